"""Issue 14's robustness matrix: robot offset {0, 2, 5 mm} x tilt {0, 1, 2 deg} on a straight 100 mm pipe.

Synthetic, the full matrix for ``ring`` (laser-dot images) and ``beam-residual`` (range tables), the
offset split between left and up and the tilt between yaw and pitch, at three noise levels standing
in for the walls (clean, and the image / range noise of a rough wall). Rendered (slow): one corner,
5 mm and 2 deg on mill-scale steel, through the real pipeline (``benchmarks/accuracy_robustness.py``
runs all 27 cases).

What one ring can tell (see ``fit_pipe_pose``): to first order only the bore at the ring's station,
``offset + x0 tilt`` (x0 = 61 mm ahead), and the diameter. The tilt shows in second order; it is
checked exactly on clean inputs and through the apparent offset at the station on noisy ones.
"""

import itertools
import math

import numpy as np
import pytest

from pipescan.detect import make_detector
from pipescan.detect.synthetic import PipeScene, SyntheticCamera, range_frame
from pipescan.ringhead import RingHead

RING = RingHead()
R = 0.05
X0 = (R - RING.radius_m) / math.tan(RING.alpha)
CASES = list(itertools.product([0.0, 2.0, 5.0], [0.0, 1.0, 2.0]))
NOISE = {"clean": (0.0, 0.0), "mild": (2.0, 1e-4), "rough": (6.0, 3e-4)}  # image sigma (DN), range sigma (m)


def apparent(off_mm, tilt_rad):
    """The robot's offset (left, up), mm, from the bore at the ring's station: a yaw to the left
    moves the axis there to the right (the robot looks further left), a nose-down pitch moves it up."""
    return np.array([off_mm[0] + 1e3 * X0 * tilt_rad[0], off_mm[1] - 1e3 * X0 * tilt_rad[1]])


def scene(off_mm, tilt_deg):
    o, t = off_mm / 1e3 / math.sqrt(2), tilt_deg / math.sqrt(2)
    return PipeScene(R, robot_offset_m=(o, o), robot_tilt_deg=(t, t))


@pytest.fixture(scope="module")
def setup():
    cam = SyntheticCamera(ring=RING)
    ring, beam = make_detector("ring"), make_detector("beam-residual")
    ring.calibrate([cam.frame(PipeScene(R), noise_sigma=2.0, rng=np.random.default_rng(9))[0]])
    tilted = make_detector("ring", pose_fit_tilt=True)  # the tilt fit (off by default) on clean images
    tilted.calibrate([cam.frame(PipeScene(R))[0]])
    beam.calibrate([range_frame(PipeScene(R), RING, sigma_m=1e-4, seed=s) for s in range(5)])
    return cam, ring, beam, tilted


@pytest.mark.parametrize("noise", list(NOISE))
def test_matrix_synthetic(setup, noise):
    cam, _, _, tilted = setup
    sig_img, sig_r = NOISE[noise]
    # calibrated once per wall (noise level) on the centred robot, as the rendered benchmark does
    ring, beam = make_detector("ring"), make_detector("beam-residual")
    ring.calibrate([cam.frame(PipeScene(R), noise_sigma=sig_img, rng=np.random.default_rng(90 + k))[0] for k in range(2)])
    beam.calibrate([range_frame(PipeScene(R), RING, sigma_m=sig_r, seed=90 + k) for k in range(5)])
    bad = []
    for (off, tilt), seed in zip(CASES, range(100)):
        o, t = off / math.sqrt(2), tilt / math.sqrt(2)
        sc = scene(off, tilt)
        for det, frames in ((ring, [cam.frame(sc, noise_sigma=sig_img, rng=np.random.default_rng(seed + k))[0] for k in range(2)]),
                            (beam, [range_frame(sc, RING, sigma_m=sig_r, seed=seed + k) for k in range(2)])):
            for fr in frames:
                d = det.detect(fr)
                tl = np.radians(d.axis_tilt_deg) if d.axis_tilt_deg is not None else np.zeros(2)
                app = apparent(d.axis_offset_mm, tl) - apparent((o, o), np.radians((t, t)))
                err = [d.label != "straight", abs(d.diameter_mm - 100) > 0.5, np.hypot(*app) > 0.5]
                if noise == "clean" and det is ring:
                    # exact inputs: with the tilt fit on, the tilt itself (second order) is found
                    dt = tilted.detect(fr)
                    tt = np.array(dt.axis_tilt_deg if dt.axis_tilt_deg is not None else (0.0, 0.0))
                    err += [dt.label != "straight", np.hypot(dt.axis_offset_mm[0] - o, dt.axis_offset_mm[1] - o) > 0.5,
                            np.hypot(*(tt - t)) > 0.2]
                if any(err):
                    bad.append((det.name, off, tilt, d.label, round(d.diameter_mm, 2), d.axis_offset_mm, d.axis_tilt_deg))
    assert not bad, bad


