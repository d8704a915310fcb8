"""ToF waveforms against analytic geometry and radiometry; datasheet accuracy over seeded draws."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipescan.ringhead import RingHead
from pipescan.tof import ToFSimulator, from_dict, load_preset

DATASHEET_CASES = {
    # preset: distances (m) on a flat 88 % white target, inside each datasheet's range
    "vl6180x": [0.02, 0.05, 0.1],
    "vl53l4cd": [0.03, 0.2, 0.6, 1.2],
    "tfmini-s": [0.3, 2.0, 6.0, 11.0],
}


@pytest.fixture(scope="module")
def S(variant):
    from pipescan.tof import scenes

    return scenes


def _pose_x(x):
    T = np.eye(4)
    T[0, 3] = x
    return T


def test_peak_at_geometric_path_length(S):
    """A square-on white plate: the histogram's peak bin holds the path length / 2."""
    p = load_preset(
        "vl53l4cd",
        beam={"baseline_m": 0.0, "divergence_half_deg": 0.5},
        waveform={"noise": False},
        firmware={"bias_sigma_m": 0.0, "range_resolution_m": 0.0},
    )
    ring = RingHead(count=4, radius_m=0.0, tilt_deg=0.2)
    sc = S.scene(plate=S.plate([0, 0, 0], [-1, 0, 0], size_m=2.0))
    sim = ToFSimulator(sc, ring, p)
    bin_m, start = p.waveform.bin_m, p.waveform.start_m
    for D in (0.05, 0.31, 0.77, 1.1):
        f = sim(_pose_x(-D), 0)
        h = f.meta["histogram"]
        centre = start + (np.argmax(h, axis=1) + 0.5) * bin_m
        assert np.all(np.abs(centre - D) <= bin_m), (D, centre)
        # sub-bin fit, noise-free, no unit bias or rounding: 0.02 mm measured
        assert np.all(np.abs(f.table["range_m"] - D) < 1e-4)


def _two_bounce_setup(S, h=0.5, split=True, mirror_reflectance=1.0):
    """Beam up at 45 deg onto a ceiling (z = h) split along the beam: the half of the spot at y > 0
    lands on a diffuse strip (direct return), the half at y < 0 on a perfect mirror that sends it
    onto a small diffuse wall at x = 1.5 h (normal -x), which the receiver sees directly."""
    from pipescan.tof.beam import sub_ray_pattern

    rho1, rho2 = 0.6, 0.8
    mirror = {
        "type": "conductor",
        "material": "none",
        "specular_reflectance": {"type": "rgb", "value": float(mirror_reflectance)},
    }
    shapes = {
        "wall": S.plate(
            [1.5 * h, 0, 0.5 * h], [-1, 0, 0], size_m=0.2 * h, bsdf=S.diffuse(rho2)
        ),
        "mirror": S.plate(
            [h, -0.25 * h if split else 0.0, h],
            [0, 0, -1],
            size_m=0.5 * h if split else h,
            bsdf=mirror,
        ),
    }
    if split:
        shapes["strip"] = S.plate(
            [h, 0.25 * h, h], [0, 0, -1], size_m=0.5 * h, bsdf=S.diffuse(rho1)
        )
    sc = S.scene(**shapes)
    bin_m = 0.005
    preset = from_dict(
        {
            "name": "two-bounce-check",
            "model": "waveform",
            "max_bounces": 2,
            "beam": {
                "sub_rays": 64,
                "profile": "tophat",
                "divergence_half_deg": 0.02,
                "fov_half_deg": 30.0,
            },
            "optics": {
                "pulse_fwhm_s": 2 * bin_m / 299_792_458.0 * 2.3548,
                "rx_aperture_m2": 1e-4,
                "optics_efficiency": 1.0,
            },
            "waveform": {
                "bin_width_s": 2 * bin_m / 299_792_458.0,
                "n_bins": 400,
                "noise": False,
            },
            "firmware": {"max_range_m": 1.9},
        }
    )
    ring = RingHead(
        angles_deg=(90.0,), radius_m=0.0, tilt_deg=45.0
    )  # points along (1, 0, 1)/sqrt 2
    # the beam frame's first axis is world +y here (pipescan.tof.beam.orthonormal_frames)
    offsets, w = sub_ray_pattern(preset.beam)
    w_strip = float(w[offsets[:, 0] > 0].sum()) if split else 0.0
    w_mirror = 1.0 - w_strip
    X1 = np.array([h, 0, h])
    X2 = np.array([1.5 * h, 0, 0.5 * h])
    r1 = np.linalg.norm(X1)
    b = np.linalg.norm(X2 - X1)
    c = np.linalg.norm(X2)
    A = 1e-4
    # radar equation, direct: w rho1/pi cos(theta_o = 45 deg) A cos(theta_rx = 0) / r1^2
    P1 = w_strip * rho1 / math.pi * math.cos(math.pi / 4) * A / r1**2
    # via the mirror (reflectance R_m, the path's BSDF sample weight): w R_m rho2/pi cos(theta_o)
    # A cos(theta_rx) / c^2
    cos_o = 1.5 * h / c
    axis = np.array([1, 0, 1]) / math.sqrt(2)
    cos_rx = float(axis @ (X2 / c))
    P2 = w_mirror * mirror_reflectance * rho2 / math.pi * cos_o * A * cos_rx / c**2
    return sc, ring, preset, (r1, P1), ((r1 + b + c) / 2, P2)


