"""``PoseHold``: the pose of the last straight frame held through a feature (issue 14), on synthetic
scenes with the robot 3 mm off centre, and its use by ``pipescan.evaluate``."""

import math

import numpy as np
import pytest

from pipescan.detect import make_detector
from pipescan.detect.pose_hold import PoseHold, holds_pose
from pipescan.detect.synthetic import PipeScene, SyntheticCamera, range_frame
from pipescan.errors import ConfigError
from pipescan.ringhead import RingHead

RING = RingHead()
R = 0.05
TEE = dict(kind="tee", sides=("right",), feature_x_m=0.06)


@pytest.fixture(scope="module")
def cam():
    return SyntheticCamera(ring=RING)


@pytest.fixture(scope="module")
def beam():
    det = make_detector("beam-residual")
    det.calibrate([range_frame(PipeScene(R), RING, sigma_m=2e-4, seed=s) for s in range(5)])
    return det


@pytest.fixture(scope="module")
def ring(cam):
    det = make_detector("ring")
    det.calibrate([cam.frame(PipeScene(R))[0]])
    return det


def _offset(ang_deg, mm=3.0):
    return (mm * 1e-3 * math.cos(math.radians(ang_deg)), mm * 1e-3 * math.sin(math.radians(ang_deg)))


def _run(det, make, off, s_tee=(0.05, 0.06)):
    """Straight frames at s = 0, 0.01, .., 0.04 m, then the tee at ``s_tee``: (free, held) labels."""
    hold = PoseHold(det)
    frames = [(make(PipeScene(R, robot_offset_m=off)), 0.01 * k) for k in range(5)]
    frames += [(make(PipeScene(R, robot_offset_m=off, **TEE)), s) for s in s_tee]
    held = [hold.detect(f, s) for f, s in frames]
    free = [det.detect(f) for f, _ in frames]
    return free, held


@pytest.mark.parametrize("ang", [0, 90, 180, 270])
def test_beam_residual_finds_the_tee_off_centre(beam, ang):
    make = lambda sc: range_frame(sc, RING, sigma_m=2e-4, seed=3)
    free, held = _run(beam, make, _offset(ang))
    assert [d.label for d in held[:5]] == ["straight"] * 5
    for d in held[5:]:
        assert d.label == "t_junction" and d.sides == ("right",), (d.label, d.sides)
        assert d.details["pose_held_from_s_m"] == pytest.approx(0.04)
        assert d.details["free_label"] == next(f.label for f in free[5:])


@pytest.mark.parametrize("ang", [0, 90, 270])
def test_ring_finds_the_tee_off_centre(cam, ring, ang):
    make = lambda sc: cam.frame(sc, noise_sigma=2, rng=np.random.default_rng(1))[0]
    _, held = _run(ring, make, _offset(ang))
    assert [d.label for d in held[:5]] == ["straight"] * 5
    assert all(d.label == "t_junction" and d.sides == ("right",) for d in held[5:]), [(d.label, d.sides) for d in held]


def test_the_hold_matters_somewhere(beam):
    """Without the hold, a tee reached off centre reads a bend for some offset direction (why the
    hold exists): the test above would pass vacuously if single frames were already right."""
    make = lambda sc: range_frame(sc, RING, sigma_m=2e-4, seed=3)
    wrong = 0
    for ang in (0, 90, 180, 270):
        free, _ = _run(beam, make, _offset(ang))
        wrong += sum(d.label != "t_junction" for d in free[5:])
    assert wrong > 0


def test_stale_or_absent_pose_is_not_held(beam):
    make = lambda sc: range_frame(sc, RING, sigma_m=2e-4, seed=3)
    off = _offset(0)
    hold = PoseHold(beam, hold_m=0.05)
    tee = make(PipeScene(R, robot_offset_m=off, **TEE))
    # no straight frame yet: the frame is judged on its own
    assert "pose_held_from_s_m" not in hold.detect(tee, 0.0).details
    hold.detect(make(PipeScene(R, robot_offset_m=off)), 0.0)
    assert hold.axis is not None
    assert "pose_held_from_s_m" in hold.detect(tee, 0.05).details     # 5 cm on: held
    assert "pose_held_from_s_m" not in hold.detect(tee, 0.06).details  # 6 cm on: stale
    assert "pose_held_from_s_m" not in hold.detect(tee, -0.01).details  # behind it: not this run
    hold.reset()
    assert hold.axis is None


def test_a_centred_fast_path_straight_frame_gives_a_pose(beam):
    # the vectorised straight test has no cylinder fit; its linear offset is held instead
    hold = PoseHold(beam)
    d = hold.detect(range_frame(PipeScene(R, robot_offset_m=(1e-4, 0.0)), RING), 0.0)
    assert d.label == "straight" and d.axis_offset_mm is not None
    q, a, r = hold.axis
    assert r == pytest.approx(d.diameter_mm / 2e3)
    assert np.allclose(a, (1, 0, 0)) and q[1] == pytest.approx(-1e-4, abs=1e-5) and abs(q[2]) < 1e-5


def test_detectors_without_an_axis_pass_through():
    det = make_detector("study-quadrant")
    assert not holds_pose(det) and holds_pose(make_detector("ring")) and holds_pose(make_detector("beam-residual"))
    with pytest.raises(ConfigError, match="hold_m"):
        PoseHold(det, hold_m=-1)


