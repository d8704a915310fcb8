"""Every bad input is a clean exit 2 that names the field, never a traceback, and writes nothing."""

import copy

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cli_helpers import call_main
from pipescan.config import apply_overrides, load_config
from pipescan.errors import ConfigError
from pipescan.render import main, prepare

BASE = {
    "network": "straight",
    "chord_tol_mm": 0.2,
    "seed": 1,
    "trajectory": {"start_m": 0.3, "spacing_m": 0.1, "max_frames": 2},
    "ring_head": {"count": 8},
    "camera": {"width": 32, "height": 24, "fov_x_deg": 90},
    "render": {"spp": 1, "max_depth": 4},
    "tof": {"preset": "ideal"},
}


@pytest.fixture(autouse=True, scope="module")
def _pip_llvm():
    """A ``backend.variant`` value makes prepare() import mitsuba; point Dr.Jit at the pip LLVM
    first, as the CLI does, or every later LLVM kernel in this test process uses the system's
    (see cli_helpers)."""
    from pipescan.backend import ensure_llvm_path

    ensure_llvm_path()


def run_main(tmp_path, capsys, cfg=BASE, sets=(), text=None, raw=None):
    p = tmp_path / "cfg.yaml"
    if raw is not None:
        p.write_bytes(raw)
    else:
        p.write_text(text if text is not None else yaml.safe_dump(cfg))
    argv = [str(p), "--out", str(tmp_path / "out"), "--quiet"]
    for s in sets:
        argv += ["--set", s]
    rc, _, err = call_main(main, argv, capsys)
    return rc, err


def test_yaml_reads_1e_minus_3_as_a_number(tmp_path):
    p = tmp_path / "cfg.yaml"
    p.write_text(yaml.safe_dump(BASE).replace("fov_x_deg: 90", "fov_x_deg: 90\n  exposure_s: 1e-3"))
    cfg = load_config(p)
    assert cfg["camera"]["exposure_s"] == 0.001
    assert prepare(cfg).camera.exposure_s == 0.001
    assert apply_overrides(cfg, ["camera.exposure_s=2E-3"])["camera"]["exposure_s"] == 0.002


BAD_SETS = [
    (["camera.fov_x_deg=ninety"], "fov_x_deg"),
    (["network=42"], "network"),
    (["camera=5"], "camera"),
    (["camera.fov_x_deg=nan"], "fov_x_deg"),
    (["camera.fov_x_deg=.nan"], "fov_x_deg"),
    (["camera.fov_x_deg=[0.1,0.2]"], "fov_x_deg"),
    (["x=nan"], "'x'"),
    (["ring_head.count=[1]"], "count"),
    (["trajectory=[1, 2]"], "trajectory"),
    (["tof.beam=3"], "beam"),
    (["tof.preset=7"], "preset"),
    (["laser.power_mW=high"], "power_mW"),
    (["led.enabled=3"], "enabled"),
    (["description=[1, 2]"], "description"),
    # resource caps
    (["camera.width=16384", "camera.height=16384"], "width x height"),
    (["chord_tol_mm=1e-9"], "chord_tol_mm"),
    (["tof.preset=vl53l4cd", "tof.waveform.n_bins=1000000000"], "n_bins"),
    (["tof.preset=vl53l4cd", "tof.beam.sub_rays=100000000"], "sub_rays"),
    (["trajectory.spacing_m=1e-7", "trajectory.max_frames=null"], "max_frames"),
    (["limits.max_pixels=-1"], "max_pixels"),
    (["limits.colour=1"], "colour"),
    # files that are not YAML are never read, so never shown
    (["network=/etc/passwd"], "network"),
    (["tof.preset=/etc/hostname"], "preset"),
]


@pytest.mark.parametrize("sets,field", BAD_SETS, ids=[b[0][0] for b in BAD_SETS])
def test_bad_values_exit_2(tmp_path, capsys, sets, field):
    rc, err = run_main(tmp_path, capsys, sets=sets)
    assert rc == 2 and field in err and "Traceback" not in err, err
    assert not (tmp_path / "out").exists()


