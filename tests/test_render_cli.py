"""The main command: ``python -m pipescan.render CONFIG --out DIR``."""

import json
import subprocess
import sys

import numpy as np
import pytest
import yaml

from cli_helpers import render_main

SMALL = {
    "network": "study_course",
    "chord_tol_mm": 0.2,
    "seed": 3,
    "trajectory": {"start_m": 0.3, "spacing_m": 0.5, "max_frames": 2},
    "ring_head": {"count": 32, "radius_m": 0.015, "tilt_deg": 30},
    "camera": {"width": 160, "height": 120, "fov_x_deg": 90, "distance_behind_ring_m": 0.15},
    "render": {"spp": 1, "max_depth": 4},
    "sensor": {"preset": "imx477"},
    "tof": {"preset": "vl53l4cd"},
}


def render(tmp_path, cfg, *sets, out="out"):
    p = tmp_path / "cfg.yaml"
    p.write_text(yaml.safe_dump(cfg))
    args = [sys.executable, "-m", "pipescan.render", str(p), "--out", str(tmp_path / out), "--quiet"]
    for s in sets:
        args += ["--set", s]
    return subprocess.run(args, capture_output=True, text=True, timeout=600)


def render_here(tmp_path, capsys, cfg, *sets, out="out"):
    """:func:`render` in this process (``pipescan.render.main``): (exit code, stdout, stderr)."""
    p = tmp_path / "cfg.yaml"
    p.write_text(yaml.safe_dump(cfg))
    argv = [p, "--out", tmp_path / out, "--quiet"]
    for s in sets:
        argv += ["--set", s]
    return render_main(argv, capsys)


@pytest.mark.slow
def test_render_writes_frames_metadata_and_is_reproducible(tmp_path, capsys):
    r = render(tmp_path, SMALL)  # the real entry point, in its own process
    assert r.returncode == 0, r.stderr
    out = tmp_path / "out"
    names = sorted(p.name for p in (out / "frames").iterdir())
    for k in range(2):
        for f in (f"cam_{k:05d}.exr", f"cam_{k:05d}.png", f"tof_{k:05d}.npz", f"frame_{k:05d}.json"):
            assert f in names
    run = json.loads((out / "manifest.json").read_text())
    assert run["status"] == "complete" and run["expected_frames"] == 2 and len(run["config_sha256"]) == 64
    assert run["seed"] == 3 and run["backend"]["variant"] and run["versions"]["mitsuba"]
    src = run["pipescan_source"]  # this checkout is a git work tree: the commit is recorded
    assert src is not None and len(src["commit"]) == 40 and isinstance(src["modified"], bool)
    assert run["config"]["camera"]["width"] == 160
    meta = json.loads((out / "frames" / "frame_00001.json").read_text())
    cam = meta["camera"]
    assert np.array(cam["K"]).shape == (3, 3) and np.array(cam["T_world_from_robot"]).shape == (4, 4)
    assert cam["exposure_s"] > 0 and cam["sensor"]["name"] == "imx477" and cam["sensor_preset"] == "imx477"
    assert cam["sensor"]["exposure_s"] == cam["exposure_s"]
    # one pixel for optics and sensor
    assert cam["camera"]["sensor_width_mm"] == pytest.approx(cam["sensor"]["pixel_pitch_m"] * 1e3 * 160)
    assert meta["truth"]["next_feature"]["kind"] == "tee"
    tof = np.load(out / "frames" / "tof_00001.npz")
    assert len(tof["range_m"]) == 32 and set(tof["hit_kind"]) <= {"wall", "opening", "crack", "obstacle", "nothing"}
    # In a straight 100 mm pipe the VL53L4CD ranges sit near the wall distance (R - r0) / sin(alpha) = 70 mm.
    ok = tof["status"] == "valid"
    assert ok.sum() > 20 and np.median(np.abs(tof["range_m"][ok] - 0.07)) < 0.007

    # the same config again in another process (this one, through main()): the same frames
    rc, _, err = render_here(tmp_path, capsys, SMALL, out="again")
    assert rc == 0, err
    rc, _, err = render_here(tmp_path, capsys, SMALL, "seed=4", out="other")
    assert rc == 0, err
    import cv2

    from pipescan.io import read_exr

    a, b, c = (cv2.imread(str(tmp_path / d / "frames" / "cam_00001.png"), -1).astype(int) for d in ("out", "again", "other"))
    # The light tracer splats from parallel threads in a varying order, so the radiance of the same
    # seed agrees to ~1e-6 relative rather than bit for bit; the noise on top is the same draw.
    ea, eb = (read_exr(tmp_path / d / "frames" / "cam_00001.exr")["RGB"] for d in ("out", "again"))
    assert np.allclose(ea, eb, rtol=1e-4, atol=1e-6 * ea.max())
    assert np.mean(a == b) > 0.999
    assert np.mean(a == c) < 0.9  # another seed: other noise
    ta, tb = (np.load(tmp_path / d / "frames" / "tof_00001.npz") for d in ("out", "again"))
    assert np.array_equal(ta["range_m"], tb["range_m"])


