# docs/replication.md, 5.2: the LIDAR ring saw T-junctions and bends 2.5 m ahead. How far ahead a
# beam can see is set by where it meets the wall, (R - r0) / tan(tilt): the beam tilt swept.
base: study_replication_base_tof.yaml
mode: grid
axes:
  ring_head.tilt_deg: [0.8, 2, 5, 10, 30]
seeds: [1]
detectors: [study-quadrant, beam-residual]
metrics: [accuracy, events.recall, per_kind.t_junction.recall, per_kind.bend_right.recall, false_alarms_per_m]
