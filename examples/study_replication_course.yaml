# docs/replication.md, study rows: the study-like world (ideal camera sensor, V-REP proximity ToF)
# through the study's course, 10 seeds (the study ran its course 10 times, 5.2), all detectors.
#   .venv/bin/python -m pipescan.sweep examples/study_replication_course.yaml
base: study_replication_base.yaml
mode: grid
axes:
  sensor.preset: [ideal]
seeds: {count: 10, start: 1}
detectors: [study-pattern, ring, study-quadrant, beam-residual, fusion]
metrics: [accuracy, per_kind.straight.recall, per_kind.t_junction.recall, per_kind.bend_right.recall, per_kind.crack.recall,
          events.recall, events.precision, false_alarms_per_m, diameter_error_mm.mean, diameter_error_mm.std]
