"""``python -m pipescan.sweep SWEEP.yaml [--out DIR] [--backend local|ray] [--address ADDR]``.

A parameter sweep renders a dataset per point and seed, evaluates it with the chosen detectors
(:mod:`pipescan.render`, :mod:`pipescan.evaluate`) and tabulates the metrics. The sweep file::

    base: study_course.yaml          # a run config, relative to this file (or an inline mapping)
    set: {trajectory.max_frames: 12} # dotted overrides applied to every point
    mode: grid                       # grid (product of the axes), zip (axes side by side),
                                     # or minimum-count (see below)
    axes:                            # any dotted config keys, each a non-empty list of values
      camera.distance_behind_ring_m: [0.05, 0.15, 0.5, 1.5]
    seeds: [1, 2, 3]                 # repeats per point (the config's ``seed``); or {count: 3, start: 1}
    detectors: [ring, study-pattern]
    metrics: [accuracy, false_alarms_per_m, diameter_error_mm.mean, events.recall]
    evaluate: {calibrate_on: null, max_calibration_frames: 10}   # also pose_hold, pose_average_m,
                                     # detector_params: {beam-residual: {footprint_wall: polished_steel}}

``mode: minimum-count`` searches, per detector, for the smallest count at which ``metric`` stays
within ``tolerance`` of the full ring's value (mean over the seeds; a value better than the full
ring's also passes for metrics where higher is better)::

    count: {key: ring_head.keep, min: 4, max: 127}   # the pattern: keep (spread evenly) or count
    metric: diameter_error_mm.mean
    tolerance: 0.5
    higher_is_better: false

It is an honest search over integers: the full ring first, then bracketing (counts below the full
one at doubling distances until one fails or ``min`` is reached), then bisection between the last
failing and the first passing count. It assumes the metric gets no better as the count falls;
every point it evaluates is in the table.

Caching and resume: a render is cached by the sha256 of its resolved config
(:func:`pipescan.render.config_hash`) together with that of the rendering code and the Mitsuba and
Dr.Jit versions (:func:`render_code_sha256`: a changed renderer renders again) in ``--cache`` (default ``$PIPESCAN_CACHE`` or
``~/.cache/pipescan``), and an evaluation by that hash plus the detectors, the evaluation options and the sha256 of the
detector and scoring code and presets (:func:`evaluation_code_sha256`: a changed detector re-evaluates).
A rerun, or another sweep sharing points, renders nothing twice; a killed sweep resumes (finished
renders and evaluations are kept, an interrupted render is resumed). ``DIR`` receives the tidy
table (``table.parquet``, ``table.csv``: one row per point x seed x detector with every swept
value and metric), plots of each metric against each axis with the spread over seeds, and
``summary.md``.

Back ends: ``local`` (default) runs points in a process pool sized to the machine, one Dr.Jit
thread per worker; ``ray`` runs each point as a Ray task (``ray start`` gives a local cluster;
``--address`` names a remote one; a task whose worker dies is retried). Both give the same table.
Every point is validated (:func:`pipescan.render.prepare`) before anything renders: a bad sweep file
exits with status 2 naming the point and the field.
"""

from __future__ import annotations

import argparse
import copy
import itertools
import json
import logging
import math
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from .errors import ConfigError

log = logging.getLogger("pipescan.sweep")
SWEEP_KEYS = {"base", "set", "mode", "axes", "seeds", "detectors", "metrics", "evaluate", "count", "metric",
              "tolerance", "higher_is_better", "description", "workers"}
MODES = ("grid", "zip", "minimum-count")
DEFAULT_METRICS = ("accuracy", "false_alarms_per_m", "diameter_error_mm.mean", "events.recall")
HIGHER_IS_BETTER = ("accuracy", "recall", "precision", "side_accuracy")


@dataclass
class Sweep:
    base: dict
    source: str
    mode: str = "grid"
    axes: dict = field(default_factory=dict)
    seeds: tuple = (0,)
    detectors: tuple = ("ring",)
    metrics: tuple = DEFAULT_METRICS
    evaluate: dict = field(default_factory=dict)
    count: dict | None = None
    metric: str | None = None
    tolerance: float | None = None
    higher_is_better: bool | None = None
    workers: int | None = None


def _where(source):
    return f"sweep {source}"


