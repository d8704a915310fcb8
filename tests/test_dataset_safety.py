"""Datasets a user can trust: safe --overwrite, one writer, resume after SIGKILL, manifest, tables."""

import json
import os
import random
import signal
import subprocess
import sys
import time
import warnings

import numpy as np
import pytest
import yaml

from cli_helpers import render_main

# ToF only, few beams, the exact ("ideal") model: fast frames.
TINY = {
    "network": "straight",
    "chord_tol_mm": 0.2,
    "seed": 5,
    "trajectory": {"start_m": 0.3, "spacing_m": 0.05, "max_frames": 4},
    "ring_head": {"count": 8, "radius_m": 0.015, "tilt_deg": 30},
    "tof": {"preset": "ideal"},
}


def cli(cfg_path, out, *extra, cwd=None, env=None):
    """The real entry point, ``python -m pipescan.render``, in a subprocess."""
    args = [sys.executable, "-m", "pipescan.render", str(cfg_path), "--out", str(out), "--quiet", *extra]
    return subprocess.run(args, capture_output=True, text=True, timeout=300, cwd=cwd, env=env)


def main_here(capsys, cfg_path, out, *extra):
    """:func:`cli` in this process (``pipescan.render.main``): (exit code, stderr). The working folder
    and HOME are the test's (monkeypatch); the tests that need a process of their own (two writers,
    SIGKILL, umask, a terminal) run :func:`cli`."""
    rc, _, err = render_main([cfg_path, "--out", out, "--quiet", *extra], capsys)
    return rc, err


def write_cfg(path, cfg=TINY):
    path.write_text(yaml.safe_dump(cfg))
    return path


def tree(d):
    return sorted(str(p.relative_to(d)) for p in d.rglob("*"))


def test_overwrite_never_deletes_the_current_folder(tmp_path, capsys, monkeypatch):
    cfg = write_cfg(tmp_path / "cfg.yaml")
    (tmp_path / "notes.txt").write_text("mine")
    monkeypatch.chdir(tmp_path)
    for out in (".", str(tmp_path), ""):
        rc, err = main_here(capsys, "cfg.yaml", out, "--overwrite")  # an exception would fail the test
        assert rc == 2, err
        assert "--out" in err and "Traceback" not in err
    assert (tmp_path / "notes.txt").read_text() == "mine" and cfg.exists()
    assert tree(tmp_path) == ["cfg.yaml", "notes.txt"]


def test_overwrite_refuses_protected_and_foreign_folders(tmp_path, capsys, monkeypatch):
    cfgdir = tmp_path / "proj" / "configs"
    cfgdir.mkdir(parents=True)
    cfg = write_cfg(cfgdir / "cfg.yaml")
    # Even a folder that looks like a dataset is kept when it holds the config or the home folder.
    for d in (tmp_path / "proj", cfgdir):
        (d / "manifest.json").write_text(json.dumps({"format": "pipescan-dataset"}))
    home = tmp_path / "home"
    home.mkdir()
    (home / "manifest.json").write_text(json.dumps({"format": "pipescan-dataset"}))
    monkeypatch.chdir(tmp_path)
    with monkeypatch.context() as m:
        m.setenv("HOME", str(home))
        for out in (tmp_path / "proj", cfgdir, home):
            rc, err = main_here(capsys, cfg, out, "--overwrite")
            assert rc == 2 and "--out" in err and "nothing was deleted" in err, err
    assert (cfgdir / "manifest.json").exists() and (home / "manifest.json").exists()
    # A folder of someone else's files: refused, the files survive.
    foreign = tmp_path / "results"
    foreign.mkdir()
    (foreign / "thesis.tex").write_text("years of work")
    rc, err = main_here(capsys, cfg, foreign, "--overwrite")
    assert rc == 2 and "pipescan dataset" in err
    assert tree(foreign) == ["thesis.tex"]


def test_overwrite_replaces_a_dataset_only_after_the_config_validated(tmp_path, capsys):
    cfg = write_cfg(tmp_path / "cfg.yaml")
    out = tmp_path / "run"
    assert main_here(capsys, cfg, out)[0] == 0
    before = tree(out)
    assert {"manifest.json", "frames.parquet", "beams.parquet", "frames/frame_00003.json"} <= set(before)
    rc, err = main_here(capsys, cfg, out, "--overwrite", "--set", "ring_head.count=x")  # a bad config: nothing deleted
    assert rc == 2 and "count" in err and tree(out) == before
    rc, err = main_here(capsys, cfg, out, "--overwrite", "--set", "trajectory.max_frames=2")
    assert rc == 0, err
    assert not (out / "frames" / "frame_00003.json").exists() and (out / "frames" / "frame_00001.json").exists()
    assert json.loads((out / "manifest.json").read_text())["expected_frames"] == 2


