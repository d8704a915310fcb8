# docs/replication.md, 5.1: at least 97 of 127 dots are needed for Algorithm 1 (with 97 "the
# straight pipe could still be detected"). Minimum-count search over the dots kept evenly spread.
base: study_replication_base.yaml
set: {tof: null}
mode: minimum-count
count: {key: ring_head.keep, min: 4, max: 127}
metric: per_kind.straight.recall
tolerance: 0.05
seeds: [1]
detectors: [study-pattern, ring]
metrics: [accuracy, per_kind.straight.recall, events.recall, diameter_error_mm.mean]
