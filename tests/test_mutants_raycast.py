"""Kill-tests for surviving mutants of ``pipescan/raycast.py`` (see docs/testing.md).

Face normals and the crack-box test by hand; on a straight pipe the cast's point, normal,
incidence angle, segment and exit by analytic geometry.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from helpers import net
from pipescan.raycast import _face_normals, _in_any_box


def test_face_normals_by_hand():
    V = np.array([[0.0, 0, 0], [2.0, 0, 0], [0, 3.0, 0], [0, 0, 5.0], [4.0, 0, 0]])
    F = np.array([[0, 1, 2], [0, 2, 1], [0, 3, 1], [0, 1, 4]])  # last: zero area
    n = _face_normals(V, F)
    np.testing.assert_allclose(n[0], [0, 0, 1.0])
    np.testing.assert_allclose(n[1], [0, 0, -1.0])
    np.testing.assert_allclose(n[2], [0, 1.0, 0])
    np.testing.assert_array_equal(n[3], [0.0, 0.0, 0.0])


def test_in_any_box_by_hand():
    e1, e2, e3 = np.eye(3)
    box = (np.array([1.0, 2.0, 3.0]), e1, e2, e3, np.array([0.02, 0.001, 0.004]))
    c = box[0]
    pts = c + np.array([
        [0.0, 0, 0], [0.0199, 0, 0], [-0.02005, 0, 0], [0.0202, 0, 0],  # the pad is 1e-4
        [0, 0.00105, 0], [0, -0.0012, 0], [0, 0, 0.00405], [0, 0, -0.0042],
    ])
    np.testing.assert_array_equal(_in_any_box(pts, [box]), [1, 1, 1, 0, 1, 0, 1, 0])
    np.testing.assert_array_equal(_in_any_box(pts, [box], pad=0.0)[[2, 4, 6]], [0, 0, 0])
    # a rotated box: along / across swapped against the world axes
    rot = (c, e2, e1, e3, np.array([0.02, 0.001, 0.004]))
    np.testing.assert_array_equal(_in_any_box(c + np.array([[0.0, 0.015, 0], [0.015, 0, 0]]), [rot]), [1, 0])
    # two boxes: either counts
    far = (c + [1.0, 0, 0], e1, e2, e3, np.array([0.01, 0.01, 0.01]))
    np.testing.assert_array_equal(_in_any_box(np.array([c, c + [1.0, 0, 0], c + [0.5, 0, 0]]), [box, far]), [1, 1, 0])
    assert not _in_any_box(pts, []).any()


def test_oblique_rays_in_a_straight_pipe_by_hand(variant):
    """From the axis, a ray at angle b to the axis meets the wall (radius R) at R / sin b,
    at incidence 90 - b from the inward normal; from off the axis the range is the line-circle root."""
    R = 0.05
    n = net({"kind": "straight", "length_mm": 600}, {"kind": "straight", "length_mm": 600}, bore_mm=100)
    f = n.frame_at(0.3)
    b = np.radians([20.0, 45.0, 70.0, 90.0])
    ang = np.radians([0.0, 100.0, 200.0, 300.0])
    radial = np.cos(ang)[:, None] * f.l + np.sin(ang)[:, None] * f.u
    d = np.cos(b)[:, None] * f.t + np.sin(b)[:, None] * radial
    o = np.repeat(f.o[None], 4, 0)
    r = n.raycaster.cast(o, 3.0 * d)  # directions are normalised by the caster
    assert list(r["hit_kind"]) == ["wall"] * 4
    # the facets lie up to 1e-5 m (the chord tolerance) inside the circle: range error / sin b
    tol = 1.2e-5 / np.sin(b)
    assert np.all(np.abs(r["range_m"] - R / np.sin(b)) <= tol)
    assert np.all(np.linalg.norm(r["point"] - (o + d * (R / np.sin(b))[:, None]), axis=1) <= tol)
    # facets: the normal is off the radial by up to half a facet's angle (under 1 degree here)
    np.testing.assert_allclose(r["incidence_deg"], 90.0 - np.degrees(b), atol=1.0)
    np.testing.assert_allclose(r["normal"], -radial, atol=0.02)  # facing the ray: inward
    assert np.all(np.einsum("ij,ij->i", r["normal"], d) < 0)
    np.testing.assert_array_equal(r["segment"], [0, 0, 0, 0])
    np.testing.assert_allclose(r["exit_m"], r["range_m"], atol=2e-5)
    assert np.all(r["face"] >= 0)
    # a ray ending in the second segment
    far = n.raycaster.cast(f.o[None], (math.cos(0.08) * f.t + math.sin(0.08) * f.u)[None])
    assert far["segment"][0] == 1 and far["range_m"][0] == pytest.approx(R / math.sin(0.08), abs=1.2e-5 / math.sin(0.08))
    # off the axis: |o + t d| = R along the radial plane, t = sqrt(R^2 - h^2) for a ray across it
    h = 0.02
    o2 = f.o + h * f.u
    r2 = n.raycaster.cast(o2[None], f.l[None])
    assert r2["range_m"][0] == pytest.approx(math.sqrt(R * R - h * h), abs=2e-5)
    assert r2["incidence_deg"][0] == pytest.approx(math.degrees(math.asin(h / R)), abs=1.0)


def test_a_ray_along_the_open_axis_hits_nothing_or_an_opening(variant):
    n = net({"kind": "straight", "length_mm": 300}, bore_mm=100)
    f = n.frame_at(0.15)
    r = n.raycaster.cast(f.o[None], f.t[None])
    assert r["hit_kind"][0] in ("nothing", "opening")
    if r["hit_kind"][0] == "nothing":
        assert r["range_m"][0] == np.inf and r["face"][0] == -1 and r["segment"][0] == -1
        assert np.isnan(r["incidence_deg"][0]) and np.all(np.isnan(r["point"][0]))


def test_obstacle_and_end_cap_normals_face_the_ray(variant):
    """Faceted faces that are not the bore wall (a sphere obstacle, a closed end): the reported
    normal faces the ray whichever way the mesh winds them, and the incidence matches it."""
    n = net({"kind": "straight", "length_mm": 600, "features": [
        {"kind": "obstacle", "at_mm": 300, "shape": "sphere", "size_mm": 30, "angle_deg": 270}]}, {"kind": "closed_end"})
    f = n.frame_at(0.3)
    o = np.stack([f.o, n.frame_at(0.5).o, n.frame_at(0.45).o + 0.01 * f.l])
    d = np.stack([-f.u, f.t, f.t])
    r = n.raycaster.cast(o, d)
    assert r["hit_kind"][0] == "obstacle" and r["hit_kind"][1] == "wall"
    dots = np.einsum("ij,ij->i", r["normal"], d)
    assert np.all(dots < 0)
    np.testing.assert_allclose(r["incidence_deg"], np.degrees(np.arccos(-dots)), atol=1e-6)
    assert r["incidence_deg"][1] < 1e-3  # square onto the end cap


def test_a_ray_onto_face_zero_is_a_hit(variant):
    """Face 0 of the wall mesh is a face like any other: hit, with a point, normal and segment."""
    n = net({"kind": "straight", "length_mm": 300}, bore_mm=100)
    m = n.raycaster.mesh
    V, F = m.vertices, m.faces
    c0 = V[F[0]].mean(axis=0)
    nrm = _face_normals(V, F)[0]
    o = np.stack([c0 + 0.002 * nrm, c0 - 0.002 * nrm])
    r = n.raycaster.cast(o, np.stack([-nrm, nrm]))
    k = int(np.flatnonzero(r["face"] == 0)[0])  # the ray from the side the face is seen from
    assert r["range_m"][k] == pytest.approx(0.002, abs=1e-5)
    assert np.all(np.isfinite(r["point"][k])) and np.all(np.isfinite(r["normal"][k]))
    assert r["segment"][k] == m.face_segment[0] and np.isfinite(r["incidence_deg"][k])
