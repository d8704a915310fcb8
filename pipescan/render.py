"""``python -m pipescan.render CONFIG --out DIR``: render a trajectory through a network.

For every frame along the robot's path it writes, into ``DIR/frames/``:

- ``cam_NNNNN.exr``: linear radiance (W m^-2 sr^-1, float32 R, G, B; R carries the laser band);
- ``cam_NNNNN.png``: the sensor image (EMVA 1288 model, 8 or 16 bit, linear DN);
- ``tof_NNNNN.npz``: the ToF range table, one row per beam (when ``tof`` is configured);
- ``frame_NNNNN.json``: metadata (intrinsics, poses, exposure, sensor preset, seeds) and the
  ground truth (segment, diameter, next and previous feature, per-beam truth);

and ``DIR/manifest.json`` (:mod:`pipescan.manifest`): how the run was made (the config as given and
resolved, its hash, run seed, versions, Mitsuba variant, LLVM path, network summary) and its status,
plus the tables ``DIR/frames.parquet`` and ``DIR/beams.parquet`` (:mod:`pipescan.tables`).
``--overwrite`` replaces only a pipescan dataset, ``--resume`` continues a killed run, and one
writer at a time holds the folder's lock (see docs/render.md). Sections of the config::

    network: study_course          # a name in scenes/ or a path to a spec
    seed: 1                        # the one run seed every random draw derives from
    backend: {variant: null, mode: rgb}
    trajectory: {spacing_m: 0.1, max_frames: 8}      # pipescan.trajectory.TrajectoryConfig
    ring_head: {count: 127, radius_m: 0.015, tilt_deg: 30}
    camera: {distance_behind_ring_m: 0.15, exposure_s: 0.033, ...}  # optics.CameraConfig; omit for none
    laser: {power_mW: 1, divergence_mrad: 1}         # pipescan.camera.lasers.LaserConfig
    led: {enabled: false}                            # pipescan.camera.lasers.LedRingConfig
    render: {spp: auto, noise_target: 0.333, max_passes: 128}  # converged (default); {spp: 1}: a preview
    sensor: {preset: imx477}                         # preset name or file, plus field overrides
    tof: {preset: vl53l4cd}                          # omit for no ToF ring
    limits: {max_pixels: 16777216, ...}              # resource caps (LIMITS), overridable

Exposure: ``camera.exposure_s`` is a number of seconds or ``auto``. With ``auto`` the run meters its
first frame (frame index 0, the first rendered) from its radiance before the sensor
(:func:`auto_exposure_for`, :func:`pipescan.camera.sensor.auto_exposure`: the mean charge of the
laser dot of rank ``camera.auto_exposure_clip_frac`` among the brightest, or with 0 of the brightest
pixel, reaches ``camera.auto_exposure_target`` of saturation, clamped to ``auto_exposure_min_s`` ..
``auto_exposure_max_s``) and exposes every frame for that one number: a pure function of scene,
config and seed. It is written to ``DIR/exposure.json`` (atomically, before frame 0's JSON) and to
the manifest's ``exposure``; ``--resume`` reads it back (bit for bit) instead of metering again, or,
when the file is gone but frame 0 is complete, meters frame 0's EXR again (the same float32
radiance). Frames record the number (``camera.exposure_s``, ``camera.sensor.exposure_s``), never
``auto``; the config hash keeps ``auto``. See docs/camera.md.

Quality: by default (``render.spp: auto``) each frame is rendered in passes until its Monte Carlo
noise is ``render.noise_target`` of the sensor's temporal noise in the dots and the background
(:mod:`pipescan.camera.converge`; the split estimator unless the run cannot use it); each frame
records its passes and noise (``camera.convergence``, ``frames.parquet``). A number of ``spp``
renders that many samples with no check: a preview.

Any key can be overridden on the command line: ``--set camera.distance_behind_ring_m=0.3``.
Per-frame seeds are derived from the run seed with ``numpy.random.SeedSequence`` (frame index as
key), so any frame can be re-rendered alone and gets the same noise.
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import math
import platform
import shutil
import sys
import time
from pathlib import Path

import numpy as np

from .config import apply_overrides, check_fields, check_keys, load_config, read_yaml
from .errors import ConfigError

SECTIONS = {"network", "chord_tol_mm", "seed", "backend", "trajectory", "ring_head", "camera", "laser", "led", "render",
            "sensor", "tof", "description", "limits"}
MAPPING_SECTIONS = ("backend", "trajectory", "ring_head", "camera", "laser", "led", "render", "sensor", "tof", "limits")
# Resource caps: refused above these unless the config's ``limits:`` section (or the environment
# variable PIPESCAN_LIMIT_<NAME>, e.g. PIPESCAN_LIMIT_MAX_PIXELS) raises them.
LIMITS = {
    "max_pixels": 4096 * 4096,      # camera width x height
    "min_chord_tol_mm": 0.001,      # finest tessellation tolerance
    "max_tof_bins": 65536,          # ToF histogram bins per beam
    "max_sub_rays": 4096,           # ToF sub-rays per beam
    "max_beams": 4096,              # emitters on the ring head
    "max_segments": 500,            # segments in a network spec
    "max_frames": 100_000,          # frames in one run
    "max_spp": 4096,                # camera samples per pixel
}
DEFAULT_RUN_SPP = "auto"  # render.spp: converged frames (pipescan.camera.converge); a number = that many samples, no check
AUTO_EXPOSURE_FIELDS = ("auto_exposure_target", "auto_exposure_min_s", "auto_exposure_max_s", "auto_exposure_clip_frac")
EXPOSURE_FILE = "exposure.json"  # the exposure a run with camera.exposure_s: auto chose
BYTES_PER_PIXEL = 64  # a rough peak: radiance, film, PSF and sensor buffers in float32/float64
log = logging.getLogger("pipescan.render")


def _dataclass(cls, d: dict | None, where: str):
    d = dict(d or {})
    check_fields(cls, d, where)
    return cls(**{k: (tuple(v) if isinstance(v, list) else v) for k, v in d.items()})


def resolve_limits(cfg: dict) -> dict:
    """The resource caps: :data:`LIMITS`, then ``PIPESCAN_LIMIT_<NAME>``, then the config's ``limits``."""
    import os

    lim = dict(LIMITS)
    given = cfg.get("limits") or {}
    check_keys("limits", given, LIMITS)
    for k in LIMITS:
        src, v = ("limits", given[k]) if k in given else ("environment", os.environ.get(f"PIPESCAN_LIMIT_{k.upper()}"))
        if v is None:
            continue
        if src == "environment":
            try:
                v = float(v) if k == "min_chord_tol_mm" else int(v)
            except ValueError:
                raise ConfigError("environment", f"PIPESCAN_LIMIT_{k.upper()}", v, "a number") from None
        ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and v > 0
        if k != "min_chord_tol_mm":
            ok = ok and isinstance(v, int)
        if not ok:
            raise ConfigError(src, k, v, "a positive integer" if k != "min_chord_tol_mm" else "a positive number of mm")
        lim[k] = v
    return lim


