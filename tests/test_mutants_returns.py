"""Kill-tests for surviving mutants of ``pipescan/tof/returns.py`` (see docs/testing.md).

The pose transforms against numpy, and the pulse: the fine-node-to-bin matrix and the histograms
it makes, against the bin-integrated Gaussian written out by hand (dense and sparse paths, with
and without wrap-around).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.special import erf

from pipescan.ringhead import RingHead
from pipescan.tof import load_preset
from pipescan.tof.presets import SPEED_OF_LIGHT


def test_pose_transforms_by_hand(variant):
    import mitsuba as mi

    from pipescan.tof.returns import _xf_point, _xf_vec

    rng = np.random.default_rng(2)
    M = rng.normal(size=(3, 4))
    m = [float(x) for x in M.ravel()]
    P = rng.normal(size=(5, 3))
    got_p = _xf_point(m, mi.Point3f(*[mi.Float(P[:, i].astype(np.float32)) for i in range(3)]))
    got_v = _xf_vec(m, mi.Vector3f(*[mi.Float(P[:, i].astype(np.float32)) for i in range(3)]))
    want_p = P @ M[:, :3].T + M[:, 3]
    want_v = P @ M[:, :3].T
    for i, comp in enumerate("xyz"):
        np.testing.assert_allclose(np.array(getattr(got_p, comp)), want_p[:, i], rtol=1e-5, atol=1e-5)
        np.testing.assert_allclose(np.array(getattr(got_v, comp)), want_v[:, i], rtol=1e-5, atol=1e-5)


def _tracer(name, n=3):
    import mitsuba as mi

    from pipescan.tof.beam import beam_geometry
    from pipescan.tof.returns import ReturnTracer

    p = load_preset(name)
    geom = beam_geometry(RingHead(count=n, radius_m=0.01, tilt_deg=30.0), p.beam)
    return p, ReturnTracer(mi.load_dict({"type": "scene"}), geom, p, freeze=False)


def _hand_pulse(p, e, f, Kpad, K, nb, wrap):
    """Histogram of one unit deposit at fine node f of extended bin e."""
    s = SPEED_OF_LIGHT * p.optics.pulse_fwhm_s / (2 * math.sqrt(2 * math.log(2))) / 2 / p.waveform.bin_m
    x = e - Kpad + (f + 0.5) / 4
    h = np.zeros(nb)
    for k in range(-K, K + 1):
        b = e - Kpad - k
        w = 0.5 * (erf((b + 1 - x) / (math.sqrt(2) * s)) - erf((b - x) / (math.sqrt(2) * s)))
        if wrap:
            h[b % nb] += w
        elif 0 <= b < nb:
            h[b] += w
    return h, s


@pytest.mark.parametrize("name", ["vl53l4cd", "vl6180x", "tfmini-s"])
def test_pulse_matrix_and_histograms_by_hand(variant, name):
    p, tr = _tracer(name)
    nb, wrap = p.waveform.n_bins, p.waveform.wrap
    s = SPEED_OF_LIGHT * p.optics.pulse_fwhm_s / (2 * math.sqrt(2 * math.log(2))) / 2 / p.waveform.bin_m
    K = math.ceil(4 * s) + 1
    Kpad = 0 if wrap else K
    assert tr.F == 4 and tr.K == K and tr.Kpad == Kpad and tr.NE == (nb + 2 * Kpad) * 4
    assert tr.sigma_bins == pytest.approx(s, rel=1e-12)
    assert (tr._M is not None) == (nb <= 64) and (tr._Ms is not None) == (nb > 64)
    NE = tr.NE
    rng = np.random.default_rng(0)
    nodes = [0, 1, NE - 1, NE // 2, NE // 2 + 3, *rng.integers(0, NE, 6)]
    fine = np.zeros((2, tr.n_beams, NE), np.float32)
    want = np.zeros((2, tr.n_beams, nb))
    for j, node in enumerate(nodes):
        fr, beam = j % 2, j % tr.n_beams
        w = 1.0 + j
        fine[fr, beam, node] += w
        h, _ = _hand_pulse(p, node // 4, node % 4, Kpad, K, nb, wrap)
        want[fr, beam] += w * h
    rows = np.flatnonzero(fine.reshape(-1, NE).any(axis=1))
    got = tr._pulse(fine, 2, rows)
    assert got.shape == (2, tr.n_beams, nb) and got.dtype == np.float64
    np.testing.assert_allclose(got, want, atol=2e-6 * want.max())
    # one interior deposit carries (almost) all of its count: the kernel spans +-4 sigma
    mid = np.zeros((1, tr.n_beams, NE), np.float32)
    mid[0, 0, NE // 2] = 1.0
    assert tr._pulse(mid, 1, np.array([0])).sum() == pytest.approx(1.0, abs=1e-4)


def test_empty_scene_returns_no_light(variant):
    p, tr = _tracer("vl53l4cd")
    out = tr.trace(np.eye(4), 7)
    assert not np.isfinite(out["centre_t"]).any()
    assert out["hist"].shape == (tr.n_beams, p.waveform.n_bins) and not out["hist"].any()
    assert out["alias"] is None
