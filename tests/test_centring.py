"""Centring as a score: the pose-aware detectors' fitted pipe axis against the robot's true pose.

``trajectory.pose_in_pipe`` inverts ``robot_pose`` (any direction the network runs in, any offset
and tilt); ``python -m pipescan.evaluate`` reports the error of the fitted offset and tilt on the
straight-truth frames of a rendered off-centre, tilted run, and nothing for the study's detectors.
"""

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from pipescan.evaluate import main as evaluate_main
from pipescan.render import prepare, run
from pipescan.scene.network import load_network
from pipescan.scoring import FrameTruth, centring
from pipescan.trajectory import TrajectoryConfig, pose_in_pipe, robot_pose

_NET = {}


def _net(name):
    if name not in _NET:
        _NET[name] = load_network(name, None)
    return _NET[name]


@settings(max_examples=60, deadline=None)
@given(name=st.sampled_from(["straight", "elbow_left_90", "tee_up"]), frac=st.floats(0.02, 0.98),
       left=st.floats(-0.008, 0.008), up=st.floats(-0.008, 0.008), yaw=st.floats(-10, 10), pitch=st.floats(-10, 10))
def test_pose_in_pipe_inverts_robot_pose(name, frac, left, up, yaw, pitch):
    net = _net(name)
    s = frac * net.length
    T = robot_pose(net, s, TrajectoryConfig(offset_m=(left, up), tilt_deg=(yaw, pitch)))
    (l, u), (y, p) = pose_in_pipe(net, s, T)
    assert (l, u) == pytest.approx((left, up), abs=1e-12)
    assert (y, p) == pytest.approx((yaw, pitch), abs=1e-9)


def test_pose_in_pipe_signs_against_the_geometry():
    """Offset left = the robot origin moved along the path frame's left axis; yaw left = the nose
    turned toward it; pitch = nose down (the conventions of trajectory.offset_m / tilt_deg)."""
    net = _net("elbow_left_90")
    s = 1.3  # in the straight after the elbow: the pipe runs along +y there
    f = net.frame_at(s)
    T = np.eye(4)
    T[:3, :3] = f.R
    T[:3, 3] = f.o + 0.004 * f.l
    assert pose_in_pipe(net, s, T)[0] == pytest.approx((0.004, 0.0))
    a = math.radians(2.0)
    T[:3, 0] = math.cos(a) * f.t - math.sin(a) * f.u  # nose down
    assert pose_in_pipe(net, s, T)[1] == pytest.approx((0.0, 2.0))


def test_centring_score_by_hand():
    tr = [FrameTruth(i, 0.1 * i, "straight", (), -1, axis_offset_mm=(3.0, 0.0), axis_tilt_deg=(1.0, 0.0)) for i in range(3)]

    class D:
        def __init__(self, off, tilt):
            self.axis_offset_mm, self.axis_tilt_deg = off, tilt

    c = centring(list(zip(tr, [D((3.0, 0.4), (1.0, 0.0)), D((2.7, 0.0), None), D(None, None)])))
    assert c["frames"] == 2 and c["frames_without_pose"] == 1
    assert c["offset_error_mm"]["worst"] == pytest.approx(0.4)
    assert c["offset_error_mm"]["rms"] == pytest.approx(math.sqrt((0.16 + 0.09) / 2))
    assert c["tilt_error_deg"]["worst"] == pytest.approx(1.0)  # a tilt not reported counts as 0
    assert centring(list(zip(tr, [D(None, None)] * 3))) is None


