# docs/replication.md, beyond the study: the robot off the pipe's axis (to the left), real sensors.
base: study_replication_base.yaml
set: {sensor.preset: imx477, tof.preset: vl53l4cd}
mode: grid
axes:
  trajectory.offset_m: [[0.0, 0.0], [0.003, 0.0], [0.008, 0.0]]
seeds: [1, 2, 3]
detectors: [study-pattern, ring, study-quadrant, beam-residual, fusion]
metrics: [accuracy, per_kind.t_junction.recall, per_kind.bend_right.recall, per_kind.crack.recall, events.recall, false_alarms_per_m, diameter_error_mm.mean]
