"""Kill-tests for surviving mutants of ``pipescan/scene/mesh.py`` (see docs/testing.md).

The chord count for a sagitta, the radius profiles of reducers, ovality and dents, the ring
vertices, the triangle bands and closed sweeps, and the crack slit box, each by hand.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from pipescan.scene.layout import Frame
from pipescan.scene.mesh import (
    ROLES,
    _band,
    _close_sweep,
    _radius_profile,
    _ring,
    crack_slit_box,
    segments_for_tolerance,
)

# a frame with t = +x, l = +y, u = +z at (1, 2, 3)
F0 = Frame(np.array([1.0, 2.0, 3.0]), np.eye(3))


def test_roles():
    assert ROLES == ("bore", "outer", "cap", "slit", "obstacle")


@pytest.mark.parametrize("r,angle,tol", [(0.05, 2 * math.pi, 1e-5), (0.05, math.pi / 2, 1e-4), (0.5, 2 * math.pi, 1e-6),
                                         (0.05, 0.3, 1e-4)])
def test_segments_for_tolerance_by_hand(r, angle, tol):
    # sagitta of a chord spanning phi: r (1 - cos(phi / 2)) <= tol
    n = segments_for_tolerance(r, angle, tol)
    assert r * (1 - math.cos(angle / n / 2)) <= tol * (1 + 1e-9)
    if n > 8:
        assert r * (1 - math.cos(angle / (n - 1) / 2)) > tol  # and no fewer would do
    assert n >= 8


def test_segments_for_tolerance_limits():
    assert segments_for_tolerance(0.01, 2 * math.pi, 0.02) == 8  # tol >= radius
    assert segments_for_tolerance(0.01, 2 * math.pi, 0.01) == 8
    assert segments_for_tolerance(0.05, 0.01, 1e-4, minimum=3) == 3
    assert segments_for_tolerance(0.05, 0.01, 1e-4, minimum=1) == 1
    # exactly 64 steps of the largest chord angle: no 65th from rounding
    tol = 1e-4
    step = 2 * math.acos(1 - tol / 0.05)
    assert segments_for_tolerance(0.05, 64 * step, tol) == 64


def test_ring_vertices_by_hand():
    theta = np.array([0.0, math.pi / 2, math.pi, 1.0])
    V = _ring(F0.o, F0.R, np.array([0.1, 0.2, 0.3, 0.4]), theta)
    # 0 = right = -l, 90 deg = up = +u
    np.testing.assert_allclose(V[0], [1.0, 2.0 - 0.1, 3.0], atol=1e-15)
    np.testing.assert_allclose(V[1], [1.0, 2.0, 3.2], atol=1e-15)
    np.testing.assert_allclose(V[2], [1.0, 2.3, 3.0], atol=1e-15)
    np.testing.assert_allclose(V[3], [1.0, 2.0 - 0.4 * math.cos(1.0), 3.0 + 0.4 * math.sin(1.0)], atol=1e-15)


def _feature(kind, **q):
    return SimpleNamespace(kind=kind, params=q)


def test_radius_profile_reducer_and_wall():
    theta = np.linspace(0, 2 * np.pi, 5, endpoint=False)
    s = np.array([0.0, 0.05, 0.2])
    r = _radius_profile({"length": 0.2, "r0": 0.05, "r1": 0.03, "wall": 0.004}, s, theta)
    np.testing.assert_allclose(r, np.repeat((np.array([0.05, 0.045, 0.03]) + 0.004)[:, None], 5, 1), rtol=1e-14)


def test_radius_profile_ovality_by_hand():
    R0, e, ang = 0.05, 0.1, math.radians(30.0)
    p = {"length": 0.4, "r0": R0, "r1": R0, "deform": [_feature("ovality", extent=(0.1, 0.3), ovality=e, angle=ang)]}
    theta = np.array([ang, ang + math.pi / 2, ang + math.pi, ang + 0.7])
    s = np.array([0.05, 0.2, 0.15])
    r = _radius_profile(p, s, theta)
    a, b = R0 * (1 + e / 2), R0 * (1 - e / 2)
    np.testing.assert_allclose(r[0], R0)  # outside the extent
    # the middle of the extent: full ellipse, semi-axes a along the angle, b across it
    np.testing.assert_allclose(r[1, :3], [a, b, a], rtol=1e-12)
    d = 0.7
    np.testing.assert_allclose(r[1, 3], a * b / math.sqrt((b * math.cos(d)) ** 2 + (a * math.sin(d)) ** 2), rtol=1e-12)
    # a quarter in: blended with sin^2(pi/4) = 1/2
    np.testing.assert_allclose(r[2, 0], R0 + 0.5 * (a - R0), rtol=1e-12)
    np.testing.assert_allclose(r[2, 1], R0 + 0.5 * (b - R0), rtol=1e-12)


def test_radius_profile_dent_by_hand():
    R0, depth, width, ang = 0.05, 0.004, math.radians(40.0), math.radians(90.0)
    p = {"length": 0.4, "r0": R0, "r1": R0, "deform": [_feature("dent", extent=(0.1, 0.2), depth=depth, width=width, angle=ang)]}
    hw = width / 2
    theta = np.array([ang, ang + hw / 2, ang - hw / 2, ang + hw, ang + 1.0, ang - 2 * math.pi + 0.1])
    s = np.array([0.15, 0.125, 0.3])
    r = _radius_profile(p, s, theta)
    h = np.array([1.0, 0.5, 0.5, 0.0, 0.0, math.cos(math.pi / 2 * 0.1 / hw) ** 2])
    np.testing.assert_allclose(r[0], R0 - depth * h, rtol=1e-12, atol=1e-15)
    g = math.sin(math.pi * 0.25) ** 2
    np.testing.assert_allclose(r[1], R0 - depth * g * h, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(r[2], R0)


def test_band_by_hand():
    F = _band(1, 2, 3)
    assert F.shape == (6, 3)
    np.testing.assert_array_equal(F[:3], [[3, 6, 4], [4, 7, 5], [5, 8, 3]])
    np.testing.assert_array_equal(F[3:], [[4, 6, 7], [5, 7, 8], [3, 8, 6]])


def _signed_volume(V, F):
    a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
    return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def test_close_sweep_is_a_closed_outward_cylinder():
    n, R, L = 64, 0.05, 0.3
    frames = [Frame(np.array([x, 0.0, 0.0]), np.eye(3)) for x in (0.0, 0.1, L)]
    radii = np.full((3, n), R)
    V, F, owner = _close_sweep(frames, radii, [7, 8], 5, 6, n)
    assert V.shape == (3 * n + 2, 3) and F.shape == (2 * n * 2 + 2 * n, 3)
    np.testing.assert_array_equal(V[-2], [0.0, 0, 0]) and np.testing.assert_array_equal(V[-1], [L, 0, 0])
    np.testing.assert_array_equal(np.bincount(owner, minlength=9)[5:], [n, n, 2 * n, 2 * n])
    # every edge used twice, in opposite directions: closed and consistently oriented
    e = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
    fwd = {tuple(x) for x in e}
    assert len(fwd) == len(e) and all((b, a) in fwd for a, b in e)
    # outward: positive volume of the inscribed polygon prism
    vol = 0.5 * n * R * R * math.sin(2 * math.pi / n) * L
    assert _signed_volume(V, F) == pytest.approx(vol, rel=1e-9)


def test_crack_slit_box_by_hand():
    R, w = 0.05, 0.004
    for orient, along in ((0.0, [1.0, 0, 0]), (math.pi / 2, None)):
        p = {"frame": F0, "angle": math.radians(90.0), "orientation": orient, "R": R, "w": w, "at": 0.2,
             "length": 0.04, "width": 0.002}
        c, e1, e2, e3, half = crack_slit_box(p)
        radial = np.array([0.0, 0.0, 1.0])  # 90 deg = up
        tang = np.array([0.0, 1.0, 0.0])  # -sin(90) (-l) + cos(90) u = +l
        np.testing.assert_allclose(e3, radial, atol=1e-15)
        r_in, r_out = 0.5 * R, R + w + 0.5 * R
        np.testing.assert_allclose(c, F0.o + [0.2, 0, 0] + 0.5 * (r_in + r_out) * radial, atol=1e-15)
        np.testing.assert_allclose(half, [0.02, 0.001, (r_out - r_in) / 2], rtol=1e-14)
        if along is not None:  # axial: along t, across the tangent
            np.testing.assert_allclose(e1, along, atol=1e-15)
            np.testing.assert_allclose(e2, tang, atol=1e-15)
        else:  # circumferential: along the tangent, across -t
            np.testing.assert_allclose(e1, tang, atol=1e-15)
            np.testing.assert_allclose(e2, [-1.0, 0, 0], atol=1e-15)
    # angle 0 = right = -l
    p["angle"] = 0.0
    c, e1, e2, e3, half = crack_slit_box(p)
    np.testing.assert_allclose(e3, [0.0, -1.0, 0.0], atol=1e-15)