def _peaks(preset, h, expected):
    bin_m, start = preset.waveform.bin_m, preset.waveform.start_m
    rng_of = start + (np.arange(len(h)) + 0.5) * bin_m
    out = []
    for r_expect in expected:
        win = np.abs(rng_of - r_expect) < 0.05
        P = h[win].sum()
        out.append(((h[win] * rng_of[win]).sum() / max(P, 1e-300), P))
    return out


def test_mirror_two_bounce_matches_analytic(S):
    """Whole beam on a 60 % mirror: one return, at (r1 + b + c) / 2, with the radar-equation power
    times the mirror's reflectance (the sample weight of the bounce)."""
    sc, ring, preset, _, (r2, P2) = _two_bounce_setup(S, split=False, mirror_reflectance=0.6)
    h = ToFSimulator(sc, ring, preset).tracer.trace(np.eye(4), 0)["hist"][0]
    ((pos, P),) = _peaks(preset, h, [r2])
    assert abs(pos - r2) < 0.2 * preset.waveform.bin_m
    assert P == pytest.approx(P2, rel=1e-3)
    assert h.sum() == pytest.approx(P2, rel=1e-3)  # a delta mirror has no direct return
    # max_bounces counts scattering vertices: 1 = direct returns only, so nothing comes back here
    direct = ToFSimulator(sc, ring, preset.replace(max_bounces=1)).tracer.trace(np.eye(4), 0)
    assert direct["hist"].sum() == 0.0


def test_two_bounce_peaks_and_relative_heights(S):
    """Half the spot on diffuse, half on the mirror: two peaks, analytic positions and height ratio.

    Tolerances: positions within 0.2 bin (1 mm); the direct peak within 0.5 %; the ratio within 3 %
    (the diffuse strip's own BSDF-sampled bounce onto the wall adds about 1 % near the second peak).
    """
    sc, ring, preset, (r1, P1), (r2, P2) = _two_bounce_setup(S)
    sim = ToFSimulator(sc, ring, preset)
    h = np.stack([sim.tracer.trace(np.eye(4), s)["hist"][0] for s in range(8)]).mean(
        axis=0
    )
    (pos1, H1), (pos2, H2) = _peaks(preset, h, [r1, r2])
    bin_m = preset.waveform.bin_m
    assert abs(pos1 - r1) < 0.2 * bin_m and abs(pos2 - r2) < 0.2 * bin_m
    assert H1 == pytest.approx(P1, rel=0.005)
    assert H2 / H1 == pytest.approx(P2 / P1, rel=0.03)
    # the firmware's strongest/first peak is the direct one, at r1
    f = sim(np.eye(4), 0)
    assert abs(f.table["range_m"][0] - r1) < 0.2 * bin_m


