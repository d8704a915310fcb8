# The study's camera-distance question (5.1: 0.5 m saw features too late, 1.5 m was chosen):
# both camera detectors, the study's course, the camera 0.05 to 1.5 m behind the ring, 2 seeds.
#   .venv/bin/python -m pipescan.sweep examples/camera_distance_sweep.yaml --out out/camera_distance
base: camera_distance_base.yaml
mode: grid
axes:
  camera.distance_behind_ring_m: [0.05, 0.15, 0.3, 0.5, 1.0, 1.5]
seeds: [1, 2]
detectors: [ring, study-pattern]
metrics: [accuracy, per_kind.t_junction.recall, per_kind.bend_right.recall, events.recall, false_alarms_per_m, diameter_error_mm.mean]
