"""Kill-tests for surviving mutants of ``pipescan/tof/firmware.py`` (see docs/testing.md).

Each expectation is a hand computation written out here: the matched filter's taps, the parabola
or Gaussian through three bins, the window sums, the sigma formula; none calls the firmware for
its expected value.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipescan.tof import load_preset
from pipescan.tof.firmware import (
    _matched_kernel,
    _pulse_width_in_window,
    ambient_estimate,
    exact_readout,
    unit_errors,
    waveform_readout,
)

N_BINS = 64  # the ideal preset: 64 bins of 37.5 mm from 0, no wrap


def _preset(**firmware):
    fw = {"bias_sigma_m": 0.0, "scale_sigma": 0.0, "range_resolution_m": 0.0}
    fw.update(firmware)
    return load_preset("ideal", firmware=fw)


def _read(p, row, sigma_bins, ambient_est=None, rng=None, path_factor=1.0, offset=0.0, scale=0.0):
    h = np.atleast_2d(np.asarray(row, dtype=float))
    n = h.shape[0]
    return waveform_readout(
        h, None, h, 0.0, sigma_bins, p, np.full(n, offset), np.full(n, scale), rng,
        path_factor=path_factor,
        ambient_est=None if ambient_est is None else np.full(n, float(ambient_est)),
    )


def _hand_filter(row, s):
    """The matched filter written out: taps exp(-k^2 / 2 s^2), |k| <= ceil(3 s), normalised."""
    h = max(1, math.ceil(3 * s))
    taps = [math.exp(-0.5 * (k / s) ** 2) for k in range(-h, h + 1)]
    tot = sum(taps)
    out = np.zeros(len(row))
    for b in range(len(row)):
        for j, k in enumerate(range(-h, h + 1)):
            if 0 <= b + k < len(row):
                out[b] += taps[j] / tot * row[b + k]
    return out


def test_zero_unit_spreads_give_exactly_zero_errors():
    p = _preset()
    off, sc = unit_errors(p, ["a", "b", "c"])
    assert np.all(off == 0.0) and np.all(sc == 0.0)


@pytest.mark.parametrize("s", [0.3, 0.33, 0.5, 1.0, 1.36, 2.4])
def test_matched_kernel_is_a_normalised_gaussian_cut_at_three_sigma(s):
    k = _matched_kernel(s)
    h = max(1, math.ceil(3 * s))
    assert len(k) == 2 * h + 1
    x = np.arange(-h, h + 1)
    want = np.exp(-0.5 * (x / s) ** 2)
    np.testing.assert_allclose(k, want / want.sum(), rtol=1e-12)


@pytest.mark.parametrize("s,half", [(0.5, 2), (1.36, 5), (2.5, 8)])
def test_pulse_width_in_window_by_hand(s, half):
    from scipy.special import erf

    kk = np.arange(-half, half + 1)
    ref = [0.5 * (erf((k + 0.5) / (math.sqrt(2) * s)) - erf((k - 0.5) / (math.sqrt(2) * s))) for k in kk]
    want = math.sqrt(sum(r * k * k for r, k in zip(ref, kk)) / sum(ref))
    assert _pulse_width_in_window(s, half) == pytest.approx(want, rel=1e-12)
    # a bin-integrated Gaussian is wider than the Gaussian, and narrower than sqrt(s^2 + 1/12) + 0.01
    assert s < want < math.sqrt(s * s + 1 / 12) + 0.01


def test_ambient_estimate_without_rng_or_light_is_the_mean():
    np.testing.assert_array_equal(ambient_estimate(2.5, 10, 3, None), [2.5, 2.5, 2.5])
    np.testing.assert_array_equal(ambient_estimate(0.0, 10, 2, np.random.default_rng(1)), [0.0, 0.0])
    a = ambient_estimate(4.0, 1000, 20000, np.random.default_rng(2))
    assert a.mean() == pytest.approx(4.0, rel=2e-3)  # Poisson(4000) / 1000: sd of mean 1e-4 x 4.5
    assert a.std() == pytest.approx(math.sqrt(4000) / 1000, rel=0.03)


def test_signal_window_is_plus_minus_one_bin_when_two_sigma_is_under_one_bin():
    """sigma 0.32 bins: W = ceil(0.64) = 1, Wm = ceil(0.96) = 1: S = the three bins, no more."""
    p = _preset(threshold_sigma=1.0, peak="strongest")
    row = np.zeros(N_BINS)
    row[30:33] = [10.0, 100.0, 10.0]
    row[29], row[33] = 3.0, 3.0  # +-2 bins from the peak: outside the +-1 bin window, not signal
    out = _read(p, row, 0.32)
    assert out["status"][0] == "valid"
    t_int, scale = p.optics.integration_time_s, p.firmware.signal_scale
    assert out["signal"][0] == pytest.approx(120.0 / t_int * scale, rel=1e-12)


@pytest.mark.parametrize("interp", ["parabolic", "gaussian"])
def test_sub_bin_interpolation_by_hand(interp):
    """The vertex of the parabola (or Gaussian) through the filtered peak bin and its neighbours."""
    s = 0.6
    p = _preset(interpolation=interp, threshold_sigma=1.0)
    row = np.zeros(N_BINS)
    row[20:25] = [5.0, 40.0, 100.0, 70.0, 8.0]
    y = _hand_filter(row, s)
    i = int(np.argmax(y))
    assert i == 22
    ym, y0, yp = y[i - 1], y[i], y[i + 1]
    if interp == "parabolic":
        delta = 0.5 * (ym - yp) / (ym - 2 * y0 + yp)
    else:
        lm, l0, lp = math.log(ym), math.log(y0), math.log(yp)
        delta = 0.5 * (lm - lp) / (lm - 2 * l0 + lp)
    assert 0.05 < delta < 0.5  # the heavier right neighbour pulls the peak right
    bin_m = p.waveform.bin_m
    out = _read(p, row, s)
    assert out["range_m"][0] == pytest.approx((i + delta + 0.5) * bin_m, rel=1e-9)
    # the flat-target divisor, then the unit scale and offset
    out2 = _read(p, row, s, path_factor=1.25, scale=0.01, offset=0.002)
    assert out2["range_m"][0] == pytest.approx((i + delta + 0.5) * bin_m / 1.25 * 1.01 + 0.002, rel=1e-9)


def test_interpolation_offset_is_clipped_to_one_bin():
    """A plateau that falls off on one side only: the parabola's vertex would be past +1 bin."""
    s = 0.3
    p = _preset(interpolation="parabolic", threshold_sigma=1.0)
    row = np.zeros(N_BINS)
    row[40:43] = [1.0, 100.0, 99.9]
    y = _hand_filter(row, s)
    i = int(np.argmax(y))
    assert i == 41
    delta = 0.5 * (y[i - 1] - y[i + 1]) / (y[i - 1] - 2 * y[i] + y[i + 1])
    assert delta > 0.45
    out = _read(p, row, s)
    assert out["range_m"][0] == pytest.approx((i + min(delta, 1.0) + 0.5) * p.waveform.bin_m, rel=1e-9)


