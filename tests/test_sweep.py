"""Sweeps: a 2 x 2 grid with 2 seeds end to end, the warm cache, resume after a kill, the
minimum-count search (synthetic and real), local vs Ray, and bad sweep files."""

import csv
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from pipescan import sweep as S

# one xdist worker runs them all: the module-scoped grid run is shared, and Ray starts once
# (the real minimum-count search, which needs neither, is its own group: another worker can take it)
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("sweep")]

BASE = {
    "network": "tee_right",
    "chord_tol_mm": 0.5,
    "seed": 1,
    "trajectory": {"start_m": 0.45, "spacing_m": 0.05, "max_frames": 10},
    "ring_head": {"count": 48, "radius_m": 0.015, "tilt_deg": 30},
    "tof": {"preset": "vrep-proximity"},
}
GRID = {"base": "base.yaml", "mode": "grid", "axes": {"ring_head.count": [16, 48], "ring_head.tilt_deg": [25, 30]},
        "seeds": [1, 2], "detectors": ["beam-residual", "study-quadrant"],
        "metrics": ["accuracy", "events.recall", "diameter_error_mm.mean"]}


def write(tmp, name, doc):
    p = tmp / name
    p.write_text(yaml.safe_dump(doc))
    return p


def table(path):
    with open(path) as fh:
        return sorted(csv.DictReader(fh), key=lambda r: (int(r["point"]), int(r["seed"]), r["detector"]))


def cpu_s() -> float:
    """CPU seconds of this process and its finished children (the pool's workers): unlike wall
    time, not inflated by other work on a shared machine."""
    import resource

    return sum(u.ru_utime + u.ru_stime for u in (resource.getrusage(resource.RUSAGE_SELF),
                                                  resource.getrusage(resource.RUSAGE_CHILDREN)))


@pytest.fixture(scope="module")
def grid_run(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("sweep")
    write(tmp, "base.yaml", BASE)
    sw = write(tmp, "grid.yaml", GRID)
    t0 = cpu_s()
    assert S.main([str(sw), "--out", str(tmp / "out"), "--cache", str(tmp / "cache"), "--quiet", "--workers", "2"]) == 0
    return tmp, sw, cpu_s() - t0


def test_grid_renders_evaluates_and_tabulates(grid_run):
    tmp, _sw, _t = grid_run
    out = tmp / "out"
    rows = table(out / "table.csv")
    assert len(rows) == 2 * 2 * 2 * 2  # points x seeds x detectors
    assert {(r["ring_head.count"], r["ring_head.tilt_deg"]) for r in rows} == {("16", "25"), ("16", "30"), ("48", "25"), ("48", "30")}
    assert {r["seed"] for r in rows} == {"1", "2"} and {r["detector"] for r in rows} == {"beam-residual", "study-quadrant"}
    ok = [r for r in rows if r["status"] == "ok"]
    assert len(ok) >= 12 and all(0.0 <= float(r["accuracy"]) <= 1.0 for r in ok)
    assert all(r["accuracy"] == "" for r in rows if r["status"] == "error")  # e.g. a failed calibration
    import pyarrow.parquet as pq

    pt = pq.read_table(out / "table.parquet")
    assert pt.num_rows == 16 and "events.recall" in pt.column_names
    assert (out / "accuracy.png").is_file() and "Means over seeds" in (out / "summary.md").read_text()
    assert len(list((tmp / "cache" / "datasets").iterdir())) == 8  # one render per point and seed


def test_warm_cache_renders_nothing_and_is_quick(grid_run):
    tmp, sw, t_first = grid_run
    t0 = cpu_s()
    assert S.main([str(sw), "--out", str(tmp / "again"), "--cache", str(tmp / "cache"), "--quiet"]) == 0
    t_warm = cpu_s() - t0
    assert table(tmp / "again" / "table.csv") == table(tmp / "out" / "table.csv")
    assert '"rendered_now": 0' in (tmp / "again" / "sweep.json").read_text()
    assert t_warm < 0.1 * t_first, (t_warm, t_first)


def test_killed_sweep_resumes_to_the_same_table(grid_run):
    tmp, sw, _t = grid_run
    cache = tmp / "cache_kill"
    args = [sys.executable, "-m", "pipescan.sweep", str(sw), "--out", str(tmp / "killed"), "--cache", str(cache),
            "--quiet", "--workers", "2"]
    # as a user starts it: no DRJIT_LIBLLVM_PATH inherited (each spawned worker must set it itself)
    env = {k: v for k, v in os.environ.items() if k != "DRJIT_LIBLLVM_PATH"}
    p = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True, env=env)
    try:
        deadline = time.time() + 300
        ev = cache / "evaluations"
        while time.time() < deadline and not (ev.is_dir() and list(ev.glob("*.json"))):
            time.sleep(0.2)
        assert list((cache / "evaluations").glob("*.json")), "no point finished in time"
    finally:
        os.killpg(p.pid, signal.SIGKILL)
        p.wait()
    done_before = len(list((cache / "evaluations").glob("*.json")))
    assert 1 <= done_before < 8
    assert S.main([str(sw), "--out", str(tmp / "killed"), "--cache", str(cache), "--quiet", "--workers", "2"]) == 0
    assert table(tmp / "killed" / "table.csv") == table(tmp / "out" / "table.csv")
    rendered = int(yaml.safe_load((tmp / "killed" / "sweep.json").read_text())["rendered_now"])
    assert rendered <= 8 - done_before  # the finished points were kept


