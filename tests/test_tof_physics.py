"""ToF physics against independent expectations: every expected value is worked by hand in the test
from the preset's published or estimated numbers (typed in below), or is an analytic case. None comes
from the simulator (no ``sim.signal_per_fraction``, ``sim.ambient_mean``, ``photons_emitted``...)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.special import erf

from pipescan.ringhead import RingHead
from pipescan.tof import ToFSimulator, load_preset

C = 299_792_458.0
H_PLANCK = 6.62607015e-34
# pipescan/presets/tof/vl53l4cd.yaml, by hand
L4 = dict(P=4.0e-5, lam=9.4e-7, t=0.01, rep=9.52e7, A=5.0e-7, eta=0.5, pde=0.02, T=3.75e-10,
          n_bins=28, start=-0.16862, dark=1.0e4, scale=1.0e-3, fwhm=1.2e-9)
L4_PHOTONS = L4["P"] * L4["t"] / (H_PLANCK * C / L4["lam"])  # 1.89e12 photons per frame
L4_AMBIENT = L4["dark"] * L4["t"] * L4["T"] * L4["rep"]  # 3.57 counts per bin
L4_BIN_M = C * L4["T"] / 2
WHITE = 0.88


@pytest.fixture(scope="module")
def S(variant):
    from pipescan.tof import scenes

    return scenes


def _pose_x(x):
    T = np.eye(4)
    T[0, 3] = x
    return T


def _narrow(**kw):
    """The VL53L4CD with a 0.5 deg beam and no parallax: a square-on plate is one spot on axis."""
    sections = {
        "beam": {"baseline_m": 0.0, "divergence_half_deg": 0.5},
        "waveform": {"noise": False},
        "firmware": {"bias_sigma_m": 0.0},
        "max_bounces": 1,
    }
    for k, v in kw.items():
        sections[k] = {**sections.get(k, {}), **v} if isinstance(v, dict) else v
    return load_preset("vl53l4cd", **sections)


def test_hand_numbers_are_the_preset():
    p = load_preset("vl53l4cd")
    o, wf = p.optics, p.waveform
    assert (o.mean_power_W, o.wavelength_m, o.integration_time_s, o.rep_rate_hz) == (
        L4["P"], L4["lam"], L4["t"], L4["rep"])
    assert (o.rx_aperture_m2, o.optics_efficiency, o.pde, o.pulse_fwhm_s) == (
        L4["A"], L4["eta"], L4["pde"], L4["fwhm"])
    assert (wf.bin_width_s, wf.n_bins, wf.start_m, wf.dark_count_rate_cps, wf.ambient_rate_cps) == (
        L4["T"], L4["n_bins"], L4["start"], L4["dark"], 0.0)
    assert p.firmware.signal_scale == L4["scale"]


# -- beam profile ---------------------------------------------------------------------------

def test_gaussian_beam_weights_by_hand():
    """Sunflower point k at rho = sqrt((k + 0.5)/S), theta = rho x 1.5 x theta_half, weight
    exp(-2 theta^2 / theta_half^2) normalised; 86.5 % of a 1/e^2 Gaussian beam's power lies within
    its 1/e^2 half-angle (1 - e^-2; truncated at 1.5: (1 - e^-2)/(1 - e^-4.5) = 87.4 %)."""
    from pipescan.tof.beam import sub_ray_pattern

    cfg = load_preset("tfmini-s").beam  # gaussian, 1 deg, truncate 1.5
    S = cfg.sub_rays
    half = math.radians(1.0)
    k = np.arange(S)
    theta = np.sqrt((k + 0.5) / S) * 1.5 * half
    w = np.exp(-2 * (theta / half) ** 2)
    off, got = sub_ray_pattern(cfg)
    np.testing.assert_allclose(got, w / w.sum(), rtol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(off, axis=1), np.tan(theta), rtol=1e-12)
    fine = load_preset("tfmini-s", beam={"sub_rays": 4096}).beam
    off, got = sub_ray_pattern(fine)
    inside = np.arctan(np.linalg.norm(off, axis=1)) <= half
    expect = (1 - math.exp(-2)) / (1 - math.exp(-4.5))
    assert got[inside].sum() == pytest.approx(expect, abs=2e-3)


def test_tophat_beam_weights_equal():
    from pipescan.tof.beam import sub_ray_pattern

    off, w = sub_ray_pattern(load_preset("vl53l4cd").beam)
    np.testing.assert_allclose(w, 1 / 64, rtol=1e-12)
    assert np.arctan(np.linalg.norm(off, axis=1)).max() < math.radians(9.0)


# -- photon budget, ambient, radar equation ----------------------------------------------------

def test_photon_budget_and_ambient_end_to_end(S):
    """White plate 0.2 m square-on, noise off: the histogram holds N_emit x pde x the radar
    equation plus (dark rate) x t x T x f_rep per bin, all worked by hand."""
    D = 0.2
    sim = ToFSimulator(S.scene(plate=S.plate([0, 0, 0], [-1, 0, 0], size_m=2.0)),
                       RingHead(count=2, radius_m=0.0, tilt_deg=0.1), _narrow())
    f = sim(_pose_x(-D), 0)
    h = f.meta["histogram"]
    frac = WHITE / math.pi * L4["A"] * L4["eta"] / D**2  # radar equation, cos terms 1 - 6e-5
    signal = frac * L4_PHOTONS * L4["pde"]  # about 790 counts
    # the pulse (peak at bin 6.6, sigma 1.36 bins, kernel +-7 bins) leaves bins 16..25 dark
    np.testing.assert_allclose(h[:, 16:26], L4_AMBIENT, rtol=1e-12)
    np.testing.assert_allclose(h.sum(axis=1), signal + L4["n_bins"] * L4_AMBIENT, rtol=5e-4)
    # the firmware's columns: ambient rate in kcps, signal = counts within +-3 bins per second
    np.testing.assert_allclose(f.table["ambient"], L4["dark"] * L4["scale"], rtol=1e-9)
    x = (D - L4["start"]) / L4_BIN_M
    sb = L4["fwhm"] / (2 * math.sqrt(2 * math.log(2))) / L4["T"]
    i = math.floor(x)
    win = 0.5 * (erf((i + 4 - x) / (math.sqrt(2) * sb)) - erf((i - 3 - x) / (math.sqrt(2) * sb)))
    np.testing.assert_allclose(f.table["signal"], signal * win / L4["t"] * L4["scale"], rtol=1e-3)
    per_pulse = (signal + L4["n_bins"] * L4_AMBIENT) / (L4["rep"] * L4["t"])
    assert f.meta["detections_per_pulse_max"] == pytest.approx(per_pulse, rel=5e-4)
    assert np.all(f.table["status"] == "valid")
    np.testing.assert_allclose(f.table["range_m"], D, atol=0.001)


def test_rgb_channel_picks_the_laser_channel(S):
    """optics.rgb_channel: a plate with RGB reflectance (0.88, 0.3, 0.6) returns 0.3 in channel 1."""
    bsdf = {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.88, 0.3, 0.6]}}
    sc = S.scene(plate=S.plate([0, 0, 0], [-1, 0, 0], size_m=2.0, bsdf=bsdf))
    ring = RingHead(count=1, radius_m=0.0, tilt_deg=0.1)
    D = 0.2
    for ch, rho in ((0, 0.88), (1, 0.3), (2, 0.6)):
        sim = ToFSimulator(sc, ring, _narrow(optics={"rgb_channel": ch}))
        tot = sim.tracer.trace(_pose_x(-D), 0)["hist"].sum()
        assert tot == pytest.approx(rho / math.pi * L4["A"] * L4["eta"] / D**2, rel=5e-4)


def test_shadow_ray_occludes_the_receiver(S):
    """A 6 mm card in front of the receiver (10 mm beside the emitter) hides the spot on a plate
    0.3 m away but not the emitter's beam: the return is exactly zero, and without the card it is
    the radar equation with the parallax angles (cos^2 off-axis / r^2)."""
    ring = RingHead(angles_deg=(90.0,), radius_m=0.0, tilt_deg=0.1)  # baseline along +y here
    p = _narrow(beam={"baseline_m": 0.01})
    D, b = 0.3, 0.01
    plate = S.plate([D, 0, 0], [-1, 0, 0], size_m=1.0)
    xc = 0.05
    card = S.plate([xc, b * (1 - xc / D), 0], [-1, 0, 0], size_m=0.006)
    open_ = ToFSimulator(S.scene(plate=plate), ring, p)
    assert np.allclose(open_.geom["rx_pos"], [[0, b, 0]])  # tangential baseline at phi = 90
    r = math.hypot(D, b)
    expect = WHITE / math.pi * (D / r) * L4["A"] * L4["eta"] * (D / r) / r**2
    assert open_.tracer.trace(np.eye(4), 0)["hist"].sum() == pytest.approx(expect, rel=2e-3)
    hidden = ToFSimulator(S.scene(plate=plate, card=card), ring, p)
    tr = hidden.tracer.trace(np.eye(4), 0)
    assert tr["hist"].sum() == 0.0
    assert tr["centre_t"][0] == pytest.approx(D / math.cos(math.radians(0.1)), rel=1e-5)
    assert hidden(np.eye(4), 0).table["status"][0] == "signal_fail"


# -- wrap-around ----------------------------------------------------------------------------

def test_wrap_folds_returns_beyond_the_span_and_flags_them(S):
    """VL53L4CD, wrap: true. Its histogram spans 28 x 56.2 mm = 1.574 m; a plate at 1.65 m reads
    1.65 - 1.574 = 0.076 m, all of its light aliased, status wrap_around. At 1.0 m nothing aliases."""
    span = L4["n_bins"] * L4_BIN_M
    ring = RingHead(count=2, radius_m=0.0, tilt_deg=0.1)
    sc = S.scene(plate=S.plate([0, 0, 0], [-1, 0, 0], size_m=3.0))
    sim = ToFSimulator(sc, ring, _narrow(optics={"mean_power_W": 8e-4}))
    D = 1.65
    tr = sim.tracer.trace(_pose_x(-D), 0)
    assert tr["alias"] is not None
    assert tr["alias"].sum() == pytest.approx(tr["hist"].sum(), rel=1e-6) and tr["hist"].sum() > 0
    t = sim(_pose_x(-D), 0).table
    assert np.all(t["status"] == "wrap_around")
    np.testing.assert_allclose(t["range_m"], D - span, atol=0.0015)
    near = sim.tracer.trace(_pose_x(-1.0), 0)
    assert near["alias"] is None
    assert np.all(sim(_pose_x(-1.0), 0).table["status"] == "valid")


def test_no_wrap_drops_returns_beyond_the_span(S):
    """VL6180X, wrap: false, span -0.045 + 24 x 15 mm = 0.315 m: a plate at 0.5 m gives no light,
    signal_fail and the no-return value 0.255; at 0.1 m it reads 0.1."""
    p = load_preset("vl6180x", beam={"baseline_m": 0.0, "divergence_half_deg": 0.5},
                    waveform={"noise": False}, firmware={"bias_sigma_m": 0.0}, max_bounces=1)
    sim = ToFSimulator(S.scene(plate=S.plate([0, 0, 0], [-1, 0, 0], size_m=3.0)),
                       RingHead(count=2, radius_m=0.0, tilt_deg=0.1), p)
    assert sim.tracer.trace(_pose_x(-0.5), 0)["hist"].sum() == 0.0
    far = sim(_pose_x(-0.5), 0).table
    assert np.all(far["status"] == "signal_fail") and np.all(far["range_m"] == 0.255)
    near = sim(_pose_x(-0.1), 0).table
    assert np.all(near["status"] == "valid")
    np.testing.assert_allclose(near["range_m"], 0.1, atol=0.0015)


# -- flat-target calibration -------------------------------------------------------------------

def _tophat_path_factor(theta_max, fov):
    """Mean path stretch 1/cos over a tophat cone (uniform in theta^2, the sunflower's disk) weighted
    by the return cos^4 (Lambertian cos, pupil cos, 1/r^2 = cos^2/D^2), by quadrature."""
    th = np.linspace(0, theta_max, 20001)
    wt = th * np.cos(th) ** 4 * (th <= fov)
    return np.trapezoid(wt / np.cos(th), th) / np.trapezoid(wt, th)


def test_flat_target_calibration(S):
    """18 deg tophat cone on a square-on plate 1 m away: the return is stretched by the mean
    1/cos (0.6 %, 6 mm); the calibrated firmware reads 1 m, uncalibrated 1 m x the factor."""
    D = 1.0
    k = _tophat_path_factor(math.radians(9.0), math.radians(9.0))
    assert 1.005 < k < 1.007
    sc = S.scene(plate=S.plate([0, 0, 0], [-1, 0, 0], size_m=3.0))
    ring = RingHead(count=2, radius_m=0.0, tilt_deg=0.1)
    reads = {}
    for cal in (True, False):
        p = load_preset("vl53l4cd", beam={"baseline_m": 0.0}, waveform={"noise": False},
                        firmware={"bias_sigma_m": 0.0, "range_resolution_m": 0.0,
                                  "flat_target_calibration": cal}, max_bounces=1)
        reads[cal] = ToFSimulator(sc, ring, p)(_pose_x(-D), 0).table["range_m"]
    np.testing.assert_allclose(reads[True], D, atol=5e-4)
    np.testing.assert_allclose(reads[False], D * k, atol=5e-4)


# -- geometry of the sensor, serials ------------------------------------------------------------

def test_sunflower_angles_and_receiver_placement():
    """Point k of the pattern at angle k x 137.508 deg; the receiver baseline_m from the emitter
    along the ring tangent (0, sin phi, cos phi), -x, or inward -u(phi), u = (0, -cos phi, sin phi)."""
    from pipescan.tof.beam import beam_geometry, sub_ray_pattern

    off, _ = sub_ray_pattern(load_preset("vl53l4cd").beam)
    golden = math.radians(137.50776405003785)
    psi = np.arctan2(off[:, 1], off[:, 0])
    k = np.arange(len(off))
    np.testing.assert_allclose(np.angle(np.exp(1j * (psi - k * golden))), 0.0, atol=1e-9)
    ring = RingHead(angles_deg=(0.0, 90.0, 200.0), radius_m=0.015, tilt_deg=30.0)
    ph = np.radians([0.0, 90.0, 200.0])
    u = np.stack([0 * ph, -np.cos(ph), np.sin(ph)], axis=1)
    b = 0.004
    expect = {
        "tangential": np.stack([0 * ph, np.sin(ph), np.cos(ph)], axis=1),
        "axial": np.tile([-1.0, 0.0, 0.0], (3, 1)),
        "radial": -u,
    }
    for name, bdir in expect.items():
        cfg = load_preset("vl53l4cd", beam={"baseline_m": b, "baseline_dir": name}).beam
        g = beam_geometry(ring, cfg)
        np.testing.assert_allclose(g["centre_o"], 0.015 * u, atol=1e-15)
        np.testing.assert_allclose(g["rx_pos"], 0.015 * u + b * bdir, atol=1e-15)
        axis = math.cos(math.radians(30)) * np.array([1.0, 0, 0]) + math.sin(math.radians(30)) * u
        np.testing.assert_allclose(g["rx_axis"], axis, atol=1e-15)


def test_unit_bias_follows_the_serial_not_the_slot(S):
    """Default serials are "<preset>-<slot id>"; a unit's offset goes with its serial: swapping the
    serials of two sensors square-on to one plate swaps their readings, frame after frame."""
    sc = S.scene(plate=S.plate([0, 0, 0], [-1, 0, 0], size_m=2.0))
    ring = RingHead(count=2, radius_m=0.0, tilt_deg=0.1)
    p = load_preset("vl53l4cd", beam={"baseline_m": 0.0, "divergence_half_deg": 0.5},
                    waveform={"noise": False}, firmware={"range_resolution_m": 0.0}, max_bounces=1)
    a = ToFSimulator(sc, ring, p)
    assert a.serials == ["vl53l4cd-0", "vl53l4cd-1"]
    b = ToFSimulator(sc, ring, p, serials=["vl53l4cd-1", "vl53l4cd-0"])
    ra, rb = (s(_pose_x(-0.5), 3).table["range_m"] for s in (a, b))
    np.testing.assert_allclose(ra, rb[::-1], atol=1e-6)  # the two slots differ by float32 only
    assert abs(ra[0] - ra[1]) > 1e-4  # the two units really differ (offset sigma 1.8 mm)
    assert a(_pose_x(-0.5), 4).meta["serials"] == a.serials


def test_bounce_direction_samples_are_uniform_in_2d(variant):
    """The bounce's 2D sample (s2.x, s2.y) = TEA(idx, seed + 1), TEA(idx, seed + 2), as returns.py
    draws it: uniform on a 32 x 32 grid (chi^2 per degree of freedom 1 +- 0.044 for 1M points; 4.5
    sigma = 1.2). Mitsuba's default 4 TEA rounds give 3.8 and biased the two-bounce light by ~8 %."""
    import mitsuba as mi

    from pipescan.tof.returns import TEA_ROUNDS

    n_idx, n_seed = 8255, 128  # a frame's lanes (127 beams x 65 rays) x frames
    idx = mi.UInt32(np.tile(np.arange(n_idx), n_seed).astype(np.uint32))
    seeds = np.random.default_rng(1).integers(0, 2**32 - 4, n_seed, dtype=np.uint64)
    base = mi.UInt32(np.repeat(seeds, n_idx).astype(np.uint32))
    u = mi.sample_tea_float32(idx, base + 1, TEA_ROUNDS).numpy()
    v = mi.sample_tea_float32(idx, base + 2, TEA_ROUNDS).numpy()
    H, _, _ = np.histogram2d(u, v, bins=32, range=[[0, 1], [0, 1]])
    chi2 = ((H - H.mean()) ** 2 / H.mean()).sum() / (H.size - 1)
    assert chi2 < 1.2


def test_long_histograms_take_the_sparse_path_with_the_same_bins(S):
    """Histograms of more than 64 bins go through the sparse pulse product (light-flagged rows
    only), shorter ones through a dense GEMM: the same light lands in the same bins either way."""
    sc = S.scene(plate=S.plate([0, 0, 0], [-1, 0, 0], size_m=2.0))
    ring = RingHead(count=3, radius_m=0.0, tilt_deg=0.1)
    h = {}
    for nb in (64, 80):
        p = load_preset("vl6180x", waveform={"n_bins": nb, "noise": False}, max_bounces=1)
        tr = ToFSimulator(sc, ring, p).tracer
        assert (tr._M is None) == (nb > 64)
        h[nb] = tr.trace(_pose_x(-0.1), 0)["hist"]
    assert h[64].sum() > 0
    np.testing.assert_allclose(h[80][:, :64], h[64], rtol=1e-6, atol=1e-6 * h[64].max())
    assert np.all(h[80][:, 64:] == 0.0)
