# docs/replication.md, beyond the study: both systems and their fusion on one network with every
# feature kind in every direction.
base: study_replication_base_all.yaml
mode: grid
axes:
  sensor.preset: [imx477]
seeds: [1, 2, 3]
detectors: [study-pattern, ring, study-quadrant, beam-residual, fusion]
metrics: [accuracy, per_kind.t_junction.recall, per_kind.t_junction.side_accuracy, per_kind.bend_left.recall, per_kind.bend_right.recall,
          per_kind.bend_up.recall, per_kind.bend_down.recall, per_kind.crack.recall, per_kind.obstacle.recall, events.recall, false_alarms_per_m]
