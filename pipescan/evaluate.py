"""``python -m pipescan.evaluate DATASET [DATASET ...] --detector NAME [...] --out REPORT``.

Scores detectors on a rendered dataset against what their sensor could see
(:mod:`pipescan.visibility`, :mod:`pipescan.scoring`) and writes ``REPORT/report.json`` with a
readable ``REPORT/report.md`` and its PNG plots (:mod:`pipescan.report_plots`).

Steps
-----
1. The dataset's config (``manifest.json`` or ``run.json``) gives the network, ring head and ToF
   preset; the network is rebuilt and each system's rays are cast at every frame's pose to find
   the feature each reaches, and the earliest frame each feature is reached in.
2. Calibration is explicit and recorded: ``--calibrate-on a:b`` (frame indices, Python slice
   style) or ``--calibrate-on OTHER_DATASET``. By default the first frames of the first straight
   stretch (before any ray of any system reaches a feature), at most ``--max-calibration-frames``
   (3), so that the rest of the stretch is scored too.
   Calibration frames from the evaluated dataset are not scored. A detector whose calibration
   fails is reported with its error in its own section; the others still run.
3. Each detector runs on every frame with data in path order (timed: ``frames_per_s``). Pose-aware
   detectors (``ring``, ``beam-residual``) hold the robot's pose from the last straight frame
   through features (:class:`~pipescan.detect.pose_hold.PoseHold`; ``--no-pose-hold`` judges every
   frame on its own; the report's ``pose_hold`` says which and how many frames were held). A
   :class:`~pipescan.detect.FeatureTracker` turns its labels into events, and the frames are
   scored (:func:`pipescan.scoring.score`).
4. Several datasets of one config with different seeds give ``repeatability``: the fraction of
   runs that reproduce the most common event sequence (the study: 9 of 10).

The report folder is built in a temporary folder beside ``--out`` and renamed into place when
complete, so a failed evaluation leaves no partial report. Exit status 2 with a one-line message
for bad input (unknown detector, empty or unreadable dataset, no frame with data anywhere).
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

import numpy as np

from .errors import ConfigError

log = logging.getLogger("pipescan.evaluate")

SYSTEM_OF = {"ring": "camera", "study-pattern": "camera", "beam-residual": "tof", "study-quadrant": "tof", "fusion": "fusion"}
DEFAULT_DETECTORS = ("ring", "study-pattern", "beam-residual", "study-quadrant")
MAX_CALIBRATION_FRAMES = 3  # of the first straight stretch; the rest of it is scored


def dataset_config(ds: Path) -> dict:
    """The resolved run config recorded in a dataset (``manifest.json``, else ``run.json``)."""
    for name in ("manifest.json", "run.json"):
        p = ds / name
        if p.is_file():
            try:
                cfg = json.loads(p.read_text()).get("config")
            except (OSError, ValueError):
                raise ConfigError(str(ds), name, str(p), "a readable pipescan manifest (JSON)") from None
            if isinstance(cfg, dict):
                return cfg
    raise ConfigError("evaluate", "DATASET", str(ds), "a folder written by python -m pipescan.render (manifest.json or run.json)")


class DatasetView:
    """One dataset's frames with the geometry needed to score them."""

    def __init__(self, path, allow_incomplete: bool = False):
        import warnings

        from .dataset import IncompleteRunWarning, MixedRunError, load_run

        self.path = Path(path)
        if not self.path.is_dir():
            raise ConfigError("evaluate", "DATASET", str(path), "an existing dataset folder")
        self.config = dataset_config(self.path)
        try:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always", IncompleteRunWarning)
                self.frames = load_run(self.path)
        except ConfigError:
            raise
        except MixedRunError as exc:
            raise ConfigError("evaluate", "DATASET", str(path), f"a dataset of one run ({exc})") from None
        except (OSError, ValueError, KeyError) as exc:
            raise ConfigError("evaluate", "DATASET", str(path), f"a readable dataset ({type(exc).__name__}: {exc})") from None
        incomplete = [w for w in caught if issubclass(w.category, IncompleteRunWarning)]
        if incomplete and not allow_incomplete:
            raise ConfigError("evaluate", "DATASET", str(path), "a complete run: resume it first "
                              "(python -m pipescan.render CONFIG --out DIR --resume) or pass --allow-incomplete "
                              f"({incomplete[0].message})")
        for w in caught:
            if not issubclass(w.category, IncompleteRunWarning):
                warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
        if incomplete:
            log.warning("%s", incomplete[0].message)
        if not self.frames:
            raise ConfigError("evaluate", "DATASET", str(path), "a dataset with at least one frame")
        self._net = None

    @property
    def network(self):
        if self._net is None:
            from .scene.network import load_network

            tol = self.config.get("chord_tol_mm")
            self._net = load_network(self.config["network"], None if tol is None else float(tol) / 1000)
        return self._net

    @property
    def ring(self):
        from .ringhead import RingHead

        return RingHead.from_dict(self.config.get("ring_head") or {})

    @property
    def tof_beam(self):
        t = self.config.get("tof")
        if not t:
            return None
        from .tof import load_preset

        t = dict(t)
        return load_preset(t.pop("preset", "vl53l4cd"), **t).beam

    def pose(self, f) -> np.ndarray:
        for x in (f.camera, f.tof):
            if x is not None and "T_world_from_robot" in x.meta:
                return np.asarray(x.meta["T_world_from_robot"], float)
        from .trajectory import TrajectoryConfig, robot_pose

        return robot_pose(self.network, f.s_m, TrajectoryConfig.from_dict(self.config.get("trajectory") or {}))


