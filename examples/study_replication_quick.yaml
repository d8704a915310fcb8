# Overrides for `python -m pipescan.replication --quick` (make replication QUICK=1): every row of
# docs/replication.md from far fewer samples. The page says at its top that it is a quick run.
description: quick run - 320 x 240, 0.1 m between frames, 2-3 seeds, fewer points per axis
set:                       # every sweep whose base has the section
  camera.width: 320
  camera.height: 240
  trajectory.spacing_m: 0.1
  chord_tol_mm: 0.3
sweeps:
  course: {seeds: [1, 2, 3]}
  presets: {seeds: [1, 2]}
  camera_distance: {seeds: [1, 2], axes: {camera.distance_behind_ring_m: [0.15, 0.5, 1.5], camera.fov_x_deg: [74.6, 31.8, 11.7]}}
  dots: {count: {min: 16}}
  beams: {count: {min: 4}}
  beam_counts: {seeds: [1]}
  tilt: {seeds: [1]}
  materials: {seeds: [1, 2]}
  offcentre: {seeds: [1, 2]}
  all_features: {seeds: [1]}
