"""Firmware emulation on synthetic histograms with known truth (no Mitsuba needed)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.special import erf

from pipescan.tof import load_preset
from pipescan.tof.firmware import STATUS_CODES, unit_errors, waveform_readout
from pipescan.tof.presets import SPEED_OF_LIGHT


def _sigma_bins(p):
    return (
        SPEED_OF_LIGHT
        * p.optics.pulse_fwhm_s
        / (2 * math.sqrt(2 * math.log(2)))
        / 2
        / p.waveform.bin_m
    )


def _pulse(p, r, counts):
    """Mean counts of a Gaussian pulse at range r, integrated over each bin."""
    wf = p.waveform
    x = (r - wf.start_m) / wf.bin_m
    b = np.arange(wf.n_bins)
    s = math.sqrt(2) * _sigma_bins(p)
    return counts * 0.5 * (erf((b + 1 - x) / s) - erf((b - x) / s))


def _read(p, rows, alias=None, ambient=0.0, rng=None):
    h = np.array(rows, dtype=float) + ambient
    n = len(h)
    sig = h - ambient
    return waveform_readout(
        h,
        np.zeros_like(h) if alias is None else alias,
        sig,
        ambient,
        _sigma_bins(p),
        p,
        np.zeros(n),
        np.zeros(n),
        rng,
    )


@pytest.fixture
def p():
    return load_preset(
        "vl53l4cd", firmware={"bias_sigma_m": 0.0, "range_resolution_m": 0.0}
    )


def test_status_codes_listed():
    assert set(STATUS_CODES) == {
        "valid",
        "signal_fail",
        "sigma_fail",
        "below_min_range",
        "out_of_range",
        "wrap_around",
        "merged_target",
    }


@pytest.mark.parametrize("r,tol", [(0.012, 3e-4), (0.105, 1e-6), (0.4567, 1e-6), (1.05, 1e-6)])
def test_single_pulse_sub_bin(p, r, tol):
    out = _read(p, [_pulse(p, r, 5000.0)])
    assert out["status"][0] == "valid"
    # the log-parabola fit is exact for a Gaussian pulse (docs): float rounding only; at 12 mm the
    # pulse sits 3.2 bins from the histogram's start and this synthetic one has no wrapped tail
    # (0.16 mm)
    assert abs(out["range_m"][0] - r) < tol


def test_empty_is_signal_fail(p):
    out = _read(p, [np.zeros(p.waveform.n_bins)], ambient=2.0)
    assert out["status"][0] == "signal_fail" and np.isnan(out["range_m"][0])


def test_merged_target(p):
    sb = _sigma_bins(p) * p.waveform.bin_m
    two = _pulse(p, 0.3, 4000.0) + _pulse(p, 0.3 + 2.0 * sb, 4000.0)
    out = _read(p, [two, _pulse(p, 0.3, 8000.0)])
    assert list(out["status"]) == ["merged_target", "valid"]


def test_wrap_around(p):
    h = _pulse(p, 0.5, 3000.0)
    out = _read(p, [h], alias=h[None, :])
    assert out["status"][0] == "wrap_around"


def test_sigma_fail(p):
    rng = np.random.default_rng(0)
    weak = _pulse(p, 0.6, 120.0)
    out = _read(p, [weak] * 20, ambient=40.0, rng=None)
    assert np.all(out["sigma_m"] > p.firmware.sigma_limit_m)
    assert np.all(out["status"] == "sigma_fail")
    strong = _read(p, [_pulse(p, 0.6, 20000.0)], ambient=40.0, rng=rng)
    assert strong["status"][0] == "valid" and strong["sigma_m"][0] < 0.003


def test_range_limits():
    p = load_preset(
        "vl53l4cd",
        firmware={"min_range_m": 0.1, "max_range_m": 0.5, "bias_sigma_m": 0.0},
    )
    out = _read(
        p, [_pulse(p, 0.05, 5000.0), _pulse(p, 0.9, 5000.0), _pulse(p, 0.3, 5000.0)]
    )
    assert list(out["status"]) == ["below_min_range", "out_of_range", "valid"]
    assert out["range_m"][0] == pytest.approx(0.05, abs=5e-4) and np.isnan(
        out["range_m"][1]
    )


def test_first_versus_strongest(p):
    h = _pulse(p, 0.15, 2000.0) + _pulse(p, 0.9, 9000.0)
    first = _read(p, [h])
    strongest = _read(load_preset(p, firmware={"peak": "strongest"}), [h])
    assert first["range_m"][0] == pytest.approx(0.15, abs=1e-5)
    assert strongest["range_m"][0] == pytest.approx(0.9, abs=1e-5)


def test_unit_bias_seeded_by_serial():
    p = load_preset("tfmini-s")
    a, sa = unit_errors(p, ["SN1", "SN2", "SN3"])
    b, sb = unit_errors(p, ["SN1", "SN2", "SN3"])
    c, _ = unit_errors(p, ["SN4", "SN5", "SN6"])
    assert np.array_equal(a, b) and np.array_equal(sa, sb)
    assert not np.allclose(a, c)
    assert len(set(a)) == 3
    many, _ = unit_errors(p, [f"u{i}" for i in range(400)])
    assert np.std(many) == pytest.approx(p.firmware.bias_sigma_m, rel=0.15)


def test_poisson_noise_spread(p):
    """The sigma estimate is the shot-noise limit of a centroid; the firmware's log-parabola fit on
    the filtered histogram spreads 1.2 times that (sigma / spread = 0.83 over 20,000 draws, at
    300 to 3000 counts). 2000 draws: the sample std is within 1.6 % (one s.e.), so 0.83 +- 0.07."""
    rng = np.random.default_rng(5)
    n = 2000
    mean = _pulse(p, 0.8, 300.0) + 0.5
    draws = rng.poisson(np.tile(mean, (n, 1))).astype(float)
    out = waveform_readout(
        draws,
        np.zeros_like(draws),
        draws - 0.5,
        0.5,
        _sigma_bins(p),
        p,
        np.zeros(n),
        np.zeros(n),
        rng,
    )
    ok = out["status"] == "valid"
    assert ok.mean() > 0.95
    spread = np.std(out["range_m"][ok])
    assert np.median(out["sigma_m"][ok]) / spread == pytest.approx(0.83, abs=0.07)
    assert abs(np.mean(out["range_m"][ok]) - 0.8) < 5 * spread / math.sqrt(ok.sum())  # unbiased


def test_poisson_splitting_matches_per_bin_draws():
    """The pooled draw for near-empty bins has the per-bin Poisson mean and variance."""
    from pipescan.tof.waveform import draw_counts

    mean = np.full((50, 30), 0.01)
    mean[:, 10] = 0.04
    mean[:, 12] = 40.0
    rng = np.random.default_rng(1)
    d = np.stack([draw_counts(mean, 0.0, rng) for _ in range(400)])
    assert d.mean(axis=(0, 1))[10] == pytest.approx(0.04, rel=0.15)
    assert d.mean(axis=(0, 1))[0] == pytest.approx(0.01, rel=0.15)
    assert d[..., :10].var() == pytest.approx(0.01, rel=0.15)
    assert d.mean(axis=(0, 1))[12] == pytest.approx(40.0, rel=0.01)


# --- planted-bug checks: every expectation below is worked by hand from the preset's numbers ---

C = 299_792_458.0
# VL53L4CD preset numbers (pipescan/presets/tof/vl53l4cd.yaml), typed in by hand
L4_FWHM_S, L4_BIN_S, L4_REP_HZ, L4_T_INT_S = 1.2e-9, 3.75e-10, 9.52e7, 0.01
L4_START_M, L4_SCALE = -0.16862, 1.0e-3
L4_SIGMA_BINS = L4_FWHM_S / (2 * math.sqrt(2 * math.log(2))) / L4_BIN_S  # 1.3589
L4_BIN_M = C * L4_BIN_S / 2  # 56.2 mm


def _hand_pulse(r, counts, n_bins=28):
    """Bin-integrated Gaussian pulse, from the hand constants above (not from the preset)."""
    x = (r - L4_START_M) / L4_BIN_M
    b = np.arange(n_bins)
    s = math.sqrt(2) * L4_SIGMA_BINS
    return counts * 0.5 * (erf((b + 1 - x) / s) - erf((b - x) / s))


def _window_fraction(r, half):
    """Share of a pulse at r in the bins within +-half of the bin holding r."""
    x = (r - L4_START_M) / L4_BIN_M
    i = math.floor(x)
    s = math.sqrt(2) * L4_SIGMA_BINS
    return 0.5 * (erf((i + half + 1 - x) / s) - erf((i - half - x) / s))


def test_hand_constants_match_the_preset(p):
    """The hand-typed numbers used below are the preset's (else the checks would test nothing)."""
    o, wf = p.optics, p.waveform
    assert (o.pulse_fwhm_s, wf.bin_width_s, o.rep_rate_hz, o.integration_time_s) == (
        L4_FWHM_S,
        L4_BIN_S,
        L4_REP_HZ,
        L4_T_INT_S,
    )
    assert (wf.start_m, p.firmware.signal_scale) == (L4_START_M, L4_SCALE)
    assert _sigma_bins(p) == pytest.approx(L4_SIGMA_BINS, rel=1e-12)