def load_sweep(path) -> Sweep:
    """Read and check a sweep file (not yet its points: see :func:`validate_points`)."""
    from .config import apply_overrides, load_config, read_yaml

    path = Path(path)
    data = read_yaml(path, "sweep")
    w = _where(path)
    if not isinstance(data, dict):
        raise ConfigError(w, "document", type(data).__name__, "a mapping at the top level")
    for k in data:
        if k not in SWEEP_KEYS:
            raise ConfigError(w, k, data[k], f"one of {sorted(SWEEP_KEYS)}")
    base = data.get("base")
    if isinstance(base, str):
        bp = (path.parent / base) if not Path(base).is_absolute() else Path(base)
        base_cfg = load_config(bp)  # its relative network path is relative to the base file
    elif isinstance(base, dict):
        base_cfg = copy.deepcopy(base)
    else:
        raise ConfigError(w, "base", base, "a run config path (relative to the sweep file) or a mapping")
    sets = data.get("set") or {}
    if not isinstance(sets, dict):
        raise ConfigError(w, "set", sets, "a mapping of dotted keys to values")
    base_cfg = apply_overrides(base_cfg, [])
    from .config import set_dotted

    for k, v in sets.items():
        base_cfg = set_dotted(base_cfg, str(k), v)
    mode = data.get("mode", "grid")
    if mode not in MODES:
        raise ConfigError(w, "mode", mode, f"one of {MODES}")
    axes = data.get("axes") or {}
    if not isinstance(axes, dict):
        raise ConfigError(w, "axes", axes, "a mapping of dotted config keys to lists of values")
    for k, vals in axes.items():
        if not isinstance(vals, list) or not vals:
            raise ConfigError(w, f"axes.{k}", vals, "a non-empty list of values")
    if mode == "zip" and len({len(v) for v in axes.values()}) > 1:
        raise ConfigError(w, "axes", {k: len(v) for k, v in axes.items()}, "lists of one length in zip mode")
    if mode in ("grid", "zip") and not axes:
        raise ConfigError(w, "axes", axes, "at least one axis")
    seeds = data.get("seeds", [base_cfg.get("seed", 0)])
    if isinstance(seeds, dict):
        n, start = seeds.get("count"), seeds.get("start", 0)
        if not (isinstance(n, int) and n >= 1 and isinstance(start, int) and start >= 0):
            raise ConfigError(w, "seeds", seeds, "{count: N >= 1, start: S >= 0} or a list of integer seeds")
        seeds = list(range(start, start + n))
    if not (isinstance(seeds, list) and seeds and all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in seeds)):
        raise ConfigError(w, "seeds", seeds, "a non-empty list of integer seeds >= 0 (or {count, start})")
    from .detect import DETECTORS
    from .evaluate import SYSTEM_OF

    dets = data.get("detectors") or ["ring"]
    if not isinstance(dets, list) or not all(isinstance(d, str) and d in DETECTORS and d in SYSTEM_OF for d in dets):
        raise ConfigError(w, "detectors", dets, f"a list of detector names from {sorted(SYSTEM_OF)}")
    metrics = data.get("metrics") or list(DEFAULT_METRICS)
    if not isinstance(metrics, list) or not all(isinstance(m, str) and m for m in metrics):
        raise ConfigError(w, "metrics", metrics, "a list of metric names (dotted paths into a detector's report section)")
    ev = data.get("evaluate") or {}
    ev_keys = {"calibrate_on", "max_calibration_frames", "pose_hold", "detector_params", "pose_average_m", "reference_bore_mm"}
    if not isinstance(ev, dict) or set(ev) - ev_keys:
        raise ConfigError(w, "evaluate", ev, f"a mapping with {', '.join(sorted(ev_keys))}")
    if not isinstance(ev.get("pose_hold", True), bool):
        raise ConfigError(w, "evaluate.pose_hold", ev["pose_hold"], "true or false")
    from .evaluate import MAX_CALIBRATION_FRAMES, check_detector_params

    try:
        params = check_detector_params(dets, ev.get("detector_params"), ev.get("pose_average_m", 0.0), ev.get("reference_bore_mm"))
    except ConfigError as exc:
        keys = ("detector_params", "pose_average_m", "reference_bore_mm")
        raise ConfigError(w, "evaluate." + " / ".join(keys), {k: ev.get(k) for k in keys}, str(exc)) from None
    # the effective options, so that they (not a default that may change) key the evaluation cache
    ev_in = ev
    ev = {"calibrate_on": ev.get("calibrate_on"), "max_calibration_frames": ev.get("max_calibration_frames", MAX_CALIBRATION_FRAMES),
          "pose_hold": ev.get("pose_hold", True)}
    # (only when given: the evaluations cached without them keep their keys)
    if params:
        ev["detector_params"] = params
    if ev_in.get("pose_average_m"):
        ev["pose_average_m"] = float(ev_in["pose_average_m"])
    if ev_in.get("reference_bore_mm") is not None:
        ev["reference_bore_mm"] = float(ev_in["reference_bore_mm"])
    sw = Sweep(base_cfg, str(path), mode, axes, tuple(seeds), tuple(dets), tuple(metrics), ev, workers=data.get("workers"))
    if mode == "minimum-count":
        c = data.get("count")
        if not isinstance(c, dict) or set(c) - {"key", "min", "max"} or not isinstance(c.get("key"), str):
            raise ConfigError(w, "count", c, "{key: ring_head.keep or ring_head.count, min: N, max: N}")
        lo, hi = c.get("min", 1), c.get("max")
        if not (isinstance(lo, int) and isinstance(hi, int) and 1 <= lo < hi):
            raise ConfigError(w, "count", c, "integers 1 <= min < max")
        m = data.get("metric")
        if not isinstance(m, str) or not m:
            raise ConfigError(w, "metric", m, "the metric to hold, e.g. diameter_error_mm.mean or per_kind.t_junction.recall")
        tol = data.get("tolerance")
        if isinstance(tol, bool) or not isinstance(tol, (int, float)) or not (tol >= 0 and math.isfinite(tol)):
            raise ConfigError(w, "tolerance", tol, "a finite number >= 0 in the metric's units")
        sw.count, sw.metric, sw.tolerance = dict(c, min=lo), m, float(tol)
        hib = data.get("higher_is_better")
        sw.higher_is_better = any(m.endswith(x) for x in HIGHER_IS_BETTER) if hib is None else bool(hib)
        if m not in sw.metrics:
            sw.metrics = tuple(sw.metrics) + (m,)
    return sw


