"""Crosstalk between the ring's sensors: co-firing receivers integrate each other's light."""

from __future__ import annotations

import numpy as np
import pytest

from pipescan.errors import ConfigError
from pipescan.ringhead import RingHead
from pipescan.tof import ToFSimulator, load_preset
from pipescan.tof.beam import beam_geometry, crosstalk_neighbours
from pipescan.tof.presets import FiringConfig


@pytest.fixture(scope="module")
def S(variant):
    from pipescan.tof import scenes

    return scenes


def _analytic_power_matrix(ring, preset, R, rho):
    """P[i, j]: power (fraction of P_t) from emitter i's spot on a Lambertian cylinder of radius
    R (axis x, inward normals) reaching receiver j, direct returns, radar equation by hand."""
    g = beam_geometry(ring, preset.beam)
    o, d, w, beam = g["origins"], g["dirs"], g["weights"], g["beam"]
    # |o_yz + t d_yz| = R, the positive root
    a = d[:, 1] ** 2 + d[:, 2] ** 2
    b = 2 * (o[:, 1] * d[:, 1] + o[:, 2] * d[:, 2])
    c = o[:, 1] ** 2 + o[:, 2] ** 2 - R**2
    t = (-b + np.sqrt(b * b - 4 * a * c)) / (2 * a)
    x = o + t[:, None] * d
    nrm = -np.stack([np.zeros(len(x)), x[:, 1], x[:, 2]], axis=1) / R
    cos_fov = np.cos(np.radians(preset.beam.fov_half_deg))
    gain = preset.optics.rx_aperture_m2 * preset.optics.optics_efficiency
    n = ring.n
    P = np.zeros((n, n))
    for j in range(n):
        v = g["rx_pos"][j] - x
        dist = np.linalg.norm(v, axis=1)
        wdir = v / dist[:, None]
        cos_rx = -(wdir @ g["rx_axis"][j])
        cos_o = np.einsum("ij,ij->i", nrm, wdir)
        ok = (cos_rx >= cos_fov) & (cos_o > 0)  # a convex interior: nothing in between
        p = np.where(ok, w * rho / np.pi * cos_o * gain * cos_rx / dist**2, 0.0)
        P[:, j] = np.bincount(beam, weights=p, minlength=n)
    return P


def test_neighbour_table():
    phi = np.radians(np.arange(12) * 30.0)
    none = crosstalk_neighbours(phi, FiringConfig(slots=0))
    assert none.shape == (12, 0)
    alls = crosstalk_neighbours(phi, FiringConfig(slots=1, crosstalk_reach_deg=180))
    assert alls.shape == (12, 11)
    assert set(alls[0]) == set(range(1, 12))
    # every 3rd sensor co-fires; within 90 degrees: 3 and 9 are 90 apart from 0, 6 is 180
    three = crosstalk_neighbours(phi, FiringConfig(slots=3, crosstalk_reach_deg=90))
    assert set(three[0]) == {3, 9}
    assert all(
        set(r[r >= 0]) <= {k for k in range(12) if k % 3 == i % 3}
        for i, r in enumerate(three)
    )


def test_crosstalk_power_matches_radar_equation(S):
    """With all sensors firing together, each histogram holds the light of every emitter whose
    spot its receiver sees: totals match a hand-computed radar equation to float32 precision
    (measured 2.2e-7 at most; 1e-6 leaves room for another summation order of the atomics)."""
    R, rho = 0.05, 0.5
    sc = S.scene(pipe=S.cylinder_pipe(R, bsdf=S.diffuse(rho)))
    ring = RingHead(count=24, radius_m=0.015, tilt_deg=30.0)
    base = load_preset("vl53l4cd", max_bounces=1)
    together = base.replace(firing={"slots": 1, "crosstalk_reach_deg": 180.0})
    P = _analytic_power_matrix(ring, together, R, rho)
    assert (
        P.sum(axis=0) > 1.5 * np.diag(P)
    ).all()  # crosstalk is large here: neighbours' spots in view
    alone = ToFSimulator(sc, ring, base).tracer.trace(np.eye(4), 0)["hist"].sum(axis=1)
    shared = (
        ToFSimulator(sc, ring, together).tracer.trace(np.eye(4), 0)["hist"].sum(axis=1)
    )
    np.testing.assert_allclose(alone, np.diag(P), rtol=1e-6)
    np.testing.assert_allclose(shared, P.sum(axis=0), rtol=1e-6)
    # interleaved slots: only co-firing sensors within reach add their light
    inter = base.replace(firing={"slots": 4, "crosstalk_reach_deg": 60.0})
    nb = crosstalk_neighbours(ring.phi, inter.firing)
    mask = np.eye(ring.n, dtype=bool)
    for j, row in enumerate(nb):
        mask[row[row >= 0], j] = True
    got = ToFSimulator(sc, ring, inter).tracer.trace(np.eye(4), 0)["hist"].sum(axis=1)
    np.testing.assert_allclose(got, (P * mask).sum(axis=0), rtol=1e-6)


def test_sequential_firing_is_the_default_and_changes_nothing(S):
    sc = S.scene(pipe=S.tube_mesh(0.05, segments=128, bsdf=S.rough_steel(0.3)))
    ring = RingHead(count=16)
    a = ToFSimulator(sc, ring, "vl53l4cd")(np.eye(4), 3)
    b = ToFSimulator(sc, ring, load_preset("vl53l4cd", firing={"slots": 0}))(
        np.eye(4), 3
    )
    # more slots than sensors: each fires alone as well
    c = ToFSimulator(sc, ring, load_preset("vl53l4cd", firing={"slots": 16}))(
        np.eye(4), 3
    )
    for f in (b, c):
        assert np.array_equal(a.meta["histogram"], f.meta["histogram"])
        assert np.array_equal(a.table["range_m"], f.table["range_m"], equal_nan=True)


def test_crosstalk_with_multipath_is_one_kernel_and_batch_independent(S):
    import drjit as dr

    sc = S.scene(pipe=S.tube_mesh(0.05, segments=128, bsdf=S.rough_steel(0.3)))
    ring = RingHead(count=16)
    p = load_preset("vl53l4cd", max_bounces=2, firing={"slots": 2})
    sim = ToFSimulator(sc, ring, p)
    poses = np.tile(np.eye(4), (3, 1, 1))
    poses[:, 0, 3] = [0.0, 0.01, 0.02]
    batch = sim.simulate_batch(poses, [1, 2, 3])
    for k in range(3):
        assert np.array_equal(
            sim(poses[k], k + 1).meta["histogram"], batch[k].meta["histogram"]
        )
    loose = ToFSimulator(sc, ring, p, freeze=False)
    loose(np.eye(4), 0)
    dr.set_flag(dr.JitFlag.KernelHistory, True)
    dr.kernel_history()
    loose(np.eye(4), 1)
    jit = [h for h in dr.kernel_history() if h.get("type") == dr.KernelType.JIT]
    dr.set_flag(dr.JitFlag.KernelHistory, False)
    assert len(jit) == 1


def test_bad_firing_configs():
    for bad, field in (
        ({"slots": -1}, "firing.slots"),
        ({"slots": 1.5}, "firing.slots"),
        ({"crosstalk_reach_deg": 200}, "firing.crosstalk_reach_deg"),
        ({"crosstalk_reach_deg": -1}, "firing.crosstalk_reach_deg"),
        ({"group": 2}, "group"),
    ):
        with pytest.raises(ConfigError, match=field):
            load_preset("vl53l4cd", firing=bad)
    with pytest.raises(ConfigError, match="exact model"):
        load_preset("ideal", firing={"slots": 2})
