"""``ring`` detector, stage by stage, on synthetic dot images with known truth.

Each test makes one documented stage of the pipeline (docs/detectors.md, ``ring``) decide the
outcome: the offset rejection, the contrast filter, the threshold-subtracted centroid weights,
the geometric (Gauss-Newton) circle refinement, the triangulation (wall point on the laser ray,
the gap check) and the profile's dent depth. Expected values come from the synthetic truth
(pipescan.detect.synthetic), from closed-form geometry written out here, or from an independent
fit (scipy), never from ring.py.
"""

from __future__ import annotations

import numpy as np
import pytest

from pipescan.detect import make_detector
from pipescan.detect.ring import fit_circle_ransac
from pipescan.detect.synthetic import PipeScene, SyntheticCamera, render_spots
from pipescan.frames import CameraFrame
from pipescan.ringhead import RingHead

R = 0.05


@pytest.fixture(scope="module")
def cam16():
    """16 well separated dots: each dot's centroid is its own (no neighbour's tail)."""
    return SyntheticCamera(ring=RingHead(keep=16))


@pytest.fixture(scope="module")
def cam127():
    return SyntheticCamera(ring=RingHead())


def draw(cam, tr, uv, meta, extra=None):
    """An 8-bit RGB frame with the dots drawn at ``uv`` (NaN rows hidden), plus ``extra``."""
    sig = render_spots((cam.setup.height, cam.setup.width), uv, tr["amplitude"], cam.sigma_px) + cam.background
    if extra is not None:
        sig = sig + extra
    im = np.zeros((cam.setup.height, cam.setup.width, 3), np.uint8)
    im[..., 0] = np.clip(np.round(sig), 0, 255)
    return CameraFrame(im, meta)


def across_lines(fr, uv):
    """Unit image vectors perpendicular to each dot's epipolar line.

    The camera sits on the robot axis looking along it, so every laser ray's image is a radial line
    through the principal point (the vanishing point of the axis).
    """
    K = np.asarray(fr.meta["K"])
    rad = uv - K[:2, 2]
    rad /= np.linalg.norm(rad, axis=1, keepdims=True)
    return np.stack([-rad[:, 1], rad[:, 0]], 1)


def shifted_frame(cam, shift_px, every=4):
    """Every ``every``-th dot moved ``shift_px`` across its epipolar line."""
    fr, tr = cam.frame(PipeScene(R))
    uv = tr["uv"].copy()
    moved = np.zeros(len(uv), bool)
    moved[::every] = True
    uv[moved] += shift_px * across_lines(fr, tr["uv"])[moved]
    return draw(cam, tr, uv, fr.meta), tr, moved


# --- step 4: centroids and their rejection ------------------------------------------------------

def test_clean_isolated_dots_are_centred_on_their_truth(cam16):
    # The weights (smoothed value - threshold) go to zero at the spot's edge: a clean, symmetric
    # spot's centroid is unbiased (measured <= 0.0074 px over the 16 dots). Weights that keep the
    # background pull every centroid towards the centre of its window.
    fr, tr = cam16.frame(PipeScene(R))
    m = make_detector("ring").measure(fr)
    assert m["found"].all()
    err = np.linalg.norm(m["uv"] - tr["uv"], axis=1)
    assert err.max() < 0.02, err.max()


def test_dots_off_their_laser_line_are_rejected(cam16):
    # max_offset_px = 0.8: a dot 1.5 px across its line is a neighbour's tail, not a dot (the band
    # is 2.5 px wide, so the dot is still seen); 0.5 px across it is kept.
    fr, _tr, moved = shifted_frame(cam16, 1.5)
    m = make_detector("ring").measure(fr)
    assert list(np.flatnonzero(~m["found"])) == list(np.flatnonzero(moved))
    fr, _tr, _moved = shifted_frame(cam16, 0.5)
    assert make_detector("ring").measure(fr)["found"].all()


def test_glow_where_the_dots_are_hidden_is_not_a_dot(cam127):
    # Five dots hidden (a branch mouth) and a broad glow (sigma 6 px, 80 grey levels) over where
    # they would be: it is above the threshold, but it does not stand out of its own surroundings
    # as a dot does (min_rel_contrast), so those five are missing.
    fr, tr = cam127.frame(PipeScene(R))
    hidden = np.arange(29, 34)
    uv = tr["uv"].copy()
    g = uv[hidden].mean(0)
    uv[hidden] = np.nan
    yy, xx = np.mgrid[: cam127.setup.height, : cam127.setup.width]
    glow = 80.0 * np.exp(-((xx - g[0]) ** 2 + (yy - g[1]) ** 2) / (2 * 6.0**2))
    m = make_detector("ring").measure(draw(cam127, tr, uv, fr.meta, glow))
    assert m["n_dots"] == 122
    assert not m["found"][hidden].any()


# --- step 5: the image circle ------------------------------------------------------------------

