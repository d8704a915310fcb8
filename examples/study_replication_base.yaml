# Base run for docs/replication.md (make replication): both sensory systems on one ring head of
# 127 emitters through the study's course with a lead-in (study_replication_network.yaml).
# The study's geometry where it states it: the camera 1.5 m behind the ring (5.1, 4.3.3), a field
# of view that gives the ring about the study's 100 px radius at 640 x 480 (5.1: 90-110 px), the
# V-REP proximity sensor (exact ray, 5.0 on no return) and an ideal camera sensor. The sweeps set
# the rest. SI units.
network: study_replication_network.yaml   # relative to this file
chord_tol_mm: 0.1
seed: 1
trajectory:
  start_m: 2.3              # the camera 1.5 m behind the ring is 0.8 m into the pipe; 0.75 m before the first tee
  end_m: 4.95               # 0.15 m into the bend: a rigid boom leaves the bore further in (the study's robot stopped there too)
  spacing_m: 0.05
  offset_m: [0.0, 0.0]
  tilt_deg: [0.0, 0.0]
ring_head: {count: 127, radius_m: 0.015, tilt_deg: 30}
camera:
  distance_behind_ring_m: 1.5
  fov_x_deg: 11.7           # ring radius ~100 px at 640 px wide: f = 100 px x (1.5 + 0.06) m / 0.05 m
  width: 640
  height: 480
laser: {wavelength_nm: 650, power_mW: 1.0}
render: {spp: 1, max_depth: 6}
sensor: {preset: ideal}
tof: {preset: vrep-proximity}