def has_data(f, system: str) -> bool:
    """Whether a frame has usable data for a system (camera in the pipe; any valid ToF beam)."""
    if system == "camera":
        return f.camera is not None and not bool(f.camera.meta.get("camera_outside_pipe", False))
    if system == "tof":
        return f.tof is not None and bool(np.any(np.asarray(f.tof.table["status"]).astype(str) == "valid"))
    return has_data(f, "camera") or has_data(f, "tof")


def visibility(view: DatasetView) -> dict:
    """Per system: the features reached in each frame and the wall-hit path position (None where
    the frame has no such sensor). All rays of a system are cast in one batch."""
    from .visibility import PathIndex, trajectory_reach

    out = {}
    recorded = True
    for system in ("camera", "tof"):
        col = []
        for f in view.frames:
            x = f.camera if system == "camera" else f.tof
            r = None if x is None else x.meta.get("reach")
            recorded &= x is None or isinstance(r, dict)
            col.append(r)
        out[system] = col
    if recorded:  # written by the renderer (pipescan.visibility), nothing to cast
        return out
    net, ring = view.network, view.ring
    path = PathIndex.cached(net)
    out = {}
    for system in ("camera", "tof"):
        idx = [k for k, f in enumerate(view.frames) if (f.camera if system == "camera" else f.tof) is not None]
        res = trajectory_reach(net, ring, [view.pose(view.frames[k]) for k in idx], system,
                               view.tof_beam if system == "tof" else None, path)
        col = [None] * len(view.frames)
        for k, r in zip(idx, res):
            col[k] = r
        out[system] = col
    return out


def frame_truths(view: DatasetView, vis: dict, system: str, skip: set) -> tuple:
    """(FrameTruth per frame, FeatureInfo per feature) for ``system`` (camera, tof or fusion)."""
    from .labels import label_for_feature
    from .scoring import FeatureInfo, FrameTruth, reportable_sides
    from .trajectory import pose_in_pipe

    net = view.network
    feats = net.features
    reached = []
    for k in range(len(view.frames)):
        rs = [vis[s][k] for s in (("camera", "tof") if system == "fusion" else (system,)) if vis[s][k] is not None]
        reached.append(sorted(set(i for r in rs for i in r["features"])))
    first = {}
    for f, r in zip(view.frames, reached):
        for i in r:
            first.setdefault(i, f.s_m)
    infos = [FeatureInfo(i, ft.kind, label_for_feature(ft.kind, ft.side[0] if ft.side else None),
                         reportable_sides(ft.side), ft.s_start, ft.s_end, first.get(i),
                         ft.info.get("angle_deg") if ft.kind == "elbow" else None) for i, ft in enumerate(feats)]
    truths = []
    for k, (f, r) in enumerate(zip(view.frames, reached)):
        fi = infos[r[0]] if r else None
        label = fi.label if fi else "straight"
        scored = k not in skip and label != "unknown"
        wall_s = [vis[s][k]["wall_s_m"] for s in (("camera", "tof") if system == "fusion" else (system,))
                  if vis[s][k] is not None and vis[s][k]["wall_s_m"] is not None]
        d_mm = net.bore_at(float(np.median(wall_s))) * 1e3 if wall_s else f.truth.get("diameter_m", np.nan) * 1e3
        sides = fi.sides if fi else ()
        if fi and fi.kind == "elbow":
            sides = ()
        pose = {}
        if label == "straight" and net.spec.segments[net.segment_at(f.s_m)].kind == "straight":
            # what the pose-aware detectors fit: the robot's offset and tilt against the pipe's axis
            off_m, tilt = pose_in_pipe(net, f.s_m, view.pose(f))
            pose = {"axis_offset_mm": (off_m[0] * 1e3, off_m[1] * 1e3), "axis_tilt_deg": tilt}
        truths.append(FrameTruth(f.index, f.s_m, label, sides, fi.index if fi else -1,
                                 no_data=not has_data(f, system), scored=scored, diameter_mm=d_mm, **pose))
    return truths, infos