def test_weak_pulse_sigma_follows_the_formula_below_one_count():
    """S = 0.5 counts, no ambient: sigma_m = bin_m sqrt(s^2 + 1/12) / sqrt(S) (B = 0)."""
    s = 0.32
    p = _preset(threshold_sigma=0.01, min_signal_counts=0.0, sigma_limit_m=1e9)
    row = np.zeros(N_BINS)
    row[30:33] = [0.05, 0.4, 0.05]
    out = _read(p, row, s)
    assert out["status"][0] == "valid"
    want = p.waveform.bin_m * math.sqrt(s * s + 1 / 12) / math.sqrt(0.5)
    assert out["sigma_m"][0] == pytest.approx(want, rel=1e-9)


def test_sigma_with_ambient_by_hand():
    """S net counts over B = a (2W + 1) ambient counts: sigma_m = bin_m w / sqrt(S) sqrt(1 + 2B/S)."""
    s = 1.0  # W = 2, Wm = 3
    p = _preset(threshold_sigma=1.0, sigma_limit_m=1e9)
    a = 2.0
    row = np.full(N_BINS, a)
    row[28:33] += [10.0, 60.0, 100.0, 60.0, 10.0]
    out = _read(p, row, s, ambient_est=a)
    S, B = 240.0, a * 5
    want = p.waveform.bin_m * math.sqrt(1 + 1 / 12) / math.sqrt(S) * math.sqrt(1 + 2 * B / S)
    assert out["sigma_m"][0] == pytest.approx(want, rel=1e-9)
    t_int = p.optics.integration_time_s
    assert out["signal"][0] == pytest.approx(S / t_int * p.firmware.signal_scale, rel=1e-12)
    rate = a / (p.waveform.bin_width_s * p.optics.rep_rate_hz * t_int) * p.firmware.signal_scale
    assert out["ambient"][0] == pytest.approx(rate, rel=1e-12)