def point_config(sw: Sweep, values: dict, seed: int) -> dict:
    from .config import set_dotted

    cfg = copy.deepcopy(sw.base)
    for k, v in values.items():
        cfg = set_dotted(cfg, k, v)
    return set_dotted(cfg, "seed", int(seed))


def grid_points(sw: Sweep) -> list:
    keys = list(sw.axes)
    if sw.mode == "zip":
        combos = list(zip(*[sw.axes[k] for k in keys]))
    else:
        combos = list(itertools.product(*[sw.axes[k] for k in keys]))
    return [dict(zip(keys, c)) for c in combos]


_VALID: dict = {}  # index key of a point's config -> its resolved-config hash, within this process


def index_key(cfg: dict) -> str:
    """The key of a config in the validation index: its sha256 together with the contents of the
    files it names (the network spec, preset files), so that an edited spec is prepared again and
    not served the hash of its old contents."""
    from .manifest import sha256
    from .paths import find_scene

    files = {}
    stack = [cfg]
    while stack:
        o = stack.pop()
        if isinstance(o, dict):
            stack.extend(o.values())
        elif isinstance(o, list):
            stack.extend(o)
        elif isinstance(o, str) and len(o) < 4096:
            p = Path(o) if o.endswith((".yaml", ".yml")) else None
            if p is None and o == cfg.get("network"):
                p = find_scene(o)
            if p is not None and p.is_file():
                import hashlib

                files[o] = hashlib.sha256(p.read_bytes()).hexdigest()
    return sha256({"config": cfg, "files": files}) if files else sha256(cfg)


def validate_point(sw: Sweep, idx: int, values: dict, seed: int, cache: Path | None = None) -> tuple:
    """(config, hash) of a point, or ConfigError naming the point and the field.

    A config validated before (in this process, or by an earlier sweep with the same ``cache``,
    which keeps an index of the configs it rendered) is not prepared again.
    """
    from .render import config_hash, prepare

    cfg = point_config(sw, values, seed)
    key = index_key(cfg)
    if key in _VALID:
        return cfg, _VALID[key]
    idx_file = None if cache is None else cache / "index" / f"{key}.txt"
    if idx_file is not None and idx_file.is_file():
        h = idx_file.read_text().strip()
        if len(h) == 64:
            _VALID[key] = h
            return cfg, h
    try:
        setup = prepare(cfg)
    except ConfigError as exc:
        raise ConfigError(f"sweep point {idx} {values} seed {seed}: {exc.where}", exc.field, exc.value, exc.allowed) from None
    except (TypeError, ValueError, KeyError) as exc:
        raise ConfigError(f"sweep point {idx} {values} seed {seed}", "config", type(exc).__name__, str(exc)[:200]) from None
    h = _VALID[key] = config_hash(setup)
    return cfg, h


def remember_valid(cache: Path, cfg: dict, h: str) -> None:
    """Record in the cache's index that ``cfg`` validated and resolves to ``h``."""
    from .io import write_text
    from .manifest import sha256

    write_text(cache / "index" / f"{index_key(cfg)}.txt", h + "\n")


def default_cache() -> Path:
    env = os.environ.get("PIPESCAN_CACHE")
    if env:
        return Path(env)
    xdg = os.environ.get("XDG_CACHE_HOME")
    return (Path(xdg) if xdg else Path.home() / ".cache") / "pipescan"


# ---------------------------------------------------------------------------------- one point
# (materials.py: beam-residual's footprint_wall reads a material's BRDF)
EVALUATION_CODE = ("detect/*.py", "presets/detect/*.yaml", "evaluate.py", "scoring.py", "visibility.py", "labels.py",
                   "dataset.py", "materials.py")
