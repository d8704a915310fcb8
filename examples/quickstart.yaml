# Quickstart: a few frames through the study's course with both sensory systems, small enough to
# render in well under a minute on a laptop CPU:
#   python -m pipescan.render examples/quickstart.yaml --out out/quickstart
# For the full demo see study_course.yaml (640 x 480, 127 emitters, 28 frames).
description: Quickstart, 6 frames of the study's course, camera + dot ring and a VL53L4CD ring.
network: study_course
chord_tol_mm: 0.1           # coarse tessellation: fast to build, range error <= 0.2 mm
seed: 1
trajectory:
  start_m: 0.25             # the camera (0.15 m behind the ring) starts inside the pipe
  spacing_m: 0.2
  max_frames: 6
ring_head:
  count: 64
  radius_m: 0.015
  tilt_deg: 30
camera:
  distance_behind_ring_m: 0.15
  fov_x_deg: 90
  width: 320
  height: 240
  f_number: 2.0
  exposure_s: 0.033
laser:
  wavelength_nm: 650
  power_mW: 1.0
render:
  spp: 1                    # the preview: 1 light-traced sample; leave spp out (auto) for converged frames, ~10 s a frame here
  max_depth: 6
sensor:
  preset: imx477
tof:
  preset: vl53l4cd
