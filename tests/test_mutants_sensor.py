"""Kill-tests for surviving mutants of ``pipescan/camera/sensor.py`` (see docs/testing.md).

Every validation bound is tried on both sides of its edge, the defaults are pinned to the values
the docstring documents, and the noise-generator check is tried with each noise source alone.
Expected values are written out here (EMVA 1288 formulas by hand), never taken from the module.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipescan.camera.sensor import (
    SensorConfig,
    dark_current_at,
    mean_photons_per_pixel,
    read_noise_at_gain,
    sensor_irradiance,
    simulate,
    to_png_array,
)
from pipescan.errors import ConfigError


def test_documented_defaults():
    c = SensorConfig()
    assert (c.pixel_pitch_m, c.exposure_s, c.full_well_e, c.read_noise_e) == (2.0e-6, 0.033, 8000.0, 3.0)
    assert (c.gain_dn_per_e, c.analog_gain, c.bit_depth, c.black_level_dn) == (0.5, 1.0, 12, 0)
    assert (c.dark_current_e_per_s, c.dark_ref_temp_c, c.dark_doubling_c, c.temperature_c) == (0.0, 25.0, 7.0, 25.0)
    assert (c.prnu_frac, c.dsnu_e, c.qe, c.bayer, c.lens_transmittance) == (0.0, 0.0, (0.5,), None, 1.0)
    assert c.read_noise_floor_e is None and c.shot_noise is True and c.quantize is True and c.fpn_seed == 0
    assert c.demosaic == "bilinear" and c.name == "custom"


@pytest.mark.parametrize(
    "field,ok,bad",
    [
        ("pixel_pitch_m", [1e-4, 1e-9], [0.0, 1.0001e-4, -1e-6]),
        ("exposure_s", [0.0, 3600.0], [-1e-9, 3600.001]),
        ("full_well_e", [1e-3], [0.0, -1.0]),
        ("read_noise_e", [0.0], [-1e-6]),
        ("gain_dn_per_e", [1e-6], [0.0, -0.1]),
        ("analog_gain", [1000.0, 1e-3], [0.0, 1000.001, -1.0]),
        ("bit_depth", [8, 16], [7, 17]),
        ("black_level_dn", [0, 4094], [-1, 4095]),
        ("dark_current_e_per_s", [0.0], [-1e-9]),
        ("dark_doubling_c", [1e-3], [0.0, -1.0]),
        ("temperature_c", [-100.0, 150.0], [-100.001, 150.001]),
        ("dark_ref_temp_c", [-100.0, 150.0], [-100.001, 150.001]),
        ("prnu_frac", [0.0, 0.5], [-1e-9, 0.5001]),
        ("dsnu_e", [0.0], [-1e-9]),
        ("lens_transmittance", [1.0, 1e-6], [0.0, 1.0001]),
        ("fpn_seed", [0], [-1]),
    ],
)
def test_validation_bounds_on_both_sides(field, ok, bad):
    for v in ok:
        assert getattr(SensorConfig(**{field: v}), field) == v
    for v in bad:
        with pytest.raises(ConfigError):
            SensorConfig(**{field: v})


def test_read_noise_floor_bounds():
    assert SensorConfig(read_noise_e=3.0, read_noise_floor_e=3.0).read_noise_floor_e == 3.0
    assert SensorConfig(read_noise_e=3.0, read_noise_floor_e=0.0).read_noise_floor_e == 0.0
    for v in (3.0001, -0.1):
        with pytest.raises(ConfigError):
            SensorConfig(read_noise_e=3.0, read_noise_floor_e=v)


def test_qe_bounds_and_counts():
    assert SensorConfig(qe=(0.0,)).qe == (0.0,)
    assert SensorConfig(qe=1.0).qe == (1.0,)
    assert SensorConfig(qe=(0.1, 0.2, 0.3)).qe == (0.1, 0.2, 0.3)
    for qe in ((1.01,), (-0.01,), (0.1, 0.2), (0.1, 0.2, 0.3, 0.4), "abc"):
        with pytest.raises(ConfigError):
            SensorConfig(qe=qe)


def test_bayer_needs_three_qe_and_quantisation_and_vng_needs_8_bit():
    SensorConfig(qe=(0.5, 0.4, 0.3), bayer="RGGB")
    SensorConfig(qe=(0.5, 0.4, 0.3), bayer="RGGB", demosaic="vng", bit_depth=8)
    with pytest.raises(ConfigError):
        SensorConfig(qe=(0.5,), bayer="RGGB")
    with pytest.raises(ConfigError):
        SensorConfig(qe=(0.5, 0.4, 0.3), bayer="RGGB", quantize=False)
    with pytest.raises(ConfigError):
        SensorConfig(qe=(0.5, 0.4, 0.3), bayer="RGGB", demosaic="vng", bit_depth=12)
    with pytest.raises(ConfigError):
        SensorConfig(qe=(0.5, 0.4, 0.3), bayer="XXXX")


def _quiet(**kw):
    base = dict(read_noise_e=0.0, shot_noise=False, dark_current_e_per_s=0.0)
    base.update(kw)
    return SensorConfig(**base)


@pytest.mark.parametrize(
    "kw,radiance",
    [
        (dict(shot_noise=True), 1.0),  # photon shot noise alone
        (dict(shot_noise=True, dark_current_e_per_s=50.0), 0.0),  # dark shot noise alone (no light)
        (dict(read_noise_e=1.0), 0.0),  # read noise alone
    ],
)
def test_each_noise_source_alone_needs_a_generator(kw, radiance):
    cfg = _quiet(**kw)
    L = np.full((4, 4), radiance)
    with pytest.raises(ConfigError):
        simulate(L, cfg, 2.0, 650e-9, None)
    simulate(L, cfg, 2.0, 650e-9, np.random.default_rng(0))


def test_noise_free_configs_run_without_a_generator():
    # (shot noise on with no light and no dark current passes the check but then calls rng.poisson:
    # reported, not tested here)
    for kw, L in ((dict(), 1.0), (dict(dark_current_e_per_s=50.0), 1.0)):
        simulate(np.full((2, 2), L), _quiet(**kw), 2.0, 650e-9, None)


def test_noise_free_chain_by_hand():
    """mu_p = tau pi L / (4 N^2) A t lambda / (h c); e = qe mu_p + dark t; DN = round(K g e + black)."""
    h, c = 6.62607015e-34, 299792458.0
    L, N, lam, tau = 0.02, 2.8, 650e-9, 0.9
    cfg = _quiet(pixel_pitch_m=3e-6, exposure_s=0.01, qe=(0.6,), lens_transmittance=tau,
                 gain_dn_per_e=0.25, analog_gain=2.0, black_level_dn=64,
                 dark_current_e_per_s=100.0, temperature_c=39.0, dark_ref_temp_c=25.0, dark_doubling_c=7.0)
    mu_p = tau * math.pi * L / (4 * N * N) * (3e-6) ** 2 * 0.01 * lam / (h * c)
    dark = 100.0 * 2.0 ** (14.0 / 7.0) * 0.01
    e = 0.6 * mu_p + dark
    out = simulate(np.full((3, 2), L), cfg, N, lam, None)
    np.testing.assert_allclose(out["photons"], mu_p, rtol=1e-12)
    np.testing.assert_allclose(out["electrons"], e, rtol=1e-12)
    assert np.all(out["dn"] == math.floor(0.5 * e + 64 + 0.5))
    assert out["dn"].dtype == np.uint16
    assert sensor_irradiance(L, N, tau) == pytest.approx(tau * math.pi * L / (4 * N * N), rel=1e-15)
    assert mean_photons_per_pixel(L, 3e-6, 0.01, N, lam, tau) == pytest.approx(mu_p, rel=1e-12)
    assert dark_current_at(cfg) == pytest.approx(400.0, rel=1e-12)


def test_full_well_clip_and_adc_clip():
    cfg = _quiet(full_well_e=1000.0, gain_dn_per_e=1.0, bit_depth=8, black_level_dn=10)
    out = simulate(np.full((2, 2), 1e3), cfg, 2.0, 650e-9, None)
    np.testing.assert_allclose(out["electrons"], 1000.0)
    assert np.all(out["dn"] == 255) and out["dn"].dtype == np.uint8
    cfgf = _quiet(full_well_e=1e9, gain_dn_per_e=1.0, quantize=False)
    outf = simulate(np.full((2, 2), 1e3), cfgf, 2.0, 650e-9, None)
    assert np.all(outf["dn"] == 4095.0) and outf["dn"].dtype == np.float64


def test_read_noise_at_gain_by_hand():
    # sigma^2 = floor^2 + (sigma_1^2 - floor^2) / g^2
    cfg = SensorConfig(read_noise_e=6.0, read_noise_floor_e=3.0, analog_gain=4.0)
    assert read_noise_at_gain(cfg) == pytest.approx(math.sqrt(9 + 27 / 16), rel=1e-12)
    assert read_noise_at_gain(SensorConfig(read_noise_e=6.0, analog_gain=4.0)) == pytest.approx(6.0, rel=1e-12)


def test_png_modes_by_hand():
    cfg = SensorConfig(bit_depth=12)
    dn = np.array([[0, 1, 4095, 2048]], dtype=np.uint16)
    np.testing.assert_array_equal(to_png_array(dn, cfg), [[0, 16, 65520, 32768]])
    np.testing.assert_array_equal(to_png_array(dn, cfg, "raw"), dn)
    np.testing.assert_array_equal(to_png_array(dn, cfg, "8bit"), [[0, 0, 255, 128]])
    np.testing.assert_array_equal(to_png_array(np.array([[1.4, 1.6, 5000.0]]), cfg, "raw"), [[1, 2, 4095]])
    c8 = SensorConfig(bit_depth=8)
    assert to_png_array(np.array([[7, 255]], dtype=np.uint8), c8).dtype == np.uint8
