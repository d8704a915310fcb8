"""ToF presets: loading, user files, citations, and ConfigErrors for bad values."""

from __future__ import annotations

import math

import pytest
import yaml

from pipescan.errors import ConfigError
from pipescan.ringhead import RingHead
from pipescan.tof import available, from_dict, load_preset

DATASHEET_PRESETS = ("vl6180x", "vl53l4cd", "tfmini-s")


def test_shipped_presets_load():
    assert {"ideal", "vrep-proximity", "vl6180x", "vl53l4cd", "tfmini-s"} <= set(
        available()
    )
    for name in available():
        p = load_preset(name)
        assert p.name == name


def test_datasheet_figures():
    l4 = load_preset("vl53l4cd")
    assert 2 * l4.beam.fov_half_deg == pytest.approx(18.0)
    assert (l4.firmware.min_range_m, l4.firmware.max_range_m) == (0.001, 1.3)
    assert l4.firmware.accuracy_m == 0.007 and l4.firmware.sigma_limit_m == 0.015
    tf = load_preset("tfmini-s")
    assert 2 * tf.beam.divergence_half_deg == pytest.approx(2.0)
    assert (tf.firmware.min_range_m, tf.firmware.max_range_m) == (0.1, 12.0)
    assert tf.firmware.accuracy_m == 0.06 and tf.firmware.range_resolution_m == 0.01
    assert tf.firmware.no_return_value_m == -1.0 and tf.firmware.min_signal == 100.0
    vr = load_preset("vrep-proximity")
    assert vr.exact and vr.firmware.no_return_value_m == 5.0
    assert load_preset("ideal").exact


@pytest.mark.parametrize("name", DATASHEET_PRESETS)
def test_every_figure_cites_a_source(name):
    p = load_preset(name)
    for key in (
        "max_range_m",
        "accuracy_m",
        "fov_half_deg",
        "wavelength_m",
        "mean_power_W",
    ):
        assert key in p.sources, f"{name}: no source for {key}"
    # guesses say so
    assert "estimate" in p.sources["mean_power_W"]


def test_user_preset_file(tmp_path):
    d = load_preset("vl53l4cd").as_dict()
    d["name"] = "my-sensor"
    d["firmware"]["max_range_m"] = 1.0
    path = tmp_path / "my-sensor.yaml"
    path.write_text(yaml.safe_dump(d))
    p = load_preset(path)
    assert p.name == "my-sensor" and p.firmware.max_range_m == 1.0
    assert load_preset(str(path)) == p


def test_overrides():
    p = load_preset("vl53l4cd", beam={"sub_rays": 16}, max_bounces=1)
    assert p.beam.sub_rays == 16 and p.max_bounces == 1 and p.beam.fov_half_deg == 9.0


def _bad(section, key, value):
    d = load_preset("vl53l4cd").as_dict()
    if section:
        d[section][key] = value
    else:
        d[key] = value
    return d


@pytest.mark.parametrize(
    "section,key,value,field",
    [
        ("beam", "sub_rays", 0, "beam.sub_rays"),
        ("beam", "divergence_half_deg", -1.0, "beam.divergence_half_deg"),
        ("waveform", "bin_width_s", 0.0, "waveform.bin_width_s"),
        ("waveform", "bin_width_s", -1e-10, "waveform.bin_width_s"),
        ("firmware", "min_range_m", 2.0, "firmware.max_range_m"),
        ("firmware", "peak", "loudest", "firmware.peak"),
        ("optics", "pde", 1.5, "optics.pde"),
        ("waveform", "start_m", 0.1, "waveform.start_m"),  # bins may start before time zero only
        (None, "max_bounces", 0, "max_bounces"),
    ],
)
def test_bad_values_raise_config_error(section, key, value, field):
    with pytest.raises(ConfigError) as ei:
        from_dict(_bad(section, key, value))
    assert ei.value.field == field
    assert ei.value.value == (value if field != "firmware.max_range_m" else 1.3)
    assert ei.value.allowed and "vl53l4cd" in ei.value.where


def test_unknown_key_and_preset():
    with pytest.raises(ConfigError) as ei:
        from_dict(_bad("beam", "spot_size", 3))
    assert ei.value.field == "spot_size" and "sub_rays" in ei.value.allowed
    with pytest.raises(ConfigError) as ei:
        from_dict(_bad(None, "colour", "red"))
    assert ei.value.field == "colour"
    with pytest.raises(ConfigError) as ei:
        load_preset("vl99")
    assert ei.value.field == "preset" and "vl53l4cd" in ei.value.allowed


def test_max_range_beyond_histogram():
    with pytest.raises(ConfigError) as ei:
        from_dict(_bad("firmware", "max_range_m", 5.0))
    assert ei.value.field == "firmware.max_range_m"


def test_zero_beams():
    with pytest.raises(ConfigError):
        RingHead(count=0)


def test_no_return_values():
    assert math.isnan(load_preset("vl53l4cd").firmware.no_return_value_m)
    assert load_preset("vl6180x").firmware.no_return_value_m == 0.255