RENDER_CODE = ("render.py", "camera/*.py", "tof/*.py", "scene/*.py", "raycast.py", "materials.py", "trajectory.py",
               "ringhead.py", "frames.py", "io.py", "backend.py", "rng.py", "dataset.py", "manifest.py", "schema.py",
               "config.py", "presets/camera/*", "presets/tof/*")
_CODE_SHA: dict = {}


def _code_sha256(key: str, patterns, fresh: bool = False) -> str:
    """sha256 of the package files matching ``patterns`` (paths and contents; read once per process,
    or with ``fresh`` from the files as they are now)."""
    if fresh or key not in _CODE_SHA:
        import hashlib

        root = Path(__file__).resolve().parent
        h = hashlib.sha256()
        for pat in patterns:
            for p in sorted(root.glob(pat)):
                h.update(str(p.relative_to(root)).encode() + b"\0" + p.read_bytes() + b"\0")
        if fresh:
            return h.hexdigest()
        _CODE_SHA[key] = h.hexdigest()
    return _CODE_SHA[key]


def code_changed_since_start() -> list:
    """The code groups (``render``, ``evaluation``) whose files differ on disk from what this process
    hashed when it started work: a sweep that runs while pipescan is edited would otherwise mix
    module versions (a worker's detector imported before an edit, its preset read after) under a
    cache key that names neither."""
    changed = []
    if "render-files" in _CODE_SHA and _code_sha256("render-files", RENDER_CODE, fresh=True) != _CODE_SHA["render-files"]:
        changed.append("render")
    if "evaluation" in _CODE_SHA and _code_sha256("evaluation", EVALUATION_CODE, fresh=True) != _CODE_SHA["evaluation"]:
        changed.append("evaluation")
    return changed


def evaluation_code_sha256() -> str:
    """sha256 of the source and presets that decide an evaluation (the detectors, their presets, the
    scoring): an evaluation cached before any of them changed is not reused (read once per process)."""
    return _code_sha256("evaluation", EVALUATION_CODE)


def render_code_sha256() -> str:
    """sha256 of the source and presets that make a dataset from a config (scene, sensors, renderer,
    writer) and of the Mitsuba and Dr.Jit versions: a render cached before any of them changed is not
    reused. The config hash alone says what was asked for, not what code answered it."""
    if "render" not in _CODE_SHA:
        from importlib.metadata import PackageNotFoundError, version

        vers = []
        for pkg in ("mitsuba", "drjit"):
            try:
                vers.append(f"{pkg}=={version(pkg)}")
            except PackageNotFoundError:
                vers.append(f"{pkg}==none")
        _CODE_SHA["render"] = _code_sha256("render-files", RENDER_CODE) + ";" + ";".join(vers)
    return _CODE_SHA["render"]


def dataset_key(task: dict) -> str:
    """The cache folder name of a point's dataset: its config hash with the rendering code's."""
    from .manifest import sha256

    return sha256({"config": task["hash"], "render_code": render_code_sha256()})


def evaluation_key(task: dict) -> str:
    from .manifest import sha256

    return sha256({"hash": task["hash"], "dataset": dataset_key(task), "detectors": list(task["detectors"]),
                   "evaluate": task["evaluate"], "code": evaluation_code_sha256()})


def cached_point(task: dict) -> dict | None:
    """The result of a point whose render and evaluation are both cached (no worker needed)."""
    cache = Path(task["cache"])
    ep = cache / "evaluations" / f"{evaluation_key(task)}.json"
    ds = cache / "datasets" / dataset_key(task)
    if not ep.is_file():
        return None
    from .manifest import read_manifest

    man = read_manifest(ds)
    if not (man and man.get("status") == "complete" and man.get("config_sha256") == task["hash"]):
        return None
    try:
        rep = json.loads(ep.read_text())
    except (OSError, ValueError):
        return None
    return {"hash": task["hash"], "dataset": str(ds), "report": rep, "rendered": False, "evaluated": False,
            "render_s": 0.0, "evaluate_s": 0.0}