def _cap(where, field, value, limit_name, lim, extra=""):
    if value > lim[limit_name]:
        raise ConfigError(where, field, value, f"<= {lim[limit_name]} (limits.{limit_name}; raise it in the config's "
                          f"'limits' section or with PIPESCAN_LIMIT_{limit_name.upper()}){extra}")


def _yaml_file(where, field, value) -> Path | None:
    """A preset or spec given as a file path: only .yaml/.yml files are read, so that an error can
    never show another file's contents. None when ``value`` is a name, not a path."""
    s = str(value)
    p = Path(s)
    if p.suffix in (".yaml", ".yml"):
        return p
    if p.exists() or "/" in s:
        raise ConfigError(where, field, s, "a name or the path of a .yaml/.yml file (other files are never read)")
    return None


def _network(cfg: dict, tol_m, lim):
    """Load the network spec safely: a name in the scene search path or a .yaml path."""
    from .paths import find_scene
    from .scene.network import Network
    from .scene.spec import parse_spec

    name = cfg["network"]
    if not isinstance(name, str) or not name.strip():
        raise ConfigError("config", "network", name, "a network name from scenes/ or the path of a spec .yaml file")
    path = _yaml_file("config", "network", name)
    if path is None:
        path = find_scene(name)
        if path is None:
            from .paths import scene_names

            raise ConfigError("config", "path", name, f"a network name ({', '.join(scene_names())}) or a spec .yaml path")
    data = read_yaml(path, "network spec")
    if not isinstance(data, dict):
        raise ConfigError(f"network spec file {path}", "document", type(data).__name__, "a mapping at the top level")
    segs = data.get("segments")
    if isinstance(segs, list):
        _cap(f"network spec file {path}", "segments", len(segs), "max_segments", lim)
    spec = parse_spec(data, source=str(path))
    if tol_m is None:
        _cap_tol = spec.chord_tol_m * 1000
        if _cap_tol < lim["min_chord_tol_mm"]:
            raise ConfigError(f"network spec file {path}", "chord_tol_mm", _cap_tol, f">= {lim['min_chord_tol_mm']} mm (limits.min_chord_tol_mm)")
    return Network(spec, tol_m)


@dataclasses.dataclass
class RunSetup:
    """Everything built from a config, validated before anything is written."""

    cfg: dict
    network: object
    trajectory: object
    ring: object
    seed: int
    camera: object | None = None
    laser: object | None = None
    led: object | None = None
    render: dict | None = None
    sensor: object | None = None
    tof: object | None = None
    backend: tuple = (None, "rgb")


def default_estimator(cfg: dict) -> str:
    """The estimator a converged run (``render.spp: auto``) uses when the config names none: the
    split (pipescan.camera.direct; 30x ptracer's cost a sample, 50-1000x less variance on the shipped
    walls), except where it does not apply (a spectral variant, or the LED ring on): ptracer."""
    mode = (cfg.get("backend") or {}).get("mode", "rgb")
    led = (cfg.get("led") or {}).get("enabled", False)
    return "split" if mode in ("rgb", "mono") and led is not True else "ptracer"


def _spp_options(r: dict, lim: dict) -> None:
    """``render.spp``: an integer, or ``auto`` (pipescan.camera.converge: passes until the render
    noise is ``noise_target`` of the sensor's, at most ``max_passes``; both filled in, and refused
    with a fixed spp)."""
    from .camera.converge import DEFAULT_MAX_PASSES, DEFAULT_NOISE_TARGET, check_options

    if r["spp"] == "auto":
        r["noise_target"], r["max_passes"] = check_options(r.setdefault("noise_target", DEFAULT_NOISE_TARGET),
                                                           r.setdefault("max_passes", DEFAULT_MAX_PASSES))
        _cap("render", "max_passes", r["max_passes"], "max_spp", lim)
        return
    if isinstance(r["spp"], bool) or not isinstance(r["spp"], int) or r["spp"] < 1:
        raise ConfigError("render", "spp", r["spp"], "an integer >= 1, or 'auto' (passes until the render noise is below the sensor's)")
    _cap("render", "spp", r["spp"], "max_spp", lim)
    for key in ("noise_target", "max_passes"):
        if key in r:
            raise ConfigError("render", key, r[key], "set only with render.spp: auto")


def _split_options(r: dict, camera_model: str = "pinhole") -> None:
    """The split estimator's ``render`` keys, checked and filled in: ``glow_cache_px`` (``auto``, its
    default: one cache point every 1/20 of the image's width; 0 = none), ``glow_cache_paths``
    (pipescan.camera.glow_cache), ``ghost_spots``, ``glossy_paths`` (pipescan.camera.direct) and ``light_paths``
    (pipescan.camera.light_paths).
    With any other estimator they are refused."""
    from .camera.direct import DEFAULT_GHOST_SPOTS, DEFAULT_LIGHT_PATHS
    from .camera.glow_cache import DEFAULT_PATHS, check_paths

    keys = ("glow_cache_px", "glow_cache_paths", "ghost_spots", "glossy_paths", "light_paths")
    if r.get("estimator", "ptracer") != "split":
        for key in keys:
            if key in r:
                raise ConfigError("render", key, r[key], "set only with render.estimator: split")
        return
    px = r.setdefault("glow_cache_px", "auto")
    if px != "auto" and (isinstance(px, bool) or not isinstance(px, int) or px < 0):
        raise ConfigError("render", "glow_cache_px", px, "'auto', 0 (no cache) or the pixels between cache points (an integer >= 1)")
    check_paths(r.setdefault("glow_cache_paths", DEFAULT_PATHS))
    _int("render", "ghost_spots", r.setdefault("ghost_spots", DEFAULT_GHOST_SPOTS), 0)
    _int("render", "glossy_paths", r.setdefault("glossy_paths", 1), 1)
    # light paths need the pinhole's density of the first vertex: off by default with a thin lens
    lp = _int("render", "light_paths", r.setdefault("light_paths", DEFAULT_LIGHT_PATHS if camera_model == "pinhole" else 0), 0)
    if lp and camera_model != "pinhole":
        raise ConfigError("render", "light_paths", lp, f"0 with camera.model {camera_model!r} (the light paths' weights need the pinhole's direction density)")