class FakeBackend:
    """Synthetic metric: the diameter error is 0 at counts >= 37 and grows below."""

    def __init__(self):
        self.counts = []

    def map(self, tasks):
        for i, t in enumerate(tasks):
            n = t["cfg"]["ring_head"]["keep"]
            self.counts.append(n)
            err = 0.0 if n >= 37 else (37 - n) * 0.1
            yield i, {"hash": t["hash"], "report": {"ring": {"diameter_error_mm": {"mean": err}}}, "rendered": True}


def test_minimum_count_finds_the_known_answer_on_a_synthetic_metric(tmp_path):
    write(tmp_path, "base.yaml", dict(BASE, ring_head={"count": 127}))
    sw = S.load_sweep(write(tmp_path, "m.yaml", {"base": "base.yaml", "mode": "minimum-count", "seeds": [1, 2],
                                                 "count": {"key": "ring_head.keep", "min": 4, "max": 127},
                                                 "metric": "diameter_error_mm.mean", "tolerance": 0.05,
                                                 "detectors": ["ring"]}))
    fake = FakeBackend()
    res = S.SweepRunner(sw, tmp_path / "out", fake, tmp_path / "cache", progress=False).run()
    assert res["ring"]["minimum"] == 37 and res["ring"]["failing_below"] == 36
    # bracketing at doubling distances below 127, then bisection: a few counts, never all of them
    assert set(fake.counts) >= {127, 126, 125, 123, 119, 111, 95, 63, 37, 36} and len(set(fake.counts)) < 20
    assert fake.counts.count(37) == 2  # each count once per seed


