# A ring head with two cone angles (ring_head.tilt_deg: [30, 45]: two axial stations, so the
# detectors measure the robot's tilt as well as its offset), VL53L4CD ToF ring only, through the
# mixed network (every feature kind, elbows left, right, up and down), the robot 2 mm off centre
# and tilted 0.5 degrees. Units: metres, degrees.
#   python -m pipescan.render examples/two_cone_mixed.yaml --out out/two_cone_mixed
#   python -m pipescan.evaluate out/two_cone_mixed --detector beam-residual --out out/two_cone_mixed_report
# Set ring_head.tilt_deg=30 for the study's one cone to compare (docs/detectors.md, "Two cone angles").
description: Two-cone VL53L4CD ring through the mixed network, 2 mm off centre and tilted 0.5 degrees.
network: mixed
chord_tol_mm: 0.5
seed: 3
trajectory: {start_m: 0.3, spacing_m: 0.02, offset_m: [0.002, -0.001], tilt_deg: [0.5, -0.5]}
ring_head: {count: 127, radius_m: 0.015, tilt_deg: [30, 45]}
tof: {preset: vl53l4cd}
