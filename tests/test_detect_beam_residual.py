"""beam-residual: labels, diameter, distance and status codes on analytic range tables."""

import numpy as np
import pytest

from pipescan.detect import make_detector
from pipescan.errors import ConfigError
from pipescan.detect.synthetic import PipeScene, range_frame
from pipescan.ringhead import RingHead

RING = RingHead()
R = 0.05
SCENES = {
    "straight": (PipeScene(R), "straight", ()),
    "tee_right": (PipeScene(R, "tee", sides=("right",), feature_x_m=0.06), "t_junction", ("right",)),
    "tee_left": (PipeScene(R, "tee", sides=("left",), feature_x_m=0.06), "t_junction", ("left",)),
    "cross": (PipeScene(R, "tee", sides=("left", "right"), feature_x_m=0.06), "t_junction", ("left", "right")),
    "bend_right": (PipeScene(R, "bend", side="right", feature_x_m=0.02, bend_radius_m=3 * R), "bend_right", ("right",)),
    "bend_left": (PipeScene(R, "bend", side="left", feature_x_m=0.02, bend_radius_m=3 * R), "bend_left", ("left",)),
    "bend_up": (PipeScene(R, "bend", side="up", feature_x_m=0.02, bend_radius_m=3 * R), "bend_up", ("up",)),
    "bend_down": (PipeScene(R, "bend", side="down", feature_x_m=0.02, bend_radius_m=3 * R), "bend_down", ("down",)),
    "crack": (PipeScene(R, "crack", crack_phi_deg=(-10, 10)), "crack", ("right",)),
    "obstacle": (PipeScene(R, "obstacle", side="down", feature_x_m=0.06), "obstacle", ("down",)),
    "closed_end": (PipeScene(R, "cap", feature_x_m=0.025), "obstacle", ()),
    "reducer": (PipeScene(R, "reducer", feature_x_m=0.0, bore2_radius_m=0.045, reducer_length_m=0.01), "diameter_change", ()),
    "dent": (PipeScene(R, "dent", side="up", feature_x_m=0.06, dent_depth_m=0.0015), "diameter_change", ("up",)),
    "ovality": (PipeScene(R, "ovality", ovality=0.03), "diameter_change", ()),
}


@pytest.fixture(scope="module")
def det():
    d = make_detector("beam-residual")
    d.calibrate([range_frame(PipeScene(R), RING)])
    return d


@pytest.mark.parametrize("name", list(SCENES))
def test_labels(det, name):
    scene, label, sides = SCENES[name]
    d = det.detect(range_frame(scene, RING))
    assert d.label == label, d.details.get("reason")
    if sides:
        assert d.sides == sides


@pytest.mark.parametrize("bore_mm", [65, 100, 125])
def test_diameter_from_ranges(bore_mm):
    d = make_detector("beam-residual").detect(range_frame(PipeScene(bore_mm / 2000), RING))
    assert d.label == "straight" and abs(d.diameter_mm - bore_mm) < 1e-3


def test_diameter_with_noise():
    # 1 mm range noise (a good short-range ToF): the median over 127 beams gives ~0.1 mm
    errs = []
    det = make_detector("beam-residual")
    for s in range(20):
        fr = range_frame(PipeScene(R), RING, sigma_m=0.001, rng=np.random.default_rng(s))
        errs.append(det.detect(fr).diameter_mm - 100)
    assert abs(np.mean(errs)) < 0.1 and np.std(errs) < 0.25


def test_distance_ahead(det):
    d = det.detect(range_frame(SCENES["tee_right"][0], RING))
    look = (R - RING.radius_m) / np.tan(RING.alpha)
    assert abs(d.distance_m - look) < 1e-4
    d = det.detect(range_frame(SCENES["obstacle"][0], RING))
    assert d.distance_m < look


def test_fewer_beams_30_and_8():
    for n in (30, 8):
        ring = RingHead(count=n)
        det = make_detector("beam-residual")
        det.calibrate([range_frame(PipeScene(R), ring)])
        assert det.detect(range_frame(PipeScene(R), ring)).label == "straight"
        d = det.detect(range_frame(SCENES["tee_right"][0], ring))
        assert d.label == "t_junction" and d.sides == ("right",)


def test_status_codes(det):
    fr = range_frame(PipeScene(R), RING)
    st = fr.table["status"].astype("U16")
    # sigma_fail / merged_target are ignored: still straight
    st[[3, 40, 90]] = "sigma_fail"
    st[[10]] = "merged_target"
    fr.table["status"] = st
    assert det.detect(fr).label == "straight"
    # below_min_range on a run of beams: something closer than measurable -> obstacle
    fr = range_frame(PipeScene(R), RING)
    st = fr.table["status"].astype("U16")
    st[60:68] = "below_min_range"
    fr.table["status"] = st
    d = det.detect(fr)
    assert d.label == "obstacle" and d.side == "left"
    # out_of_range / wrap_around runs are missing returns: a narrow one is a crack
    fr = range_frame(PipeScene(R), RING)
    st = fr.table["status"].astype("U16")
    st[30:34] = "wrap_around"
    st[34:36] = "out_of_range"
    fr.table["status"] = st
    assert det.detect(fr).label == "crack"


def test_no_return_value_counts_as_missing(det):
    fr = range_frame(PipeScene(R), RING, no_return_value=5.0)
    fr.table["range_m"][30:35] = 5.0  # status still 'valid', as the V-REP sensor reported it
    assert det.detect(fr).label == "crack"


