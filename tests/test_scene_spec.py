"""Every class of bad spec is refused with an error naming segment, field, value and what is allowed;
the command line exits 2 and writes nothing."""

import subprocess
import sys

import pytest
import yaml

from cli_helpers import scene_main
from pipescan.errors import ConfigError
from pipescan.scene.spec import parse_spec

MATS = {"m", "rust"}


def spec(*segments, **top):
    return {"name": "t", "material": "m", "segments": list(segments), **top}


def straight(length=500, **kw):
    return {"kind": "straight", "length_mm": length, **kw}


BAD = [
    # (what, spec, where, field, value fragment, allowed fragment)
    ("bend radius below pipe radius", spec(straight(), {"kind": "elbow", "angle_deg": 90, "bend_radius_mm": 40, "turn": "left"}),
     "segments[1] (elbow)", "bend_radius_mm", "40", "outer radius 54"),
    ("elbow angle 0", spec({"kind": "elbow", "angle_deg": 0, "bend_radius_mm": 150, "turn": "left"}),
     "segments[0] (elbow)", "angle_deg", "0", ">= 1.0"),
    ("elbow angle 181", spec({"kind": "elbow", "angle_deg": 181, "bend_radius_mm": 150, "turn": "left"}),
     "segments[0] (elbow)", "angle_deg", "181", "<= 180"),
    ("crack longer than its segment", spec(straight(100, features=[{"kind": "crack", "at_mm": 50, "angle_deg": 0, "length_mm": 120, "width_mm": 1}])),
     "segments[0] (straight).features[0] (crack)", "at_mm", "50", "within the segment's 100 mm"),
    ("overlapping features", spec(straight(500, features=[
        {"kind": "crack", "at_mm": 200, "angle_deg": 0, "length_mm": 40, "width_mm": 1},
        {"kind": "obstacle", "at_mm": 210, "shape": "sphere", "size_mm": 20}])),
     "segments[0] (straight).features[1] (obstacle)", "at_mm", "210", "does not overlap the crack"),
    ("negative length", spec(straight(-5)), "segments[0] (straight)", "length_mm", "-5", "> 0"),
    ("negative crack width", spec(straight(500, features=[{"kind": "crack", "at_mm": 200, "angle_deg": 0, "length_mm": 40, "width_mm": -1}])),
     "segments[0] (straight).features[0] (crack)", "width_mm", "-1", "> 0"),
    ("negative wall", spec(straight(), wall_mm=-1), "network", "wall_mm", "-1", "> 0"),
    ("unknown segment key", spec(straight(lenght_mm=3)), "segments[0] (straight)", "lenght_mm", "3", "known key"),
    ("unknown top key", spec(straight(), colour="red"), "network", "colour", "red", "known key"),
    ("unknown kind", spec({"kind": "spiral", "length_mm": 3}), "segments[0]", "kind", "spiral", "one of"),
    ("unknown feature kind", spec(straight(features=[{"kind": "hole", "at_mm": 3}])), "segments[0] (straight).features[0]", "kind", "hole", "one of"),
    ("missing required key", spec({"kind": "elbow", "angle_deg": 90, "turn": "left"}), "segments[0] (elbow)", "bend_radius_mm", "<missing>", "required"),
    ("bore too small", spec(straight(), bore_mm=10), "network", "bore_mm", "10", ">= 20"),
    ("bore too large", spec(straight(), bore_mm=1200), "network", "bore_mm", "1200", "<= 1000"),
    ("unknown material", spec(straight(material="gold")), "segments[0] (straight)", "material", "gold", "materials/"),
    ("closed end not last", spec({"kind": "closed_end"}, straight()), "segments[0] (closed_end)", "kind", "closed_end", "last"),
    ("follow a capped run", spec({"kind": "tee", "branch": "left", "run": "capped", "follow": "run"}), "segments[0] (tee)", "follow", "run", "['left']"),
    ("bad branch side", spec({"kind": "tee", "branch": "sideways"}), "segments[0] (tee)", "branch", "sideways", "left"),
    ("tee too short", spec({"kind": "tee", "branch": "left", "length_mm": 50}), "segments[0] (tee)", "length_mm", "50", ">= 108"),
    ("coupling narrower than pipe", spec(straight(), {"kind": "coupling", "length_mm": 30, "bore_mm": 90}), "segments[1] (coupling)", "bore_mm", "90", "> the incoming bore"),
    ("reducer to the same bore", spec({"kind": "reducer", "length_mm": 100, "to_bore_mm": 100}), "segments[0] (reducer)", "to_bore_mm", "100", "different"),
    ("bore jump without reducer", spec(straight(), straight(bore_mm=80)), "segments[1] (straight)", "bore_mm", "80", "use a reducer"),
    ("obstacle larger than bore", spec(straight(features=[{"kind": "obstacle", "at_mm": 200, "shape": "sphere", "size_mm": 150}])),
     "segments[0] (straight).features[0] (obstacle)", "size_mm", "150", "fits inside"),
    ("box obstacle with 2 sizes", spec(straight(features=[{"kind": "obstacle", "at_mm": 200, "shape": "box", "size_mm": [10, 10]}])),
     "segments[0] (straight).features[0] (obstacle)", "size_mm", "[10, 10]", "3 positive"),
    ("dent too deep", spec(straight(features=[{"kind": "dent", "at_mm": 200, "angle_deg": 0, "depth_mm": 40, "length_mm": 30}])),
     "segments[0] (straight).features[0] (dent)", "depth_mm", "40", "<= 25"),
    ("ovality out of range", spec(straight(features=[{"kind": "ovality", "at_mm": 200, "length_mm": 30, "ovality": 0.9}])),
     "segments[0] (straight).features[0] (ovality)", "ovality", "0.9", "(0, 0.5]"),
    ("crack orientation word", spec(straight(features=[{"kind": "crack", "at_mm": 200, "angle_deg": 0, "length_mm": 20, "width_mm": 1, "orientation": "diagonal"}])),
     "segments[0] (straight).features[0] (crack)", "orientation", "diagonal", "axial"),
    ("no segments", spec(), "network", "segments", "[]", "at least one"),
]


