# docs/replication.md, beyond the study: polished, mill-scale and rusted steel, real sensors.
# Network paths are relative to this file.
base: study_replication_base.yaml
set: {sensor.preset: imx477, tof.preset: vl53l4cd}
mode: grid
axes:
  network: [study_replication_network_polished.yaml, study_replication_network.yaml, study_replication_network_rusted.yaml]
seeds: [1, 2, 3]
detectors: [study-pattern, ring, study-quadrant, beam-residual, fusion]
metrics: [accuracy, per_kind.t_junction.recall, per_kind.bend_right.recall, per_kind.crack.recall, events.recall, false_alarms_per_m, diameter_error_mm.mean]