def test_peak_in_the_first_and_last_bins_of_a_non_wrapping_histogram():
    """Window bins outside the histogram count as empty (no wrap): the edge peaks read as such."""
    s = 0.32
    p = _preset(threshold_sigma=1.0, interpolation="none")
    for i in (0, N_BINS - 1):
        row = np.zeros(N_BINS)
        row[i] = 100.0
        row[1 if i == 0 else N_BINS - 2] = 10.0
        out = _read(p, row, s)
        assert out["status"][0] in ("valid", "below_min_range", "out_of_range")
        assert out["signal"][0] == pytest.approx(110.0 / p.optics.integration_time_s * p.firmware.signal_scale)
        if out["status"][0] == "valid":
            assert out["range_m"][0] == pytest.approx((i + 0.5) * p.waveform.bin_m)


def test_exact_readout_by_hand():
    p = _preset(range_resolution_m=0.001, min_range_m=0.01, max_range_m=1.0)
    t = np.array([0.5004, 0.005, 2.0, np.inf, 1.0])
    out = exact_readout(t, p, np.array([0.0, 0.0, 0.0, 0.0, 0.0002]), np.array([0.01, 0.0, 0.0, 0.0, 0.0]))
    assert list(out["status"]) == ["valid", "below_min_range", "out_of_range", "out_of_range", "valid"]
    assert out["range_m"][0] == pytest.approx(round(0.5004 * 1.01 / 0.001) * 0.001, abs=1e-12)
    assert out["range_m"][1] == pytest.approx(0.005, abs=1e-12)
    assert out["range_m"][4] == pytest.approx(1.0, abs=1e-12)  # 1.0002 rounds to 1.000 (hit: t <= max)
    nr = p.firmware.no_return_value_m
    assert np.array_equal(out["range_m"][2:4], [nr, nr], equal_nan=True)
    np.testing.assert_array_equal(out["signal"], [1.0, 1.0, 0.0, 0.0, 1.0])
    np.testing.assert_array_equal(out["ambient"], np.zeros(5))
    np.testing.assert_array_equal(out["sigma_m"], np.zeros(5))


def test_parabolic_vertex_at_the_first_bin_takes_the_missing_neighbour_as_zero():
    s = 0.32
    p = _preset(threshold_sigma=1.0, interpolation="parabolic")
    row = np.zeros(N_BINS)
    row[0], row[1] = 100.0, 30.0
    y = _hand_filter(row, s)
    ym, y0, yp = 0.0, y[0], y[1]  # bin -1 does not exist: 0
    delta = 0.5 * (ym - yp) / (ym - 2 * y0 + yp)
    out = _read(p, row, s)
    assert out["status"][0] in ("valid", "below_min_range")
    assert out["range_m"][0] == pytest.approx((0 + delta + 0.5) * p.waveform.bin_m, rel=1e-9)
