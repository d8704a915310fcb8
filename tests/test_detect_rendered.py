"""Detectors on small rendered fixtures: the straight, T (right) and right-bend scenes, through the
real pipeline (mesh -> Mitsuba renders / ToF ring -> sensor -> files -> detectors).

Camera set-ups: ours (camera 0.15 m behind the ring, 90° FoV, IMX477 sensor) for ``ring``, and
the study's (the ring about 100 px in radius, as in its Figure 5.2: 0.4 m behind, 40° FoV, a
noise-free sensor like V-REP's) for ``study-pattern``; ``ring`` also runs on the study's geometry
(IMX477 and noise-free) and on 0.25 m / 60° (IMX477). The ToF ring is the study's ``vrep-proximity`` sensor for both ``study-quadrant``
and ``beam-residual``; ``beam-residual`` is also run on the VL53L4CD preset.
"""

from pathlib import Path

import numpy as np
import pytest

from pipescan.dataset import load_run
from pipescan.detect import make_detector
from pipescan.render import prepare, run
from pipescan.scene.network import load_network

pytestmark = pytest.mark.slow
TOL = 2e-4  # coarse tessellation keeps the fixtures quick


def positions():
    tee = next(f for f in load_network("tee_right", TOL).features if f.kind == "tee")
    bend = next(f for f in load_network("elbow_right_90", TOL).features if f.kind == "elbow")
    # The ring meets the wall (R - r0) / tan(30°) = 61 mm ahead of the robot: put those hits into
    # the branch mouth, and into the start of the bend.
    return {"straight": ("straight", [0.5, 0.8, 1.1]),
            "tee": ("tee_right", [tee.s_start - 0.01]),
            "bend": ("elbow_right_90", [bend.s_start, bend.s_start + 0.05])}


def render_set(root: Path, camera: dict, tof: str, sensor: str = "imx477"):
    out = {}
    for name, (net, s) in positions().items():
        cfg = {"network": net, "chord_tol_mm": TOL * 1000, "seed": 5,
               "trajectory": {"start_m": s[0], "spacing_m": max(1e-3, (s[-1] - s[0]) / max(1, len(s) - 1)),
                              "max_frames": len(s)},
               "ring_head": {"count": 127, "radius_m": 0.015, "tilt_deg": 30},
               "camera": dict(camera, width=640, height=480), "render": {"spp": 2, "max_depth": 6},
               "sensor": {"preset": sensor}, "tof": {"preset": tof}}
        run(prepare(cfg), root / name, progress=False)
        out[name] = load_run(root / name)
    return out


@pytest.fixture(scope="module")
def ours(tmp_path_factory):
    return render_set(tmp_path_factory.mktemp("ours"), {"fov_x_deg": 90, "distance_behind_ring_m": 0.15}, "vrep-proximity")


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    # The study's camera was V-REP's ideal vision sensor: the noise-free `ideal` sensor preset.
    return render_set(tmp_path_factory.mktemp("study"), {"fov_x_deg": 40, "distance_behind_ring_m": 0.4}, "vl53l4cd", "ideal")


def labels(det, frames, kind):
    out = []
    for f in frames:
        d = det.detect(getattr(f, kind))
        out.append((d.label, tuple(d.sides)))
    return out


def test_ring_on_rendered_frames(ours):
    det = make_detector("ring")
    det.calibrate([f.camera for f in ours["straight"]])
    assert det.config.nominal_diameter_mm == pytest.approx(100, abs=1.0)  # triangulated from the render
    assert labels(det, ours["straight"], "camera") == [("straight", ())] * 3
    d = det.detect(ours["tee"][0].camera)
    # An equal-bore branch opens the run's wall over -90°..90°, so the opening may reach "down".
    assert d.label == "t_junction" and d.side == "right" and "right" in d.sides and "left" not in d.sides
    assert d.diameter_mm == pytest.approx(100, abs=1.5)
    assert [lab for lab, _ in labels(det, ours["bend"], "camera")] == ["bend_right", "bend_right"]


@pytest.fixture(scope="module")
def study_imx477(tmp_path_factory):
    return render_set(tmp_path_factory.mktemp("study_imx477"), {"fov_x_deg": 40, "distance_behind_ring_m": 0.4}, "vrep-proximity")


@pytest.fixture(scope="module")
def mid_imx477(tmp_path_factory):
    return render_set(tmp_path_factory.mktemp("mid_imx477"), {"fov_x_deg": 60, "distance_behind_ring_m": 0.25}, "vrep-proximity")


@pytest.mark.parametrize("fixture", ["study_imx477", "mid_imx477", "study"])
def test_ring_across_camera_geometry(request, fixture):
    # 0.4 m behind the ring with a 40° FoV (0.25 m, 60°) the laser rays' vanishing points are off the
    # frame, the wall between camera and ring glows (interreflections, the light tracer's speckle)
    # and the saturated dots merge into one band: the dots are searched on their epipolar segments.
    frames = request.getfixturevalue(fixture)
    det = make_detector("ring")
    det.calibrate([f.camera for f in frames["straight"]])
    assert det.config.nominal_diameter_mm == pytest.approx(100, abs=1.5)
    for f in frames["straight"]:
        d = det.detect(f.camera)
        assert (d.label, d.sides) == ("straight", ()) and d.diameter_mm == pytest.approx(100, abs=1.5)
    d = det.detect(frames["tee"][0].camera)
    assert d.label == "t_junction" and "right" in d.sides and "left" not in d.sides
    assert d.diameter_mm == pytest.approx(100, abs=1.5)
    # only bend frame 0: 5 cm into the elbow (frame 1) a camera this far behind the ring is outside the pipe
    assert det.detect(frames["bend"][0].camera).label == "bend_right"
    # docs/detectors.md: frames where the camera has left the pipe (d >= 0.2 m) read unknown
    # (measured: 0 to 7 dots found there)
    assert det.detect(frames["bend"][1].camera).label == "unknown"