@pytest.mark.xdist_group("sweep-minimum-count")  # no grid run, no Ray: free to run beside the "sweep" group
def test_minimum_count_on_a_small_real_case(tmp_path, monkeypatch):
    """Fewest beams of ``beam-residual`` that keep the full 24-beam ring's accuracy on the tee
    run, on the study's proximity sensor: 4 (three beams cannot fit the pipe, so calibration fails).
    (``study-quadrant`` is no test of the search: it keeps its accuracy and recall down to 2 beams,
    so nothing fails and the bisection is never exercised.) The search calls the local pool once per
    count: its workers start once for the whole search (they used to start again for every count)."""
    write(tmp_path, "base.yaml", dict(BASE, ring_head={"count": 24, "radius_m": 0.015, "tilt_deg": 30}))
    p = write(tmp_path, "m.yaml", {"base": "base.yaml", "mode": "minimum-count", "seeds": [1],
                                   "count": {"key": "ring_head.keep", "min": 2, "max": 24},
                                   "metric": "accuracy", "tolerance": 0.0, "detectors": ["beam-residual"]})
    calls = []  # per map call: (the pool, the pids of its worker processes)

    class Recording(S.LocalBackend):
        def map(self, tasks, progress=None):
            yield from super().map(tasks, progress)
            calls.append((self._pool, frozenset(self._pool._processes)))

    monkeypatch.setattr(S, "LocalBackend", Recording)
    assert S.main([str(p), "--out", str(tmp_path / "out"), "--cache", str(tmp_path / "cache"), "--quiet", "--workers", "2"]) == 0
    rows = table(tmp_path / "out" / "table.csv")
    acc = {int(r["ring_head.keep"]): float(r["accuracy"]) if r["status"] == "ok" else None for r in rows}
    summary = (tmp_path / "out" / "summary.md").read_text()
    m = int(summary.split("| beam-residual | **")[1].split("**")[0])
    assert m == 4 and acc[m] >= acc[24] > 0.5
    below = [n for n in acc if n < m]
    assert below and all(acc[n] is None or acc[n] < acc[24] for n in below)  # the edge was found
    assert [r["status"] for r in rows if int(r["ring_head.keep"]) == 3] == ["error"]  # 3 beams: no fit
    assert len(calls) == len(acc) >= 3  # one call per count evaluated
    assert len({id(pool) for pool, _ in calls}) == 1 and len(set().union(*(pids for _, pids in calls))) <= 2


def test_local_pool_closes_after_a_failed_task_and_starts_afresh(monkeypatch):
    """A task that fails closes the pool (as the per-call pool did); the next call gets a new one.
    A thread pool stands in for the processes (the logic is the backend's, not the workers')."""
    from concurrent.futures import ThreadPoolExecutor

    b = S.LocalBackend(2)
    made = []

    def executor():
        if b._pool is None:
            b._pool = ThreadPoolExecutor(2)
            made.append(b._pool)
        return b._pool

    monkeypatch.setattr(b, "_executor", executor)
    monkeypatch.setattr(S, "run_point", lambda t: {"n": t["n"] * 10} if t["n"] >= 0 else 1 / 0)
    assert sorted(r["n"] for _i, r in b.map([{"n": 1}, {"n": 2}])) == [10, 20]
    assert sorted(r["n"] for _i, r in b.map([{"n": 3}])) == [30] and len(made) == 1  # kept between calls
    with pytest.raises(ZeroDivisionError):
        list(b.map([{"n": 4}, {"n": -1}]))
    assert b._pool is None and made[0]._shutdown
    assert [r["n"] for _i, r in b.map([{"n": 5}])] == [50] and len(made) == 2
    b.close()
    assert b._pool is None and made[1]._shutdown


def test_local_and_ray_backends_give_the_same_table(grid_run):
    try:
        import ray  # noqa: F401
    except ImportError:
        pytest.skip("Ray is not installed here (pip install 'pipescan[ray]'); the Ray back end was not tested")
    tmp, sw, _t = grid_run
    assert S.main([str(sw), "--out", str(tmp / "ray"), "--cache", str(tmp / "cache_ray"), "--quiet", "--backend", "ray",
                   "--workers", "2"]) == 0
    import ray

    ray.shutdown()
    assert table(tmp / "ray" / "table.csv") == table(tmp / "out" / "table.csv")


