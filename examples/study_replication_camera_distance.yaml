# docs/replication.md, 5.1: the camera 0.5 m behind the ring saw features too late, 1.5 m worked.
# Camera distance zipped with the field of view that keeps the ring at ~100 px radius at 640 px
# (fov = 2 atan(320 / (2000 (d + 0.06)))), so that only the viewpoint changes, not the ring's size.
base: study_replication_base.yaml
mode: zip
axes:
  camera.distance_behind_ring_m: [0.15, 0.5, 1.0, 1.5]
  camera.fov_x_deg: [74.6, 31.8, 17.2, 11.7]
seeds: [1, 2, 3]
detectors: [study-pattern, ring]
metrics: [accuracy, per_kind.t_junction.recall, per_kind.bend_right.recall, events.recall, false_alarms_per_m]