@pytest.mark.slow
def test_evaluate_reports_centring_on_an_off_centre_tilted_run(tmp_path, variant):
    cfg = {"network": "straight", "chord_tol_mm": 0.2, "seed": 4,
           "trajectory": {"start_m": 0.4, "spacing_m": 0.05, "max_frames": 10, "offset_m": [0.002, -0.001], "tilt_deg": [1.0, 0.5]},
           "ring_head": {"count": 127, "radius_m": 0.015, "tilt_deg": [20.0, 60.0]}, "tof": {"preset": "vl53l4cd"}}
    run(prepare(cfg), tmp_path / "ds", progress=False)
    out = tmp_path / "rep"
    assert evaluate_main([str(tmp_path / "ds"), "--detector", "beam-residual", "--detector", "study-quadrant",
                          "--calibrate-on", "0:3", "--out", str(out)]) == 0
    rep = json.loads((out / "report.json").read_text())
    c = rep["detectors"]["beam-residual"]["centring"]
    assert c["largest_true_offset_mm"] == pytest.approx(math.hypot(2.0, 1.0))
    assert c["largest_true_tilt_deg"] == pytest.approx(math.hypot(1.0, 0.5))
    assert c["frames"] + c["frames_without_pose"] == 7  # 10 frames, 3 calibrated on (not scored)
    assert c["frames"] >= 6
    # calibrated on these off-centre frames, the fitted axis is still the true one to the sensor's noise
    assert c["offset_error_mm"]["worst"] < 0.5 and c["tilt_error_deg"]["rms"] < 0.3  # measured 0.29 mm, 0.10 deg
    assert rep["detectors"]["study-quadrant"]["centring"] is None
    assert "## Centring" in (out / "report.md").read_text()
    # the detector's own options from the command line, and the pose averaged over 0.1 m
    out2 = tmp_path / "rep2"
    assert evaluate_main([str(tmp_path / "ds"), "--detector", "beam-residual", "--calibrate-on", "0:3",
                          "--set", "beam-residual.footprint_wall=mill_scale_steel", "--set", "beam-residual.noise_k=4.5",
                          "--pose-average-m", "0.1", "--out", str(out2)]) == 0
    sec = json.loads((out2 / "report.json").read_text())["detectors"]["beam-residual"]
    assert sec["params"] == {"footprint_wall": "mill_scale_steel", "noise_k": 4.5}
    assert sec["pose_hold"]["average_m"] == 0.1
    c2 = sec["centring"]
    assert c2["frames"] >= 4 and c2["offset_error_mm"]["worst"] < 0.5 and c2["tilt_error_deg"]["rms"] < 0.3


@pytest.mark.slow
def test_evaluate_calibrates_on_a_jig_of_known_bore(tmp_path, variant):
    """A centred jig dataset of known bore (``--calibrate-on JIG --reference-bore-mm 100``):
    beam-residual's units get absolute range offsets, and the fitted axis of an off-centre, tilted
    run on polished steel (20/60 cones, 50 ms, the wall's BRDF named, pose averaged over 0.2 m) is
    the true one to 0.1 mm and 0.1 deg rms (measured 0.06 / 0.07; calibrated without the bore,
    0.32 mm and 0.28 deg). The study's detector has no use for the bore and ignores it."""
    spec = tmp_path / "polished.yaml"
    spec.write_text("name: straight_polished\nbore_mm: 100\nwall_mm: 4\nmaterial: polished_steel\n"
                    "segments:\n  - {kind: straight, length_mm: 2000}\n")
    cfg = {"network": str(spec), "chord_tol_mm": 0.2, "seed": 7,
           "trajectory": {"start_m": 0.4, "spacing_m": 0.05, "max_frames": 14, "offset_m": [0.002, 0.0022], "tilt_deg": [1.0, -1.1]},
           "ring_head": {"count": 127, "radius_m": 0.015, "tilt_deg": [20.0, 60.0]},
           "tof": {"preset": "vl53l4cd", "optics": {"integration_time_s": 0.05}}}
    run(prepare(cfg), tmp_path / "ds", progress=False)
    jig = dict(cfg, seed=8, trajectory={"start_m": 0.4, "spacing_m": 0.05, "max_frames": 25})
    run(prepare(jig), tmp_path / "jig", progress=False)
    out = tmp_path / "rep"
    assert evaluate_main([str(tmp_path / "ds"), "--detector", "beam-residual", "--detector", "study-quadrant",
                          "--calibrate-on", str(tmp_path / "jig"), "--max-calibration-frames", "25", "--reference-bore-mm", "100",
                          "--set", "beam-residual.footprint_wall=polished_steel", "--pose-average-m", "0.2", "--out", str(out)]) == 0
    rep = json.loads((out / "report.json").read_text())
    br = rep["detectors"]["beam-residual"]
    assert br["calibration"]["reference_bore_mm"] == 100.0 and br["calibration"]["frames"] == 25 and br["calibration"]["per_unit"]
    assert "reference_bore_mm" not in rep["detectors"]["study-quadrant"]["calibration"]
    c = br["centring"]
    assert c["frames"] == 14
    assert c["offset_error_mm"]["rms"] < 0.15 and c["tilt_error_deg"]["rms"] < 0.12, c