def _int(where, field, v, lo):
    if isinstance(v, bool) or not isinstance(v, int) or v < lo:
        raise ConfigError(where, field, v, f"an integer >= {lo}")
    return v


def _backend(cfg: dict) -> tuple:
    from .backend import BACKENDS, MODES

    b = cfg.get("backend") or {}
    check_keys("backend", b, {"variant", "mode"})
    mode = b.get("mode", "rgb")
    if mode not in MODES:
        raise ConfigError("backend", "mode", mode, f"one of {MODES}")
    variant = b.get("variant")
    if variant is not None:
        from .backend import ensure_llvm_path

        ensure_llvm_path()  # before mitsuba imports drjit (the system LLVM aborts)
        import mitsuba

        if not isinstance(variant, str) or (variant not in BACKENDS and variant not in mitsuba.variants()):
            raise ConfigError("backend", "variant", variant, f"one of {BACKENDS} or a Mitsuba variant {mitsuba.variants()}")
    return variant, mode


def prepare(cfg: dict) -> RunSetup:
    """Validate a config completely and build its parts (no Mitsuba work yet).

    Everything that can be checked without rendering is checked here, so that a bad config never
    leaves output behind.
    """
    from .ringhead import RingHead
    from .trajectory import TrajectoryConfig, frames

    check_keys("config", cfg, SECTIONS)
    if "network" not in cfg:
        raise ConfigError("config", "network", None, "a network name from scenes/ or a spec path")
    for k in MAPPING_SECTIONS:
        if cfg.get(k) is not None and not isinstance(cfg[k], dict):
            raise ConfigError("config", k, cfg[k], f"a mapping of {k} settings (or omit it)")
    if not isinstance(cfg.get("description", ""), str):
        raise ConfigError("config", "description", cfg["description"], "a string")
    lim = resolve_limits(cfg)
    seed = _int("config", "seed", cfg.get("seed", 0), 0)
    variant, mode = _backend(cfg)
    tol = cfg.get("chord_tol_mm")
    if tol is not None and (isinstance(tol, bool) or not isinstance(tol, (int, float)) or not math.isfinite(tol)
                            or not 0 < tol <= 10):
        raise ConfigError("config", "chord_tol_mm", tol, "a tessellation tolerance 0 < tol <= 10 mm")
    if tol is not None and tol < lim["min_chord_tol_mm"]:
        raise ConfigError("config", "chord_tol_mm", tol, f">= {lim['min_chord_tol_mm']} mm (limits.min_chord_tol_mm; a finer "
                          "tessellation needs more memory than it is worth: raise the limit in the 'limits' section)")
    net = _network(cfg, None if tol is None else float(tol) / 1000, lim)
    check_fields(TrajectoryConfig, cfg.get("trajectory") or {}, "trajectory")
    traj = TrajectoryConfig.from_dict(cfg.get("trajectory") or {})
    if traj.start_m >= net.length:
        raise ConfigError("trajectory", "start_m", traj.start_m, f"< the path length {net.length:.3f} m of {net.name}")
    rh = cfg.get("ring_head") or {}
    check_fields(RingHead, rh, "ring_head")
    for k in ("count", "drop_every", "keep"):  # before the ring head allocates its emitters
        if isinstance(rh.get(k), int):
            _cap("ring_head", k, rh[k], "max_beams", lim)
    if len(rh.get("angles_deg") or ()) > lim["max_beams"]:
        raise ConfigError("ring_head", "angles_deg", f"{len(rh['angles_deg'])} angles", f"<= {lim['max_beams']} (limits.max_beams)")
    ring = RingHead.from_dict(rh)
    _cap("ring_head", "count", ring.count, "max_beams", lim)
    setup = RunSetup(cfg, net, traj, ring, seed)
    camera_parts = ("laser", "led", "render", "sensor")
    if cfg.get("camera") is None:
        for k in camera_parts:
            if cfg.get(k) is not None:
                raise ConfigError("config", k, cfg[k], "no such section without a 'camera' section (it configures the camera)")
    else:
        from .camera import lasers as L
        from .camera import optics as O
        from .camera.render import DEFAULT_MAX_DEPTH, ESTIMATORS, INTEGRATORS
        from .camera.sensor import load_sensor_preset

        r = {"spp": DEFAULT_RUN_SPP, "max_depth": DEFAULT_MAX_DEPTH, "integrator": "ptracer"} | dict(cfg.get("render") or {})
        if r["spp"] == "auto" and "estimator" not in r:  # converged by default: the split where it applies
            r["estimator"] = default_estimator(cfg)
        check_keys("render", r, {"spp", "max_depth", "integrator", "estimator", "glow_cache_px", "glow_cache_paths", "ghost_spots",
                                 "glossy_paths", "light_paths", "noise_target", "max_passes"})
        if r["integrator"] not in INTEGRATORS:
            raise ConfigError("render", "integrator", r["integrator"], f"one of {INTEGRATORS}")
        if r.get("estimator", "ptracer") not in ESTIMATORS:
            raise ConfigError("render", "estimator", r["estimator"], f"one of {ESTIMATORS}")
        _spp_options(r, lim)
        if isinstance(r["max_depth"], bool) or not isinstance(r["max_depth"], int) or not (r["max_depth"] == -1 or r["max_depth"] >= 2):
            raise ConfigError("render", "max_depth", r["max_depth"], "-1 (unbounded) or an integer >= 2")
        _split_options(r, (cfg.get("camera") or {}).get("model", "pinhole"))
        setup.render = r
        from .camera.sensor import SensorConfig

        s = dict(cfg.get("sensor") or {})
        preset = s.pop("preset", "imx477")
        if not isinstance(preset, str) or not preset:
            raise ConfigError("sensor", "preset", preset, "a sensor preset name or the path of a .yaml file")
        file_values = {}
        if (p := _yaml_file("sensor", "preset", preset)) is not None:
            # Read with pipescan's loader (binary, malformed or oversized files refused, naming only the
            # path; 1e-3 a number); its typed values then replace what the preset loader read.
            data = read_yaml(p, "sensor preset")
            if not isinstance(data, dict):
                raise ConfigError(f"sensor preset file {p}", "document", type(data).__name__, "a mapping")
            from .camera.sensor import _PRESET_META_KEYS

            file_values = {k: v for k, v in data.items() if k not in _PRESET_META_KEYS}
            check_fields(SensorConfig, file_values, f"sensor preset file {p}", finite=False)
        if "exposure_s" in s:
            raise ConfigError("sensor", "exposure_s", s["exposure_s"], "not set here: the exposure is camera.exposure_s")
        check_fields(SensorConfig, s, "sensor", finite=False)
        check_fields(O.CameraConfig, cfg["camera"], "camera")
        cam = dict(cfg["camera"])
        probe = _dataclass(O.CameraConfig, cam, "camera")  # exposure_s and the auto-exposure limits, before the sensor
        # With exposure_s: auto the sensor holds the longest allowed exposure until the run has metered
        # its first frame (run()); its resolved config records "auto" (resolved_config).
        exposure = probe.auto_exposure_max_s if probe.auto_exposure else float(probe.exposure_s)
        w_px, h_px = cam.get("width", O.CameraConfig.width), cam.get("height", O.CameraConfig.height)
        if w_px * h_px > lim["max_pixels"]:
            gb = w_px * h_px * BYTES_PER_PIXEL / 1e9
            raise ConfigError("camera", "width x height", f"{w_px} x {h_px}",
                              f"at most {lim['max_pixels']} pixels (limits.max_pixels; this image would need roughly "
                              f"{gb:.1f} GB of memory: raise the limit in the config's 'limits' section or with "
                              "PIPESCAN_LIMIT_MAX_PIXELS)")
        sensor = load_sensor_preset(preset, **(file_values | s | {"exposure_s": exposure}))
        # One pixel for optics and sensor: the image's pixel is the sensor preset's pixel, so the
        # sensor's width follows from its pitch unless the config gives one that agrees.
        width_px = cam.get("width", O.CameraConfig.width)
        implied_mm = sensor.pixel_pitch_m * 1e3 * (width_px if isinstance(width_px, int) else 0)
        if "sensor_width_mm" in cam and abs(cam["sensor_width_mm"] - implied_mm) > 1e-6 * max(implied_mm, 1e-9):
            raise ConfigError("camera", "sensor_width_mm", cam["sensor_width_mm"],
                              f"{implied_mm:.4g} mm (= width x the {preset} pixel pitch {sensor.pixel_pitch_m * 1e6:g} um), or omit it")
        if isinstance(width_px, int) and width_px > 0:
            cam["sensor_width_mm"] = implied_mm
        setup.camera = _dataclass(O.CameraConfig, cam, "camera")
        setup.laser = _dataclass(L.LaserConfig, cfg.get("laser"), "laser")
        setup.led = _dataclass(L.LedRingConfig, cfg.get("led"), "led")
        setup.sensor = sensor
        channels = 1 if mode == "mono" else 3
        if channels == 1 and (sensor.bayer or len(sensor.qe) == 3):
            raise ConfigError("sensor", "preset", preset, "a monochrome sensor (no Bayer mosaic, one QE) in mono mode")
    if cfg.get("tof") is not None:
        from .tof import load_preset

        if mode == "spectral":
            raise ConfigError("backend", "mode", mode, "'rgb' or 'mono' with a ToF ring (its BSDF evaluation is RGB/mono)")
        from .tof.presets import ToFPreset

        t = dict(cfg["tof"])
        tp = t.pop("preset", "vl53l4cd")
        if not isinstance(tp, str) or not tp:
            raise ConfigError("tof", "preset", tp, "a ToF preset name or the path of a .yaml file")
        if (p := _yaml_file("tof", "preset", tp)) is not None:
            # Read with pipescan's loader (binary, malformed or oversized files refused, naming only the
            # path; 1e-3 a number) and built from that.
            from .tof.presets import from_dict as tof_from_dict

            data = read_yaml(p, "tof preset")
            if isinstance(data, dict):
                check_fields(ToFPreset, {k: v for k, v in data.items() if k != "preset"}, f"tof preset file {p}", finite=False)
        check_fields(ToFPreset, t, "tof", finite=False)
        try:
            if p is not None:
                tp = tof_from_dict(data, where=f"tof preset file {p}")
            setup.tof = load_preset(tp, **t)
        except ConfigError:
            raise
        except (TypeError, ValueError, KeyError, AttributeError) as exc:
            where = f"tof preset file {p}" if p is not None else "tof"
            raise ConfigError(where, "preset", tp, f"a valid ToF preset ({type(exc).__name__} while reading it)") from None
        beam, wf = getattr(setup.tof, "beam", None), getattr(setup.tof, "waveform", None)
        if beam is not None:
            _cap("tof", "beam.sub_rays", beam.sub_rays, "max_sub_rays", lim)
        if wf is not None and not setup.tof.exact:
            mb = ring.count * wf.n_bins * 8 * 4 / 1e6
            _cap("tof", "waveform.n_bins", wf.n_bins, "max_tof_bins", lim,
                 f"; the histograms of {ring.count} beams would need roughly {mb:.0f} MB")
    if setup.camera is None and setup.tof is None:
        raise ConfigError("config", "camera/tof", None, "at least one sensory system: a 'camera' or a 'tof' section")
    from .trajectory import frame_count

    n_frames = frame_count(net, traj)
    if n_frames == 0:
        raise ConfigError("trajectory", "start_m", traj.start_m, "a trajectory with at least one frame")
    if n_frames > lim["max_frames"]:
        raise ConfigError("trajectory", "frames", f"more than {lim['max_frames']}",
                          f"<= {lim['max_frames']} frames (limits.max_frames; set trajectory.max_frames or raise the limit)")
    from .trajectory import check_placement

    check_placement(net, traj, ring)  # the robot and every emitter inside the bore, at every frame
    setup.backend = (variant, mode)
    return setup


