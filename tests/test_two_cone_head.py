"""A ring head with two cone angles (``ring_head.tilt_deg: [30, 45]``): the geometry, its range
physics, and the robot tilt it makes observable for ``ring`` and ``beam-residual``.

One cone puts every wall hit near one axial station, where a tilt moves the bore just as an offset
does (``fit_pipe_pose``). Two cones put the hits at two stations, 60.6 mm and 35.0 mm ahead in a
100 mm bore; their apparent offsets differ by ``tan(tilt) x 25.6 mm``, 0.45 mm per degree, so the
pose fit separates offset and tilt to first order.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from pipescan.config import ConfigError
from pipescan.detect import make_detector
from pipescan.detect.dots import _window_index
from pipescan.detect.sectors import analyse, held_axis
from pipescan.detect.synthetic import (
    PipeScene,
    SyntheticCamera,
    range_frame,
    wall_points,
)
from pipescan.frames import RangeFrame
from pipescan.ringhead import RingHead

R = 0.05
HEAD = RingHead(count=127, radius_m=0.015, tilt_deg=[30, 45])


def test_slots_take_the_cone_angles_in_turn():
    h = RingHead(count=7, tilt_deg=[30, 45, 60])
    assert h.tilts_deg.tolist() == [30, 45, 60, 30, 45, 60, 30]
    assert h.multi_cone and h.alpha.shape == (7,)
    # each direction is tilted by its own angle from the axis, outward in its own radial plane
    cos_tilt = h.directions()[:, 0]
    assert np.allclose(np.degrees(np.arccos(cos_tilt)), h.tilts_deg, atol=1e-12)
    radial = np.einsum("ij,ij->i", h.directions(), h.radial())
    assert np.allclose(radial, np.sin(np.radians(h.tilts_deg)), atol=1e-12)
    # the straight-pipe range, by hand: (R - r0) / sin(alpha)
    assert np.allclose(h.straight_range_m(R), (R - 0.015) / np.sin(np.radians([30, 45, 60, 30, 45, 60, 30])), rtol=1e-14)


def test_one_cone_is_unchanged():
    # a one-element list is the one-cone head; alpha stays a float, and so do the dict and the ranges
    a, b = RingHead(count=12, tilt_deg=[30]), RingHead(count=12, tilt_deg=30.0)
    assert a == b and not a.multi_cone and isinstance(a.alpha, float)
    assert a.as_dict()["tilt_deg"] == 30.0
    # dropping every other slot of a [30, 45] head leaves only the 30 degree beams: one cone
    c = RingHead(count=12, tilt_deg=[30, 45], drop_every=2)
    assert c.tilts_deg.tolist() == [30.0] * 6 and not c.multi_cone


def test_round_trips_through_its_dict():
    h = RingHead(count=9, tilt_deg=(20, 60), keep=5)
    d = h.as_dict()
    assert d["tilt_deg"] == [20.0, 60.0]
    assert RingHead.from_dict(d) == h


@pytest.mark.parametrize("bad", [[], [30, "a"], [30, 0], [30, 91], [float("nan"), 30], True])
def test_bad_cone_angles_are_refused_by_name(bad):
    with pytest.raises(ConfigError) as e:
        RingHead(tilt_deg=bad)
    assert "tilt_deg" in str(e.value)


def test_ray_cast_ranges_match_the_two_stations():
    t, P = wall_points(PipeScene(R), HEAD)
    assert np.allclose(t, HEAD.straight_range_m(R), atol=1e-12)
    ahead = np.where(HEAD.tilts_deg == 30, 0.035 / math.tan(math.radians(30)), 0.035 / math.tan(math.radians(45)))
    assert np.allclose(P[:, 0], ahead, atol=1e-12)  # 60.62 mm and 35.00 mm ahead


def test_each_cone_is_analysed_as_its_own_ring():
    # a centred robot: every ring reads the 100 mm bore exactly, and the verdicts are kept per cone
    t = HEAD.straight_range_m(R)
    det = make_detector("beam-residual")
    res = analyse(HEAD.phi, t, None, HEAD.radius_m, HEAD.alpha, det.config)
    assert res["label"] == "straight" and abs(res["diameter_mm"] - 100.0) < 1e-9
    assert np.nanmax(np.abs(res["residual_mm"])) < 1e-9 and res["residual_mm"].shape == (HEAD.n,)
    cones = {c["tilt_deg"]: c for c in res["cones"]}
    assert set(cones) == {30.0, 45.0} and cones[30.0]["n_beams"] == 64 and cones[45.0]["n_beams"] == 63
    # a crack seen by one ring only (the other straight) is the frame's verdict, with that ring's
    # distance ahead: 8 of the 30 degree cone's beams return nothing
    code = np.zeros(HEAD.n, np.int8)
    thirty = np.flatnonzero(HEAD.tilts_deg == 30)
    code[thirty[10:13]] = 1  # MISSING
    res = analyse(HEAD.phi, t, code, HEAD.radius_m, HEAD.alpha, det.config)
    assert res["label"] == "crack", res.get("reason")
    assert abs(res["distance_m"] - 0.035 / math.tan(math.radians(30))) < 1e-9
    assert {c["tilt_deg"]: c["label"] for c in res["cones"]} == {30.0: "crack", 45.0: "straight"}


def test_dot_continuity_compares_dots_of_one_cone():
    # the cones' dots lie on two image circles: a dot's neighbours for the continuity median are
    # the nearest dots of its own cone around the ring
    cones = HEAD.tilts_deg
    idx = _window_index(np.argsort(HEAD.phi), 5, cones)
    assert idx.shape == (HEAD.n, 5)
    assert np.all(cones[idx] == cones[:, None])
    assert np.all(idx[:, 2] == np.arange(HEAD.n))  # the middle of each window is the emitter itself
    # without the cones, the window is the plain circular neighbourhood
    plain = _window_index(np.argsort(HEAD.phi), 5)
    assert np.array_equal(plain[:, 2], np.arange(HEAD.n)) and not np.all(cones[plain] == cones[:, None])


# the robustness matrix's cases (issue 14): offset split between left and up, tilt between yaw and pitch
CASES = list(itertools.product([0.0, 2.0, 5.0], [0.0, 1.0, 2.0]))
NOISE = {"clean": (0.0, 0.0), "mild": (2.0, 1e-4), "rough": (6.0, 3e-4)}  # image sigma (DN), range sigma (m)


@pytest.fixture(scope="module")
def cam():
    return SyntheticCamera(ring=HEAD)


@pytest.mark.parametrize("noise", list(NOISE))
def test_two_cones_measure_offset_and_tilt(cam, noise):
    sig_img, sig_r = NOISE[noise]
    ring, beam = make_detector("ring"), make_detector("beam-residual")
    ring.calibrate([cam.frame(PipeScene(R), noise_sigma=sig_img, rng=np.random.default_rng(90 + k))[0] for k in range(2)])
    beam.calibrate([range_frame(PipeScene(R), HEAD, sigma_m=sig_r, seed=90 + k) for k in range(5)])
    bad, z = [], []
    for (off, tilt), seed in zip(CASES, range(100)):
        o, t = off / math.sqrt(2), tilt / math.sqrt(2)
        sc = PipeScene(R, robot_offset_m=(o / 1e3, o / 1e3), robot_tilt_deg=(t, t))
        for det, fr in ((ring, cam.frame(sc, noise_sigma=sig_img, rng=np.random.default_rng(seed))[0]),
                        (beam, range_frame(sc, HEAD, sigma_m=sig_r, seed=seed))):
            d = det.detect(fr)
            assert d.axis_tilt_deg is not None, (det.name, off, tilt, d.details.get("pose"))
            dt = np.array(d.axis_tilt_deg) - t
            do = np.array(d.axis_offset_mm) - o
            z.extend(dt / d.details["tilt_sigma_deg"])
            # the matrix's bounds; at the rough wall's 0.3 mm range noise the ToF ring's tilt has
            # a standard error of 0.09 deg a frame, so there it is held to 4 sigma instead of 0.2 deg
            tilt_tol = 0.2 if (det is ring or noise != "rough") else 4 * d.details["tilt_sigma_deg"]
            if d.label != "straight" or abs(d.diameter_mm - 100) > 0.5 or np.hypot(*do) > 0.5 or np.abs(dt).max() > tilt_tol:
                bad.append((det.name, off, tilt, d.label, round(d.diameter_mm, 3), np.round(do, 3), np.round(dt, 3)))
    assert not bad, bad
    if noise != "clean":
        # the reported standard error is honest: the errors over 36 axes scatter like it (within 2x)
        rms = float(np.sqrt(np.mean(np.square(z))))
        assert 0.4 < rms < 2.0, rms


def test_one_cone_cannot_tell_tilt_from_offset():
    # the same frames from one 30 degree cone: the fit reports no tilt, only the apparent offset
    head = RingHead(count=127, radius_m=0.015, tilt_deg=30)
    beam = make_detector("beam-residual")
    beam.calibrate([range_frame(PipeScene(R), head, sigma_m=1e-4, seed=90 + k) for k in range(5)])
    d = beam.detect(range_frame(PipeScene(R, robot_tilt_deg=(2.0, 0.0)), head, sigma_m=1e-4, seed=1))
    assert d.label == "straight" and d.axis_tilt_deg is None
    two = make_detector("beam-residual")
    two.calibrate([range_frame(PipeScene(R), HEAD, sigma_m=1e-4, seed=90 + k) for k in range(5)])
    d2 = two.detect(range_frame(PipeScene(R, robot_tilt_deg=(2.0, 0.0)), HEAD, sigma_m=1e-4, seed=1))
    assert d2.label == "straight" and abs(d2.axis_tilt_deg[0] - 2.0) < 0.1 and abs(d2.axis_tilt_deg[1]) < 0.1


FEATURES = {
    "tee_right": (dict(kind="tee", sides=("right",), feature_x_m=0.06), "t_junction", "right"),
    "branch_up": (dict(kind="tee", sides=("up",), feature_x_m=0.06), "t_junction", "up"),
    "bend_left": (dict(kind="bend", side="left", feature_x_m=0.03, bend_radius_m=0.15), "bend_left", "left"),
}


@pytest.mark.parametrize("which", ["ring", "beam-residual"])
@pytest.mark.parametrize("name", list(FEATURES))
@pytest.mark.parametrize("ang", [0, 90, 180, 270])
def test_two_cones_still_find_features_off_centre_and_tilted(cam, which, name, ang):
    # issue 14's features with the robot 3 mm off centre (4 directions) and yawed 1 deg, the pose
    # held from the straight frame before (as PoseHold does): the right label and side
    kw, label, side = FEATURES[name]
    off = (3e-3 * math.cos(math.radians(ang)), 3e-3 * math.sin(math.radians(ang)))
    det = make_detector(which)
    if which == "ring":
        mk = lambda sc: cam.frame(sc, noise_sigma=2, rng=np.random.default_rng(1))[0]
    else:
        mk = lambda sc: range_frame(sc, HEAD, sigma_m=2e-4, seed=3)
    det.calibrate([mk(PipeScene(R))])
    st = det.detect(mk(PipeScene(R, robot_offset_m=off, robot_tilt_deg=(1.0, 0.0))))
    assert st.label == "straight" and abs(st.axis_tilt_deg[0] - 1.0) < 0.2
    d = det.detect(mk(PipeScene(R, robot_offset_m=off, robot_tilt_deg=(1.0, 0.0), **kw)), axis=held_axis(st))
    assert d.label == label and d.side == side and side in d.sides, (d.label, d.sides, d.details.get("cones"))


def _biased(frame, bias_m):
    """The frame with a fixed per-unit range bias added (the units' part-to-part offsets)."""
    t = dict(frame.table, range_m=frame.table["range_m"] + bias_m)
    return type(frame)(t, dict(frame.meta))


def test_per_unit_jig_calibration_removes_a_fixed_pattern_that_reads_as_tilt():
    # each unit has its own fixed bias (1.7 mm sd, as the VL53L4CD ring's in the jig), the 30 degree
    # units read 1.8 mm shorter than the 45 degree ones (the footprint on an oblique wall), and the
    # pattern has a first harmonic of opposite sign on the two rings: 0.4 mm of range, about 0.25 mm
    # of apparent offset between the stations 25.6 mm apart, which one ring offset reads as 0.5 deg
    g = np.random.default_rng(4)
    sign = np.where(HEAD.tilts_deg == 30, -1.0, 1.0)
    bias = g.normal(0.0, 1.7e-3, HEAD.n) + 0.9e-3 * sign + 0.4e-3 * sign * np.cos(HEAD.phi)
    jig = [_biased(range_frame(PipeScene(R), HEAD, sigma_m=5e-4, seed=s), bias) for s in range(20)]
    tilted = PipeScene(R, robot_offset_m=(0.002, 0.0), robot_tilt_deg=(0.0, 1.0))
    runs = [_biased(range_frame(tilted, HEAD, sigma_m=5e-4, seed=100 + s), bias) for s in range(10)]
    one = make_detector("beam-residual")
    one.calibrate(jig, reference_diameter_mm=100, per_unit=False)
    assert isinstance(one.config.range_offset_mm, float)
    unit = make_detector("beam-residual")
    unit.calibrate(jig, reference_diameter_mm=100)  # per unit: the default on a two-cone head
    off = np.asarray(unit.config.range_offset_mm) * 1e-3
    assert off.shape == (HEAD.n,)
    # each unit's offset to the noise over 20 jig frames (0.5 mm / sqrt(20) = 0.11 mm; 4 sigma)
    assert np.abs(off - bias).max() < 0.45e-3
    err_one, err_unit = [], []
    for fr in runs:
        a, b = one.detect(fr), unit.detect(fr)
        err_one.append(np.array(a.axis_tilt_deg) - (0.0, 1.0))
        err_unit.append(np.array(b.axis_tilt_deg) - (0.0, 1.0))
        assert b.label == "straight" and abs(b.diameter_mm - 100.0) < 0.3
    bias_one = np.hypot(*np.mean(err_one, 0))
    bias_unit = np.hypot(*np.mean(err_unit, 0))
    assert bias_unit < 0.1 and bias_one > 0.3, (bias_unit, bias_one)
    # with the units calibrated the noise floor is lower, so the thresholds are tighter
    assert unit.calibration["sigma_mm"] < 0.5 * one.calibration["sigma_mm"]


def test_per_unit_offsets_refuse_another_ring():
    det = make_detector("beam-residual")
    jig = [range_frame(PipeScene(R), HEAD, sigma_m=2e-4, seed=s) for s in range(3)]
    det.calibrate(jig, reference_diameter_mm=100)
    other = range_frame(PipeScene(R), RingHead(count=64, tilt_deg=[30, 45]), seed=1)
    with pytest.raises(ConfigError) as e:
        det.detect(other)
    assert "range_offset_mm" in str(e.value) and "64" in str(e.value)
    with pytest.raises(ConfigError) as e:
        make_detector("beam-residual").calibrate(jig, per_unit="yes")
    assert "per_unit" in str(e.value)
    with pytest.raises(ConfigError):
        make_detector("beam-residual", range_offset_mm=[1.0, float("nan")])


def test_a_saturated_neighbours_tail_is_not_taken_for_the_dot():
    # saturated dots (flat-topped, 1 px blur): a neighbour of the other cone leaves a bright tail in
    # each band, nearer along the ray than the band's own dot, which the first-hit rule would take
    import dataclasses

    from pipescan.detect import dots

    cam = dataclasses.replace(SyntheticCamera(ring=HEAD), amplitude=2000.0, sigma_px=1.0)
    det = make_detector("ring")
    fr, truth = cam.frame(PipeScene(R))
    m = det.measure(fr)
    assert m["found"].all()
    # each its own dot (a tail lies 11 px off, at the other cone's radius), to 0.3 px: saturated
    # dots clipped by their band's edges centroid less well than the 0.05 px of unsaturated ones
    assert np.nanmax(np.hypot(*(m["uv"] - truth["uv"]).T)) < 0.3
    det.calibrate([fr])
    assert det.detect(cam.frame(PipeScene(R, robot_offset_m=(0.002, 0.0)))[0]).label == "straight"
    # the rule itself, on the candidates of a rendered frame's emitters 2-4: 45 degree emitter 3's
    # nearer candidate (75.3 px) is the tail of its 30 degree neighbours' dots (75.5, 75.6 px),
    # which stand more than 1.3x higher; its own dot (86.5 px) is not masked by their fainter tails,
    # and is itself what their far candidates (86.4, 86.6 px) are the tails of
    both = np.array([[75.5, 86.4], [75.3, 86.5], [75.6, 86.6]])
    amps = np.vstack([np.array([[38000.0, 18000.0]]), np.array([[25000.0, 52000.0]]), np.array([[38000.0, 18000.0]])])
    tails = dots.neighbour_tails(both, amps, np.arange(3), np.array([30.0, 45.0, 30.0]), 2.0)
    assert tails.tolist() == [[False, True], [True, False], [False, True]]
    # a neighbour of the same cone never masks (its dot is at the same radius as this one's)
    same = dots.neighbour_tails(both, amps, np.arange(3), np.array([30.0, 30.0, 30.0]), 2.0)
    assert not same.any()


def test_pose_averaging_over_a_straight_run():
    # 0.5 mm of range noise (a VL53L4CD's, without its 1 mm quantum) on a two-cone head: each
    # frame's tilt scatters; the mean over 0.2 m of straight pipe (11 frames at 2 cm) scatters
    # about sqrt(11) less, and a feature starts a new run
    from pipescan.detect.pose_hold import PoseHold

    det = make_detector("beam-residual")
    det.calibrate([range_frame(PipeScene(R), HEAD, sigma_m=5e-4, seed=90 + k) for k in range(5)])
    truth = np.array([1.0, -0.5])
    sc = PipeScene(R, robot_offset_m=(0.002, 0.001), robot_tilt_deg=tuple(truth))
    frames = [range_frame(sc, HEAD, sigma_m=5e-4, seed=s) for s in range(40)]
    s_m = 0.02 * np.arange(40)
    hold = PoseHold(det, average_m=0.2)
    raw, avg = [], []
    for fr, s in zip(frames, s_m):
        d = hold.detect(fr, float(s))
        assert d.label == "straight"
        raw.append(np.array(d.details["pose_frame"]["tilt_deg"]) - truth)
        avg.append(np.array(d.axis_tilt_deg) - truth)
        assert d.details["pose_averaged"]["frames"] == min(len(raw), 11)
    raw, avg = np.array(raw)[10:], np.array(avg)[10:]  # full windows
    # the averaged error is the mean of the raw errors of its window (independent frames)
    rms_raw, rms_avg = np.sqrt(np.mean(raw ** 2)), np.sqrt(np.mean(avg ** 2))
    assert rms_avg < 0.5 * rms_raw and rms_avg < 0.1, (rms_raw, rms_avg)
    # the offset is averaged too, and the held axis is the mean
    d = hold.detect(frames[0], 0.8)
    assert np.allclose(d.axis_offset_mm, (2.0, 1.0), atol=0.1)
    assert hold.axis is not None and abs(hold.axis[2] - R) < 1e-4
    # a feature clears the run: the next straight frame is its own mean
    tee = PipeScene(R, robot_offset_m=(0.002, 0.001), robot_tilt_deg=tuple(truth), kind="tee", sides=("up",), feature_x_m=0.05)
    assert hold.detect(range_frame(tee, HEAD, sigma_m=5e-4, seed=99), 0.82).label == "t_junction"
    assert hold.detect(frames[1], 0.84).details["pose_averaged"]["frames"] == 1
    # no path position: no mean
    assert hold.detect(frames[2]).details["pose_averaged"]["frames"] == 1
    with pytest.raises(ConfigError):
        PoseHold(det, average_m=2.0)  # longer than hold_m
    with pytest.raises(ConfigError):
        PoseHold(det, average_m=-0.1)


def test_relative_unit_calibration_without_a_jig():
    # calibrated on a run's straight frames (no known bore, as evaluate does), the robot off centre
    # and tilted there: the units are made to agree on one cylinder. Everything in their biases
    # but a pattern that looks like a pose (and a common shift) is measured; that part cannot be
    # told from the robot's pose without a jig, and stays in the pose as a fixed error
    g = np.random.default_rng(1)
    sign = np.where(HEAD.tilts_deg == 30, -1.0, 1.0)
    bias = g.normal(0.0, 1.7e-3, HEAD.n) + 0.9e-3 * sign
    posed = PipeScene(R, robot_offset_m=(0.002, -0.001), robot_tilt_deg=(0.7, 0.3))
    cal = [_biased(range_frame(posed, HEAD, sigma_m=5e-4, seed=s), bias) for s in range(20)]
    det = make_detector("beam-residual")
    det.calibrate(cal)  # per unit, relative: the default on a two-cone head
    off = np.asarray(det.config.range_offset_mm) * 1e-3
    assert off.shape == (HEAD.n,)
    # off - bias = a common shift + the range change of a small pose change, by hand: a beam
    # tilted alpha whose hit lies x ahead, radial unit u, reads a shift c and slope a of the axis
    # as -(u . (c + a x)) / sin(alpha) of range
    _, P = wall_points(PipeScene(R), HEAD)
    u, sa, x = HEAD.radial(), np.sin(HEAD.alpha), P[:, 0]
    B = np.stack([np.ones(HEAD.n), -u[:, 1] / sa, -u[:, 2] / sa, -u[:, 1] * x / sa, -u[:, 2] * x / sa], 1)
    d = off - bias
    left = d - B @ np.linalg.lstsq(B, d, rcond=None)[0]
    assert np.std(left) < 0.2e-3, np.std(left)  # 20 frames of 0.5 mm noise: about 0.11 mm a unit
    # every frame straight, on the bore within 0.3 mm, with a noise floor like the jig's
    one = make_detector("beam-residual")
    one.calibrate(cal, per_unit=False)
    labels = []
    for s in range(10):
        fr = _biased(range_frame(PipeScene(R, robot_tilt_deg=(-1.0, 0.5)), HEAD, sigma_m=5e-4, seed=200 + s), bias)
        dd = det.detect(fr)
        assert dd.label == "straight" and abs(dd.diameter_mm - 100.0) < 0.3
        labels.append(one.detect(fr).label)
    assert det.calibration["sigma_mm"] < 0.3 * one.calibration["sigma_mm"]
    # one offset for the ring leaves the 1.8 mm step between the cones: not straight
    assert labels.count("straight") < 5, labels


def _quantised(frame, q=1e-3):
    """Ranges in whole ``q`` steps, as a VL53L4CD reports them, with the preset's resolution in meta."""
    t = dict(frame.table, range_m=np.round(frame.table["range_m"] / q) * q)
    meta = dict(frame.meta, preset_config={"firmware": {"range_resolution_m": q}})
    return type(frame)(t, meta)


def test_per_unit_thresholds_keep_the_range_quantum():
    # a quiet wall (0.05 mm of noise) and whole millimetres: the jig frames repeat one rounding per
    # unit, so their residuals after per-unit offsets are nearly zero, but another pose rounds each
    # unit differently (uniform, +-0.5 mm). The thresholds keep that quantum's scatter
    jig = [_quantised(range_frame(PipeScene(R), HEAD, sigma_m=5e-5, seed=s)) for s in range(3)]
    det = make_detector("beam-residual")
    det.calibrate(jig, reference_diameter_mm=100)
    q_sigma = 1.0 * math.sin(math.radians(45)) / math.sqrt(12)  # mm, by hand
    assert det.calibration["sigma_mm"] >= q_sigma - 1e-12
    moved = [PipeScene(R, robot_offset_m=(0.005 * math.cos(a), 0.005 * math.sin(a)), robot_tilt_deg=(1.0, -1.0)) for a in (0.3, 1.9, 4.0)]
    labels = [det.detect(_quantised(range_frame(sc, HEAD, sigma_m=5e-5, seed=7))).label for sc in moved]
    assert labels == ["straight"] * 3, labels


def test_one_lost_dot_of_a_cone_is_not_a_crack(cam):
    """Each cone of the 127-beam two-cone head has 64 beams 5.6 deg apart, so min_run_deg (5 deg)
    alone made one lost dot a 'crack' (the glints of polished steel: 6 of 27 rendered frames read
    crack, diameter_change or t_junction from one stray or lost dot). ``min_run_beams: 2`` (ring's
    preset) needs two; a real crack 40 mm long spans about 8 beams of each cone."""
    det = make_detector("ring")
    det.calibrate([cam.frame(PipeScene(R), noise_sigma=2.0, rng=np.random.default_rng(k))[0] for k in range(2)])
    fr = cam.frame(PipeScene(R), noise_sigma=2.0, rng=np.random.default_rng(5), drop=(40,))[0]
    assert not det.measure(fr)["found"][40]
    assert det.detect(fr).label == "straight"
    old = make_detector("ring", min_run_beams=1)
    old.calibrate([cam.frame(PipeScene(R), noise_sigma=2.0, rng=np.random.default_rng(k))[0] for k in range(2)])
    assert old.detect(fr).label == "crack"  # the rule before
    crack = cam.frame(PipeScene(R, "crack"), noise_sigma=2.0, rng=np.random.default_rng(6))[0]
    assert det.detect(crack).label == "crack"


@pytest.mark.parametrize("bad", [0, -1, 1.5, True, "2"])
def test_min_run_beams_is_a_positive_integer(bad):
    for name in ("ring", "beam-residual"):
        with pytest.raises(ConfigError, match="min_run_beams"):
            make_detector(name, min_run_beams=bad)


def test_a_lone_noisy_beam_is_not_a_feature():
    """127 beams of a two-cone head: now and then one valid reading lands just past far_mm (3 of 25
    rendered mill-scale frames read diameter_change or t_junction). A one-beam run of a valid range
    needs ``lone_beam_factor`` (1.5) times the threshold; twice the threshold, or a missing return
    in one beam of an 8-beam ring, is still a feature."""
    jig = [range_frame(PipeScene(R), HEAD, sigma_m=2e-4, seed=s) for s in range(4)]
    det = make_detector("beam-residual")
    det.calibrate(jig, reference_diameter_mm=100)
    far = det.config.far_mm
    fr = range_frame(PipeScene(R), HEAD, sigma_m=2e-4, seed=11)
    k = 40
    sa = math.sin(math.radians(HEAD.tilts_deg[k]))
    for dev_mm, factor, want in ((1.2 * far, 1.5, "straight"), (1.2 * far, 1.0, "not straight"), (2.0 * far, 1.5, "not straight")):
        f = RangeFrame(table=dict(fr.table), meta=fr.meta)
        f.table["range_m"] = fr.table["range_m"].copy()
        f.table["range_m"][k] += dev_mm * 1e-3 / sa
        d = make_detector("beam-residual", lone_beam_factor=factor)
        d.calibrate(jig, reference_diameter_mm=100)
        label = d.detect(f).label
        assert (label == "straight") == (want == "straight"), (dev_mm, factor, label)
    ring8 = RingHead(count=8, radius_m=0.015, tilt_deg=30.0)
    det8 = make_detector("beam-residual")
    det8.calibrate([range_frame(PipeScene(R), ring8, seed=s) for s in range(2)])
    f8 = range_frame(PipeScene(R), ring8, seed=3)
    f8.table["status"] = f8.table["status"].copy()
    f8.table["status"][2] = "signal_fail"
    runs = det8.analyse(f8)["runs"]  # (one beam of 8 is 45 deg wide: it reads as an opening)
    assert [(r["n_beams"], r["missing_frac"]) for r in runs] == [(1, 1.0)] and det8.detect(f8).label != "straight"
    with pytest.raises(ConfigError, match="lone_beam_factor"):
        make_detector("beam-residual", lone_beam_factor=0.5)