def test_a_cap_can_be_raised(tmp_path):
    cfg = copy.deepcopy(BASE)
    cfg["camera"] |= {"width": 5000, "height": 4000}
    with pytest.raises(ConfigError, match="roughly"):  # says how much memory it would need
        prepare(cfg)
    prepare(cfg | {"limits": {"max_pixels": 5000 * 4000}})


def test_bad_files_exit_2_without_showing_their_contents(tmp_path, capsys):
    rc, err = run_main(tmp_path, capsys, raw=b"\x89PNG\r\n\x1a\n\x00\x00secret")
    assert rc == 2 and "binary" in err and "secret" not in err
    rc, err = run_main(tmp_path, capsys, raw="network: straight\nsecret: \xe9".encode("latin-1"))
    assert rc == 2 and "UTF-8" in err and "secret" not in err
    rc, err = run_main(tmp_path, capsys, text="network: [straight\nsecret_line: 1\n")
    assert rc == 2 and "line" in err and "secret" not in err
    bad = tmp_path / "bad_preset.yaml"
    bad.write_text("name: mine\nbeam: {sub_rays: [1,\nsecret_key: hunter2\n")
    rc, err = run_main(tmp_path, capsys, sets=[f"tof.preset={bad}"])
    assert rc == 2 and str(bad) in err and "hunter2" not in err and "Traceback" not in err, err
    shadow = tmp_path / "shadow"
    shadow.write_text("root:$6$saltsalt$hashhashhash:19000:0:99999:7:::\n")
    for s in (f"network={shadow}", f"tof.preset={shadow}", f"sensor.preset={shadow}"):
        rc, err = run_main(tmp_path, capsys, sets=[s])
        assert rc == 2 and str(shadow) in err and "hash" not in err.replace(str(shadow), ""), err
    assert not (tmp_path / "out").exists()


def test_alias_bomb_is_refused_at_once(tmp_path, capsys):
    lines = ["a0: &a0 [x, x, x, x, x, x, x, x, x, x]"]
    for i in range(1, 9):
        lines.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 10) + "]")
    text = yaml.safe_dump(BASE) + "\n".join(lines).replace("a0:", "description:", 1) + "\n"
    rc, err = run_main(tmp_path, capsys, text=text)
    assert rc == 2 and "alias expansion" in err and not (tmp_path / "out").exists()


def test_spec_limits_and_names(tmp_path, capsys):
    spec = {"name": "many", "segments": [{"kind": "straight", "length_mm": 100}] * 10000}
    (tmp_path / "many.yaml").write_text(yaml.safe_dump(spec))
    rc, err = run_main(tmp_path, capsys, sets=[f"network={tmp_path / 'many.yaml'}"])
    assert rc == 2 and "max_segments" in err
    for name in ("../../x", "/tmp/x", "a/b", ".hidden"):
        (tmp_path / "evil.yaml").write_text(yaml.safe_dump({"name": name, "segments": [{"kind": "straight", "length_mm": 1000}]}))
        rc, err = run_main(tmp_path, capsys, sets=[f"network={tmp_path / 'evil.yaml'}"])
        assert rc == 2 and "'name'" in err, (name, err)
    assert not (tmp_path / "out").exists()