def source_revision() -> dict | None:
    """The git commit of the pipescan source tree and whether it had local changes, when the
    package runs from a git checkout (an editable install); None otherwise."""
    import os
    import subprocess

    root = Path(__file__).resolve().parent.parent
    try:
        head = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True,
                              text=True, timeout=10, check=True).stdout.strip()
        # GIT_OPTIONAL_LOCKS=0: status only reads, never takes the checkout's index.lock (parallel
        # renders, or one killed mid-call, left a stale lock that blocked the user's next commit)
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=10, check=True,
                               env={**os.environ, "GIT_OPTIONAL_LOCKS": "0"}).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return {"commit": head, "modified": bool(dirty)}


def _dist_versions(*names) -> dict:
    """Installed versions of distributions by name (None where one is not installed)."""
    from importlib import metadata

    out = {}
    for n in names:
        try:
            out[n] = metadata.version(n)
        except metadata.PackageNotFoundError:
            out[n] = None
    return out


def run_info(setup: RunSetup) -> dict:
    from . import __version__, backend

    info = backend._ACTIVE  # chosen by run(); never re-select here (that could change the mode)
    import cv2
    import drjit
    import manifold3d
    import mitsuba
    import scipy
    import trimesh

    return {
        "pipescan": __version__,
        "pipescan_source": source_revision(),
        "config": setup.cfg,
        "seed": setup.seed,
        "backend": info.as_dict(),
        "versions": {"python": platform.python_version(), "numpy": np.__version__, "scipy": scipy.__version__,
                     "mitsuba": mitsuba.__version__,
                     "drjit": drjit.__version__, "opencv": cv2.__version__, "trimesh": trimesh.__version__,
                     "manifold3d": getattr(manifold3d, "__version__", None) or _dist_versions("manifold3d")["manifold3d"]} | _dist_versions(
                         "pyarrow", "PyYAML", "OpenEXR", "scikit-image", "tqdm", "threadpoolctl", "karellen-llvm-core"),
        "machine": {"platform": platform.platform(), "processor": platform.processor() or platform.machine()},
        "network": setup.network.summary(),
        "command": sys.argv,
    }