def test_random_ranges_are_unknown(det):
    rng = np.random.default_rng(0)
    for s in range(10):
        fr = range_frame(PipeScene(R), RING)
        fr.table["range_m"] = rng.uniform(0.01, 0.3, RING.n)
        assert det.detect(fr).label == "unknown"
    fr = range_frame(PipeScene(R), RING)
    fr.table["status"] = np.full(RING.n, "signal_fail")
    assert det.detect(fr).label == "unknown"


def test_batch_matches_single(det):
    frames = [range_frame(sc, RING) for sc, _, _ in SCENES.values()]
    frames += [range_frame(PipeScene(R), RING, sigma_m=1e-4, rng=np.random.default_rng(i)) for i in range(5)]
    one = [det.detect(f) for f in frames]
    many = det.detect_batch(frames)
    assert [d.label for d in one] == [d.label for d in many]
    assert np.allclose([d.diameter_mm or 0 for d in one], [d.diameter_mm or 0 for d in many])


def test_crack_width_and_dent_depth_are_detection_fields(det):
    """Sizes in mm as main Detection fields: the crack's extent around the wall (to the beam
    spacing) and the dent's depth."""
    crack = det.detect(range_frame(PipeScene(R, "crack", crack_phi_deg=(-10, 10)), RING))
    spacing_mm = 2 * np.pi * R * 1e3 / RING.n
    assert crack.label == "crack" and abs(crack.crack_width_mm - np.deg2rad(20) * R * 1e3) <= 2 * spacing_mm
    dent = det.detect(range_frame(PipeScene(R, "dent", side="up", feature_x_m=0.06, dent_depth_m=0.0015), RING))
    assert dent.label == "diameter_change" and abs(dent.dent_depth_mm - 1.5) < 0.3
    assert det.detect(range_frame(PipeScene(R), RING)).dent_depth_mm is None


def _biased(scene, ring, bias_m, seed, sigma_m=1.5e-3):
    """A range frame read as a VL53L4CD-like unit does: biased by ``bias_m``, noisy, whole mm."""
    fr = range_frame(scene, ring, sigma_m=sigma_m, seed=seed)
    r = fr.table["range_m"]
    ok = fr.table["status"] == "valid"
    r[ok] = np.round((r[ok] + bias_m) * 1e3) / 1e3
    return fr


@pytest.mark.parametrize("bias_mm", [-1.9, 0.7])
def test_range_offset_calibrated_in_a_reference_bore(bias_mm):
    """A biased, millimetre-quantised ToF ring (the VL53L4CD reads ~1.9 mm short in a 100 mm bore):
    without a reference the diameter is off by 2 bias sin(tilt); calibrated in a pipe of known bore
    the offset is found to 0.15 mm and the diameter, centred or 3 mm off, is within 0.3 mm."""
    ring = RingHead(count=127)
    b = bias_mm * 1e-3
    cal = [_biased(PipeScene(R), ring, b, s) for s in range(6)]
    tests = [_biased(PipeScene(R, robot_offset_m=off), ring, b, 100 + k) for k, off in enumerate([(0, 0), (0.003, 0), (0, -0.003)] * 3)]
    plain = make_detector("beam-residual")
    plain.calibrate(cal)
    expected_error = 2 * bias_mm * np.sin(ring.alpha)  # mm of diameter
    assert np.median([plain.detect(f).diameter_mm - 100 for f in tests]) == pytest.approx(expected_error, abs=0.35)
    det = make_detector("beam-residual")
    det.calibrate(cal, reference_diameter_mm=100.0)
    assert det.calibration["range_offset_mm"] == pytest.approx(bias_mm, abs=0.15)
    assert det.config.range_offset_mm == det.calibration["range_offset_mm"]
    for f in tests:
        d = det.detect(f)
        assert d.label == "straight" and abs(d.diameter_mm - 100) < 0.3, (d.label, d.diameter_mm)


def test_jig_bore_is_the_nominal():
    """Calibrated in a jig of known bore, the nominal diameter is the jig's: the floor thresholds
    measure a frame's diameter from the beams at the median range alone, in whole millimetres (a
    125 mm bore, 1 mm range steps, 2 mm noise: the three frames' median read 124.46 mm, and every
    frame the nominal hypothesis won then read that)."""
    ring = RingHead(count=127)
    big = 0.0625
    jig = [_biased(PipeScene(big), ring, -1.0e-3, s, sigma_m=2e-3) for s in range(3)]
    det = make_detector("beam-residual")
    det.calibrate(jig, reference_diameter_mm=125.0)
    assert det.config.nominal_diameter_mm == 125.0
    for k in range(6):
        d = det.detect(_biased(PipeScene(big), ring, -1.0e-3, 50 + k, sigma_m=2e-3))
        assert d.label == "straight" and abs(d.diameter_mm - 125.0) < 0.3, d.diameter_mm


def test_range_offset_preset_and_bad_values():
    ring = RingHead(count=64)
    fr = range_frame(PipeScene(R), ring)
    a = make_detector("beam-residual")
    a.calibrate([fr])
    b = make_detector("beam-residual", range_offset_mm=2.0)  # ranges read 2 mm long -> 2 sin(30) = 2 mm of diameter less
    b.calibrate([fr])
    assert b.detect(fr).diameter_mm == pytest.approx(a.detect(fr).diameter_mm - 2.0, abs=1e-9)
    for bad in (float("nan"), 80.0, "2"):
        with pytest.raises(ConfigError, match="range_offset_mm"):
            make_detector("beam-residual", range_offset_mm=bad)
    with pytest.raises(ConfigError, match="reference_diameter_mm"):
        make_detector("beam-residual").calibrate([fr], reference_diameter_mm=-100.0)