@pytest.mark.parametrize("name", ["study-quadrant", "beam-residual"])
def test_range_detectors_on_rendered_frames(ours, name):
    det = make_detector(name)
    det.calibrate([f.tof for f in ours["straight"]])
    assert labels(det, ours["straight"], "tof") == [("straight", ())] * 3
    assert labels(det, ours["tee"], "tof") == [("t_junction", ("right",))]
    assert [lab for lab, _ in labels(det, ours["bend"], "tof")] == ["bend_right", "bend_right"]


def test_beam_residual_on_vl53l4cd_sees_the_tee(study):
    det = make_detector("beam-residual")
    det.calibrate([f.tof for f in study["straight"]])
    assert labels(det, study["straight"], "tof") == [("straight", ())] * 3
    assert labels(det, study["tee"], "tof") == [("t_junction", ("right",))]
    # The wide 18° cone reads a few mm short (97.6-97.8 mm on the three straight frames, the narrow
    # vrep-proximity beams 99.88 mm on the same scene); the footprint model takes that out (100.26
    # mm measured), and without it the short reading is back.
    for f in study["straight"]:
        assert 99.5 < det.detect(f.tof).diameter_mm < 100.6
    raw = make_detector("beam-residual", footprint_model=False)
    raw.calibrate([f.tof for f in study["straight"]])
    for f in study["straight"]:
        assert 96.5 < raw.detect(f.tof).diameter_mm < 99.0


def test_study_pattern_on_rendered_frames(study):
    det = make_detector("study-pattern")
    det.calibrate([f.camera for f in study["straight"]])
    # The Hough circle is the ring's image: the ring meets the 50 mm wall (R - r0) / tan 30° =
    # 60.6 mm ahead of the ring, 0.4606 m in front of the camera, f = 320 / tan 20° = 879.2 px:
    # radius 879.2 x 0.05 / 0.4606 = 95.4 px (measured 92.9-97.9: the ring of dots is ~5 px thick),
    # centred on the principal point (319.5, 239.5). Measured with the dots at their configured
    # power (ideal sensor, dots saturated): centres (319.5, 239.5) twice and (318.5, 242.5) with
    # radius 95.4 instead of 97.9 px: HoughCircles' circle jumps between accumulator cells together,
    # so the bound is 3.5 px (it was 2 px when the dots carried 0.717 P and saturated less).
    for f in study["straight"]:
        d = det.detect(f.camera)
        assert d.label == "straight"
        assert abs(d.details["radius_px"] - 95.4) < 3.5, d.details["radius_px"]
        assert np.hypot(*(np.asarray(d.details["centre_px"]) - (319.5, 239.5))) < 3.5, d.details["centre_px"]
    # The study's own finding: Algorithm 1 does not always see the right bend. It may miss it or
    # defer (unknown), but it must not report a feature on the wrong side; and 5 cm into the elbow, where the camera
    # 0.4 m behind the ring has left the pipe and sees no ring, it reads unknown.
    # (With the dots at their configured power the first bend frame reads unknown, the study's
    # "decision making required": no feature, so no wrong side.)
    got = [lab for lab, _ in labels(det, study["bend"], "camera")]
    assert got[0] in {"straight", "bend_right", "unknown"} and got[1] == "unknown"


@pytest.mark.xfail(strict=True, reason="finding: on physically rendered frames Algorithm 1 misses this T "
                   "(Hough keeps fitting the intact part of the ring, so the radius stays in the straight band); "
                   "with sensor noise its a/b/c rule calls it a crack instead (docs/detectors.md)")
def test_study_pattern_sees_the_tee(study):
    det = make_detector("study-pattern")
    det.calibrate([f.camera for f in study["straight"]])
    assert labels(det, study["tee"], "camera")[0][0] == "t_junction"


def test_ring_on_a_bayer_sensor_finds_every_dot(tmp_path):
    """Sub-pixel dots on an RGGB mosaic: a dot off a red site is dimmer after demosaicing. With the
    wider pre-filter on Bayer images every dot is found (with the mono-sensor filter 5 of 64 were
    lost and the gaps read as a crack)."""
    cfg = {"network": "straight", "chord_tol_mm": TOL * 1000, "seed": 2,
           "trajectory": {"start_m": 0.3, "spacing_m": 0.2, "max_frames": 4}, "ring_head": {"count": 64},
           "camera": {"width": 320, "height": 240, "fov_x_deg": 90}, "render": {"spp": 1, "max_depth": 4},
           "sensor": {"preset": "imx477"}}
    run(prepare(cfg), tmp_path / "run", progress=False)
    frames = load_run(tmp_path / "run")
    assert frames[0].camera.meta["sensor"]["bayer"]
    det = make_detector("ring")
    det.calibrate([f.camera for f in frames[:2]])
    for f in frames:
        d = det.detect(f.camera)
        assert d.label == "straight" and d.details["n_dots"] == 64
        assert d.diameter_mm == pytest.approx(100, abs=1.5)
