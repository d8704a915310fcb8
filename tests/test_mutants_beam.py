"""Kill-tests for surviving mutants of ``pipescan/tof/beam.py`` (see docs/testing.md).

The sunflower pattern, the Gaussian / top-hat weights, the sub-ray directions, the receiver
positions, the flat-target factor and the crosstalk graph, each written out by hand.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipescan.ringhead import RingHead
from pipescan.tof.beam import (
    GOLDEN_ANGLE,
    beam_geometry,
    crosstalk_neighbours,
    flat_target_path_factor,
    orthonormal_frames,
    sub_ray_pattern,
    sunflower,
)
from pipescan.tof.presets import BeamConfig, FiringConfig


def test_sunflower_by_hand():
    assert GOLDEN_ANGLE == pytest.approx(math.pi * (3 - math.sqrt(5)), rel=1e-15)
    n = 7
    p = sunflower(n)
    assert p.shape == (n, 2)
    for k in range(n):
        rho, psi = math.sqrt((k + 0.5) / n), k * math.pi * (3 - math.sqrt(5))
        assert p[k] == pytest.approx([rho * math.cos(psi), rho * math.sin(psi)], abs=1e-12)


@pytest.mark.parametrize("profile", ["gaussian", "tophat"])
def test_sub_ray_pattern_by_hand(profile):
    cfg = BeamConfig(sub_rays=9, profile=profile, divergence_half_deg=2.0, truncate=1.5)
    off, w = sub_ray_pattern(cfg)
    div = math.radians(2.0)
    tmax = div * (1.5 if profile == "gaussian" else 1.0)
    want_w = []
    for k in range(9):
        rho, psi = math.sqrt((k + 0.5) / 9), k * math.pi * (3 - math.sqrt(5))
        th = rho * tmax
        assert off[k] == pytest.approx([math.tan(th) * math.cos(psi), math.tan(th) * math.sin(psi)], rel=1e-12)
        want_w.append(math.exp(-2 * (th / div) ** 2) if profile == "gaussian" else 1.0)
    want_w = np.array(want_w) / sum(want_w)
    np.testing.assert_allclose(w, want_w, rtol=1e-12)
    assert w.sum() == pytest.approx(1.0, abs=1e-15)


@pytest.mark.parametrize("cfg", [BeamConfig(sub_rays=1, divergence_half_deg=3.0),
                                 BeamConfig(sub_rays=16, divergence_half_deg=0.0)])
def test_single_central_ray(cfg):
    off, w = sub_ray_pattern(cfg)
    np.testing.assert_array_equal(off, [[0.0, 0.0]])
    np.testing.assert_array_equal(w, [1.0])


def test_orthonormal_frames():
    d = np.array([[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0], [0.95, 0.3122, 0.0], [0.3, -0.4, 0.866]])
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    t1, t2 = orthonormal_frames(d)
    for a, b, c in zip(d, t1, t2):
        assert np.linalg.norm(b) == pytest.approx(1.0) and np.linalg.norm(c) == pytest.approx(1.0)
        assert abs(a @ b) < 1e-12 and abs(a @ c) < 1e-12 and abs(b @ c) < 1e-12
        assert np.cross(a, b) @ c == pytest.approx(1.0)  # t2 = d x t1
        ref = np.array([1.0, 0, 0]) if abs(a[0]) < 0.9 else np.array([0, 0, 1.0])
        want = np.cross(a, ref)
        assert b == pytest.approx(want / np.linalg.norm(want), abs=1e-12)


@pytest.mark.parametrize("bdir", ["tangential", "axial", "radial"])
def test_beam_geometry_by_hand(bdir):
    ring = RingHead(count=4, radius_m=0.02, tilt_deg=30.0, phase_deg=10.0)
    cfg = BeamConfig(sub_rays=5, divergence_half_deg=1.5, truncate=1.5, baseline_m=0.004, baseline_dir=bdir)
    g = beam_geometry(ring, cfg)
    n, S = 4, 5
    assert g["sub_rays"] == S
    assert g["origins"].shape == (n * S, 3) and g["dirs"].shape == (n * S, 3)
    phi = np.radians(10.0 + 90.0 * np.arange(4))
    np.testing.assert_allclose(g["phi"], phi, atol=1e-12)
    u = np.stack([np.zeros(4), -np.cos(phi), np.sin(phi)], axis=1)
    d = math.cos(math.radians(30)) * np.array([1.0, 0, 0]) + math.sin(math.radians(30)) * u
    np.testing.assert_allclose(g["centre_o"], 0.02 * u, atol=1e-15)
    np.testing.assert_allclose(g["centre_d"], d, atol=1e-15)
    np.testing.assert_allclose(g["rx_axis"], d, atol=1e-15)
    np.testing.assert_allclose(g["origins"], np.repeat(0.02 * u, S, axis=0), atol=1e-15)
    np.testing.assert_array_equal(g["beam"], np.repeat(np.arange(4), S))
    _, w = sub_ray_pattern(cfg)
    np.testing.assert_allclose(g["weights"], np.tile(w, n), rtol=1e-15)
    dirs = g["dirs"].reshape(n, S, 3)
    np.testing.assert_allclose(np.linalg.norm(dirs, axis=2), 1.0, atol=1e-12)
    # each sub-ray sits at its sunflower angle off its beam's axis
    div = math.radians(1.5) * 1.5
    for b in range(n):
        for k in range(S):
            th = math.sqrt((k + 0.5) / S) * div
            assert math.acos(np.clip(dirs[b, k] @ d[b], -1, 1)) == pytest.approx(th, rel=1e-6)
    tang = np.stack([np.zeros(4), np.sin(phi), np.cos(phi)], axis=1)
    b_dir = {"tangential": tang, "axial": np.tile([-1.0, 0, 0], (4, 1)), "radial": -u}[bdir]
    np.testing.assert_allclose(g["rx_pos"], 0.02 * u + 0.004 * b_dir, atol=1e-15)


def test_flat_target_path_factor_by_hand():
    cfg = BeamConfig(sub_rays=12, divergence_half_deg=4.0, truncate=1.5, fov_half_deg=5.0)
    off, w = sub_ray_pattern(cfg)
    th = np.arctan(np.hypot(off[:, 0], off[:, 1]))
    inside = th <= math.radians(5.0) + 1e-12
    assert 0 < inside.sum() < 12  # the field of view cuts the outer sub-rays
    W = w * np.cos(th) ** 4 * inside
    want = float(np.sum(W / np.cos(th)) / np.sum(W))
    assert want > 1.0
    assert flat_target_path_factor(cfg) == pytest.approx(want, rel=1e-12)
    assert flat_target_path_factor(BeamConfig(sub_rays=1)) == 1.0
    # a field of view narrower than every sub-ray: no calibration
    assert flat_target_path_factor(BeamConfig(sub_rays=8, divergence_half_deg=4.0, fov_half_deg=0.5)) == 1.0


def test_crosstalk_neighbours_by_hand():
    phi = np.radians(np.arange(8) * 45.0)
    # two slots: sensors 0,2,4,6 and 1,3,5,7; within 90 degrees: two neighbours each
    nb = crosstalk_neighbours(phi, FiringConfig(slots=2, crosstalk_reach_deg=90.0))
    assert nb.shape == (8, 2)
    for i in range(8):
        assert set(nb[i]) == {(i + 2) % 8, (i - 2) % 8}
    # reach 89.9: nobody in the same slot is close enough
    assert crosstalk_neighbours(phi, FiringConfig(slots=2, crosstalk_reach_deg=89.9)).shape == (8, 0)
    # one slot, reach 45: the two ring neighbours; reach 180: all the others
    nb1 = crosstalk_neighbours(phi, FiringConfig(slots=1, crosstalk_reach_deg=45.0))
    assert [set(r) for r in nb1] == [{(i + 1) % 8, (i - 1) % 8} for i in range(8)]
    nb_all = crosstalk_neighbours(phi, FiringConfig(slots=1, crosstalk_reach_deg=180.0))
    assert nb_all.shape == (8, 7) and all(set(r) == set(range(8)) - {i} for i, r in enumerate(nb_all))
    # no crosstalk
    assert crosstalk_neighbours(phi, FiringConfig(slots=0)).shape == (8, 0)
    assert crosstalk_neighbours(phi[:1], FiringConfig(slots=1)).shape == (1, 0)
    # rows padded with -1 where a sensor has fewer neighbours
    phi3 = np.radians([0.0, 30.0, 200.0])
    nb3 = crosstalk_neighbours(phi3, FiringConfig(slots=1, crosstalk_reach_deg=40.0))
    assert nb3.tolist() == [[1], [0], [-1]]