@pytest.mark.parametrize("doc,field", [
    ({"base": "base.yaml", "axes": {"ring_head.count": [16]}, "colour": "red"}, "colour"),
    ({"base": "base.yaml", "axes": {"ring_head.count": []}}, "axes.ring_head.count"),
    ({"base": "base.yaml", "axes": {"camera.no_such_key": [1]}}, "camera"),
    ({"base": "base.yaml", "axes": {"ring_head.count": [16, -3]}}, "count"),
    ({"base": "base.yaml", "axes": {"ring_head.count": [16]}, "detectors": ["nope"]}, "detectors"),
    ({"base": "missing.yaml", "axes": {"ring_head.count": [16]}}, "path"),
    ({"base": "base.yaml", "axes": {"ring_head.count": [16]}, "detectors": ["beam-residual"],
      "evaluate": {"detector_params": {"beam-residual": {"footprint_walll": "pvc"}}}}, "footprint_walll"),
    ({"base": "base.yaml", "axes": {"ring_head.count": [16]}, "evaluate": {"pose_average_m": 7}}, "pose_average_m"),
    ({"base": "base.yaml", "axes": {"ring_head.count": [16]}, "evaluate": {"reference_bore_mm": -1}}, "reference_bore_mm"),
])
def test_bad_sweep_files_exit_2_before_rendering(tmp_path, capsys, doc, field):
    write(tmp_path, "base.yaml", BASE)
    p = write(tmp_path, "bad.yaml", doc)
    assert S.main([str(p), "--out", str(tmp_path / "out"), "--cache", str(tmp_path / "cache"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "error:" in err and field in err
    assert not (tmp_path / "cache" / "datasets").exists() and not (tmp_path / "out").exists()
    if "ring_head.count" in str(doc.get("axes")) and -3 in doc["axes"]["ring_head.count"]:
        assert "sweep point 1" in err


def test_cached_renders_are_keyed_by_the_rendering_code(tmp_path, monkeypatch):
    """A render is reused only by the same config and the same rendering code: a changed file of
    the renderer (here: a copy of the package with one renderer file edited) gives another dataset
    key, and so another evaluation key; a changed detector alone keeps the dataset key."""
    import shutil

    task = {"hash": "a" * 64, "detectors": ["ring"], "evaluate": {"calibrate_on": None, "max_calibration_frames": 3}}
    monkeypatch.setattr(S, "_CODE_SHA", {})
    k0, e0 = S.dataset_key(task), S.evaluation_key(task)
    assert S.dataset_key(dict(task, hash="b" * 64)) != k0  # another config
    pkg = Path(S.__file__).resolve().parent
    copy = tmp_path / "pipescan"
    shutil.copytree(pkg, copy, ignore=shutil.ignore_patterns("__pycache__"))
    fake = copy / "sweep.py"  # _code_sha256 hashes the files beside the module it is given
    monkeypatch.setattr(S, "__file__", str(fake))
    monkeypatch.setattr(S, "_CODE_SHA", {})
    assert S.dataset_key(task) == k0 and S.evaluation_key(task) == e0  # a faithful copy: same keys
    (copy / "camera" / "render.py").write_text((copy / "camera" / "render.py").read_text() + "\n# changed\n")
    monkeypatch.setattr(S, "_CODE_SHA", {})
    assert S.dataset_key(task) != k0 and S.evaluation_key(task) != e0
    (copy / "camera" / "render.py").write_text((pkg / "camera" / "render.py").read_text())
    (copy / "detect" / "ring.py").write_text((copy / "detect" / "ring.py").read_text() + "\n# changed\n")
    monkeypatch.setattr(S, "_CODE_SHA", {})
    assert S.dataset_key(task) == k0 and S.evaluation_key(task) != e0


def test_code_edited_during_a_sweep_is_noticed(tmp_path, monkeypatch):
    """A sweep that runs while pipescan is edited mixes module versions (a worker's detector module
    imported before an edit, its preset read after: a replication run failed every beam-residual
    evaluation so, 'footprint_wall is invalid'). Each process hashes the code when it starts work
    and checks the files again before it caches an evaluation: an edited detector module, detector
    preset or renderer file is noticed (here in a copy of the package), a faithful copy is not."""
    import shutil

    pkg = Path(S.__file__).resolve().parent
    copy = tmp_path / "pipescan"
    shutil.copytree(pkg, copy, ignore=shutil.ignore_patterns("__pycache__"))
    monkeypatch.setattr(S, "__file__", str(copy / "sweep.py"))
    for edited, group in (("detect/ring.py", "evaluation"), ("presets/detect/beam-residual.yaml", "evaluation"),
                          ("camera/render.py", "render")):
        monkeypatch.setattr(S, "_CODE_SHA", {})
        assert S.code_changed_since_start() == []  # nothing hashed yet: nothing to compare
        S.render_code_sha256(), S.evaluation_code_sha256()
        assert S.code_changed_since_start() == []
        f = copy / edited
        text = f.read_text()
        f.write_text(text + "\n# edited\n")
        assert S.code_changed_since_start() == [group], edited
        f.write_text(text)
        assert S.code_changed_since_start() == []