def run_point(task: dict) -> dict:
    """Render (unless cached) and evaluate (unless cached) one point; return its metrics.

    Runs in a worker process (local pool or Ray task). Pure function of the task: the same task gives
    the same result wherever it runs.
    """
    from .backend import ensure_llvm_path, select_variant

    # the code this worker runs, hashed before it imports any of it (checked again before caching)
    render_code_sha256()
    evaluation_code_sha256()
    ensure_llvm_path()  # before Dr.Jit's first import in this worker: never the system LLVM
    threads = task.get("threads")
    if threads:
        b = task["cfg"].get("backend") or {}
        select_variant(b.get("variant"), b.get("mode", "rgb"))
        import drjit as dr

        dr.set_thread_count(int(threads))
    from .evaluate import evaluate
    from .io import write_json
    from .lock import DatasetLock
    from .manifest import read_manifest
    from .render import prepare, run

    cache = Path(task["cache"])
    h = task["hash"]
    ds = cache / "datasets" / dataset_key(task)
    t0 = time.perf_counter()
    rendered = False
    man = read_manifest(ds)
    if not (man and man.get("status") == "complete" and man.get("config_sha256") == h):
        ds.mkdir(parents=True, exist_ok=True)
        with DatasetLock(ds):
            man = read_manifest(ds)
            if not (man and man.get("status") == "complete" and man.get("config_sha256") == h):
                setup = prepare(task["cfg"])
                resume = bool(man and man.get("config_sha256") == h)
                run(setup, ds, progress=False, overwrite=bool(man) and not resume, resume=resume, locked=True)
                rendered = True
    t1 = time.perf_counter()
    ep = cache / "evaluations" / f"{evaluation_key(task)}.json"
    if ep.is_file():
        rep = json.loads(ep.read_text())
        evaluated = False
    else:
        full = evaluate([ds], list(task["detectors"]), task["evaluate"].get("calibrate_on"),
                        task["evaluate"]["max_calibration_frames"], pose_hold=task["evaluate"].get("pose_hold", True),
                        detector_params=task["evaluate"].get("detector_params"), pose_average_m=task["evaluate"].get("pose_average_m", 0.0),
                        reference_bore_mm=task["evaluate"].get("reference_bore_mm"))
        rep = {name: {k: v for k, v in sec.items() if k not in ("frames_detail",)} for name, sec in full["detectors"].items()}
        changed = code_changed_since_start()
        if changed:
            raise RuntimeError(f"pipescan's {' and '.join(changed)} code changed on disk while this sweep ran: its "
                               "evaluations would mix code versions; nothing was cached for this point; rerun the sweep")
        write_json(ep, rep)
        rep = json.loads(ep.read_text())  # the same JSON round trip as a cached one
        evaluated = True
    return {"hash": h, "dataset": str(ds), "report": rep, "rendered": rendered, "evaluated": evaluated,
            "render_s": t1 - t0, "evaluate_s": time.perf_counter() - t1}


def metric_value(section: dict, name: str):
    """A dotted metric path in a detector's report section (None where absent)."""
    if "error" in section:
        return None
    x = section
    for part in name.split("."):
        if not isinstance(x, dict) or part not in x:
            return None
        x = x[part]
    if isinstance(x, bool):
        return float(x)
    return float(x) if isinstance(x, (int, float)) else None


