# Base run for the every-feature row of docs/replication.md: both systems through
# study_replication_network_all.yaml (tees, elbows, cracks, obstacles in all four directions).
# The camera rides on the path 0.15 m behind the ring (camera.mount: path, an articulated robot):
# a rigid boom 1.5 m long leaves the bore in the first elbow. Real sensors (IMX477, VL53L4CD). SI units.
network: study_replication_network_all.yaml
chord_tol_mm: 0.1
seed: 1
trajectory: {start_m: 0.25, spacing_m: 0.05, offset_m: [0.0, 0.0], tilt_deg: [0.0, 0.0]}
ring_head: {count: 127, radius_m: 0.015, tilt_deg: 30}
camera: {distance_behind_ring_m: 0.15, mount: path, fov_x_deg: 74.6, width: 640, height: 480}
laser: {wavelength_nm: 650, power_mW: 1.0}
render: {spp: 1, max_depth: 6}
sensor: {preset: imx477}
tof: {preset: vl53l4cd}
