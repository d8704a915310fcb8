# Base run for examples/minimum_count.yaml: both sensory systems on one ring head through the
# study's course, at a coarse frame spacing. SI units.
network: study_course
chord_tol_mm: 0.1
seed: 1
trajectory: {start_m: 0.25, spacing_m: 0.1, max_frames: 33}
ring_head: {count: 127, radius_m: 0.015, tilt_deg: 30}
camera: {distance_behind_ring_m: 0.15, fov_x_deg: 90, width: 320, height: 240}
render: {spp: 1, max_depth: 6}
sensor: {preset: imx477}
tof: {preset: vrep-proximity}
