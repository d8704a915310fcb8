# docs/replication.md, beyond the study: the same course under each sensor preset; the first point is
# the study-like one of study_replication_course.yaml (shared in the render cache).
base: study_replication_base.yaml
mode: zip
axes:
  sensor.preset: [ideal, webcam_lowlight, imx477, imx477]
  tof.preset: [vrep-proximity, vl53l4cd, vl53l4cd, tfmini-s]
seeds: [1, 2, 3]
detectors: [study-pattern, ring, study-quadrant, beam-residual, fusion]
metrics: [accuracy, per_kind.straight.recall, per_kind.t_junction.recall, per_kind.bend_right.recall, per_kind.crack.recall,
          events.recall, false_alarms_per_m, diameter_error_mm.mean]