def test_circle_fit_is_the_geometric_least_squares_fit():
    # A noisy 100-degree arc: the algebraic (Kasa) fit is biased there, the geometric fit is what
    # the docs promise (RANSAC, then Gauss-Newton). Reference: scipy's least_squares on the
    # geometric residuals |p - c| - r.
    from scipy.optimize import least_squares

    rng = np.random.default_rng(4)
    th = np.radians(np.linspace(10, 110, 40))
    c_true, r_true = np.array([320.0, 240.0]), 90.0
    pts = c_true + r_true * np.stack([np.cos(th), np.sin(th)], 1) + rng.normal(0, 0.3, (40, 2))
    order = np.argsort(np.arctan2(pts[:, 1] - 240, pts[:, 0] - 320))
    c, r, inl, rms = fit_circle_ransac(pts, order, trials=64, thr=2.0, seed=0)
    assert inl.all()

    def res(q):
        return np.hypot(pts[:, 0] - q[0], pts[:, 1] - q[1]) - q[2]

    ref = least_squares(res, [c_true[0], c_true[1], r_true], xtol=1e-12, ftol=1e-12, gtol=1e-12).x
    np.testing.assert_allclose([c[0], c[1], r], ref, atol=1e-4)
    assert abs(rms - np.sqrt(np.mean(res(ref) ** 2))) < 1e-6


# --- step 6: triangulation ----------------------------------------------------------------------

def hand_triangulation(meta, ring, uv):
    """Closest approach of each camera ray (through pixel uv) and its laser ray, solved here as
    the 2 x 2 normal equations of min |C + s d - (o + t l)|. Returns t, the laser-ray point, gap."""
    K = np.asarray(meta["K"], float)
    T = np.asarray(meta["T_robot_from_camera"], float)
    C = T[:3, 3]
    d = (np.linalg.inv(K) @ np.c_[uv, np.ones(len(uv))].T).T @ T[:3, :3].T
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    o, l = ring.origins(), ring.directions()
    ts, P, gaps = [], [], []
    for di, oi, li in zip(d, o, l):
        A = np.array([[di @ di, -di @ li], [di @ li, -li @ li]])
        b = np.array([(oi - C) @ di, (oi - C) @ li])
        s, t = np.linalg.solve(A, b)
        ts.append(t)
        P.append(oi + t * li)
        gaps.append(np.linalg.norm(C + s * di - (oi + t * li)))
    return np.array(ts), np.array(P), np.array(gaps)


def test_wall_points_lie_on_the_laser_rays_and_the_gap_is_checked(cam16):
    # Dots 0.5 px across their lines: the camera rays then miss the laser rays by about 0.3 mm.
    fr, tr, moved = shifted_frame(cam16, 0.5)
    ring = cam16.ring
    m = make_detector("ring").measure(fr)
    assert m["found"].all()
    t, P, gap = hand_triangulation(fr.meta, ring, m["uv"])
    assert gap[moved].min() > 0.25e-3 and gap[~moved].max() < 0.02e-3
    np.testing.assert_allclose(m["gap_m"], gap, atol=1e-9)
    # the wall point is the laser ray's point (the laser ray is the better known), at range t
    np.testing.assert_allclose(m["range_m"], t, atol=1e-9)
    np.testing.assert_allclose(m["wall_points"], P, atol=1e-9)
    # ... within 0.05 mm of the true wall point on the undisplaced dots
    assert np.abs(m["wall_points"][~moved] - tr["points"][~moved]).max() < 5e-5
    # A gap above gap_max_mm leaves the dot found but without a range.
    m = make_detector("ring", gap_max_mm=0.2).measure(fr)
    assert m["found"].all()
    assert list(np.flatnonzero(~np.isfinite(m["range_m"]))) == list(np.flatnonzero(moved))


# --- step 8: profile ----------------------------------------------------------------------------

def test_dent_depth_is_the_deepest_inward_deviation(cam127):
    det = make_detector("ring")
    det.calibrate([cam127.frame(PipeScene(R))[0]])
    scene = PipeScene(R, "dent", side="up", feature_x_m=0.06, dent_depth_m=0.0015)
    fr, tr = cam127.frame(scene)
    truth = 1e3 * (R - np.nanmin(np.hypot(tr["points"][:, 1], tr["points"][:, 2])))  # mm
    assert 1.3 < truth < 1.5
    p = det.detect(fr).details["profile"]
    assert abs(p["dent_depth_mm"] - truth) < 0.15, (p["dent_depth_mm"], truth)


def test_dent_depth_is_a_detection_field(cam127):
    det = make_detector("ring")
    det.calibrate([cam127.frame(PipeScene(R))[0]])
    d = det.detect(cam127.frame(PipeScene(R, "dent", side="up", feature_x_m=0.06, dent_depth_m=0.0015))[0])
    assert d.label == "diameter_change" and d.dent_depth_mm == d.details["profile"]["dent_depth_mm"]
    assert 1.3 < d.dent_depth_mm < 1.6


def test_dots_outside_the_image_are_not_openings():
    """A camera close behind the ring with a narrow field of view sees only part of the ring: the
    dots whose wall point falls outside the image say nothing (they are not missing returns), so a
    straight pipe reads straight and a tee still reads as a tee."""
    from pipescan.detect.synthetic import CameraSetup, SyntheticCamera

    cam = SyntheticCamera(ring=RingHead(count=127, radius_m=0.015, tilt_deg=30.0),
                          setup=CameraSetup(width=320, height=240, fov_x_deg=60.0, distance_m=0.05))
    straight = PipeScene(R)
    fr, tr = cam.frame(straight)
    assert 0 < (~tr["visible"] | ~np.isfinite(tr["uv"]).all(axis=1) |
                (tr["uv"][:, 1] < 0) | (tr["uv"][:, 1] > 239)).sum() < 127  # some dots are out of view
    det = make_detector("ring")
    det.calibrate([fr])
    assert det.detect(fr).label == "straight"
    tee = det.detect(cam.frame(PipeScene(R, "tee", sides=("right",), feature_x_m=0.06))[0])
    assert tee.label == "t_junction" and "right" in tee.sides