@pytest.mark.slow
def test_a_jig_takes_out_the_units_part_to_part_bias(tmp_path, variant):
    """VL53L4CD units differ part to part (the preset's bias_sigma_m, 1.8 mm): on the default one-cone
    head of 64 the biases' first harmonic reads as the centred robot 0.5 mm off (measured 0.55 mm
    rms; 0.10 mm with bias_sigma_m 0). A jig of known bore measures every unit's own offset:
    0.10 mm, and the diameter error 0.44 -> 0.04 mm."""
    cfg = {"network": "straight", "seed": 3, "trajectory": {"start_m": 0.3, "spacing_m": 0.1, "max_frames": 10},
           "ring_head": {"count": 64, "radius_m": 0.015, "tilt_deg": 30}, "tof": {"preset": "vl53l4cd"}}
    run(prepare(cfg), tmp_path / "ds", progress=False)
    run(prepare(dict(cfg, seed=9, trajectory=dict(cfg["trajectory"], max_frames=12))), tmp_path / "jig", progress=False)
    got = {}
    for name, extra in (("own", []), ("with_jig", ["--calibrate-on", str(tmp_path / "jig"), "--max-calibration-frames", "12",
                                             "--reference-bore-mm", "100"])):
        out = tmp_path / name
        assert evaluate_main([str(tmp_path / "ds"), "--detector", "beam-residual", "--no-plots", "--out", str(out), *extra]) == 0
        got[name] = json.loads((out / "report.json").read_text())["detectors"]["beam-residual"]
    assert got["with_jig"]["calibration"]["per_unit"]
    own, jig = got["own"]["centring"]["offset_error_mm"]["rms"], got["with_jig"]["centring"]["offset_error_mm"]["rms"]
    assert own > 0.35 and jig < 0.25, (own, jig)
    assert abs(got["with_jig"]["diameter_error_mm"]["mean"]) < 0.15 < abs(got["own"]["diameter_error_mm"]["mean"])


@pytest.mark.parametrize("args,field", [
    (["--set", "beam-residual.footprint_walll=pvc"], "footprint_walll"),
    (["--set", "beam-residual.footprint_wall=pvc"], "footprint_wall"),
    (["--set", "beam-residual.tol_mm=abc"], "tol_mm"),
    (["--set", "nosuch.tol_mm=1"], "nosuch"),
    (["--set", "tol_mm=1"], "--set"),
    (["--pose-average-m", "5"], "--pose-average-m"),
    (["--reference-bore-mm", "-5"], "--reference-bore-mm"),
])
def test_evaluate_refuses_bad_detector_options(tmp_path, capsys, args, field):
    """Checked before any work: exit 2, the field named, no report written."""
    ds = tmp_path / "ds"
    ds.mkdir()
    (ds / "run.json").write_text(json.dumps({"config": {"network": "straight"}}))
    out = tmp_path / "rep"
    assert evaluate_main([str(ds), "--detector", "beam-residual", "--out", str(out), *args]) == 2
    assert field in capsys.readouterr().err
    assert not out.exists()