BAD = [
    (["camera.fov_x_deg=180"], "fov_x_deg"),
    (["ring_head.tilt_deg=91"], "tilt_deg"),
    (["ring_head.count=0"], "count"),
    (["camera.exposure_s=-0.01"], "exposure_s"),
    (["sensor.bit_depth=17"], "bit_depth"),
    (["sensor.preset=nosuchcam"], "preset"),
    (["tof.preset=nosuchtof"], "preset"),
    (["colour=red"], "colour"),
    (["trajectory.speed_m_s=0"], "speed_m_s"),
    (["network=nosuchnet"], "path"),
    # caught before any output, though they would only fail while rendering
    (["render.spp=0"], "spp"),
    (["render.max_depth=1"], "max_depth"),
    (["chord_tol_mm=0"], "chord_tol_mm"),
    (["backend.mode=mono"], "preset"),  # the default imx477 has a Bayer mosaic
    (["backend.mode=spectral"], "mode"),  # with a ToF ring
    (["backend.variant=opengl"], "variant"),
    (["trajectory.start_m=100"], "start_m"),
    (["sensor.exposure_s=0.5"], "exposure_s"),  # one exposure: camera.exposure_s
    (["camera.sensor_width_mm=9"], "sensor_width_mm"),  # disagrees with the preset's pixel pitch
    (["seed=true"], "seed"),
    (["trajectory.max_frames=2.5"], "max_frames"),
    (["tof.firing.slots=-1"], "firing.slots"),
    (["render.estimator=split", "camera.model=thinlens", "render.light_paths=2"], "light_paths"),
    (["render.spp=fast"], "spp"),
    (["render.noise_target=0", "render.spp=auto"], "noise_target"),
    (["render.noise_target=1.5", "render.spp=auto"], "noise_target"),
    (["render.max_passes=1", "render.spp=auto"], "max_passes"),
    (["render.max_passes=100000", "render.spp=auto"], "max_passes"),  # above limits.max_spp
    (["render.noise_target=0.2"], "noise_target"),  # only with spp auto (the quickstart fixes spp 1)
    # found only while the sensors are built (the split estimator's scene checks): still exit 2, nothing left
    (["render.estimator=split", "led.enabled=true"], "estimator"),
]


@pytest.mark.parametrize("sets,field", BAD, ids=[b[1] + ":" + b[0][0] for b in BAD])
def test_bad_config_exits_2_and_writes_nothing(tmp_path, capsys, sets, field):
    # in process: main()'s return value is the exit code (test_no_sensory_system_is_an_error runs
    # the real `python -m pipescan.render`)
    rc, _, err = render_here(tmp_path, capsys, SMALL, *sets)
    assert rc == 2, err
    assert field in err
    assert not (tmp_path / "out").exists()


def test_tof_only_run(tmp_path, capsys):
    cfg = {k: v for k, v in SMALL.items() if k not in ("camera", "render", "sensor")}
    cfg["tof"] = {"preset": "ideal"}
    cfg["chord_tol_mm"] = 0.01  # the default tessellation: range error <= 0.01 mm / sin(30°)
    rc, _, err = render_here(tmp_path, capsys, cfg)
    assert rc == 0, err
    names = sorted(p.name for p in (tmp_path / "out" / "frames").iterdir())
    assert names == ["frame_00000.json", "frame_00001.json", "tof_00000.npz", "tof_00001.npz"]
    t = np.load(tmp_path / "out" / "frames" / "tof_00000.npz")
    # ideal preset on the axis of a straight 100 mm pipe: exactly (R - r0) / sin(30°) = 70 mm
    assert np.allclose(t["range_m"], 0.07, atol=2.1e-5) and np.allclose(t["true_range_m"], 0.07, atol=2.1e-5)
    assert set(t["hit_kind"]) == {"wall"}