def _file_sha256(path) -> str | None:
    import hashlib

    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except (OSError, TypeError):
        return None


def resolved_config(setup: RunSetup) -> dict:
    """What the config resolved to: every part with its defaults, the presets' values, the network."""
    def d(x):
        return None if x is None else dataclasses.asdict(x)

    camera, sensor = d(setup.camera), d(setup.sensor)
    if camera is not None and setup.camera.auto_exposure:
        sensor["exposure_s"] = "auto"  # chosen by the run (exposure.json), not by the config
    elif camera is not None:  # a fixed exposure: the hash of a config that predates auto exposure is unchanged
        for k in AUTO_EXPOSURE_FIELDS:
            camera.pop(k)
    return {
        "network": setup.network.summary() | {"chord_tol_m": setup.network.chord_tol_m, "source": setup.network.spec.source,
                                              "spec_sha256": _file_sha256(setup.network.spec.source)},
        "trajectory": d(setup.trajectory), "ring_head": d(setup.ring), "camera": camera,
        "laser": d(setup.laser), "led": d(setup.led), "render": setup.render, "sensor": sensor,
        "tof": None if setup.tof is None else setup.tof.as_dict(),
        "backend": {"variant": setup.backend[0], "mode": setup.backend[1]},
        "seed": setup.seed,
    }


def config_hash(setup: RunSetup) -> str:
    """sha256 of the canonical JSON of the config as given and as resolved: equal hashes, equal runs."""
    from .manifest import sha256

    return sha256({"config": setup.cfg, "resolved": resolved_config(setup)})


def manifest_for(setup: RunSetup, n_frames: int, frame_list) -> dict:
    """A new manifest (status ``running``) for a run of ``n_frames`` frames."""
    from . import manifest as M

    info = run_info(setup)
    return {"format": M.FORMAT, "schema_version": M.SCHEMA_VERSION, "status": "running",
            "created": M.now(), "expected_frames": n_frames, "frames_done": 0,
            "frames": [[k, s] for k, s, *_ in frame_list],
            "config_sha256": config_hash(setup), "resolved": resolved_config(setup), **info}


def frame_complete(setup: RunSetup, fdir: Path, k: int, chash: str) -> bool:
    """Whether frame ``k`` is whole: its JSON (written last) names this config, and its files exist."""
    import json

    try:
        meta = json.loads((fdir / f"frame_{k:05d}.json").read_text())
    except (OSError, ValueError):
        return False
    if not isinstance(meta, dict) or meta.get("config_sha256") != chash or meta.get("frame") != k:
        return False
    need = ([f"cam_{k:05d}.exr", f"cam_{k:05d}.png"] if setup.camera is not None else []) + (
        [f"tof_{k:05d}.npz"] if setup.tof is not None else [])
    return all((fdir / n).is_file() for n in need)


def clear_dataset(out: Path) -> None:
    """Delete everything in a dataset folder but its lock file (see :func:`check_out` for when)."""
    from .manifest import LOCK, MANIFEST

    # The manifest goes last: a clear cut short by a kill still leaves a folder marked as a dataset,
    # which the next --overwrite may clear.
    for p in sorted(out.iterdir(), key=lambda p: p.name == MANIFEST):
        if p.name == LOCK:
            continue
        if p.is_dir() and not p.is_symlink():
            shutil.rmtree(p)
        else:
            p.unlink()


def check_out(out_arg: str, config_path, overwrite: bool, resume: bool) -> Path:
    """Check ``--out`` before anything is written; return it resolved.

    A new or empty folder is always fine. A folder with files needs ``--resume`` (and a manifest)
    or ``--overwrite``, and ``--overwrite`` deletes only a pipescan dataset (its manifest), never the
    current folder, the config's folder, the home folder or a folder above any of them.
    """
    import os

    from .manifest import LOCK, is_dataset, read_manifest

    if not isinstance(out_arg, str) or not out_arg.strip():
        raise ConfigError("command line", "--out", out_arg, "a folder path (an empty path is refused)")
    o = Path(out_arg).expanduser().resolve()
    if o.exists() and not o.is_dir():
        raise ConfigError("command line", "--out", out_arg, "a folder (this path is a file)")
    probe = o
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir() or not os.access(probe, os.W_OK | os.X_OK):
        raise ConfigError("command line", "--out", out_arg, f"a folder you may write ({probe} is not writable)")
    entries = [p for p in o.iterdir() if p.name != LOCK] if o.is_dir() else []
    if not entries:
        return o
    if resume:
        if read_manifest(o) is None:
            raise ConfigError("command line", "--out", out_arg, "with --resume, a folder holding a pipescan dataset "
                              "(manifest.json)")
        return o
    if not overwrite:
        raise ConfigError("command line", "--out", out_arg, "a new or empty folder (or pass --overwrite to replace a "
                          "pipescan dataset, or --resume to continue one), so that frames of an earlier run are "
                          "never mixed with this one")
    protected = {"the current folder": Path.cwd().resolve(), "the home folder": Path.home().resolve(),
                 "the config's folder": Path(config_path).expanduser().resolve().parent}
    for what, p in protected.items():
        if o == p or o in p.parents:
            raise ConfigError("command line", "--out", out_arg, f"with --overwrite, a folder other than {what} or a "
                              "folder above it (nothing was deleted)")
    if not is_dataset(o):
        raise ConfigError("command line", "--out", out_arg, "with --overwrite, a folder holding a pipescan dataset "
                          "(manifest.json); this one holds other files, so nothing was deleted: remove them "
                          "yourself or choose another --out")
    return o