def first_straight_stretch(view: DatasetView, vis: dict) -> list:
    """Indices of the frames before any sensor's ray reaches a feature (the pipe's open end included)."""
    idx = []
    for k in range(len(view.frames)):
        if any(vis[s][k] is not None and vis[s][k]["features"] for s in ("camera", "tof")):
            break
        idx.append(k)
    return idx


def calibration_frames(view: DatasetView, vis: dict, spec: str | None, max_frames: int):
    """(frames to calibrate on, indices of this dataset's frames used, description)."""
    if spec and Path(spec).is_dir():
        # its first straight stretch, as in the evaluated dataset (a frame whose rays reach the
        # pipe's open end, or a feature, is not a calibration frame)
        other = DatasetView(spec)
        first = first_straight_stretch(other, visibility(other))[:max_frames]
        if not first:
            raise ConfigError("evaluate", "--calibrate-on", spec, "a dataset that starts in straight pipe (its first frame already sees a feature)")
        return ([other.frames[k] for k in first], set(),
                f"dataset {spec} (its first straight stretch: frames {first[0]}..{first[-1]})")
    n = len(view.frames)
    if spec:
        try:
            a, b = (None if x == "" else int(x) for x in spec.split(":"))
        except ValueError:
            raise ConfigError("evaluate", "--calibrate-on", spec, "a:b frame indices (slice style) or a dataset folder") from None
        idx = list(range(n))[slice(a, b)]
        if not idx:
            raise ConfigError("evaluate", "--calibrate-on", spec, f"a non-empty range of the {n} frames")
        return [view.frames[i] for i in idx], set(idx), f"frames {spec}"
    idx = first_straight_stretch(view, vis)[:max_frames]
    return [view.frames[i] for i in idx], set(idx), f"the first straight stretch: frames {idx[0]}..{idx[-1]}" if idx else "none (no straight stretch before the first feature)"


def _sensor_input(f, system):
    if system == "fusion":
        return {"camera": f.camera if has_data(f, "camera") else None, "lidar": f.tof if has_data(f, "tof") else None}
    return f.camera if system == "camera" else f.tof