@pytest.mark.parametrize("what,data,where,field,value,allowed", BAD, ids=[b[0] for b in BAD])
def test_bad_spec_names_segment_field_value_allowed(what, data, where, field, value, allowed):
    with pytest.raises(ConfigError) as e:
        parse_spec(data, known_materials=MATS)
    err = e.value
    assert err.where == where
    assert err.field == field
    assert value in repr(err.value) or value in str(err.value)
    assert allowed in err.allowed
    assert where in str(err) and field in str(err)


def test_good_spec_in_si_units():
    s = parse_spec(spec(straight(1500), {"kind": "elbow", "angle_deg": 90, "bend_radius_mm": 150, "turn": "up"}, bore_mm=65),
                   known_materials=MATS)
    assert s.bore_m == pytest.approx(0.065)
    assert s.segments[0].params["length"] == pytest.approx(1.5)
    assert s.segments[1].params["bend_radius"] == pytest.approx(0.15)
    assert s.segments[1].params["angle"] == pytest.approx(1.5707963)


def run_cli(*args, cwd=None):
    """The real entry point, ``python -m pipescan.scene`` in a subprocess."""
    return subprocess.run([sys.executable, "-m", "pipescan.scene", *args], capture_output=True, text=True, cwd=cwd, timeout=300)


@pytest.mark.parametrize("what,data,where,field,value,allowed", BAD[:6] + BAD[8:11], ids=[b[0] for b in BAD[:6] + BAD[8:11]])
def test_cli_exit_2_and_writes_nothing(tmp_path, capsys, what, data, where, field, value, allowed):
    # in process (scene's main(); its return value is the exit code): test_cli_bad_yaml_and_missing_file
    # and test_scene_collide run the real `python -m pipescan.scene`
    data = dict(data, material="mill_scale_steel")
    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump(data))
    out = tmp_path / "out"
    rc, _, err = scene_main([p, "--out", out], capsys)
    assert rc == 2, err
    assert field in err and where in err
    assert not out.exists()
    assert sorted(x.name for x in tmp_path.iterdir()) == ["bad.yaml"]