def test_out_is_a_file_or_unwritable(tmp_path, capsys):
    cfg = write_cfg(tmp_path / "cfg.yaml")
    (tmp_path / "file").write_text("x")
    rc, err = main_here(capsys, cfg, tmp_path / "file")
    assert rc == 2 and "is a file" in err and (tmp_path / "file").read_text() == "x"
    if os.geteuid() != 0:  # root may write anywhere
        ro = tmp_path / "ro"
        ro.mkdir()
        ro.chmod(0o555)
        rc, err = main_here(capsys, cfg, ro / "run")
        assert rc == 2 and "writable" in err and not (ro / "run").exists()


def test_two_writers_started_together(tmp_path):
    cfg = TINY | {"tof": {"preset": "vl53l4cd"}, "trajectory": TINY["trajectory"] | {"max_frames": 6}}
    cfgp = write_cfg(tmp_path / "cfg.yaml", cfg)
    out = tmp_path / "run"
    args = [sys.executable, "-m", "pipescan.render", str(cfgp), "--out", str(out), "--quiet"]
    procs = [subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for _ in range(2)]
    res = [(p.wait(timeout=300), p.stderr.read()) for p in procs]
    codes = sorted(rc for rc, _ in res)
    assert codes == [0, 2], res
    err = next(e for rc, e in res if rc == 2)
    assert ("another pipescan process" in err or "--out" in err) and "Traceback" not in err
    m = json.loads((out / "manifest.json").read_text())
    assert m["status"] == "complete"
    from pipescan.dataset import load_run

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert len(load_run(out)) == 6


def test_lock_refuses_a_second_writer_at_once(tmp_path):
    from pipescan.lock import DatasetLock, DatasetLocked

    a = DatasetLock(tmp_path).acquire()
    t0 = time.perf_counter()
    with pytest.raises(DatasetLocked, match=f"pid {os.getpid()}"):
        DatasetLock(tmp_path).acquire()
    assert time.perf_counter() - t0 < 1
    a.release()
    DatasetLock(tmp_path).acquire().release()


def _npz(p):
    with np.load(p) as d:
        return {k: d[k] for k in d.files}