@pytest.mark.slow
def test_matrix_rendered_corner(tmp_path):
    import importlib.util
    from pathlib import Path

    spec = importlib.util.spec_from_file_location("acc", Path(__file__).parent.parent / "benchmarks" / "accuracy_robustness.py")
    acc = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(acc)
    base = acc.render_case(tmp_path, "mill_scale_steel", 0.0, 0.0, frames=2)
    case = acc.render_case(tmp_path, "mill_scale_steel", 5.0, 2.0, frames=2)
    ring, beam = make_detector("ring"), make_detector("beam-residual")
    ring.calibrate([f.camera for f in base])
    beam.calibrate([f.tof for f in base])
    s = acc.score(ring, case, "camera", 5.0, 2.0)
    assert s["straight"] == 1.0 and s["dD"] <= 0.5
    # the apparent offset at the ring's station is what one rendered ring fixes
    for f in case:
        d = ring.detect(f.camera)
        tl = np.radians(d.axis_tilt_deg or (0.0, 0.0))
        o, t = 5.0 / math.sqrt(2), math.radians(2.0 / math.sqrt(2))
        app = apparent(d.axis_offset_mm, tl) - apparent((o, o), (t, t))
        assert np.hypot(*app) <= 0.5, (d.axis_offset_mm, d.axis_tilt_deg)
    assert acc.score(beam, case, "tof", 5.0, 2.0)["straight"] == 1.0


def test_matrix_rendered_polished_two_cones_auto_exposure(tmp_path):
    """The case polished steel lost a frame in (5 mm off, 1 deg), two cones, 640 x 480, the camera
    metered on the dots: the continuity reference followed the off-centre slope of the band radii
    badly and two dots were taken at their ghosts (`crack`). Read straight, pose within the goal."""
    import importlib.util
    from pathlib import Path

    spec = importlib.util.spec_from_file_location("acc", Path(__file__).parent.parent / "benchmarks" / "accuracy_robustness.py")
    acc = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(acc)
    kw = dict(frames=1, width=640, height=480, cone_tilts=(30.0, 45.0), exposure_s="auto")
    base = acc.render_case(tmp_path, "polished_steel", 0.0, 0.0, **kw)
    case = acc.render_case(tmp_path, "polished_steel", 5.0, 1.0, **kw)
    ring = make_detector("ring")
    ring.calibrate([f.camera for f in base])
    s = acc.score(ring, case, "camera", 5.0, 1.0)
    assert s["straight"] == 1.0 and s["dD"] <= 0.5 and s["dO"] <= 0.5 and s["dT"] <= 0.2, s


def test_matrix_rendered_polished_two_cones_saturated_dots(tmp_path):
    """The frame polished steel lost at the fixed 33 ms (centred, 2 deg, second frame), two cones,
    640 x 480: the dots saturate, a third dot's tail in a band was as bright as a dot and masked
    the dot beyond, which was taken at a ghost 65 px along its band (`t_junction`)."""
    import importlib.util
    from pathlib import Path

    spec = importlib.util.spec_from_file_location("acc", Path(__file__).parent.parent / "benchmarks" / "accuracy_robustness.py")
    acc = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(acc)
    kw = dict(width=640, height=480, cone_tilts=(30.0, 45.0))
    base = acc.render_case(tmp_path, "polished_steel", 0.0, 0.0, frames=1, **kw)
    case = acc.render_case(tmp_path, "polished_steel", 0.0, 2.0, frames=2, **kw)
    ring = make_detector("ring")
    ring.calibrate([f.camera for f in base])
    s = acc.score(ring, case[1:], "camera", 0.0, 2.0)
    assert s["straight"] == 1.0 and s["dD"] <= 0.5 and s["dO"] <= 0.5 and s["dT"] <= 0.2, s


def test_matrix_rendered_polished_tof_glossy_footprint(tmp_path):
    """beam-residual on polished steel, the matrix's worst ToF corner (5 mm off, 2 deg): 20/60 deg
    cones, a 50 ms integration, the pose averaged over 0.2 m, the wall's BRDF in the footprint
    model (``footprint_wall: polished_steel``). Noise-free the Lambertian model leaves the grazing
    cone's footprint 0.5 mm sd off around the ring at this pose; with the glossy BRDF the tilt is
    within the goal and the Lambertian reading of the same frames is not (12 frames, 8 scored:
    tilt 0.14 against 0.33 deg, offset 0.12 / 0.13 mm, dD 0.20 / 0.21 mm)."""
    import importlib.util
    from pathlib import Path

    spec = importlib.util.spec_from_file_location("acc", Path(__file__).parent.parent / "benchmarks" / "accuracy_robustness.py")
    acc = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(acc)
    kw = dict(frames=12, camera=False, cone_tilts=(20.0, 60.0), spacing_m=0.05, tof_integration_s=0.05)
    base = acc.render_case(tmp_path, "polished_steel", 0.0, 0.0, **kw)
    case = acc.render_case(tmp_path, "polished_steel", 5.0, 2.0, **kw)
    got = {}
    for wall in ("polished_steel", "lambertian"):
        det = make_detector("beam-residual", footprint_wall=wall)
        det.calibrate([f.tof for f in base], reference_diameter_mm=100)
        got[wall] = acc.score(det, case, "tof", 5.0, 2.0, average_m=0.2)
    s = got["polished_steel"]
    assert s["n"] >= 6 and s["straight"] == 1.0 and s["dD"] <= 0.5 and s["dO"] <= 0.5 and s["dT"] <= 0.2, got
    assert got["lambertian"]["dT"] > s["dT"] + 0.05, got