def _sensor_wavelengths(setup: RunSetup):
    """Wavelength per channel for the photon count: the laser's in R; with the LED ring on, the
    centres of the sRGB G and B bands (540, 465 nm) for its white light."""
    lam = setup.laser.wavelength_nm * 1e-9
    if setup.sensor.bayer or len(setup.sensor.qe) == 3:
        return np.array([lam, 540e-9, 465e-9])
    return lam


def build_sensors(setup: RunSetup):
    """The camera renderer and the ToF simulator of a run (None where not configured); the Mitsuba
    variant must be selected (``backend.select_variant(*setup.backend)``)."""
    net = setup.network
    renderer = tof_sim = None
    if setup.camera is not None:
        from .camera.render import DotRingRenderer
        from .scene.export import mitsuba_shapes

        mode = setup.backend[1]
        shapes = mitsuba_shapes(net, "rgb_laser" if mode == "rgb" else mode, setup.laser.wavelength_nm)
        # spp auto: the renderer draws one sample a pass; the frame loop runs the passes (render_converged)
        opts = {k: v for k, v in setup.render.items() if k not in ("noise_target", "max_passes")}
        renderer = DotRingRenderer(shapes, setup.ring, setup.laser, setup.camera, led=setup.led,
                                   **(opts | ({"spp": 1} if opts["spp"] == "auto" else {})))
    if setup.tof is not None:
        import mitsuba as mi

        from .scene.export import mitsuba_shapes
        from .tof import ToFSimulator

        def truth(o, d):
            r = net.raycaster.cast(o, d)
            return {"true_range_m": r["range_m"], "hit_kind": r["hit_kind"], "incidence_deg": r["incidence_deg"]}

        # Its own scene: the ToF ring needs the geometry and BSDFs, not the camera and emitters.
        # The walls as the ToF sees them: every material at the ToF laser's wavelength (940 nm for ST).
        shapes = mitsuba_shapes(net, "mono", setup.tof.optics.wavelength_m * 1e9)
        tof_sim = ToFSimulator(mi.load_dict({"type": "scene", **shapes}), setup.ring, setup.tof, truth_fn=truth)
    return renderer, tof_sim


def run(setup: RunSetup, out: Path, progress=True, overwrite=False, resume=False, locked=False) -> dict:
    """Render every frame of the trajectory into ``out``; return timing figures.

    ``overwrite`` clears the folder once the scene has loaded (the CLI checks first that it holds a
    dataset: :func:`check_out`); ``resume`` keeps the frames that are complete and renders the rest.
    ``run`` takes the dataset's lock (:class:`pipescan.lock.DatasetLock`) itself unless the caller
    holds it (``locked=True``), so a second writer fails with :class:`pipescan.lock.DatasetLocked`.
    """
    if not locked:
        from .lock import DatasetLock

        Path(out).mkdir(parents=True, exist_ok=True)
        with DatasetLock(out):
            return run(setup, Path(out), progress, overwrite, resume, locked=True)
    out = Path(out)
    from . import backend
    from .io import write_json
    from .manifest import write_manifest
    from .trajectory import frames

    backend.select_variant(*setup.backend)
    net = setup.network
    t0 = time.perf_counter()
    renderer, tof_sim = build_sensors(setup)
    t_load = time.perf_counter() - t0
    # Only now, with the whole config validated and the scene loaded, is anything deleted or written.
    out.mkdir(parents=True, exist_ok=True)
    if overwrite:
        clear_dataset(out)
    fdir = out / "frames"
    frame_list = list(frames(net, setup.trajectory))
    chash = config_hash(setup)
    done = set()
    manifest = manifest_for(setup, len(frame_list), frame_list)
    if resume:
        from .io import remove_temp_files
        from .manifest import read_manifest

        gone = remove_temp_files(out) + remove_temp_files(fdir)
        if gone:
            log.info("removed %d temporary files of the interrupted run", len(gone))
        done = {k for k, *_ in frame_list if frame_complete(setup, fdir, k, chash)}
        old = read_manifest(out) or {}
        manifest["created"] = old.get("created", manifest["created"])
        manifest["resumed"] = old.get("resumed", 0) + 1
    meter = None
    if setup.camera is not None and setup.camera.auto_exposure:
        def meter(k, rad, source="render"):
            """Choose the run's exposure from frame ``k``'s radiance and record it before any frame uses it."""
            rec = {"mode": "auto", "frame": int(k), "source": source, "config_sha256": chash} | auto_exposure_for(setup, rad)
            write_json(out / EXPOSURE_FILE, rec)
            manifest["exposure"] = rec
            write_manifest(out, manifest)
            return rec["exposure_s"]

        k0 = frame_list[0][0]
        rec = read_exposure(out, chash) if resume else None
        if rec is None and k0 in done:  # frame 0 is on disk but its exposure is not: meter its EXR again
            rec = {"exposure_s": meter(k0, read_radiance(fdir / f"cam_{k0:05d}.exr"), source="exr")}
        if rec is not None:
            manifest["exposure"] = rec
            setup = with_exposure(setup, rec["exposure_s"])
            meter = None
    manifest["frames_done"] = len(done)
    write_manifest(out, manifest)
    fdir.mkdir(exist_ok=True)
    try:
        stats = _render_frames(setup, out, fdir, frame_list, done, chash, renderer, tof_sim, progress, meter)
        stats["load_s"] = t_load
        from .tables import write_tables

        write_tables(out)
        write_json(out / "timing.json", stats)
    except BaseException as exc:
        manifest.update(status="failed", error=f"{type(exc).__name__}: {exc}"[:1000],
                        frames_done=sum(frame_complete(setup, fdir, k, chash) for k, *_ in frame_list))
        write_manifest(out, manifest)
        raise
    manifest.update(status="complete", frames_done=len(frame_list))
    write_manifest(out, manifest)
    return stats


def _render_frames(setup, out, fdir, frame_list, done, chash, renderer, tof_sim, progress, meter=None) -> dict:
    from .io import WriteQueue

    with WriteQueue() as writes:  # leaving it waits for every write and raises the first failed one
        return _frame_loop(setup, fdir, frame_list, done, renderer, tof_sim, progress, chash, writes, meter)


def with_exposure(setup: RunSetup, exposure_s: float) -> RunSetup:
    """A copy of ``setup`` whose sensor exposes for ``exposure_s`` (the caller's setup is left as it
    is: its config hash, which names the dataset, still says ``auto``)."""
    return dataclasses.replace(setup, sensor=dataclasses.replace(setup.sensor, exposure_s=float(exposure_s)))


