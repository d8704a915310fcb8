# Base run for examples/camera_distance_sweep.yaml: the camera + dot ring through the study's
# course (with a lead-in, so that the camera is in the pipe at every distance swept). SI units.
network: study_course_lead_in.yaml   # relative to this file
chord_tol_mm: 0.1
seed: 1
trajectory:
  start_m: 2.3              # 0.2 m past the largest camera distance's need, 0.75 m before the first tee
  end_m: 4.95               # into the bend's first 0.15 m (a rigid boom leaves the bore further in)
  spacing_m: 0.05
ring_head: {count: 127, radius_m: 0.015, tilt_deg: 30}
camera:
  distance_behind_ring_m: 0.15
  fov_x_deg: 60
  width: 640
  height: 480
render: {spp: 2, max_depth: 6}
sensor: {preset: imx477}