def test_evaluate_holds_the_pose_through_a_rendered_tee(tmp_path):
    """A ToF dataset (the study's proximity model, 48 beams) with the robot 3 mm to the left, away
    from a right tee: judged frame by frame the tee reads a right bend (the tee's wall step looks like
    the offset); with the pose held from the straight frames before it, a right tee."""
    from pipescan.evaluate import evaluate
    from pipescan.render import prepare, run

    cfg = {"network": "tee_right", "chord_tol_mm": 0.5, "seed": 2,
           "trajectory": {"start_m": 0.45, "spacing_m": 0.05, "max_frames": 10, "offset_m": [0.003, 0.0]},
           "ring_head": {"count": 48, "radius_m": 0.015, "tilt_deg": 30}, "tof": {"preset": "vrep-proximity"}}
    run(prepare(cfg), tmp_path / "ds", progress=False)
    free, held = (evaluate([tmp_path / "ds"], ["beam-residual"], pose_hold=h)["detectors"]["beam-residual"] for h in (False, True))
    tee = lambda sec: [f for f in sec["frames_detail"] if f["truth"] == "t_junction" and f["scored"]]
    assert len(tee(held)) >= 2
    assert all(f["label"] == "t_junction" and f["sides"] == ["right"] and f["pose_held"] for f in tee(held))
    assert all(f["label"] == "bend_right" and not f["pose_held"] for f in tee(free))
    assert held["pose_hold"] == {"on": True, "hold_m": 1.0, "frames_held": len(tee(held)), "average_m": 0.0}
    assert free["pose_hold"]["on"] is False and held["accuracy"] > free["accuracy"]


def test_a_held_pose_keeps_its_bore_through_a_rendered_elbow(tmp_path):
    """VL53L4CD frames (noisy, whole millimetres: calibrated tol_mm ~3 mm) through a 45 degree
    left elbow. The bend's outer wall moves toward the robot; refitting the bore to it under the
    held axis (it moved the radius 2.8 mm, inside tol_mm) read the bend frames as tees with the
    wrong sides (up, down). The held bore stands where fewer than 90 % of the beams agree with the
    refit: no bend frame reads a tee, and the bend is named, on its side."""
    from pipescan.evaluate import evaluate
    from pipescan.render import prepare, run

    cfg = {"network": "elbow_left_45", "chord_tol_mm": 0.5, "seed": 2,
           "trajectory": {"start_m": 0.5, "spacing_m": 0.02, "max_frames": 25},
           "ring_head": {"count": 48, "radius_m": 0.015, "tilt_deg": 30}, "tof": {"preset": "vl53l4cd"}}
    run(prepare(cfg), tmp_path / "ds", progress=False)
    sec = evaluate([tmp_path / "ds"], ["beam-residual"])["detectors"]["beam-residual"]
    bend = [f for f in sec["frames_detail"] if f["truth"] == "bend_left" and f["scored"]]
    assert len(bend) >= 6
    held = [f for f in bend if f["pose_held"]]
    assert held and not any(f["label"] == "t_junction" for f in held), [(f["s_m"], f["label"], f["sides"]) for f in bend]
    named = [f for f in bend if f["label"] == "bend_left"]
    assert len(named) >= 2 and all(f["sides"] == ["left"] for f in named)


@pytest.mark.parametrize("ang", [0, 90, 180, 270])
def test_fusion_holds_each_sensors_pose(cam, ring, beam, ang):
    """``fusion`` through a pose hold: the camera's and the ToF ring's poses are held each on its own
    and the held detections fused. Off centre, a right tee then reads a right tee from both."""
    from pipescan.detect.fusion import fuse

    fus = make_detector("fusion")
    fus.camera, fus.lidar = ring, beam  # the calibrated sub-detectors of the fixtures
    assert not holds_pose(fus) and PoseHold(fus).enabled
    make_cam = lambda sc: cam.frame(sc, noise_sigma=2, rng=np.random.default_rng(1))[0]
    make_tof = lambda sc: range_frame(sc, RING, sigma_m=2e-4, seed=3)
    off = _offset(ang)
    scenes = [(PipeScene(R, robot_offset_m=off), 0.01 * k) for k in range(5)]
    scenes += [(PipeScene(R, robot_offset_m=off, **TEE), s) for s in (0.05, 0.06)]
    frames = [((make_cam(sc), make_tof(sc)), s) for sc, s in scenes]
    hold, h_cam, h_tof = PoseHold(fus), PoseHold(ring), PoseHold(beam)
    for (pair, s) in frames:
        got = hold.detect(pair, s)
        want = fuse(h_cam.detect(pair[0], s), h_tof.detect(pair[1], s), fus.config)
        assert (got.label, got.sides, got.diameter_mm) == (want.label, want.sides, want.diameter_mm)
    tee = [hold.detect(p, s) for p, s in frames[5:]]
    if ang == 0:  # judged frame by frame, both sensors read the tee as a right bend
        assert fus.detect(frames[5][0]).label == "bend_right"
    assert all(d.label == "t_junction" and d.sides == ("right",) for d in tee), [(d.label, d.sides) for d in tee]
    assert all(d.details["pose_held_from_s_m"] == pytest.approx(0.04) and d.details["pose_held_by"] for d in tee)
    hold.reset()
    assert all(p.axis is None for p in hold.parts.values())
