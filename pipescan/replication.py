"""``python -m pipescan.replication [--quick] [--out DIR]``: the study replicated, one page.

Runs the sweeps ``examples/study_replication_*.yaml`` with :mod:`pipescan.sweep` (render cache in
``$PIPESCAN_CACHE``, local process pool) and writes ``DIR/replication.md`` (default ``docs/``)
with its plots in ``DIR/replication/``: one row per claim of the study (section, the study's
figure, pipescan's with its spread over seeds, agree/disagree, the physical reason), then the
same claims beyond the study (sensor presets, wall materials, the robot off centre, every feature
kind in every direction with fusion), and the modelling choices that decide them.

Every pipescan figure on the page is computed here from the sweeps' tables (``table.parquet``) and
their evaluation reports; the verdicts and the choice of reason are rules in
:mod:`pipescan.replication_claims`. The study's figures are quoted from the paper with their section.

``--quick`` applies ``examples/study_replication_quick.yaml`` (fewer frames, seeds and points, a
lower resolution; the page says so at its top); ``--overrides FILE`` applies another file of the
same form (the test uses a smaller one)::

    set: {camera.width: 320, trajectory.spacing_m: 0.1}   # every sweep whose base has the section
    sweeps:
      course: {seeds: [1, 2], set: {...}, axes: {sensor.preset: [ideal]}, count: {min: 8}}

Bad input (an unknown sweep or key, an axis not in the sweep, an empty list, a value the config
refuses) exits with status 2 before anything renders. The page and its plot folder are written
atomically (a failed run leaves the previous page).
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import shutil
import sys
import tempfile
import time
from pathlib import Path

from .errors import ConfigError

log = logging.getLogger("pipescan.replication")
REPO = Path(__file__).resolve().parent.parent
EXAMPLES = REPO / "examples"
SWEEPS = ("course", "presets", "camera_distance", "dots", "beams", "beam_counts", "tilt", "materials", "offcentre",
          "all_features")
QUICK = EXAMPLES / "study_replication_quick.yaml"
OVERRIDE_KEYS = {"set", "sweeps", "description"}
SWEEP_OVERRIDE_KEYS = {"seeds", "axes", "set", "count"}


def sweep_file(name: str) -> Path:
    return EXAMPLES / f"study_replication_{name}.yaml"


# ------------------------------------------------------------------------------ overrides
def read_overrides(path) -> dict:
    from .config import read_yaml

    data = read_yaml(Path(path), "replication overrides")
    where = f"replication overrides {path}"
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(where, "document", type(data).__name__, "a mapping with set and/or sweeps")
    for k in data:
        if k not in OVERRIDE_KEYS:
            raise ConfigError(where, k, data[k], f"one of {sorted(OVERRIDE_KEYS)}")
    if not isinstance(data.get("set") or {}, dict):
        raise ConfigError(where, "set", data.get("set"), "a mapping of dotted config keys to values")
    sweeps = data.get("sweeps") or {}
    if not isinstance(sweeps, dict):
        raise ConfigError(where, "sweeps", sweeps, f"a mapping from sweep names ({', '.join(SWEEPS)})")
    for name, ov in sweeps.items():
        if name not in SWEEPS:
            raise ConfigError(where, f"sweeps.{name}", ov, f"one of {', '.join(SWEEPS)}")
        if not isinstance(ov, dict):
            raise ConfigError(where, f"sweeps.{name}", ov, f"a mapping with {sorted(SWEEP_OVERRIDE_KEYS)}")
        for k in ov:
            if k not in SWEEP_OVERRIDE_KEYS:
                raise ConfigError(where, f"sweeps.{name}.{k}", ov[k], f"one of {sorted(SWEEP_OVERRIDE_KEYS)}")
    data["_source"] = str(path)
    return data


def _resolve_network(value, folder: Path):
    """A network axis value that is a spec path, made absolute relative to the sweep file."""
    if isinstance(value, str) and value.endswith((".yaml", ".yml")) and not Path(value).is_absolute():
        return str(folder / value)
    return value


def load_sweeps(overrides: dict | None) -> dict:
    """Load every sweep file and apply the overrides; ConfigError naming the sweep and field."""
    from .config import set_dotted
    from .sweep import load_sweep

    overrides = overrides or {}
    where = f"replication overrides {overrides.get('_source', '')}".strip()
    gset = overrides.get("set") or {}
    per = overrides.get("sweeps") or {}
    out = {}
    for name in SWEEPS:
        path = sweep_file(name)
        sw = load_sweep(path)
        for k, v in sw.axes.items():
            if k == "network":
                sw.axes[k] = [_resolve_network(x, path.parent) for x in v]
        ov = per.get(name) or {}
        for k, v in gset.items():
            # a global override only touches the sections a base has (no camera on a ToF-only run)
            if "." in str(k) and sw.base.get(str(k).split(".")[0]) is None:
                continue
            sw.base = set_dotted(sw.base, str(k), v)
        for k, v in (ov.get("set") or {}).items():
            sw.base = set_dotted(sw.base, str(k), v)
        if "seeds" in ov:
            s = ov["seeds"]
            if isinstance(s, dict) and isinstance(s.get("count"), int) and s["count"] >= 1:
                s = list(range(int(s.get("start", 0)), int(s.get("start", 0)) + s["count"]))
            if not (isinstance(s, list) and s and all(isinstance(x, int) and not isinstance(x, bool) and x >= 0 for x in s)):
                raise ConfigError(where, f"sweeps.{name}.seeds", s, "a non-empty list of integer seeds >= 0 or {count, start}")
            sw.seeds = tuple(s)
        for k, v in (ov.get("axes") or {}).items():
            if k not in sw.axes:
                raise ConfigError(where, f"sweeps.{name}.axes.{k}", v, f"an axis of {path.name}: {sorted(sw.axes)}")
            if not isinstance(v, list) or not v:
                raise ConfigError(where, f"sweeps.{name}.axes.{k}", v, "a non-empty list of values")
            sw.axes[k] = [_resolve_network(x, path.parent) for x in v] if k == "network" else v
        if sw.mode == "zip" and len({len(v) for v in sw.axes.values()}) > 1:
            raise ConfigError(where, f"sweeps.{name}.axes", {k: len(v) for k, v in sw.axes.items()}, "lists of one length (zip)")
        if "count" in ov:
            c = ov["count"]
            if sw.mode != "minimum-count" or not isinstance(c, dict) or set(c) - {"min", "max"}:
                raise ConfigError(where, f"sweeps.{name}.count", c, "{min, max} on a minimum-count sweep")
            new = dict(sw.count, **c)
            if not (isinstance(new["min"], int) and isinstance(new["max"], int) and 1 <= new["min"] < new["max"]):
                raise ConfigError(where, f"sweeps.{name}.count", c, "integers 1 <= min < max")
            sw.count = new
        out[name] = sw
    return out


# ------------------------------------------------------------------------------ running
class _Pool:
    """The sweep's local back end, sized to the tasks of each call: one task runs in this process
    (no worker start-up, which is most of a small point's time), more in a pool of processes. The
    pool is kept from call to call until :meth:`close` (its workers start once, not once per call;
    they start as tasks need them, so a call of 2 tasks starts at most 2)."""

    def __init__(self, workers: int):
        self.workers = max(1, workers)
        self._local = None

    def map(self, tasks, progress=None):
        from .sweep import LocalBackend

        if self.workers == 1 or len(tasks) <= 1:
            yield from LocalBackend(1).map(tasks, progress)
            return
        if self._local is None:
            self._local = LocalBackend(self.workers)
        yield from self._local.map(tasks, progress)

    def close(self) -> None:
        local, self._local = self._local, None
        if local is not None:
            local.close()


def run_sweeps(sweeps: dict, work: Path, cache: Path, workers: int, progress: bool) -> dict:
    """Run each sweep (validating all of them first); return name -> SweepResult."""
    from .sweep import SweepRunner, grid_points, validate_point, write_outputs

    pool = _Pool(workers)
    for name, sw in sweeps.items():  # every point of every sweep validates before anything renders
        try:
            if sw.mode == "minimum-count":
                for n in (sw.count["min"], sw.count["max"]):
                    for s in sw.seeds:
                        validate_point(sw, -1, {sw.count["key"]: n}, s, cache)
            else:
                for i, v in enumerate(grid_points(sw)):
                    for s in sw.seeds:
                        validate_point(sw, i, v, s, cache)
        except ConfigError as exc:
            raise ConfigError(f"sweep {name}: {exc.where}", exc.field, exc.value, exc.allowed) from None
    done = {}
    try:
        for name, sw in sweeps.items():
            t0 = time.perf_counter()
            runner = SweepRunner(sw, work / name, pool, cache, progress)
            search = runner.run()
            write_outputs(runner, search, time.perf_counter() - t0)
            done[name] = SweepResult(name, sw, runner, search, work / name, time.perf_counter() - t0)
            log.warning("replication: sweep %s: %d rows, %d renders, %.0f s", name, len(runner.rows), runner.n_rendered,
                        done[name].elapsed_s)
    finally:
        pool.close()
    return done


class SweepResult:
    """A finished sweep: its table (read back from table.parquet) and each point's report."""

    def __init__(self, name, sw, runner, search, out: Path, elapsed_s: float):
        import pyarrow.parquet as pq

        self.name, self.sw, self.search, self.out, self.elapsed_s = name, sw, search, out, elapsed_s
        self.rows = pq.read_table(out / "table.parquet").to_pylist()
        self.n_rendered = runner.n_rendered
        self.points = []  # (values, seed, result) with result["report"][detector] and result["dataset"]
        for key, res in runner.results.items():
            vals, seed = key.rsplit("|", 1)
            self.points.append((json.loads(vals), int(seed), res))
        self.points.sort(key=lambda p: (json.dumps(p[0], sort_keys=True), p[1]))

    def select(self, **values) -> list:
        """Points whose swept values include ``values`` (dotted keys with ``__`` for ``.``)."""
        want = {k.replace("__", "."): v for k, v in values.items()}
        return [p for p in self.points if all(p[0].get(k) == v for k, v in want.items())]


# ------------------------------------------------------------------------------ the Hough radius
def hough_radii(dataset, max_calibration_frames: int) -> list:
    """The study-pattern detector's Hough radius (px) on every scored straight-truth frame of a
    dataset, calibrated as :func:`pipescan.evaluate.evaluate` calibrates it: [(s_m, radius or None)]."""
    from .detect import make_detector
    from .evaluate import DatasetView, calibration_frames, frame_truths, has_data, visibility

    view = DatasetView(dataset)
    vis = visibility(view)
    cal, skip, _desc = calibration_frames(view, vis, None, max_calibration_frames)
    truths, _ = frame_truths(view, vis, "camera", skip)
    det = make_detector("study-pattern")
    det.calibrate([f.camera for f in cal if has_data(f, "camera")])
    out = []
    for f, t in zip(view.frames, truths):
        if t.scored and not t.no_data and t.label == "straight":
            d = det.detect(f.camera)
            r = d.details.get("radius_px")
            out.append((float(f.s_m), None if r is None else float(r)))
    return out


# ------------------------------------------------------------------------------ the page
def tree_modified(root: Path, excluded=()) -> bool | None:
    """Whether tracked files of the git checkout ``root`` differ from its commit, leaving out the
    paths in ``excluded`` (files or folders; those outside ``root`` are ignored). None: not a git
    checkout, or git failed."""
    import subprocess

    root = Path(root).resolve()
    pathspec = ["."]
    for own in excluded:
        try:
            pathspec.append(f":(exclude){Path(own).resolve().relative_to(root)}")
        except ValueError:  # outside the checkout: nothing to leave out
            pass
    try:
        return bool(subprocess.run(
            ["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no", "--", *pathspec],
            capture_output=True, text=True, timeout=10, check=True,
            env={**os.environ, "GIT_OPTIONAL_LOCKS": "0"}).stdout.strip())
    except (OSError, subprocess.SubprocessError):
        return None


def _commit(out: Path | None = None) -> str:
    """The commit the page comes from, "with local changes" where tracked files differ from it.

    The page's own outputs (``out/replication.md`` and ``out/replication/``) do not count: a second
    run in one checkout rewrites them, and that is not a change to the code that made them."""
    from .render import source_revision

    rev = source_revision()
    if not rev:
        return "unknown (not a git checkout)"
    modified = rev["modified"]
    if modified and out is not None:
        own = (Path(out) / "replication.md", Path(out) / "replication")
        narrowed = tree_modified(Path(__file__).resolve().parent.parent, own)
        modified = modified if narrowed is None else narrowed
    return rev["commit"][:12] + (" with local changes" if modified else "")


def write_page(results: dict, out: Path, mode: str, command: str, elapsed_s: float, workers: int) -> Path:
    """Build the plots in a temporary folder and the page, then move both into place."""
    from .io import write_text
    from .replication_claims import build_page

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    figs_final = out / "replication"
    tmp = Path(tempfile.mkdtemp(prefix=".replication.", dir=out))
    try:
        text = build_page(results, tmp, "replication", mode=mode, command=command, commit=_commit(out),
                          elapsed_s=elapsed_s, workers=workers)
        os.chmod(tmp, 0o755)
        old = None
        if figs_final.exists():
            old = out / f".replication.old.{os.getpid()}"
            os.replace(figs_final, old)
        os.replace(tmp, figs_final)
        if old is not None:
            shutil.rmtree(old, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    page = out / "replication.md"
    write_text(page, text)
    return page


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pipescan.replication", description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help=f"apply {QUICK.relative_to(REPO)} (few frames, seeds, low resolution)")
    ap.add_argument("--overrides", default=None, help="a file of overrides (the form of study_replication_quick.yaml)")
    ap.add_argument("--out", default=str(REPO / "docs"), help="where replication.md and replication/ go (default docs/)")
    ap.add_argument("--work", default=None, help="sweep outputs (default out/replication/<full|quick|custom>)")
    ap.add_argument("--cache", default=None, help="render/evaluation cache (default $PIPESCAN_CACHE or ~/.cache/pipescan)")
    ap.add_argument("--workers", type=int, default=None, help="local processes (default: the CPU count)")
    ap.add_argument("--quiet", action="store_true")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    t0 = time.perf_counter()
    try:
        if args.quick and args.overrides:
            raise ConfigError("command line", "--overrides", args.overrides, "either --quick or --overrides, not both")
        if args.workers is not None and args.workers < 1:
            raise ConfigError("command line", "--workers", args.workers, "an integer >= 1")
        ov_path = QUICK if args.quick else (Path(args.overrides) if args.overrides else None)
        mode = "quick" if args.quick else ("custom" if ov_path else "full")
        overrides = read_overrides(ov_path) if ov_path else None
        sweeps = load_sweeps(overrides)
        from .sweep import default_cache

        cache = Path(args.cache) if args.cache else default_cache()
        work = Path(args.work) if args.work else REPO / "out" / "replication" / mode
        workers = args.workers or os.cpu_count() or 1
        results = run_sweeps(sweeps, work, cache, workers, not args.quiet)
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    cmd = "python -m pipescan.replication" + (" --quick" if args.quick else "") + \
        (f" --overrides {args.overrides}" if args.overrides else "")
    page = write_page(results, Path(args.out), mode, cmd, time.perf_counter() - t0, workers)
    print(f"replication: {page} ({mode}, {time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