def test_direct_radiometry_one_over_r_squared(S):
    """Signal on a white plate falls as 1/r^2 (receiver pupil inside the FoV, no parallax)."""
    p = load_preset(
        "vl53l4cd",
        beam={"baseline_m": 0.0, "divergence_half_deg": 0.5},
        waveform={"noise": False},
    )
    ring = RingHead(count=1, radius_m=0.0, tilt_deg=0.1)
    sim = ToFSimulator(
        S.scene(plate=S.plate([0, 0, 0], [-1, 0, 0], size_m=2.0)), ring, p
    )
    tot = [sim.tracer.trace(_pose_x(-D), 0)["hist"].sum() for D in (0.2, 0.4)]
    expect = (
        0.88 / math.pi * p.optics.rx_aperture_m2 * p.optics.optics_efficiency / 0.2**2
    )
    assert tot[0] == pytest.approx(expect, rel=1e-3)
    assert tot[0] / tot[1] == pytest.approx(4.0, rel=1e-3)


@pytest.mark.parametrize("name", sorted(DATASHEET_CASES))
def test_datasheet_accuracy_on_white_target(S, name):
    """16 units (serials) x 8 seeded frames per distance: errors sit inside the datasheet figure."""
    p = load_preset(name)
    ring = RingHead(count=16, radius_m=0.0, tilt_deg=0.5)
    sim = ToFSimulator(
        S.scene(plate=S.plate([0, 0, 0], [-1, 0, 0], size_m=3.0)), ring, p
    )
    acc_m, acc_rel = p.firmware.accuracy_m, p.firmware.accuracy_rel
    for D in DATASHEET_CASES[name]:
        tol = max(acc_m, acc_rel * D) if D > 6.0 else acc_m
        errs, ok = [], []
        for seed in range(8):
            t = sim(_pose_x(-D), seed).table
            ok.append(t["status"] == "valid")
            errs.append(t["range_m"] - t["true_range_m"])
        e = np.concatenate(errs)[np.concatenate(ok)]
        assert len(e) >= 0.97 * 16 * 8, f"{name} at {D} m: too few valid readings"
        inside = np.mean(np.abs(e) <= tol)
        assert inside >= 0.95, (
            f"{name} at {D} m: only {inside:.0%} within +-{tol * 1000:.0f} mm"
        )
        assert np.std(e) > tol / 50  # the noise and unit spread are really applied
    # the per-unit bias is fixed per serial: same units, new seeds, same mean offset
    a = np.mean(
        [sim(_pose_x(-DATASHEET_CASES[name][0]), s).table["range_m"] for s in range(4)],
        axis=0,
    )
    b = np.mean(
        [
            sim(_pose_x(-DATASHEET_CASES[name][0]), s).table["range_m"]
            for s in range(4, 8)
        ],
        axis=0,
    )
    if p.firmware.bias_sigma_m > 0:
        spread_units = np.std(a)
        assert (
            np.std(a - b) < spread_units
        )  # unit offsets dominate the frame-to-frame noise


def test_tfmini_weak_signal_reads_minus_one(S):
    p = load_preset("tfmini-s")
    ring = RingHead(count=4, radius_m=0.0, tilt_deg=0.5)
    grey = S.scene(
        plate=S.plate([0, 0, 0], [-1, 0, 0], size_m=3.0, bsdf=S.diffuse(0.1))
    )
    t = ToFSimulator(grey, ring, p)(
        _pose_x(-11.0), 0
    ).table  # 10 % target at 11 m: too weak
    assert np.all(t["status"] == "signal_fail") and np.all(t["range_m"] == -1.0)
    assert np.all(t["signal"] <= 100)