def test_sigkill_then_resume_equals_an_uninterrupted_run(tmp_path, capsys):
    n = 24  # killed at a random frame in [2, n - 8]: 8 frames (~0.4 s) of margin before the run ends
    cfg = TINY | {"tof": {"preset": "vl53l4cd"},
                  "trajectory": {"start_m": 0.3, "spacing_m": 0.02, "max_frames": n}}
    cfgp = write_cfg(tmp_path / "cfg.yaml", cfg)
    ref, out = tmp_path / "ref", tmp_path / "killed"
    rc, err = main_here(capsys, cfgp, ref)  # the reference, in this process: another process than the killed run's
    assert rc == 0, err
    kill_at = random.Random().randint(2, n - 8)
    p = subprocess.Popen([sys.executable, "-m", "pipescan.render", str(cfgp), "--out", str(out), "--quiet"],
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline and p.poll() is None:
        if len(list((out / "frames").glob("frame_*.json"))) >= kill_at:
            break
        time.sleep(0.002)
    p.send_signal(signal.SIGKILL)
    p.wait()
    m = json.loads((out / "manifest.json").read_text())
    done = len(list((out / "frames").glob("frame_*.json")))
    assert m["status"] == "running" and m["expected_frames"] == n and done < n, (kill_at, done)
    from pipescan.dataset import IncompleteRunWarning, load_run

    with pytest.warns(IncompleteRunWarning):
        assert len(load_run(out)) == done
    # What a kill in the middle of a write leaves: a truncated temporary file, a frame without JSON.
    (out / "frames" / f".tof_{done:05d}.npz.k1lled.npz").write_bytes(b"PK\x03\x04trunc")
    rc, err = main_here(capsys, cfgp, out, "--resume", "--set", "seed=6")  # another config: refused
    assert rc == 2 and "sha256" in err
    r = cli(cfgp, out, "--resume")  # the lock died with the killed process
    assert r.returncode == 0, r.stderr
    assert tree(out) == tree(ref)
    m = json.loads((out / "manifest.json").read_text())
    assert m["status"] == "complete" and m["frames_done"] == n and m["resumed"] == 1
    for k in range(n):
        a, b = _npz(ref / "frames" / f"tof_{k:05d}.npz"), _npz(out / "frames" / f"tof_{k:05d}.npz")
        assert a.keys() == b.keys() and all(np.array_equal(a[c], b[c]) for c in a), k
        ja, jb = (json.loads((d / "frames" / f"frame_{k:05d}.json").read_text()) for d in (ref, out))
        # The truth bit for bit; of the metadata, only the simulator's diagnostic peak detection
        # rate may differ, at float32 precision (kernel launches may sum in another order).
        pa, pb = (j["tof"].pop("detections_per_pulse_max") for j in (ja, jb))
        assert ja == jb and pa == pytest.approx(pb, rel=1e-6), k
    from pipescan.dataset import load_tables

    ta, tb = load_tables(ref), load_tables(out)
    for name in ("frames", "beams"):
        assert ta[name].keys() == tb[name].keys()
        for c in ta[name]:
            assert np.array_equal(ta[name][c], tb[name][c]), (name, c)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert len(load_run(out)) == n


def test_mixed_dataset_is_refused_and_manifest_describes_the_run(tmp_path, capsys):
    cfg = write_cfg(tmp_path / "cfg.yaml")
    out = tmp_path / "run"
    assert main_here(capsys, cfg, out)[0] == 0
    m = json.loads((out / "manifest.json").read_text())
    assert m["format"] == "pipescan-dataset" and m["schema_version"] == 1 and m["status"] == "complete"
    assert m["seed"] == 5 and m["expected_frames"] == 4 and m["config"] == TINY
    assert m["backend"]["variant"] and m["versions"]["mitsuba"] and m["resolved"]["tof"]["name"] == "ideal"
    from pipescan.manifest import sha256

    assert m["config_sha256"] == sha256({"config": m["config"], "resolved": m["resolved"]})
    from pipescan.dataset import MixedRunError, load_run, load_tables

    t = load_tables(out)
    assert len(t["frames"]["frame"]) == 4 and len(t["beams"]["frame"]) == 4 * 8
    assert set(t["beams"]["hit_kind"]) == {"wall"} and np.allclose(t["beams"]["range_m"], 0.07, atol=5e-4)
    f = out / "frames" / "frame_00002.json"
    meta = json.loads(f.read_text())
    f.write_text(json.dumps(meta | {"config_sha256": "0" * 64}))
    with pytest.raises(MixedRunError, match="frames \\[2\\]"):
        load_run(out)


def test_files_respect_the_umask(tmp_path):
    # a process of its own: pipescan.io reads the process umask once
    cfg = write_cfg(tmp_path / "cfg.yaml")
    out = tmp_path / "run"
    r = subprocess.run(f"umask 027 && exec {sys.executable} -m pipescan.render {cfg} --out {out} --quiet",
                       shell=True, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    modes = {p.name: p.stat().st_mode & 0o777 for p in out.rglob("*") if p.is_file()}
    assert modes and all(m == 0o640 for m in modes.values()), modes


def test_progress_bar_on_a_terminal_only(tmp_path):
    import pty

    cfg = write_cfg(tmp_path / "cfg.yaml")
    import fcntl
    import struct
    import termios

    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 120, 0, 0))
    p = subprocess.Popen([sys.executable, "-m", "pipescan.render", str(cfg), "--out", str(tmp_path / "tty")],
                         stdout=subprocess.PIPE, stderr=slave, text=True)
    os.close(slave)
    chunks = []
    while True:
        try:
            b = os.read(master, 4096)
        except OSError:
            break
        if not b:
            break
        chunks.append(b)
    p.wait(timeout=300)
    os.close(master)
    tty = b"".join(chunks).decode(errors="replace")
    assert p.returncode == 0 and "4/4" in tty and "frame/s" in tty, tty
    # not a terminal: just the summary line
    r = subprocess.run([sys.executable, "-m", "pipescan.render", str(cfg), "--out", str(tmp_path / "pipe2")],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0 and r.stderr == "" and r.stdout.startswith("rendered 4 frames")


def test_overwrite_accepts_a_dataset_from_before_manifests(tmp_path, capsys):
    cfg = write_cfg(tmp_path / "cfg.yaml")
    old = tmp_path / "old"
    (old / "frames").mkdir(parents=True)
    (old / "frames" / "frame_00000.json").write_text("{}")
    (old / "run.json").write_text(json.dumps({"pipescan": "0.1.0", "config": {}, "seed": 1}))
    rc, err = main_here(capsys, cfg, old, "--resume")  # no manifest: nothing to resume
    assert rc == 2 and "manifest" in err
    rc, err = main_here(capsys, cfg, old, "--overwrite")
    assert rc == 0, err
    assert not (old / "run.json").exists() and json.loads((old / "manifest.json").read_text())["status"] == "complete"
