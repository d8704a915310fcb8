# docs/replication.md, 5.2: 30 LIDARs as good as 127, 8 less accurate: the counts side by side.
base: study_replication_base_tof.yaml
mode: grid
axes:
  ring_head.keep: [8, 12, 30, 64, 127]
seeds: [1, 2]
detectors: [study-quadrant, beam-residual]
metrics: [accuracy, events.recall, per_kind.t_junction.recall, per_kind.bend_right.recall, per_kind.crack.recall, false_alarms_per_m]