def evaluate_detector(name: str, view: DatasetView, vis: dict, cal, skip: set, cal_desc: str, pose_hold: bool = True,
                      params: dict | None = None, pose_average_m: float = 0.0, reference_bore_mm: float | None = None) -> dict:
    from .detect import FeatureTracker, make_detector
    from .detect.pose_hold import PoseHold
    from .scoring import score

    system = SYSTEM_OF.get(name)
    section = {"system": system, "calibration": {"on": cal_desc, "frames": len(cal)}, "params": dict(params or {})}
    truths, infos = frame_truths(view, vis, system, skip)
    if all(t.no_data for t in truths):
        # e.g. a camera detector on a ToF-only dataset: reported as no data, not as an error
        from .scoring import score

        section.update(score(truths, [None] * len(truths), infos))
        section.update({"status": "no data", "frames_per_s": None,
                        "note": f"no frame of this dataset has {system} data"})
        return section
    try:
        det = make_detector(name, **(params or {}))
        cal_in = [_sensor_input(f, system) for f in cal if has_data(f, system)]
        if not cal_in:
            raise ValueError(f"no calibration frame has {system} data")
        jig = jig_calibration(det, reference_bore_mm)
        det.calibrate(cal_in, **jig)
        if jig:
            section["calibration"].update(reference_bore_mm=reference_bore_mm, per_unit=bool(jig.get("per_unit")))
    except Exception as exc:  # one detector's failure is reported in its section; the others run
        section["error"] = f"calibration failed: {type(exc).__name__}: {exc}"
        return section
    dets, t_det = [], 0.0
    hold = PoseHold(det, average_m=pose_average_m) if pose_hold else None
    section["pose_hold"] = {"on": bool(hold and hold.enabled), "hold_m": hold.hold_m if hold else None, "frames_held": 0,
                            "average_m": pose_average_m if hold else None}
    judge = hold.detect if hold else (lambda x, s: det.detect(x))
    for f, t in zip(view.frames, truths):
        if t.no_data:
            dets.append(None)
            continue
        t0 = time.perf_counter()
        try:
            dets.append(judge(_sensor_input(f, system), f.s_m))
            section["pose_hold"]["frames_held"] += "pose_held_from_s_m" in (dets[-1].details or {})
        except ValueError as exc:
            section.setdefault("frame_errors", []).append({"frame": f.index, "error": str(exc)})
            dets.append(None)
        t_det += time.perf_counter() - t0
    tracker = FeatureTracker()
    done = [(d, f.s_m, view.pose(f)) for d, f in zip(dets, view.frames) if d is not None]
    events = tracker.track([d for d, *_ in done], [s for _, s, _ in done], [p for *_, p in done])
    section.update(score(truths, dets, infos, events))
    n_run = sum(d is not None for d in dets)
    section["frames_per_s"] = n_run / t_det if t_det > 0 else None
    section["detect_s"] = t_det
    section["frames_detail"] = [
        {"frame": t.index, "s_m": t.s_m, "truth": t.label, "truth_sides": list(t.sides), "feature": t.feature,
         "no_data": t.no_data, "scored": t.scored,
         "label": d.label if d else None, "sides": list(d.sides) if d else None,
         "diameter_mm": d.diameter_mm if d else None, "truth_diameter_mm": t.diameter_mm,
         "pose_held": bool(d and "pose_held_from_s_m" in (d.details or {}))}
        for t, d in zip(truths, dets)]
    return section


def jig_calibration(det, reference_bore_mm: float | None) -> dict:
    """The keyword arguments of ``det.calibrate`` for a jig of known bore: none where there is no
    bore or the detector cannot use one. With a bore every unit's own range offset is measured
    (``per_unit``): real units differ part to part (VL53L4CD 1.8 mm), and on one cone their first
    harmonic reads as a centred robot 0.5 mm off."""
    import inspect

    if reference_bore_mm is None:
        return {}
    takes = inspect.signature(det.calibrate).parameters
    if "reference_diameter_mm" not in takes:
        return {}
    return {"reference_diameter_mm": reference_bore_mm, **({"per_unit": True} if "per_unit" in takes else {})}


def check_detector_params(detectors, params: dict | None, pose_average_m: float = 0.0,
                          reference_bore_mm: float | None = None) -> dict:
    """``params`` ({detector: {field: value}}) checked by building each detector with them, before
    any work: an unknown detector or field, or a wrong value, is a ConfigError naming it."""
    from .detect import make_detector
    from .detect.pose_hold import HOLD_M

    params = dict(params or {})
    for name, p in params.items():
        if name not in detectors:
            raise ConfigError("evaluate", "--set", name, f"a detector being evaluated ({', '.join(detectors)})")
        if not isinstance(p, dict):
            raise ConfigError("evaluate", f"--set {name}", p, "a mapping of the detector's fields to values")
    for name in detectors:
        p = params.get(name) or {}
        try:
            make_detector(name, **p)
        except ConfigError:
            raise
        except (TypeError, ValueError) as exc:
            raise ConfigError("evaluate", f"--set {name}", p, f"values of the fields' types ({type(exc).__name__}: {exc})") from None
    if not (isinstance(pose_average_m, (int, float)) and not isinstance(pose_average_m, bool) and 0 <= pose_average_m <= HOLD_M):
        raise ConfigError("evaluate", "--pose-average-m", pose_average_m, f"a path length in metres, 0 (off) to {HOLD_M:g}")
    if reference_bore_mm is not None and not (isinstance(reference_bore_mm, (int, float)) and not isinstance(reference_bore_mm, bool)
                                              and 0 < reference_bore_mm < 2000):
        raise ConfigError("evaluate", "--reference-bore-mm", reference_bore_mm, "the calibration jig's bore in mm, 0 < D < 2000")
    return params