def test_signal_is_the_counts_within_two_pulse_sigmas(p):
    """Signal = net counts within +-ceil(2 s_p) = +-3 bins, as a rate times signal_scale (kcps)."""
    r, N = 0.5, 5000.0
    out = _read(p, [_hand_pulse(r, N)])
    W = math.ceil(2 * L4_SIGMA_BINS)
    assert W == 3
    S = N * _window_fraction(r, W)  # 0.99 N; a +-1 sigma window (2 bins) holds 0.93 N
    assert out["signal"][0] == pytest.approx(S / L4_T_INT_S * L4_SCALE, rel=1e-6)


def test_sigma_estimate_matches_the_documented_formula(p):
    """sigma_r = (cT/2) sqrt(s_p^2 + 1/12) / sqrt(S) * sqrt(1 + 2B/S), B the ambient in the window."""
    r, N, a = 0.5, 400.0, 2.0
    out = _read(p, [_hand_pulse(r, N)], ambient=a)
    S = N * _window_fraction(r, 3)
    B = a * 7
    expect = L4_BIN_M * math.sqrt(L4_SIGMA_BINS**2 + 1 / 12) / math.sqrt(S)
    expect *= math.sqrt(1 + 2 * B / S)
    assert out["sigma_m"][0] == pytest.approx(expect, rel=1e-6)


