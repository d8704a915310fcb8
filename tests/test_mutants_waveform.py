"""Kill-tests for surviving mutants of ``pipescan/tof/waveform.py`` (see docs/testing.md).

The photon budget and the ambient floor by hand from the preset's numbers and CODATA constants;
the Poisson draws against their means and the splitting property.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipescan.tof import load_preset
from pipescan.tof.waveform import (
    PILEUP_LIMIT,
    ambient_per_bin,
    detections_per_pulse,
    draw_counts,
    photons_emitted,
)

H, C = 6.62607015e-34, 299792458.0


@pytest.fixture
def p():
    return load_preset("vl53l4cd", waveform={"ambient_rate_cps": 3.0e6, "dark_count_rate_cps": 4.0e5})


def test_photons_emitted_by_hand(p):
    o = p.optics
    want = o.mean_power_W * o.integration_time_s * o.wavelength_m / (H * C)
    assert photons_emitted(p) == pytest.approx(want, rel=1e-12)
    # 1 mW for 1 s at 940 nm is 4.73e15 photons
    q = load_preset("vl53l4cd", optics={"mean_power_W": 1e-3, "integration_time_s": 1.0, "wavelength_m": 940e-9})
    assert photons_emitted(q) == pytest.approx(4.732e15, rel=1e-3)


def test_ambient_per_bin_by_hand(p):
    o, wf = p.optics, p.waveform
    want = (3.0e6 + 4.0e5) * o.integration_time_s * wf.bin_width_s * o.rep_rate_hz
    assert ambient_per_bin(p) == pytest.approx(want, rel=1e-12)
    q = load_preset("vl53l4cd", waveform={"ambient_rate_cps": 0.0, "dark_count_rate_cps": 4.0e5})
    assert ambient_per_bin(q) == pytest.approx(want * 4.0e5 / 3.4e6, rel=1e-12)


def test_detections_per_pulse_by_hand(p):
    o = p.optics
    pulses = o.rep_rate_hz * o.integration_time_s
    np.testing.assert_allclose(detections_per_pulse([pulses, 2 * pulses, 0.0], p), [1.0, 2.0, 0.0], rtol=1e-12)
    assert PILEUP_LIMIT == 0.05


def test_draw_counts_without_rng_is_the_mean():
    s = np.array([[0.0, 1.0, 2.5], [0.01, 0.0, 7.0]])
    np.testing.assert_array_equal(draw_counts(s, 0.5, None), s + 0.5)


def test_bright_floor_is_plain_per_bin_poisson():
    s = np.array([[0.0, 3.0, 10.0], [1.0, 0.0, 4.0]])
    got = draw_counts(s, 0.2, np.random.default_rng(5))
    want = np.random.default_rng(5).poisson(s + 0.2).astype(np.float64)
    np.testing.assert_array_equal(got, want)
    assert got.shape == s.shape


def test_mixed_floor_means_and_variances_per_bin():
    """Dark bins drawn together: each bin still has its own Poisson mean and variance."""
    s = np.zeros((1, 12))
    s[0, 3] = 4.0  # one bright bin
    s[0, 8] = 0.03  # a small one, above the floor
    amb = 0.004
    rng = np.random.default_rng(11)
    draws = draw_counts(np.repeat(s, 20000, axis=0), amb, rng)  # 20000 histograms in one call
    mean = s[0] + amb
    tol = 5 * np.sqrt(mean / 20000)
    np.testing.assert_array_less(np.abs(draws.mean(axis=0) - mean), tol)
    np.testing.assert_allclose(draws.var(axis=0)[[3, 8]], mean[[3, 8]], rtol=0.06)
    assert np.all(draws >= 0) and np.all(draws == np.round(draws))
    # the dark bins together: Poisson with the summed mean
    dark = np.delete(draws, 3, axis=1).sum(axis=1)
    mu = mean.sum() - mean[3]
    assert dark.mean() == pytest.approx(mu, abs=5 * math.sqrt(mu / 20000))
    assert dark.var() == pytest.approx(mu, abs=5 * math.sqrt((mu + 2 * mu * mu) / 20000))


def test_bins_with_zero_mean_get_no_counts():
    s = np.zeros((2, 50))
    s[0, 10] = 0.02
    s[1, 49] = 0.01
    rng = np.random.default_rng(3)
    tot = draw_counts(np.tile(s, (3000, 1, 1)), 0.0, rng).sum(axis=0)
    nz = set(zip(*np.nonzero(tot)))
    assert nz <= {(0, 10), (1, 49)}
    assert tot[0, 10] == pytest.approx(0.02 * 3000, rel=0.25)
    assert tot[1, 49] == pytest.approx(0.01 * 3000, rel=0.35)


def test_small_threshold_is_a_parameter():
    s = np.array([0.5, 0.5, 0.5, 0.5])
    # with small=1.0 every bin is "small": drawn together, the same total distribution
    rng = np.random.default_rng(8)
    tot = draw_counts(np.tile(s, (20000, 1)), 0.0, rng, small=1.0).sum(axis=1)
    assert tot.mean() == pytest.approx(2.0, rel=0.02) and tot.var() == pytest.approx(2.0, rel=0.05)
    # with small=0.1 they are drawn per bin: the same stream as rng.poisson
    np.testing.assert_array_equal(draw_counts(s, 0.0, np.random.default_rng(1), small=0.1),
                                  np.random.default_rng(1).poisson(s))
    assert math.isclose(draw_counts(np.zeros(3), 0.0, np.random.default_rng(1)).sum(), 0.0)


def test_a_dark_histogram_with_under_one_count_in_total_still_gets_counts():
    """Dark bins summing to 0.3 counts: one Poisson(0.3) draw per call, not zero."""
    s = np.full(30, 0.01)
    rng = np.random.default_rng(21)
    tot = np.array([draw_counts(s, 0.0, rng).sum() for _ in range(3000)])
    assert tot.mean() == pytest.approx(0.3, abs=5 * math.sqrt(0.3 / 3000))
    assert np.mean(tot == 0) == pytest.approx(math.exp(-0.3), abs=0.03)