def test_cli_bad_yaml_and_missing_file(tmp_path, capsys):
    p = tmp_path / "bad.yaml"
    p.write_text("segments: [ {kind: straight\n")
    r = run_cli(str(p), "--out", str(tmp_path / "o"))  # the real entry point
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert scene_main([tmp_path / "nope.yaml"], capsys)[0] == 2
    assert not (tmp_path / "o").exists()


def test_cli_builds_exports_and_draws(tmp_path, capsys, variant):
    out = tmp_path / "tee"
    rc, _, err = scene_main(["tee_right", "--out", out, "--chord-tol-mm", "0.1"], capsys)
    assert rc == 0, err
    names = sorted(p.name for p in out.iterdir())
    for ext in ("ply", "obj", "glb", "xml", "png", "json"):
        assert f"tee_right.{ext}" in names
    assert "tee_right.mill_scale_steel.ply" in names
    # The Mitsuba XML opens in Mitsuba directly.
    import mitsuba as mi

    assert len(mi.load_file(str(out / "tee_right.xml")).shapes()) == 1
    import trimesh

    assert trimesh.load(out / "tee_right.glb", force="mesh").is_watertight


def test_spec_files_read_1e_minus_2_as_a_number(tmp_path):
    """YAML 1.1 reads 1e-2 as a string; every pipescan file loader reads it as the number."""
    from pipescan.camera.sensor import load_sensor_preset
    from pipescan.scene.spec import load_spec

    p = tmp_path / "s.yaml"
    p.write_text("name: s\nchord_tol_mm: 1e-2\nsegments:\n  - {kind: straight, length_mm: 1e3}\n")
    spec = load_spec(p)
    assert spec.chord_tol_m == pytest.approx(1e-5) and spec.segments[0].params["length"] == pytest.approx(1.0)
    cam = tmp_path / "cam.yaml"
    from pipescan.camera.sensor import CAMERA_PRESETS_DIR

    cam.write_text((CAMERA_PRESETS_DIR / "imx477.yaml").read_text().replace("dark_current_e_per_s: 5.0", "dark_current_e_per_s: 1e1"))
    assert load_sensor_preset(str(cam)).dark_current_e_per_s == pytest.approx(10.0)


@pytest.mark.slow
def test_a_spec_names_its_own_material_file_and_the_xml_is_included_from_anywhere(tmp_path, capsys, variant):
    """``material: my/polished.yaml`` is a file relative to the spec; the exported Mitsuba XML
    names its PLYs by absolute path, so a scene in another folder can <include> it."""
    import shutil

    import mitsuba as mi

    from pipescan.paths import materials_dir
    from pipescan.scene.network import Network

    (tmp_path / "spec" / "my").mkdir(parents=True)
    shutil.copytree(materials_dir() / "spectra", tmp_path / "spec" / "my" / "spectra")  # its n, k files beside it
    doc = (materials_dir() / "polished_steel.yaml").read_text().replace("name: polished_steel", "name: polished")
    (tmp_path / "spec" / "my" / "polished.yaml").write_text(doc)
    spec = tmp_path / "spec" / "net.yaml"
    spec.write_text("name: net\nmaterial: my/polished.yaml\nchord_tol_mm: 0.5\nsegments:\n  - {kind: straight, length_mm: 300}\n")
    net = Network.from_file(spec)
    assert net.spec.material == str((tmp_path / "spec" / "my" / "polished.yaml").resolve())
    out = tmp_path / "scene"
    rc, _, err = scene_main([spec, "--out", out, "--formats", "ply", "--no-draw"], capsys)
    assert rc == 0, err
    other = tmp_path / "elsewhere"
    other.mkdir()
    (other / "outer.xml").write_text(f'<scene version="3.0.0"><include filename="{out / "net.xml"}"/></scene>')
    scene = mi.load_file(str(other / "outer.xml"))
    assert len(scene.shapes()) == 1
    bad = tmp_path / "spec" / "bad.yaml"
    bad.write_text("name: bad\nmaterial: my/missing.yaml\nsegments:\n  - {kind: straight, length_mm: 300}\n")
    from pipescan.errors import ConfigError

    with pytest.raises(ConfigError, match="material"):
        Network.from_file(bad)