def test_reported_ambient_is_a_rate(p):
    """a counts per bin over bin_width x rep_rate x integration time: dark 1e4 cps reads 10 kcps."""
    a = 1e4 * L4_T_INT_S * L4_BIN_S * L4_REP_HZ  # 3.57 counts per bin
    out = _read(p, [_hand_pulse(0.5, 2000.0)], ambient=a)
    assert out["ambient"][0] == pytest.approx(10.0, rel=1e-9)  # 1e4 cps in kcps


def _filtered_noise_and_peak(counts_per_unit, a):
    """By hand: the matched filter (Gaussian of the pulse sigma, +-ceil(3 s) taps, unit sum) of a
    pulse of unit counts, its peak, and the filtered Poisson noise sigma sqrt(a sum k^2)."""
    h = math.ceil(3 * L4_SIGMA_BINS)
    k = np.exp(-0.5 * (np.arange(-h, h + 1) / L4_SIGMA_BINS) ** 2)
    k /= k.sum()
    return np.convolve(counts_per_unit, k, mode="same").max(), math.sqrt(a * (k**2).sum())


def test_detection_threshold_is_five_filtered_noise_sigmas(p):
    """A peak 15 % above 5 sigma of the filtered ambient noise is found, 15 % below is not."""
    a, r = 50.0, 0.5
    peak1, noise = _filtered_noise_and_peak(_hand_pulse(r, 1.0), a)
    n_thr = 5.0 * noise / peak1  # counts whose filtered peak sits on the threshold
    q = load_preset(p, firmware={"sigma_limit_m": math.inf})  # weak peaks: sigma ~ 20 mm
    out = _read(q, [_hand_pulse(r, 1.15 * n_thr), _hand_pulse(r, 0.87 * n_thr)], ambient=a)
    assert list(out["status"]) == ["valid", "signal_fail"]
    assert 0.87 * n_thr > 2 * p.firmware.min_signal_counts  # the threshold decides, not S