def render_quality(views) -> dict | None:
    """How the datasets' camera frames were rendered: ``mode`` ``converged`` (``render.spp: auto``,
    with the frames converged, the passes and the worst render/sensor noise ratios the frames
    recorded) or ``fixed`` (a number of samples: a preview whose noise nobody checked); None
    without a camera."""
    frames = [f.camera.meta for v in views for f in v.frames if f.camera is not None and f.camera.meta.get("spp") is not None]
    if not frames:
        return None
    conv = [m["convergence"] for m in frames if m.get("convergence")]
    est = sorted({str(m.get("estimator")) for m in frames})
    if not conv:
        return {"mode": "fixed", "frames": len(frames), "spp": sorted({int(m["spp"]) for m in frames}), "estimator": est}
    passes = [c["passes"] for c in conv]
    return {"mode": "converged", "frames": len(conv), "converged": sum(bool(c["converged"]) for c in conv),
            "target": max(c["target"] for c in conv), "passes_min": min(passes), "passes_median": float(np.median(passes)),
            "passes_max": max(passes), "worst_dots": max(c["dots"]["ratio"] for c in conv),
            "worst_background": max(c["background"]["ratio"] for c in conv), "estimator": est}


def evaluate(datasets, detectors, calibrate_on=None, max_calibration_frames: int = MAX_CALIBRATION_FRAMES,
             allow_incomplete: bool = False, pose_hold: bool = True, detector_params: dict | None = None,
             pose_average_m: float = 0.0, reference_bore_mm: float | None = None) -> dict:
    """Evaluate ``detectors`` on one or more datasets (several: seeds of one config).
    ``pose_hold``: pose-aware detectors hold the last straight frame's pose through features.
    ``detector_params``: {detector: {field: value}}, over each detector's preset (e.g.
    ``{"beam-residual": {"footprint_wall": "polished_steel"}}``). ``pose_average_m``: the held pose
    is also averaged over that much straight path behind each frame (``PoseHold(average_m=)``;
    0: each frame's own), which the centring score then measures. ``reference_bore_mm``: the
    calibration frames are of a jig of this known bore (mm): detectors that can use it
    (``beam-residual``: an absolute range offset per unit, on any head) calibrate against it."""
    from .detect import DETECTORS
    from .scoring import repeatability

    for name in detectors:
        if name not in DETECTORS or name not in SYSTEM_OF:
            raise ConfigError("evaluate", "--detector", name, f"one of {sorted(SYSTEM_OF)}")
    detector_params = check_detector_params(detectors, detector_params, pose_average_m, reference_bore_mm)
    views = [DatasetView(d, allow_incomplete) for d in datasets]
    t0 = time.perf_counter()
    runs = []
    for view in views:
        vis = visibility(view)
        cal, skip, desc = calibration_frames(view, vis, calibrate_on, max_calibration_frames)
        runs.append({name: evaluate_detector(name, view, vis, cal, skip, desc, pose_hold, detector_params.get(name), pose_average_m,
                                             reference_bore_mm) for name in detectors})
    report = {
        "schema": 1,
        "datasets": [str(v.path) for v in views],
        "network": views[0].network.summary(),
        "config": views[0].config,
        "scoring_rule": "truth = the first feature any of the sensor's rays reaches (else straight); "
                        "no-data and unscorable frames apart; sides without 'front'; diameter on straight-truth frames",
        "detectors": runs[0],
        "render_quality": render_quality(views),
        "evaluation_s": time.perf_counter() - t0,
    }
    if len(runs) > 1:
        report["repeatability"] = {
            name: repeatability([r[name].get("events", {}).get("sequence", []) for r in runs if "error" not in r[name]])
            for name in detectors}
        report["per_dataset"] = [{n: {k: r[n].get(k) for k in ("accuracy", "false_alarms_per_m", "diameter_error_mm", "centring", "error")}
                                  for n in detectors} for r in runs]
    return report


