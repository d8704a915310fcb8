"""Kill-tests for surviving mutants of ``pipescan/detect/ring.py`` (see docs/testing.md).

The geometric helpers of the pipeline by hand: circumcircles, the Kasa and Gauss-Newton circle
fits on exact and noisy circles, RANSAC against outliers, the closest approach of two rays, and
the index slices of the search bands.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipescan.detect.ring import (
    _slices,
    circle_through,
    closest_points,
    fit_circle_ransac,
    kasa_circle,
    refine_circle,
)


def _circle(c, r, n, phase=0.3, span=2 * math.pi):
    a = phase + span * np.arange(n) / n
    return np.stack([c[0] + r * np.cos(a), c[1] + r * np.sin(a)], axis=1)


def test_circle_through_by_hand():
    p1 = np.array([[1.0, 0.0], [0.0, 0.0], [3.0, 4.0]])
    p2 = np.array([[0.0, 1.0], [2.0, 0.0], [3.0, 4.0]])
    p3 = np.array([[-1.0, 0.0], [0.0, 2.0], [7.0, 1.0]])
    c, r = circle_through(p1, p2, p3)
    assert c[0] == pytest.approx([0.0, 0.0], abs=1e-12) and r[0] == pytest.approx(1.0)
    assert c[1] == pytest.approx([1.0, 1.0], abs=1e-12) and r[1] == pytest.approx(math.sqrt(2))
    assert not np.isfinite(r[2])  # two equal points: degenerate
    # an off-origin circle, points in any order
    pts = _circle((5.0, -3.0), 2.5, 3, phase=0.1, span=4.0)
    c, r = circle_through(pts[[2]], pts[[0]], pts[[1]])
    assert c[0] == pytest.approx([5.0, -3.0], abs=1e-9) and r[0] == pytest.approx(2.5, rel=1e-12)
    # collinear: no circle
    _, r = circle_through(np.array([[0.0, 0.0]]), np.array([[1.0, 1.0]]), np.array([[2.0, 2.0]]))
    assert not np.isfinite(r[0])


@pytest.mark.parametrize("c,r", [((0.0, 0.0), 1.0), ((320.5, 240.25), 87.0), ((-4.0, 9.0), 0.3)])
def test_kasa_and_refine_on_an_exact_circle(c, r):
    pts = _circle(c, r, 17)
    kc, kr = kasa_circle(pts)
    assert kc == pytest.approx(c, abs=1e-9 * max(1.0, r)) and kr == pytest.approx(r, rel=1e-12)
    gc, gr, rms = refine_circle(pts, (c[0] + 0.1 * r, c[1] - 0.05 * r), 0.9 * r)
    assert gc == pytest.approx(c, abs=1e-9 * max(1.0, r)) and gr == pytest.approx(r, rel=1e-9)
    assert rms < 1e-9 * max(1.0, r)


def test_kasa_is_biased_on_an_arc_and_gauss_newton_removes_it():
    """On a short noisy arc the algebraic fit shrinks the radius; the geometric fit does not."""
    rng = np.random.default_rng(4)
    c, r = np.array([100.0, 50.0]), 40.0
    a = np.linspace(0.2, 1.4, 60)
    rr = r + rng.normal(0, 1.0, len(a))
    pts = np.stack([c[0] + rr * np.cos(a), c[1] + rr * np.sin(a)], axis=1)
    kc, kr = kasa_circle(pts)
    gc, gr, rms = refine_circle(pts, kc, kr, iters=20)
    res = np.hypot(pts[:, 0] - gc[0], pts[:, 1] - gc[1]) - gr
    assert rms == pytest.approx(math.sqrt(np.mean(res**2)), rel=1e-12)
    # the geometric fit minimises the rms distance: better than the Kasa circle and the truth
    res_k = np.hypot(pts[:, 0] - kc[0], pts[:, 1] - kc[1]) - kr
    res_t = np.hypot(pts[:, 0] - c[0], pts[:, 1] - c[1]) - r
    assert rms <= math.sqrt(np.mean(res_k**2)) and rms <= math.sqrt(np.mean(res_t**2))
    # and it is a stationary point: the gradient of sum(res^2) vanishes
    d = pts - gc
    rho = np.hypot(d[:, 0], d[:, 1])
    grad = np.array([np.sum(res * -d[:, 0] / rho), np.sum(res * -d[:, 1] / rho), np.sum(-res)])
    assert np.abs(grad).max() < 1e-6


def test_refine_circle_few_iterations_still_improve():
    pts = _circle((0.0, 0.0), 10.0, 12)
    c1, r1, rms1 = refine_circle(pts, (1.0, -0.5), 9.0, iters=1)
    c3, r3, rms3 = refine_circle(pts, (1.0, -0.5), 9.0, iters=3)
    assert rms3 < rms1 < math.sqrt(np.mean((np.hypot(pts[:, 0] - 1.0, pts[:, 1] + 0.5) - 9.0) ** 2))
    assert rms3 < 1e-6


def test_ransac_ignores_outliers():
    c, r = (200.0, 150.0), 60.0
    pts = _circle(c, r, 40)
    rng = np.random.default_rng(0)
    pts = pts + rng.normal(0, 0.05, pts.shape)
    out_idx = [3, 11, 25, 31]
    radial = (pts[out_idx] - c) / r
    pts[out_idx] += radial * np.array([[15.0], [-20.0], [8.0], [-30.0]])  # off the circle
    order = np.argsort(np.arctan2(pts[:, 1] - c[1], pts[:, 0] - c[0]))
    fc, fr, inl, rms = fit_circle_ransac(pts, order, trials=64, thr=1.0, seed=1)
    assert fc == pytest.approx(c, abs=0.05) and fr == pytest.approx(r, abs=0.05)
    assert inl.sum() == 36 and not inl[out_idx].any()
    good = ~np.isin(np.arange(40), out_idx)
    res = np.hypot(pts[good, 0] - fc[0], pts[good, 1] - fc[1]) - fr
    assert rms == pytest.approx(math.sqrt(np.mean(res**2)), rel=1e-6)
    assert rms < 0.1


def test_ransac_on_degenerate_points_returns_none():
    pts = np.zeros((6, 2))
    assert fit_circle_ransac(pts, np.arange(6), trials=10, thr=1.0, seed=0) is None


def test_closest_points_by_hand():
    # camera ray along +x from (0, 0, 1); laser ray along +y from (2, -3, 0): closest at x=2, y=0
    C = np.array([[0.0, 0.0, 1.0]])
    d = np.array([[1.0, 0.0, 0.0]])
    o = np.array([[2.0, -3.0, 0.0]])
    l = np.array([[0.0, 1.0, 0.0]])
    s, t, P2, gap = closest_points(C, d, o, l)
    assert s[0] == pytest.approx(2.0) and t[0] == pytest.approx(3.0)
    assert P2[0] == pytest.approx([2.0, 0.0, 0.0]) and gap[0] == pytest.approx(1.0)
    # intersecting rays at an angle: gap 0, both parameters by hand
    u = np.array([[math.cos(0.4), math.sin(0.4), 0.0]])
    s, t, P2, gap = closest_points(np.array([[0.0, 0.0, 0.0]]), np.array([[1.0, 0.0, 0.0]]),
                                   np.array([[5.0, 0.0, 0.0]]) - 2.0 * u, u)
    assert s[0] == pytest.approx(5.0) and t[0] == pytest.approx(2.0) and gap[0] == pytest.approx(0.0, abs=1e-12)
    assert P2[0] == pytest.approx([5.0, 0.0, 0.0])


def test_slices_by_hand():
    np.testing.assert_array_equal(_slices(np.array([2, 10, 5]), np.array([5, 12, 5])), [2, 3, 4, 10, 11])
    np.testing.assert_array_equal(_slices(np.array([0, 7]), np.array([1, 3])), [0])
    assert _slices(np.array([4, 4]), np.array([4, 2])).shape == (0,)
    np.testing.assert_array_equal(_slices(np.array([3]), np.array([6])), [3, 4, 5])


def test_config_bounds_on_both_sides():
    from pipescan.detect import make_detector
    from pipescan.errors import ConfigError

    ok = [dict(noise_stride=1), dict(min_range_m=0.0, max_range_m=0.001), dict(peak_window_px=0.01),
          dict(local_rel=0.0), dict(local_rel=0.999), dict(min_dots=3), dict(channel="red"),
          dict(channel="gray"), dict(channel="max")]
    bad = [dict(noise_stride=0), dict(min_range_m=-0.001), dict(min_range_m=0.1, max_range_m=0.1),
           dict(peak_window_px=0.0), dict(local_rel=-0.01), dict(local_rel=1.0), dict(min_dots=2),
           dict(channel="blue")]
    for kw in ok:
        det = make_detector("ring", **kw)
        for k, v in kw.items():
            assert getattr(det.config, k) == v
    for kw in bad:
        with pytest.raises(ConfigError):
            make_detector("ring", **kw)


@pytest.mark.parametrize("seed", [4, 8])
def test_ransac_alternates_inliers_and_refinement_until_stable(seed):
    """One noisy minimal sample (seeds 4 and 8 draw triplets whose circle holds only 12 and 35 of
    the 40 points within the threshold): alternating inlier selection and refinement still ends with
    every point and the least-squares circle."""
    c, r = (200.0, 150.0), 60.0
    a = 0.3 + 2 * np.pi * np.arange(40) / 40
    rr = r + np.random.default_rng(7).normal(0, 0.4, 40)
    pts = np.stack([c[0] + rr * np.cos(a), c[1] + rr * np.sin(a)], 1)
    g = np.random.default_rng(seed)
    i = g.integers(0, 40, 1)
    j = i + g.integers(6, 20, 1)
    k = j + g.integers(6, 20, 1)
    cen, rad = circle_through(pts[i % 40], pts[j % 40], pts[k % 40])
    first = np.abs(np.hypot(pts[:, 0] - cen[0, 0], pts[:, 1] - cen[0, 1]) - rad[0]) < 1.2
    assert first.sum() < 40  # the sample circle alone misses some
    fc, fr, inl, rms = fit_circle_ransac(pts, np.arange(40), trials=1, thr=1.2, seed=seed)
    assert inl.all()
    gc, gr, grms = refine_circle(pts, c, r, iters=20)
    assert fc == pytest.approx(gc, abs=1e-6) and fr == pytest.approx(gr, abs=1e-6) and rms == pytest.approx(grms, rel=1e-6)


def test_gauss_newton_step_with_a_point_at_the_centre_by_hand():
    """8 points on the unit circle and one at the start centre: J = (-cos, -sin, -1) rows with
    residual 0, and (0, 0, -1) with residual -1 for the centre point (rho taken as ~0): the normal
    equations diag(4, 4, 9) step = (0, 0, -1/9)."""
    a = 2 * np.pi * np.arange(8) / 8
    pts = np.concatenate([np.stack([np.cos(a), np.sin(a)], 1), [[0.0, 0.0]]])
    c, r, _ = refine_circle(pts, (0.0, 0.0), 1.0, iters=1)
    assert c == pytest.approx([0.0, 0.0], abs=1e-12)
    assert r == pytest.approx(1.0 - 1.0 / 9.0, abs=1e-9)



# --- the search-band geometry and the Bayer path (survivors of the 2026-12-17 evening sample) ----
def _geometry(T=None, width=640, height=480):
    from pipescan.detect import make_detector
    from pipescan.detect.ring import _Geometry
    from pipescan.detect.synthetic import SyntheticCamera
    from pipescan.ringhead import RingHead

    ring = RingHead()
    meta = SyntheticCamera(ring=ring).setup.meta(ring)
    K = np.asarray(meta["K"], float)
    T = np.asarray(meta["T_robot_from_camera"], float) if T is None else T
    return _Geometry(K, np.zeros(5), T, ring, width, height, make_detector("ring").config), K, T


def test_the_projected_axis_of_a_yawed_camera_is_its_vanishing_point():
    # a camera yawed 8 degrees on its mount: the image of the robot axis (the centre the search
    # bands radiate from) is where a point far along the axis projects, not the principal point
    _, K, T = _geometry()
    th = math.radians(8.0)
    Rz = np.array([[math.cos(th), -math.sin(th), 0.0], [math.sin(th), math.cos(th), 0.0], [0.0, 0.0, 1.0]])
    T2 = T.copy()
    T2[:3, :3] = Rz @ T[:3, :3]
    geo, _, _ = _geometry(T2)
    far = geo.project(np.array([[1e7, 0.0, 0.0]]))[0]
    assert np.hypot(*(geo.centre - far)) < 1e-3
    assert np.hypot(*(geo.centre - K[:2, 2])) > 0.1 * K[0, 0] * math.tan(th)  # well off the principal point


def test_in_image_keeps_its_margin_inside_the_last_row_and_column():
    # a dot counts as in the image when it lies margin_px inside the last pixel (index H - 1)
    geo, _, _ = _geometry()
    t = 0.07
    P = geo.o + t * geo.l
    q = geo.project(P)
    i = int(np.argmax(q[:, 1]))  # the lowest dot (near the middle column, so the other bounds hold)
    m = geo.height - 1 - q[i, 1] + 0.5  # it then lies 0.5 px below the margin's line
    assert not geo.in_image(t, margin_px=m)[i]
    assert geo.in_image(t, margin_px=m - 1.0)[i]


def test_the_raw_bayer_background_comes_from_the_red_sites_only():
    # bayer_raw: the matched filter uses the measured red samples; the background subtracted first
    # is their median. Here the demosaiced red at the green and blue sites is garbage (200 DN) and
    # the red sites hold the dots on 8 DN: the background must be the red sites' 8, not 200
    from pipescan.detect import make_detector
    from pipescan.detect.dots import red_site_mask
    from pipescan.detect.synthetic import PipeScene, SyntheticCamera
    from pipescan.frames import CameraFrame

    cam = SyntheticCamera()
    fr, tr = cam.frame(PipeScene(0.05))
    img = fr.image.copy()
    red = red_site_mask(img.shape[:2], "RGGB") > 0
    img[..., 0][~red] = 200
    bay = CameraFrame(img, {**fr.meta, "sensor": {**(fr.meta.get("sensor") or {}), "bayer": "RGGB"}})
    det = make_detector("ring", bayer_raw=True)
    m = det.measure(bay)
    clean = det.measure(CameraFrame(fr.image, bay.meta))  # the same frame without the garbage
    assert m["found"].sum() == clean["found"].sum() >= 100, (m["found"].sum(), clean["found"].sum())
    assert abs(m["stats"]["background"]) < 20  # the red sites' level after the subtraction


def test_ransac_triplets_spread_up_to_half_the_ring():
    # each next point of a triplet lies m/6 to m/2 (exclusive) further around the angle-sorted ring,
    # so a triplet spans at most the whole ring and often more than half of it (a narrow triplet
    # fixes the circle badly); by hand for m = 127
    from pipescan.detect.ring import _triplets

    m = 127
    i, j, k = (np.asarray(a) for a in _triplets(m, 4000, 7))
    dj, dk = (j - i) % m, (k - j) % m
    assert dj.min() == m // 6 == dk.min()
    assert dj.max() == m // 2 - 1 == dk.max()