def _radiance_in(setup: RunSetup, rad):
    """The frame's radiance as the sensor model takes it: (H, W, 3) for a colour sensor, else (H, W)."""
    if setup.sensor.bayer or len(setup.sensor.qe) == 3:
        if rad.shape[-1] == 1:  # a spectral run's laser band: all in R, where an RGB render puts the laser
            rad = np.concatenate([rad, np.zeros_like(rad), np.zeros_like(rad)], axis=-1)
        return rad
    return rad[..., 0]


def auto_exposure_for(setup: RunSetup, rad) -> dict:
    """The exposure ``camera.exposure_s: auto`` chooses from a frame's radiance ``rad`` (H, W, C)
    (:func:`pipescan.camera.sensor.auto_exposure`, with the camera's target and limits and the
    firefly guard of its film, :func:`pipescan.camera.optics.peak_neighbour_ratio`). The radiance is
    taken as float32, as ``cam_NNNNN.exr`` stores it, so metering the EXR again gives the same number."""
    from .camera.optics import meter_exposure

    rad = np.asarray(rad, dtype=np.float32)
    spots = len(setup.ring.directions()) if setup.laser is not None else None  # one local maximum per laser dot
    return meter_exposure(setup.camera, _radiance_in(setup, rad), setup.sensor, _sensor_wavelengths(setup), spots)


def read_radiance(path) -> np.ndarray:
    """A ``cam_NNNNN.exr`` as the (H, W, C) float32 radiance the frame loop wrote (C = 1 or 3)."""
    from .io import read_exr

    ch = read_exr(path)
    if "RGB" in ch:  # OpenEXR hands R, G, B back as one (H, W, 3) layer
        return np.asarray(ch["RGB"], dtype=np.float32)
    names = [c for c in ("R", "G", "B") if c in ch]
    if not names:
        raise ValueError(f"{path}: no R, G, B or RGB channel (has {sorted(ch)})")
    return np.stack([np.asarray(ch[c], dtype=np.float32) for c in names], axis=-1)


def read_exposure(out: Path, chash: str) -> dict | None:
    """The exposure an auto-exposure run chose (``exposure.json``), or None when there is none for
    this config (missing, unreadable, another config's, or not a positive number)."""
    import json

    try:
        rec = json.loads((Path(out) / EXPOSURE_FILE).read_text())
    except (OSError, ValueError):
        return None
    t = rec.get("exposure_s") if isinstance(rec, dict) else None
    if not isinstance(rec, dict) or rec.get("config_sha256") != chash or isinstance(t, bool) \
            or not isinstance(t, (int, float)) or not (math.isfinite(t) and t > 0):
        return None
    return rec


def _frame_loop(setup, fdir, frame_list, done, renderer, tof_sim, progress, chash, writes, meter=None) -> dict:
    from .io import write_exr, write_json, write_npz, write_png
    from .rng import child_int, child_rng, child_seed

    net = setup.network
    times = []
    bar = None
    if progress and sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=len(frame_list), initial=len(done), unit="frame", desc="render", file=sys.stderr,
                   dynamic_ncols=True)
    for k, s, T, truth in frame_list:
        if k in done:
            continue
        tf = time.perf_counter()
        meta = {"frame": k, "s_m": s, "T_world_from_robot": T, "truth": truth, "run_seed": setup.seed,
                "config_sha256": chash}
        if renderer is not None:
            from .camera.sensor import simulate, to_png_array

            from .camera.mounts import camera_extrinsics

            # the camera's true pose draws the image; the detectors get the nominal one
            T_rc_true, T_rc_nominal = camera_extrinsics(setup.camera, net, s, T, setup.trajectory)
            seed_k = child_int(setup.seed, "render", k)
            if setup.render["spp"] == "auto":  # passes until the render noise is below the sensor's
                from .camera.converge import render_converged

                first = meter is not None  # the first frame of an auto exposure: meter each pass's mean

                def on_pass(n, ratios, s=s):  # a converged frame can take minutes: show its passes
                    if bar is not None:
                        bar.set_postfix_str(f"s={s:.3f} m, pass {n}: render/sensor noise {ratios['dots']['ratio']:.2f} dots, "
                                            f"{ratios['background']['ratio']:.2f} background")

                img = render_converged(renderer, setup.sensor, seed_k,
                                       (lambda m: auto_exposure_for(setup, m)["exposure_s"]) if first else None,
                                       setup.render["noise_target"], setup.render["max_passes"], T, T_rc_true, on_pass)
            else:
                img = renderer.render(T, seed=seed_k, T_robot_from_camera=T_rc_true)
            img["meta"]["T_robot_from_camera"] = T_rc_nominal
            img["meta"]["T_robot_from_camera_true"] = T_rc_true
            # In spectral variants Mitsuba's film is sRGB; the renderer converts the laser band back.
            rad = img.get("laser_band_radiance", img["radiance"]) if setup.backend[1] == "spectral" else img["radiance"]
            rad = rad if rad.ndim == 3 else rad[..., None]
            chans = {"R": rad[..., 0]} if rad.shape[-1] == 1 else {"R": rad[..., 0], "G": rad[..., 1], "B": rad[..., 2]}
            writes.submit(write_exr, fdir / f"cam_{k:05d}.exr", {c: a.copy() for c, a in chans.items()})
            if meter is not None:  # exposure_s: auto, and this is the run's first frame (run() saw to it)
                if k != frame_list[0][0]:
                    raise RuntimeError(f"auto exposure: frame {k} would be exposed before frame {frame_list[0][0]} was metered")
                setup = with_exposure(setup, meter(k, rad))
                meter = None
            # The lens PSF is already in the image: the film splats each sample with it (film_filter).
            radiance_in = _radiance_in(setup, rad)
            sens = simulate(radiance_in, setup.sensor, setup.camera.f_number, _sensor_wavelengths(setup),
                            child_rng(setup.seed, "sensor", k))  # fixed pattern: the preset's camera serial
            writes.submit(write_png, fdir / f"cam_{k:05d}.png", to_png_array(sens.get("rgb", sens["dn"]), setup.sensor))
            meta["camera"] = img["meta"] | {"sensor_preset": setup.sensor.name, "sensor": dataclasses.asdict(setup.sensor),
                                            "render_seed": seed_k, "sensor_seed_key": ["sensor", k]}
            # the exposure the sensor used: the configured one, or the one auto exposure chose (never "auto")
            meta["camera"]["exposure_s"] = setup.sensor.exposure_s
            if setup.camera.auto_exposure:
                meta["camera"]["camera"] = dict(meta["camera"]["camera"], exposure_s=setup.sensor.exposure_s)
                meta["camera"]["exposure_auto"] = True
            # A rigid camera boom does not follow a bend: say so when the camera has left the bore.
            # Outside: the camera is not in the bore (behind the open entrance, past an open end,
            # in or beyond the wall), or a wall lies between it and the robot.
            cam = (T @ T_rc_true)[:3, 3]
            back = cam - T[:3, 3]
            dist = float(np.linalg.norm(back))
            # a rigid boom is a straight line from the robot; a path-following mount bends with the pipe
            blocked = (setup.camera.mount == "rigid" and dist > 0
                       and net.raycaster.cast(T[:3, 3][None], (back / dist)[None])["range_m"][0] < dist)
            outside = bool(blocked or not net.inside_bore(cam[None])[0])
            meta["camera"]["camera_outside_pipe"] = outside
            if outside:
                log.warning("frame %d: the camera (%.3f m behind the ring) is outside the pipe", k, dist)
            # Per-beam truth for the dots: where each laser ray meets the wall.
            o = (T[:3, :3] @ setup.ring.origins().T).T + T[:3, 3]
            d = (T[:3, :3] @ setup.ring.directions().T).T
            hit = net.raycaster.cast(o, d)
            meta["camera"]["beam_truth"] = {k2: hit[k2] for k2 in ("range_m", "hit_kind", "incidence_deg", "point")}
        if tof_sim is not None:
            frame = tof_sim(T, child_seed(setup.seed, "tof", k))
            writes.submit(write_npz, fdir / f"tof_{k:05d}.npz", **{c: np.array(v) for c, v in frame.table.items()})
            meta["tof"] = {kk: v for kk, v in frame.meta.items() if kk != "histogram"}
        # What each sensor could see: the feature each dot's ray and each ToF beam reaches
        # (pipescan.visibility), the truth an evaluation scores against.
        from .visibility import frame_reach

        if renderer is not None:
            meta["camera"]["reach"] = frame_reach(net, setup.ring, T, "camera")
        if tof_sim is not None:
            meta["tof"]["reach"] = frame_reach(net, setup.ring, T, "tof", setup.tof.beam)
        # last (the queue keeps the order): a frame is complete once its JSON exists
        writes.submit(write_json, fdir / f"frame_{k:05d}.json", meta, indent=None)
        writes.throttle(8)  # at most two frames' files in flight
        times.append(time.perf_counter() - tf)
        if bar is not None:
            bar.set_postfix_str(f"s={s:.3f} m", refresh=False)
            bar.update(1)
        else:
            conv = (meta.get("camera") or {}).get("convergence")
            log.info("frame %d/%d  s=%.3f m  %.2f s%s", k + 1, len(frame_list), s, times[-1],
                     "" if not conv else f"  {conv['passes']} passes, render/sensor noise {conv['dots']['ratio']:.2f} dots, "
                     f"{conv['background']['ratio']:.2f} background")
    if bar is not None:
        bar.close()
    return {"frames": len(frame_list), "rendered": len(times), "skipped": len(done),
            "first_frame_s": times[0] if times else 0.0,
            "steady_frame_s": float(np.median(times[1:])) if len(times) > 1 else (times[0] if times else 0.0)}