def write_report(report: dict, out: Path, plots: bool = True) -> Path:
    """Write ``report.json``, ``report.md`` and the plots into ``out``, all or nothing."""
    from .io import write_json

    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        figs = {}
        if plots:
            from .report_plots import evaluation_figures

            figs = evaluation_figures(report, tmp)
        write_json(tmp / "report.json", report)
        from .report_plots import evaluation_markdown

        (tmp / "report.md").write_text(evaluation_markdown(report, figs))
        os.chmod(tmp, 0o777 & ~_umask())
        if out.exists():
            if not (out / "report.json").is_file():
                raise ConfigError("evaluate", "--out", str(out), "a new folder or an earlier report folder (holding report.json)")
            shutil.rmtree(out)
        os.replace(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out


def _umask() -> int:
    m = os.umask(0)
    os.umask(m)
    return m


def parse_sets(items) -> dict:
    """``--set DETECTOR.FIELD=VALUE`` strings -> {detector: {field: value}} (VALUE read as YAML)."""
    import yaml

    out: dict = {}
    for item in items:
        key, eq, text = item.partition("=")
        name, dot, field = key.strip().partition(".")  # (detector names have no dot)
        if not (eq and dot and name and field):
            raise ConfigError("evaluate", "--set", item, "DETECTOR.FIELD=VALUE, e.g. beam-residual.footprint_wall=polished_steel")
        try:
            value = yaml.safe_load(text)
        except yaml.YAMLError:
            raise ConfigError("evaluate", "--set", item, "a VALUE in YAML") from None
        out.setdefault(name.strip(), {})[field.strip()] = value
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pipescan.evaluate", description=__doc__.splitlines()[0])
    ap.add_argument("datasets", nargs="+", help="dataset folder(s); several: the same config with different seeds")
    ap.add_argument("--detector", action="append", default=[], help=f"detector name (repeatable; default {', '.join(DEFAULT_DETECTORS)})")
    ap.add_argument("--out", default=None, help="report folder (default: DATASET/report)")
    ap.add_argument("--calibrate-on", default=None, help="a:b frame indices or a calibration dataset folder")
    ap.add_argument("--max-calibration-frames", type=int, default=MAX_CALIBRATION_FRAMES)
    ap.add_argument("--no-plots", action="store_true")
    ap.add_argument("--allow-incomplete", action="store_true", help="score an interrupted run's frames (warns)")
    ap.add_argument("--no-pose-hold", action="store_true", help="judge every frame on its own (no pose held from straight frames)")
    ap.add_argument("--set", action="append", default=[], metavar="DETECTOR.FIELD=VALUE",
                    help="a detector field over its preset (repeatable; VALUE in YAML), e.g. beam-residual.footprint_wall=polished_steel")
    ap.add_argument("--pose-average-m", type=float, default=0.0, metavar="M",
                    help="average the held pose over this much straight path behind each frame (0: off)")
    ap.add_argument("--reference-bore-mm", type=float, default=None, metavar="D",
                    help="the calibration frames are of a jig of this known bore: beam-residual calibrates its units' range offsets against it")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING)
    dets = args.detector or list(DEFAULT_DETECTORS)
    out = Path(args.out) if args.out else Path(args.datasets[0]) / "report"
    try:
        params = parse_sets(args.set)
        rep = evaluate(args.datasets, dets, args.calibrate_on, args.max_calibration_frames, args.allow_incomplete,
                       pose_hold=not args.no_pose_hold, detector_params=params, pose_average_m=args.pose_average_m,
                       reference_bore_mm=args.reference_bore_mm)
        write_report(rep, out, plots=not args.no_plots)
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    for name, sec in rep["detectors"].items():
        if "error" in sec:
            print(f"{name:16s} {sec['error']}")
            continue
        acc = sec["accuracy"]
        ev = sec.get("events", {})
        print(f"{name:16s} accuracy {acc if acc is None else f'{acc:.1%}'}  scored {sec['scored_frames']}  "
              f"no data {len(sec['no_data_frames'])}  events {ev.get('sequence')}  {sec['frames_per_s'] or 0:.0f} frames/s")
    print(f"report: {out / 'report.md'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