# Fuzz: wrong types and values in every field; prepare() must either accept the config or raise
# ConfigError (which main() turns into exit 2), never anything else.
FIELDS = ["network", "seed", "chord_tol_mm", "description", "backend.mode", "backend.variant",
          "trajectory.speed_m_s", "trajectory.frame_rate_hz", "trajectory.spacing_m", "trajectory.start_m",
          "trajectory.end_m", "trajectory.offset_m", "trajectory.tilt_deg", "trajectory.max_frames",
          "ring_head.count", "ring_head.radius_m", "ring_head.tilt_deg", "ring_head.phase_deg", "ring_head.angles_deg",
          "ring_head.drop_every", "ring_head.keep",
          "camera.width", "camera.height", "camera.fov_x_deg", "camera.focal_length_mm", "camera.model",
          "camera.f_number", "camera.focus_distance_m", "camera.distance_behind_ring_m", "camera.dist",
          "camera.exposure_s", "camera.psf_sigma_px", "camera.sensor_width_mm",
          "laser.wavelength_nm", "laser.power_mW", "laser.divergence_mrad", "laser.powers_mW",
          "led.enabled", "led.count", "render.spp", "render.max_depth", "render.integrator",
          "sensor.preset", "sensor.bit_depth", "sensor.read_noise_e", "tof.preset", "tof.max_bounces",
          "tof.beam.sub_rays", "tof.firing.slots", "tof.firmware.max_range_m", "limits.max_pixels", "camera", "tof",
          "trajectory", "nosuchkey"]
VALUES = st.one_of(
    st.none(), st.booleans(), st.integers(-10**12, 10**12), st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12), st.lists(st.one_of(st.integers(-5, 5), st.floats(-1, 1), st.text(max_size=3)), max_size=4),
    st.dictionaries(st.text(max_size=4), st.integers(), max_size=2),
)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(field=st.sampled_from(FIELDS), value=VALUES)
def test_fuzz_every_field_gives_config_error_or_a_valid_setup(field, value):
    from pipescan.config import set_dotted

    try:
        cfg = set_dotted(copy.deepcopy(BASE), field, value)
        prepare(cfg)
    except ConfigError:
        pass


def test_json_schema_accepts_the_examples_and_refuses_wrong_types():
    from pathlib import Path

    jsonschema = pytest.importorskip("jsonschema")
    from pipescan.config import read_yaml
    from pipescan.schema import config_schema

    schema = config_schema()
    jsonschema.Draft202012Validator.check_schema(schema)
    for name in ("study_course", "quickstart", "two_cone_mixed"):
        jsonschema.validate(read_yaml(Path(__file__).parent.parent / "examples" / f"{name}.yaml"), schema)
    for bad in ({"camera": {"fov_x_deg": "ninety"}}, {"camera": 5}, {"colour": "red"}, {"network": 42}):
        with pytest.raises(jsonschema.ValidationError):
            jsonschema.validate({"network": "straight"} | bad, schema)


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(field=st.sampled_from(FIELDS), raw=st.one_of(
    st.text(max_size=16), st.sampled_from(["nan", ".nan", ".inf", "-.inf", "1e-3", "1e400", "[0.1, 0.2]", "{a: 1}",
                                            "!!python/object:os.system ls", "&a [*a]", "'", "[", "~", "0x10", "1_0"])))
def test_fuzz_set_strings_give_config_error_or_a_valid_setup(field, raw):
    try:
        prepare(apply_overrides(copy.deepcopy(BASE), [f"{field}={raw}"]))
    except ConfigError:
        pass


def test_preset_files_are_read_with_1e_minus_3_as_a_number(tmp_path):
    from pipescan.paths import PRESETS_DIR

    tof = (PRESETS_DIR / "tof" / "vl53l4cd.yaml").read_text().replace("mean_power_W: 4.0e-5", "mean_power_W: 4e-5")
    cam = (PRESETS_DIR / "camera" / "imx477.yaml").read_text().replace("pixel_pitch_m: 1.55e-6", "pixel_pitch_m: 155e-8")
    assert "4e-5" in tof and "155e-8" in cam
    (tmp_path / "tof.yaml").write_text(tof)
    (tmp_path / "imx477.yaml").write_text(cam)
    ref = prepare(copy.deepcopy(BASE) | {"tof": {"preset": "vl53l4cd"}})
    mine = prepare(copy.deepcopy(BASE) | {"tof": {"preset": str(tmp_path / "tof.yaml")},
                                          "sensor": {"preset": str(tmp_path / "imx477.yaml")}})
    assert mine.tof.as_dict() == ref.tof.as_dict() and mine.sensor == ref.sensor
