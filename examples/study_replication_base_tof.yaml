# Base run for the ToF-only sweeps of docs/replication.md (beam counts, beam tilt): the LIDAR ring
# alone through study_replication_network.yaml, from 0.25 m, so that beams tilted almost along the
# axis (which meet the wall up to 2.75 m ahead) see a straight stretch before the first tee. SI units.
network: study_replication_network.yaml
chord_tol_mm: 0.1
seed: 1
trajectory: {start_m: 0.25, end_m: 4.95, spacing_m: 0.05, offset_m: [0.0, 0.0], tilt_deg: [0.0, 0.0]}
ring_head: {count: 127, radius_m: 0.015, tilt_deg: 30}
tof: {preset: vrep-proximity}
