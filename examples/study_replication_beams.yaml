# docs/replication.md, 5.2: 30 LIDARs give the same results as 127. Minimum-count search over the
# beams kept evenly spread, holding the features found as tracker events (events.recall).
base: study_replication_base_tof.yaml
mode: minimum-count
count: {key: ring_head.keep, min: 4, max: 127}
metric: events.recall
tolerance: 0.0
seeds: [1]
detectors: [study-quadrant, beam-residual]
metrics: [accuracy, events.recall, per_kind.t_junction.recall, per_kind.bend_right.recall, per_kind.crack.recall]
