"""Kill-tests for surviving mutants of ``pipescan/camera/lasers.py`` (see docs/testing.md).

The cone's solid angle, I = P / Omega, the spot dicts, the LED ring and the emitter frames, each by
hand; the config bounds on both sides of each edge.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipescan.camera.lasers import (
    LED_BAND_NM,
    LaserConfig,
    LedRingConfig,
    _spectrum,
    cone_solid_angle,
    frames_along,
    laser_emitters,
    laser_key,
    led_emitters,
    led_key,
)
from pipescan.errors import ConfigError
from pipescan.ringhead import RingHead


@pytest.mark.parametrize("a", [1e-4, 0.01, 0.5, 1.0, 1.5])
def test_cone_solid_angle_by_hand(a):
    assert cone_solid_angle(a) == pytest.approx(2 * math.pi * (1 - math.cos(a)), rel=1e-9)
    assert cone_solid_angle(math.pi / 2) == pytest.approx(2 * math.pi, rel=1e-12)


def test_laser_intensity_by_hand():
    las = LaserConfig(power_mW=2.0, divergence_mrad=4.0)
    a = 2e-3  # half of the full 4 mrad
    assert las.half_angle_rad == pytest.approx(a, rel=1e-15)
    omega = 2 * math.pi * (1 - math.cos(a))
    assert las.solid_angle_sr == pytest.approx(omega, rel=1e-9)
    np.testing.assert_allclose(las.powers_W(3), [2e-3] * 3, rtol=1e-15)
    np.testing.assert_allclose(las.intensities_W_sr(2), [2e-3 / omega] * 2, rtol=1e-9)
    per = LaserConfig(powers_mW=(1.0, 0.0, 3.0))
    np.testing.assert_allclose(per.powers_W(3), [1e-3, 0.0, 3e-3], rtol=1e-15)
    with pytest.raises(ConfigError):
        per.powers_W(2)
    d = las.as_dict()
    assert d["solid_angle_sr"] == pytest.approx(omega, rel=1e-9) and d["powers_mW"] == []


def test_laser_defaults_and_bounds():
    las = LaserConfig()
    assert (las.wavelength_nm, las.power_mW, las.divergence_mrad, las.bandwidth_nm, las.powers_mW) == (650.0, 1.0, 1.0, 1.0, ())
    for kw in (dict(wavelength_nm=360.0), dict(wavelength_nm=830.0), dict(power_mW=0.0),
               dict(divergence_mrad=3141.0), dict(divergence_mrad=1e-6), dict(bandwidth_nm=1e-6),
               dict(powers_mW=(0.0, 1.0))):
        LaserConfig(**kw)
    for kw in (dict(wavelength_nm=359.9), dict(wavelength_nm=830.1), dict(wavelength_nm=float("nan")),
               dict(power_mW=-1e-9), dict(power_mW=float("inf")), dict(divergence_mrad=0.0),
               dict(divergence_mrad=3141.6), dict(bandwidth_nm=0.0), dict(powers_mW=(1.0, -0.1)),
               dict(powers_mW=(float("nan"),))):
        with pytest.raises(ConfigError):
            LaserConfig(**kw)


def test_led_ring_defaults_and_bounds():
    led = LedRingConfig()
    assert (led.enabled, led.count, led.radius_m, led.x_m, led.tilt_deg, led.half_angle_deg, led.power_mW) == (
        False, 8, 0.02, 0.0, 0.0, 60.0, 10.0)
    for kw in (dict(count=1), dict(radius_m=0.0), dict(tilt_deg=0.0), dict(tilt_deg=89.9),
               dict(half_angle_deg=89.9), dict(half_angle_deg=1e-3), dict(power_mW=0.0)):
        LedRingConfig(**kw)
    for kw in (dict(count=0), dict(count=2.0), dict(radius_m=-1e-9), dict(x_m=float("inf")),
               dict(tilt_deg=-1e-9), dict(tilt_deg=90.0), dict(half_angle_deg=0.0),
               dict(half_angle_deg=90.0), dict(power_mW=-1e-9)):
        with pytest.raises(ConfigError):
            LedRingConfig(**kw)


def test_led_geometry_and_intensity_by_hand():
    led = LedRingConfig(enabled=True, count=4, radius_m=0.03, x_m=0.05, tilt_deg=20.0, half_angle_deg=30.0,
                        power_mW=6.0)
    o, d = led.geometry()
    phi = 2 * np.pi * np.arange(4) / 4
    u = np.stack([np.zeros(4), -np.cos(phi), np.sin(phi)], axis=1)
    np.testing.assert_allclose(o, 0.03 * u + [0.05, 0.0, 0.0], atol=1e-15)
    t = math.radians(20.0)
    np.testing.assert_allclose(d, math.cos(t) * np.array([1.0, 0, 0]) + math.sin(t) * u, atol=1e-15)
    omega = 2 * math.pi * (1 - math.cos(math.radians(30.0)))
    assert led.intensity_W_sr() == pytest.approx(6e-3 / omega, rel=1e-12)
    # no tilt: straight ahead
    o0, d0 = LedRingConfig(count=3, tilt_deg=0.0).geometry()
    np.testing.assert_allclose(d0, np.tile([1.0, 0, 0], (3, 1)), atol=1e-9)


def test_frames_along_is_right_handed_with_z_along_the_direction():
    d = np.array([[1.0, 0, 0], [0, 0, 2.0], [0.95, 0.1, 0.2], [0.1, -0.7, 0.3]])
    o = np.arange(12.0).reshape(4, 3)
    T = frames_along(o, d)
    for k in range(4):
        R = T[k, :3, :3]
        np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
        assert np.linalg.det(R) == pytest.approx(1.0)
        np.testing.assert_allclose(R[:, 2], d[k] / np.linalg.norm(d[k]), atol=1e-12)
        np.testing.assert_allclose(T[k, :3, 3], o[k])
        np.testing.assert_allclose(T[k, 3], [0, 0, 0, 1])
        dn = d[k] / np.linalg.norm(d[k])
        helper = np.array([1.0, 0, 0]) if abs(dn[0]) < 0.9 else np.array([0, 1.0, 0])
        x = np.cross(helper, dn)
        np.testing.assert_allclose(R[:, 0], x / np.linalg.norm(x), atol=1e-12)


def test_spectrum_modes_by_hand():
    s = _spectrum(6.0, "spectral", (1.0, 0.0, 0.0), (640.0, 660.0))
    assert s == {"type": "regular", "wavelength_min": 640.0, "wavelength_max": 660.0, "values": "0.3, 0.3"}
    assert _spectrum(6.0, "mono", (1 / 3, 1 / 3, 1 / 3), LED_BAND_NM) == {"type": "uniform", "value": pytest.approx(6.0)}
    assert _spectrum(6.0, "mono", (1.0, 0.0, 0.0), LED_BAND_NM)["value"] == 6.0
    assert _spectrum(6.0, "rgb", (1.0, 0.5, 0.0), LED_BAND_NM) == {"type": "rgb", "value": [6.0, 3.0, 0.0]}
    assert LED_BAND_NM == (400.0, 700.0)


def test_emitter_dicts_by_hand(variant):
    ring = RingHead(count=3, radius_m=0.01, tilt_deg=25.0)
    las = LaserConfig(power_mW=1.5, divergence_mrad=2.0, wavelength_nm=650.0, bandwidth_nm=4.0)
    T = np.eye(4)
    T[:3, 3] = [1.0, 2.0, 3.0]
    em = laser_emitters(ring, las, T, "rgb")
    assert list(em) == ["laser_000", "laser_001", "laser_002"] == [laser_key(i) for i in range(3)]
    omega = 2 * math.pi * (1 - math.cos(1e-3))
    for i, (k, e) in enumerate(em.items()):
        assert e["type"] == "spot"
        assert e["cutoff_angle"] == pytest.approx(math.degrees(1e-3)) and e["beam_width"] == e["cutoff_angle"]
        assert e["intensity"]["type"] == "rgb"
        assert e["intensity"]["value"] == pytest.approx([1.5e-3 / omega, 0.0, 0.0], rel=1e-9)
        assert e["sampling_weight"] == pytest.approx(1.5e-3)
        M = np.array(e["to_world"].matrix, dtype=float).reshape(4, 4)
        np.testing.assert_allclose(M[:3, 3], ring.origins()[i] + [1.0, 2.0, 3.0], atol=1e-6)
        np.testing.assert_allclose(M[:3, 2], ring.directions()[i], atol=1e-6)
    spec = laser_emitters(ring, las, np.eye(4), "spectral")["laser_001"]["intensity"]
    assert (spec["wavelength_min"], spec["wavelength_max"]) == (648.0, 652.0)
    v = 1.5e-3 / omega / 4.0
    assert [float(x) for x in spec["values"].split(",")] == pytest.approx([v, v], rel=1e-9)
    # a dark dot is still sampled (weight floor), never with weight 0
    dark = laser_emitters(ring, LaserConfig(power_mW=0.0), np.eye(4), "rgb")
    assert all(e["sampling_weight"] > 0 for e in dark.values())

    assert led_emitters(LedRingConfig(enabled=False), np.eye(4), "rgb") == {}
    led = LedRingConfig(enabled=True, count=2, half_angle_deg=40.0, power_mW=9.0)
    le = led_emitters(led, np.eye(4), "rgb")
    assert list(le) == [led_key(0), led_key(1)] == ["led_000", "led_001"]
    I = 9e-3 / (2 * math.pi * (1 - math.cos(math.radians(40.0))))
    for e in le.values():
        assert e["cutoff_angle"] == pytest.approx(40.0) and e["beam_width"] == pytest.approx(40.0)
        assert e["intensity"]["value"] == pytest.approx([I / 3] * 3, rel=1e-9)
        assert e["sampling_weight"] == pytest.approx(9e-3)
    les = led_emitters(led, np.eye(4), "spectral")["led_000"]["intensity"]
    assert (les["wavelength_min"], les["wavelength_max"]) == (400.0, 700.0)


def test_configs_are_frozen():
    import dataclasses

    for cfg, field in ((LaserConfig(), "power_mW"), (LedRingConfig(), "count")):
        with pytest.raises(dataclasses.FrozenInstanceError):
            setattr(cfg, field, 2)


@pytest.mark.parametrize("lam,bw,channel", [(650.0, 1.0, 0), (650.0, 60.0, 0), (532.0, 2.0, 1), (450.0, 40.0, 2)])
def test_spectral_band_gain_by_hand(variant, lam, bw, channel):
    """The band's nine sample wavelengths lam + bw (k + 0.5 - 4.5) / 9, k = 0..8, through the CIE
    observer to linear sRGB, averaged, times the Y normalisation; the largest channel."""
    import mitsuba as mi

    from pipescan.camera.lasers import spectral_band_gain

    ls = [lam + bw * (k + 0.5 - 4.5) / 9 for k in range(9)]
    assert ls[0] == pytest.approx(lam - 4 * bw / 9) and ls[-1] == pytest.approx(lam + 4 * bw / 9)
    g = np.zeros(3)
    for x in ls:
        xyz = mi.cie1931_xyz(mi.Float(np.float32(x)))
        rgb = mi.xyz_to_srgb(mi.Color3f(xyz))
        g += np.array([float(np.array(rgb[c])[0]) for c in range(3)]) / 9
    g *= mi.MI_CIE_Y_NORMALIZATION
    c, v = spectral_band_gain(LaserConfig(wavelength_nm=lam, bandwidth_nm=bw))
    assert c == channel == int(np.argmax(np.abs(g)))
    assert v == pytest.approx(g[c], rel=1e-5)