# ---------------------------------------------------------------------------------- back ends
class LocalBackend:
    """A process pool sized to the machine (``spawn``: workers start Dr.Jit fresh), one Dr.Jit
    thread per worker so that the workers share the cores instead of fighting over them.

    The pool lives from the first :meth:`map` to :meth:`close` (or the end of a ``with`` block):
    a worker's start-up (Python, Mitsuba, Dr.Jit, the scene libraries: seconds of CPU) is paid once
    per sweep, not once per call; a minimum-count search calls :meth:`map` once per count. Workers
    start as tasks need them (at most ``workers``). A failed call closes the pool (as before, after
    the tasks already submitted have finished); the next call starts a fresh one."""

    def __init__(self, workers: int | None = None):
        self.workers = max(1, int(workers or os.cpu_count() or 1))
        self._pool = None

    def _executor(self):
        if self._pool is None:
            import multiprocessing as mp
            from concurrent.futures import ProcessPoolExecutor

            self._pool = ProcessPoolExecutor(self.workers, mp_context=mp.get_context("spawn"))
        return self._pool

    def close(self) -> None:
        """Stop the pool's workers (waiting for running tasks); a later :meth:`map` starts a new pool."""
        pool, self._pool = self._pool, None
        if pool is not None:
            pool.shutdown(wait=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def map(self, tasks: list, progress=None):
        from concurrent.futures import as_completed

        threads = 1 if self.workers > 1 else None
        for t in tasks:
            t.setdefault("threads", threads)
        if self.workers == 1:
            for i, t in enumerate(tasks):
                yield i, run_point(t)
            return
        pool = self._executor()
        try:
            futs = {pool.submit(run_point, t): i for i, t in enumerate(tasks)}
            for f in as_completed(futs):
                yield futs[f], f.result()
        except BaseException:  # a failed task, a broken pool or an abandoned call: as the old per-call pool did
            self.close()
            raise


class RayBackend:
    """Each point a Ray task (``max_retries``: a task whose worker dies runs again)."""

    def __init__(self, address: str | None = None, workers: int | None = None):
        try:
            import ray
        except ImportError:
            raise ConfigError("command line", "--backend", "ray", "Ray installed: pip install 'pipescan[ray]'") from None
        self.ray = ray
        if not ray.is_initialized():
            kw = {"address": address} if address else {"num_cpus": workers or os.cpu_count(), "include_dashboard": False}
            ray.init(ignore_reinit_error=True, log_to_driver=False, **kw)

    def map(self, tasks: list, progress=None):
        ray = self.ray

        @ray.remote(num_cpus=1, max_retries=3)
        def task(t):
            gpu = ray.get_gpu_ids()
            if gpu:  # a worker with a GPU renders with a CUDA variant
                t = dict(t, cfg=dict(t["cfg"], backend=dict(t["cfg"].get("backend") or {}, variant="cuda")))
            return run_point(t)

        for t in tasks:
            t.setdefault("threads", 1)
        refs = {task.remote(t): i for i, t in enumerate(tasks)}
        pending = list(refs)
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for r in done:
                yield refs[r], ray.get(r)


# ---------------------------------------------------------------------------------- the sweep
class SweepRunner:
    def __init__(self, sw: Sweep, out: Path, backend, cache: Path, progress: bool = True):
        self.sw, self.out, self.backend, self.cache, self.progress = sw, Path(out), backend, Path(cache), progress
        self.rows: list = []
        self.results: dict = {}  # (values json, seed) -> result
        self.n_rendered = 0

    def _key(self, values, seed):
        return json.dumps(values, sort_keys=True) + f"|{seed}"

    def evaluate_points(self, points: list) -> None:
        """Run the (values, seed) points not yet done, through the back end, with a progress bar."""
        todo, tasks = [], []
        for idx, values, seed in points:
            k = self._key(values, seed)
            if k in self.results:
                continue
            cfg, h = validate_point(self.sw, idx, values, seed, self.cache)
            todo.append((idx, values, seed))
            tasks.append({"cfg": cfg, "hash": h, "cache": str(self.cache), "detectors": list(self.sw.detectors),
                          "evaluate": dict(self.sw.evaluate)})
        if not tasks:
            return
        cached = {i: r for i, r in enumerate(cached_point(t) for t in tasks) if r is not None}
        bar = None
        if self.progress:
            from tqdm import tqdm

            bar = tqdm(total=len(tasks), desc="sweep points", unit="point", file=sys.stderr, disable=None)
        need = [i for i in range(len(tasks)) if i not in cached]
        done = list(cached.items())
        mapped = ((need[j], r) for j, r in self.backend.map([tasks[i] for i in need])) if need else iter(())
        for i, res in itertools.chain(done, mapped):
            idx, values, seed = todo[i]
            self.results[self._key(values, seed)] = res
            self.n_rendered += bool(res["rendered"])
            remember_valid(self.cache, tasks[i]["cfg"], res["hash"])
            for det in self.sw.detectors:
                sec = res["report"].get(det, {"error": "missing"})
                row = {"point": idx, "seed": seed, "detector": det, **values, "dataset": res["hash"][:16],
                       "status": "error" if "error" in sec else sec.get("status", "ok")}
                for m in self.sw.metrics:
                    row[m] = metric_value(sec, m)
                self.rows.append(row)
            if bar is not None:
                bar.update(1)
        if bar is not None:
            bar.close()

    def mean_metric(self, values, det, metric):
        vals = [r[metric] for r in self.rows if r["detector"] == det and all(r.get(k) == v for k, v in values.items())]
        vals = [v for v in vals if v is not None]
        return (sum(vals) / len(vals)) if vals else None

    def run(self) -> dict:
        sw = self.sw
        # validate every point of a grid or zip before anything renders
        if sw.mode in ("grid", "zip"):
            pts = [(i, v, s) for i, v in enumerate(grid_points(sw)) for s in sw.seeds]
            for i, v, s in pts:
                validate_point(sw, i, v, s, self.cache)
            self.evaluate_points(pts)
            return {}
        return self.minimum_count()

    def minimum_count(self) -> dict:
        sw = self.sw
        key, lo, hi = sw.count["key"], sw.count["min"], sw.count["max"]
        # every count that can be asked for must validate, before anything renders
        for n in (lo, hi):
            for s in sw.seeds:
                validate_point(sw, -1, {key: n}, s, self.cache)
        idx = {}

        def at(n):
            if n not in idx:
                idx[n] = len(idx)
            self.evaluate_points([(idx[n], {key: n}, s) for s in sw.seeds])

        at(hi)
        result = {}
        for det in sw.detectors:
            full = self.mean_metric({key: hi}, det, sw.metric)

            def ok(n, det=det, full=full):
                at(n)
                v = self.mean_metric({key: n}, det, sw.metric)
                if v is None or full is None:
                    return False
                return abs(v - full) <= sw.tolerance or ((v > full) if sw.higher_is_better else (v < full))

            good, bad, step = hi, None, 1
            while True:  # bracketing: counts below the full one at doubling distances
                n = max(lo, hi - step)
                if ok(n):
                    good = n
                    if n == lo:
                        break
                    step *= 2
                else:
                    bad = n
                    break
            while bad is not None and good - bad > 1:  # bisection between a failing and a passing count
                mid = (good + bad) // 2
                if ok(mid):
                    good = mid
                else:
                    bad = mid
            result[det] = {"minimum": good, "full_value": full, "value_at_minimum": self.mean_metric({key: good}, det, sw.metric),
                           "failing_below": bad, "evaluated": sorted(set(r[key] for r in self.rows if r["detector"] == det))}
        return result


# ---------------------------------------------------------------------------------- outputs
def write_outputs(runner: SweepRunner, search: dict, elapsed_s: float) -> Path:
    from .io import atomic_path, write_json, write_text

    out = runner.out
    out.mkdir(parents=True, exist_ok=True)
    rows = sorted(runner.rows, key=lambda r: (r["point"], r["seed"], r["detector"]))
    axes = list(runner.sw.axes) if runner.sw.mode != "minimum-count" else [runner.sw.count["key"]]
    cols = ["point", "seed", "detector", *axes, "status", "dataset", *runner.sw.metrics]
    import csv

    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.Table.from_pylist([{c: r.get(c) for c in cols} for r in rows])
    with atomic_path(out / "table.parquet") as tmp:
        pq.write_table(table, tmp)
    with atomic_path(out / "table.csv") as tmp, open(tmp, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=cols)
        w.writeheader()
        for r in rows:
            w.writerow({c: r.get(c) for c in cols})
    figs = cached_plots(runner, rows, axes, out)
    write_json(out / "sweep.json", {"sweep": runner.sw.source, "mode": runner.sw.mode, "axes": runner.sw.axes,
                                     "seeds": list(runner.sw.seeds), "detectors": list(runner.sw.detectors),
                                     "metrics": list(runner.sw.metrics), "minimum_count": search or None,
                                     "points": len({(r['point'], r['seed']) for r in rows}),
                                     "rendered_now": runner.n_rendered, "elapsed_s": elapsed_s})
    lines = [f"# Sweep: {Path(runner.sw.source).name}", "",
             f"Mode `{runner.sw.mode}`, seeds {list(runner.sw.seeds)}, detectors {', '.join(runner.sw.detectors)}; "
             f"{len(rows)} rows (point x seed x detector) in `table.parquet` / `table.csv`; "
             f"{runner.n_rendered} renders this run, {elapsed_s:.0f} s.", ""]
    if search:
        lines += ["## Minimum count", "", f"Count `{runner.sw.count['key']}` in {runner.sw.count['min']}..{runner.sw.count['max']}; "
                  f"metric `{runner.sw.metric}` within {runner.sw.tolerance:g} of the full ring's (mean over seeds).", "",
                  "| detector | minimum count | metric at full | at minimum | fails at | counts evaluated |", "|---|---|---|---|---|---|"]
        for det, r in search.items():
            f = lambda x: "-" if x is None else f"{x:.4g}"  # noqa: E731
            lines.append(f"| {det} | **{r['minimum']}** | {f(r['full_value'])} | {f(r['value_at_minimum'])} | "
                         f"{r['failing_below'] if r['failing_below'] is not None else '-'} | {', '.join(map(str, r['evaluated']))} |")
        lines.append("")
    lines += ["## Means over seeds", "", "| " + " | ".join([*axes, "detector", *runner.sw.metrics]) + " |",
              "|" + "---|" * (len(axes) + 1 + len(runner.sw.metrics))]
    groups = {}
    for r in rows:
        groups.setdefault((tuple(json.dumps(r.get(a)) for a in axes), r["detector"]), []).append(r)
    for (vals, det), rs in sorted(groups.items(), key=lambda kv: (kv[0][1], kv[0][0])):
        cells = []
        for m in runner.sw.metrics:
            v = [x[m] for x in rs if x[m] is not None]
            cells.append("-" if not v else (f"{sum(v) / len(v):.4g}" + (f" ± {_std(v):.2g}" if len(v) > 1 else "")))
        lines.append("| " + " | ".join([*[str(json.loads(v)) for v in vals], det, *cells]) + " |")
    lines.append("")
    for title, fn in figs:
        lines += [f"![{title}]({fn})", ""]
    write_text(out / "summary.md", "\n".join(lines) + "\n")
    return out / "summary.md"


def _std(v):
    m = sum(v) / len(v)
    return math.sqrt(sum((x - m) ** 2 for x in v) / (len(v) - 1))


def cached_plots(runner, rows, axes, out: Path) -> list:
    """:func:`plot_metrics`, kept in the cache by the table's content: a rerun whose table is the
    same copies the figures instead of drawing them again (drawing is most of a warm rerun)."""
    import shutil

    from .manifest import sha256

    key = sha256({"rows": rows, "axes": axes, "metrics": list(runner.sw.metrics), "seeds": list(runner.sw.seeds), "v": 1})
    kept = runner.cache / "plots" / key
    index = kept / "figures.json"
    if index.is_file():
        try:
            figs = [tuple(x) for x in json.loads(index.read_text())]
            for _t, fn in figs:
                shutil.copyfile(kept / fn, out / fn)
            return figs
        except (OSError, ValueError):
            pass
    figs = plot_metrics(runner, rows, axes, out)
    try:
        kept.mkdir(parents=True, exist_ok=True)
        for _t, fn in figs:
            shutil.copyfile(out / fn, kept / fn)
        from .io import write_text

        write_text(index, json.dumps(figs))
    except OSError:
        pass
    return figs


def plot_metrics(runner, rows, axes, out: Path) -> list:
    """One figure per metric, one panel per swept axis: the mean over seeds with ±1 std error bars
    and the min..max band, one line per detector (and per value of the other axes)."""
    from .report_plots import _plt

    plt = _plt()
    figs = []
    num_axes = [a for a in axes if len({r.get(a) for r in rows if isinstance(r.get(a), (int, float))}) >= 2]
    if not num_axes:
        return figs
    n_seeds = len(runner.sw.seeds)
    for m in runner.sw.metrics:
        fig, panels = plt.subplots(1, len(num_axes), figsize=(5.2 * len(num_axes), 3.4), squeeze=False)
        drawn = False
        for ax, a in zip(panels[0], num_axes):
            others = [o for o in axes if o != a]
            series = {}
            for r in rows:
                if r[m] is None or not isinstance(r.get(a), (int, float)):
                    continue
                key = (r["detector"], tuple((o, r.get(o)) for o in others))
                series.setdefault(key, {}).setdefault(r[a], []).append(r[m])
            for (det, oth), pts in sorted(series.items(), key=lambda kv: str(kv[0])):
                xs = sorted(pts)
                mean = [sum(pts[x]) / len(pts[x]) for x in xs]
                sd = [_std(pts[x]) if len(pts[x]) > 1 else 0.0 for x in xs]
                label = det + ("" if not oth else " " + ", ".join(f"{o.split('.')[-1]}={v}" for o, v in oth))
                ax.errorbar(xs, mean, yerr=sd, marker="o", capsize=3, label=label)
                ax.fill_between(xs, [min(pts[x]) for x in xs], [max(pts[x]) for x in xs], alpha=0.12)
                drawn = True
            ax.set_xlabel(a)
            ax.set_ylabel(m)
            if series:
                ax.legend(fontsize=7)
        fig.suptitle(f"{m}: mean ± std over {n_seeds} seed{'s' if n_seeds > 1 else ''} (band: min..max)", fontsize=9)
        fig.subplots_adjust(left=0.08 if len(num_axes) > 1 else 0.15, right=0.98, bottom=0.16, top=0.88, wspace=0.25)
        if drawn:
            fn = f"{m.replace('.', '_')}.png"
            fig.savefig(out / fn, dpi=80)
            figs.append((m, fn))
        plt.close(fig)
    return figs


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pipescan.sweep", description=__doc__.splitlines()[0])
    ap.add_argument("sweep", help="sweep file (YAML)")
    ap.add_argument("--out", default=None, help="output folder (default: out/sweeps/<sweep name>)")
    ap.add_argument("--backend", choices=("local", "ray"), default="local")
    ap.add_argument("--address", default=None, help="Ray cluster address (with --backend ray)")
    ap.add_argument("--workers", type=int, default=None, help="local processes (default: the CPU count)")
    ap.add_argument("--cache", default=None, help="render/evaluation cache (default $PIPESCAN_CACHE or ~/.cache/pipescan)")
    ap.add_argument("--quiet", action="store_true")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    t0 = time.perf_counter()
    try:
        sw = load_sweep(args.sweep)
        out = Path(args.out) if args.out else Path("out/sweeps") / Path(args.sweep).stem
        if args.workers is not None and args.workers < 1:
            raise ConfigError("command line", "--workers", args.workers, "an integer >= 1")
        if args.backend == "ray":
            backend = RayBackend(args.address, args.workers)
        else:
            if args.address:
                raise ConfigError("command line", "--address", args.address, "only with --backend ray")
            backend = LocalBackend(args.workers or sw.workers)
        runner = SweepRunner(sw, out, backend, Path(args.cache) if args.cache else default_cache(), not args.quiet)
        try:
            search = runner.run()  # every point validates before anything renders
        finally:
            if hasattr(backend, "close"):
                backend.close()
    except ConfigError as exc:
        print(f"error: invalid sweep: {exc}", file=sys.stderr)
        return 2
    page = write_outputs(runner, search, time.perf_counter() - t0)
    for det, r in (search or {}).items():
        print(f"{det}: minimum {runner.sw.count['key']} = {r['minimum']} (metric {r['value_at_minimum']} vs full {r['full_value']})")
    print(f"sweep: {len(runner.rows)} rows, {runner.n_rendered} renders, {time.perf_counter() - t0:.0f} s; see {page}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