def _short(v, n=120) -> str:
    r = repr(v)
    return r if len(r) <= n else r[: n - 3] + "..."


def _error(exc: ConfigError, what="invalid config") -> int:
    # Values are shortened: an error never prints a file, only names it.
    print(f"error: {what}: {exc.where}: field '{exc.field}' = {_short(exc.value)} is invalid; allowed: {exc.allowed}",
          file=sys.stderr)
    return 2


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pipescan.render", description=__doc__.splitlines()[0])
    ap.add_argument("config", help="run config (YAML)")
    ap.add_argument("--out", required=True, help="output folder (must be new or empty, unless --overwrite or --resume)")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a config key (dotted)")
    ap.add_argument("--overwrite", action="store_true",
                    help="replace the pipescan dataset in --out (only a folder holding a manifest.json; never the "
                         "current, home or config folder), once the config has validated")
    ap.add_argument("--resume", action="store_true",
                    help="continue an interrupted run in --out with the same config: render only missing frames")
    ap.add_argument("--quiet", action="store_true", help="no progress bar")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    import yaml

    from .lock import DatasetLock, DatasetLocked
    from .manifest import read_manifest

    try:
        if args.overwrite and args.resume:
            raise ConfigError("command line", "--resume", True, "either --resume or --overwrite, not both")
        cfg = apply_overrides(load_config(args.config), args.set)
        setup = prepare(cfg)
        out = check_out(args.out, args.config, args.overwrite, args.resume)
    except ConfigError as exc:
        return _error(exc)
    except (TypeError, ValueError, KeyError, AttributeError, OSError, yaml.YAMLError) as exc:
        # A last resort: every known bad input has a check of its own that names the field.
        print(f"error: invalid config ({type(exc).__name__}): {_short(str(exc), 300)}", file=sys.stderr)
        return 2
    fresh = not out.exists()
    try:
        out.mkdir(parents=True, exist_ok=True)
        lock = DatasetLock(out).acquire()
    except DatasetLocked as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"error: cannot write to --out {args.out}: {exc.strerror}", file=sys.stderr)
        return 2
    with lock:
        try:
            check_out(args.out, args.config, args.overwrite, args.resume)  # again, now that this process is the writer
            old = read_manifest(out) if args.resume else None
            if old is not None and old.get("config_sha256") != config_hash(setup):
                raise ConfigError("command line", "--resume", str(out), "the config the dataset was rendered with "
                                  f"(sha256 {str(old.get('config_sha256'))[:12]}..., this one {config_hash(setup)[:12]}...): "
                                  "resume with the same config and --set options")
        except ConfigError as exc:
            return _error(exc, "refused")
        try:
            stats = run(setup, out, progress=not args.quiet, overwrite=args.overwrite, resume=args.resume, locked=True)
        except ConfigError as exc:  # found while building the sensors (a check that needs the scene)
            lock.release()
            if fresh and [p.name for p in out.iterdir()] == [lock.path.name]:  # only this run's lock: leave nothing
                lock.path.unlink()
                out.rmdir()
            return _error(exc)
    if stats["skipped"]:
        print(f"resumed {out}: {stats['skipped']} frames were complete, rendered {stats['rendered']}", file=sys.stderr)
    print(f"rendered {stats['frames']} frames into {out} (load {stats['load_s']:.2f} s, first frame "
          f"{stats['first_frame_s']:.2f} s, steady {stats['steady_frame_s']:.2f} s/frame)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