def test_a_relative_network_spec_is_read_beside_the_config(tmp_path, capsys, monkeypatch):
    """A config's relative spec path is relative to the config file, not to the working folder."""
    (tmp_path / "specs").mkdir()
    spec = {"name": "narrow", "bore_mm": 80, "wall_mm": 4, "material": "mill_scale_steel",
            "segments": [{"kind": "straight", "length_mm": 1000}]}
    (tmp_path / "specs" / "narrow.yaml").write_text(yaml.safe_dump(spec))
    cfg = {k: v for k, v in SMALL.items() if k not in ("camera", "render", "sensor")}
    cfg.update(network="narrow.yaml", tof={"preset": "ideal"}, chord_tol_mm=0.01)
    (tmp_path / "specs" / "cfg.yaml").write_text(yaml.safe_dump(cfg))
    monkeypatch.chdir(tmp_path)  # the spec is not in the working folder
    rc, _, err = render_main([tmp_path / "specs" / "cfg.yaml", "--out", tmp_path / "out", "--quiet"], capsys)
    assert rc == 0, err
    t = np.load(tmp_path / "out" / "frames" / "tof_00000.npz")
    # the 80 mm bore of the spec beside the config: (40 - 15) mm / sin(30°) = 50 mm
    assert np.allclose(t["range_m"], 0.05, atol=2.1e-5)


def test_orphan_camera_sections_and_existing_output_are_refused(tmp_path, capsys):
    cfg = {k: v for k, v in SMALL.items() if k not in ("camera",)}
    rc, _, err = render_here(tmp_path, capsys, cfg)
    assert rc == 2 and "'render'" in err and not (tmp_path / "out").exists()
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "old.txt").write_text("an earlier run")
    rc, _, err = render_here(tmp_path, capsys, {k: v for k, v in SMALL.items() if k not in ("camera", "render", "sensor")})
    assert rc == 2 and "--out" in err
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["old.txt"]


def test_no_sensory_system_is_an_error(tmp_path):
    """The real entry point (``python -m pipescan.render`` in a subprocess): exit 2, the message on
    stderr, no traceback, nothing written. The other refusals call main() in process."""
    cfg = {k: v for k, v in SMALL.items() if k not in ("camera", "tof", "render", "sensor")}
    r = render(tmp_path, cfg)
    assert r.returncode == 2 and "camera/tof" in r.stderr
    assert r.stderr.startswith("error: invalid config") and "Traceback" not in r.stderr and r.stdout == ""
    assert not (tmp_path / "out").exists()


def test_tof_firing_schedule_from_the_command_line(tmp_path, capsys):
    """A dotted override sets the ring's firing schedule; the frame metadata records it."""
    cfg = {k: v for k, v in SMALL.items() if k not in ("camera", "render", "sensor")}
    cfg["trajectory"] = {**cfg["trajectory"], "max_frames": 1}
    rc, _, err = render_here(tmp_path, capsys, cfg, "tof.firing.slots=4", "tof.max_bounces=1")
    assert rc == 0, err
    meta = json.loads((tmp_path / "out" / "frames" / "frame_00000.json").read_text())
    assert meta["tof"]["preset_config"]["firing"] == {"slots": 4, "crosstalk_reach_deg": 60.0}
    t = np.load(tmp_path / "out" / "frames" / "tof_00000.npz")
    assert (t["status"] == "valid").sum() > 20


@pytest.mark.slow
def test_spectral_run_with_a_colour_sensor(tmp_path):
    """A spectral variant renders the laser band alone (one channel); a Bayer sensor takes it in R,
    as an RGB render carries the laser. Found 2026-12-24: the sensor refused the one-band frame
    (exit 2, "radiance (H, W, 1)") for every spectral run with the default IMX477; and a second frame
    failed: the ray caster, built after the first render, switched the variant to RGB under the run."""
    import cv2

    cfg = {k: v for k, v in SMALL.items() if k != "tof"} | {"backend": {"mode": "spectral"}}  # two frames
    r = render(tmp_path, cfg)
    assert r.returncode == 0, r.stderr
    frames = tmp_path / "out" / "frames"
    img = cv2.imread(str(frames / "cam_00000.png"), cv2.IMREAD_UNCHANGED)[..., ::-1].astype(float)  # RGB
    assert img.shape == (120, 160, 3)
    assert img[..., 0].max() > 10 * max(img[..., 1].max(), img[..., 2].max(), 1.0)  # the dots are red, nothing else lit
    for k in range(2):
        meta = json.loads((frames / f"frame_{k:05d}.json").read_text())["camera"]
        assert "spectral" in meta["variant"]