def test_merged_target_near_the_width_threshold(p):
    """Two equal pulses d pulse-sigmas apart: RMS width sqrt(s^2 + 1/12 + (d s / 2)^2) against one
    pulse's sqrt(s^2 + 1/12). By hand the ratio is 1.21 at d = 1.4 (< 1.25: valid) and 1.30 at
    d = 1.7 (> 1.25: merged)."""
    s = L4_SIGMA_BINS
    rows, ratios = [], []
    for d in (1.4, 1.7):
        half = d * s * L4_BIN_M / 2
        rows.append(_hand_pulse(0.5 - half, 4000.0) + _hand_pulse(0.5 + half, 4000.0))
        ratios.append(math.sqrt(1 + (d * s / 2) ** 2 / (s**2 + 1 / 12)))
    assert ratios[0] < 0.975 * p.firmware.merge_width_factor
    assert ratios[1] > 1.035 * p.firmware.merge_width_factor
    out = _read(p, rows)
    assert list(out["status"]) == ["valid", "merged_target"]
    # judged only with enough counts: the same pair at 1/50 of the counts (S ~ 160 < 200)
    low = _read(p, [rows[1] / 50.0])
    assert 8000 / 50 < p.firmware.merge_min_counts and low["status"][0] == "valid"


def test_wrap_around_when_most_of_the_peak_is_aliased(p):
    """wrap_around when more than half the peak's counts came from beyond the span."""
    h = _hand_pulse(0.5, 3000.0)
    out = _read(p, [h, h, h], alias=np.stack([0.7 * h, 0.3 * h, 0 * h]))
    assert list(out["status"]) == ["wrap_around", "valid", "valid"]


def test_unit_scale_and_offset_are_applied(p):
    """r' = r (1 + e_scale) + e_offset, waveform and exact models."""
    h = np.array([_hand_pulse(0.5, 5000.0)] * 2)
    out = waveform_readout(
        h, np.zeros_like(h), h, 0.0, _sigma_bins(p), p,
        np.array([0.0, 0.002]), np.array([0.01, -0.004]), None,
    )
    np.testing.assert_allclose(out["range_m"], [0.505, 0.5 * 0.996 + 0.002], atol=1e-6)
    from pipescan.tof.firmware import exact_readout

    ex = exact_readout(
        np.array([0.5, np.inf]), load_preset("ideal"), np.array([0.002, 0.0]),
        np.array([0.01, 0.0]),
    )
    assert ex["range_m"][0] == pytest.approx(0.507, abs=1e-12)
    assert list(ex["status"]) == ["valid", "out_of_range"]
    # exact model: a hit beyond max_range_m is out_of_range with the no-return value (study: 5.0)
    vr = exact_readout(np.array([4.9, 6.0]), load_preset("vrep-proximity"), np.zeros(2), np.zeros(2))
    assert list(vr["status"]) == ["valid", "out_of_range"] and list(vr["range_m"]) == [4.9, 5.0]


def test_unit_scale_errors_have_the_preset_spread():
    p = load_preset("tfmini-s")
    _, sc = unit_errors(p, [f"u{i}" for i in range(400)])
    # the sample std of 400 normals is within 15 % of sigma at over 4 sigma (s.e. 3.5 %)
    assert np.std(sc) == pytest.approx(0.0025, rel=0.15)
    assert abs(np.mean(sc)) < 4 * 0.0025 / math.sqrt(400)


def test_range_rounded_to_resolution():
    """1 cm resolution: 0.4610 m reads 0.46, 0.4672 m reads 0.47 (exact multiples of 1 cm)."""
    p = load_preset("vl53l4cd", firmware={"bias_sigma_m": 0.0, "range_resolution_m": 0.01})
    out = _read(p, [_hand_pulse(0.4610, 5000.0), _hand_pulse(0.4672, 5000.0)])
    assert list(out["range_m"]) == [round(0.46 / 0.01) * 0.01, round(0.47 / 0.01) * 0.01]
    from pipescan.tof.firmware import exact_readout

    e = exact_readout(
        np.array([0.4672]), load_preset("vrep-proximity", firmware={"range_resolution_m": 0.01}),
        np.zeros(1), np.zeros(1),
    )
    assert e["range_m"][0] == round(0.47 / 0.01) * 0.01


def test_interpolation_none_reads_bin_centres():
    p = load_preset("vl53l4cd", firmware={"bias_sigma_m": 0.0, "range_resolution_m": 0.0,
                                          "interpolation": "none"})
    r = 0.5
    out = _read(p, [_hand_pulse(r, 5000.0)])
    i = math.floor((r - L4_START_M) / L4_BIN_M)
    # the flat-target divisor is 1 here (path_factor defaults to 1 in waveform_readout)
    assert out["range_m"][0] == pytest.approx(L4_START_M + (i + 0.5) * L4_BIN_M, abs=1e-12)
    par = _read(load_preset(p, firmware={"interpolation": "parabolic"}), [_hand_pulse(r, 5000.0)])
    assert abs(par["range_m"][0] - r) < 0.1 * L4_BIN_M


def test_status_priority(p):
    """First that applies wins: signal_fail > out_of_range > below_min_range > wrap_around >
    sigma_fail > merged_target."""
    q = load_preset(p, firmware={"min_range_m": 0.2, "max_range_m": 1.0})
    far = _hand_pulse(1.1, 3000.0)
    near = _hand_pulse(0.1, 3000.0)
    out = _read(q, [far, near], alias=np.stack([far, near]))
    assert list(out["status"]) == ["out_of_range", "below_min_range"]
    weak = _hand_pulse(0.6, 120.0)
    out = _read(q, [weak], alias=weak[None, :], ambient=40.0)
    assert out["status"][0] == "wrap_around"  # over sigma_fail (sigma > 15 mm here)


def test_too_few_counts_is_signal_fail():
    """A peak above the detection threshold (dark histogram: noise floor of 1 count) with fewer net
    counts than min_signal_counts (20) is signal_fail; 40 counts read valid."""
    p = load_preset("vl53l4cd", firmware={"bias_sigma_m": 0.0, "range_resolution_m": 0.0,
                                          "sigma_limit_m": math.inf})
    peak1, noise = _filtered_noise_and_peak(_hand_pulse(0.5, 1.0), 1.0)
    assert 15.0 * peak1 > 5.0 * noise  # 15 counts pass the threshold
    out = _read(p, [_hand_pulse(0.5, 15.0), _hand_pulse(0.5, 40.0)])
    assert list(out["status"]) == ["signal_fail", "valid"]


def test_ambient_window_is_poisson_over_n_bins():
    """The VCSEL-off window counts n_bins bins: its per-bin estimate has mean a and variance a/n."""
    from pipescan.tof.firmware import ambient_estimate

    a, nb, n = 3.57, 28, 20000
    est = ambient_estimate(a, nb, n, np.random.default_rng(3))
    assert abs(est.mean() - a) < 5 * math.sqrt(a / nb / n)
    assert est.var() == pytest.approx(a / nb, rel=5 * math.sqrt(2 / n))
    assert np.all(ambient_estimate(a, nb, 4, None) == a)
