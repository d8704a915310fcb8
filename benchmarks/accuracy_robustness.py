"""The robustness matrix of issue 14: robot offset x tilt x wall on a straight 100 mm pipe, rendered.

Run by hand:  .venv/bin/python benchmarks/accuracy_robustness.py [--frames 3] [--width 320 --height 240]
              [--offsets 0 2 5] [--tilts 0 1 2] [--walls polished_steel mill_scale_steel rusted_steel]

Each case renders a few frames through the real pipeline (network spec -> mesh -> Mitsuba laser-dot
render with the IMX477 sensor, and the ToF ring with the VL53L4CD preset) with the robot moved by
``trajectory.offset_m`` (the offset split evenly between left and up) and ``trajectory.tilt_deg``
(the tilt split evenly between yaw and pitch). ``ring`` and ``beam-residual`` are calibrated once per
wall on the centred, untilted case (as a user calibrates a robot once), then read every case. It
prints, per case and detector: the fraction of frames read ``straight``, the worst diameter error
(mm), the worst error of the fitted offset (mm, as a vector) and of the fitted tilt (deg), and the
fit model used (``cylinder`` where the tilt was significant, ``circle`` where it was taken as 0).
Done when (issue 14): straight >= 95 %, |dD| <= 0.5 mm, |d offset| <= 0.5 mm, |d tilt| <= 0.2 deg.
``--reference-bore-mm 100`` calibrates ``beam-residual``'s range offset on the centred case as in a
jig of known bore; ``--tof-only`` skips the camera renders. ``--cone-tilts 30 45`` renders a head
with two cone angles (``ring_head.tilt_deg: [30, 45]``), whose two axial stations make the tilt
observable (one cone, the default 30, cannot measure it: see ``fit_pipe_pose``). ``--exposure-s``
sets the camera's exposure (at the default 33 ms the 1 mW dots clip on mill scale and rust), in seconds
or ``auto`` (each case meters its first frame: ``camera.exposure_s: auto``). ``--average-m 0.2``
scores the pose averaged over that much straight pipe behind each frame (``PoseHold(average_m=)``),
on the frames whose window is full (``--spacing-m`` sets the frame spacing, ``--frames`` the count).
``--tof-integration-s 0.05`` sets the ToF preset's ``optics.integration_time_s`` (VL53L4CD: 0.01 s; the
part's timing budget runs 10-200 ms): counts, hence range noise, scale with it.
"""

from __future__ import annotations

import argparse
import itertools
import math
import time
from pathlib import Path

import numpy as np

SPEC = """name: straight_{wall}
bore_mm: 100
wall_mm: 4
material: {wall}
segments:
  - {{kind: straight, length_mm: 2000}}
"""


def render_case(root: Path, wall: str, offset_mm: float, tilt_deg: float, frames: int = 3, width: int = 320, height: int = 240,
                spp: int = 2, seed: int = 5, camera: bool = True, cone_tilts=(30.0,), spacing_m: float = 0.2,
                tof_preset: str = "vl53l4cd", exposure_s: float | str | None = None, dots: int = 127,
                tof_integration_s: float | None = None):
    """Render one case; returns the loaded frames (:func:`pipescan.dataset.load_run`).
    ``camera=False``: the ToF ring only (the camera's detector is then not scored).
    ``tof_integration_s``: the ToF preset's ``optics.integration_time_s`` (default: the preset's)."""
    from pipescan.dataset import load_run
    from pipescan.render import prepare, run

    root.mkdir(parents=True, exist_ok=True)
    spec = root / f"straight_{wall}.yaml"
    spec.write_text(SPEC.format(wall=wall))
    o = offset_mm / 1e3 / math.sqrt(2)
    t = tilt_deg / math.sqrt(2)
    cfg = {"network": str(spec), "chord_tol_mm": 0.2, "seed": seed,
           "trajectory": {"start_m": 0.5, "spacing_m": spacing_m, "max_frames": frames, "offset_m": [o, o], "tilt_deg": [t, t]},
           "ring_head": {"count": dots, "radius_m": 0.015, "tilt_deg": list(cone_tilts) if len(cone_tilts) > 1 else float(cone_tilts[0])},
           "camera": {"fov_x_deg": 90, "distance_behind_ring_m": 0.15, "width": width, "height": height},
           "render": {"spp": spp, "max_depth": 6}, "sensor": {"preset": "imx477"}, "tof": {"preset": tof_preset}}
    if tof_integration_s is not None:
        cfg["tof"]["optics"] = {"integration_time_s": float(tof_integration_s)}
    if exposure_s is not None:
        cfg["camera"]["exposure_s"] = exposure_s if exposure_s == "auto" else float(exposure_s)
    if not camera:
        for k in ("camera", "render", "sensor"):
            cfg.pop(k)
    cones = "" if len(cone_tilts) == 1 and cone_tilts[0] == 30 else "_c" + "-".join(f"{c:g}" for c in cone_tilts)
    step = ("" if spacing_m == 0.2 else f"_s{spacing_m:g}") + ("" if tof_preset == "vl53l4cd" else f"_{tof_preset}")
    step += "" if exposure_s is None else "_eauto" if exposure_s == "auto" else f"_e{float(exposure_s):g}"
    step += "" if dots == 127 else f"_n{dots}"
    step += "" if tof_integration_s is None else f"_ti{float(tof_integration_s):g}"
    out = root / f"{wall}_o{offset_mm:g}_t{tilt_deg:g}{cones}{step}{'' if camera else '_tof'}"
    run(prepare(cfg), out, progress=False)
    return load_run(out)


def score(det, frames, kind: str, offset_mm: float, tilt_deg: float, average_m: float = 0.0) -> dict:
    """Fraction straight, worst |dD| (mm), worst |d offset| (mm), worst |d tilt| (deg), models.
    ``average_m``: the pose averaged over that much path (frames before the window fills are skipped)."""
    from pipescan.detect.pose_hold import PoseHold

    o = offset_mm / math.sqrt(2)
    t = tilt_deg / math.sqrt(2)
    n_ok, dD, dO, dT, models = 0, 0.0, 0.0, 0.0, set()
    hold = PoseHold(det, hold_m=max(1.0, average_m), average_m=average_m) if average_m > 0 else None
    scored = []
    for f in frames:
        d = hold.detect(getattr(f, kind), f.s_m) if hold else det.detect(getattr(f, kind))
        if hold and d.label == "straight" and (d.details or {}).get("pose_averaged", {"over_m": average_m})["over_m"] < average_m - 1e-9:
            continue
        scored.append(d)
    for d in scored:
        n_ok += d.label == "straight"
        dD = max(dD, abs(d.diameter_mm - 100.0) if d.diameter_mm is not None else math.inf)
        off = d.axis_offset_mm
        dO = max(dO, math.hypot(off[0] - o, off[1] - o) if off is not None else math.inf)
        tl = d.axis_tilt_deg if d.axis_tilt_deg is not None else (0.0, 0.0)
        dT = max(dT, math.hypot(tl[0] - t, tl[1] - t))
        models.add(((d.details.get("pose") or {}).get("model")) or "linear")
    return {"straight": n_ok / max(len(scored), 1), "dD": dD, "dO": dO, "dT": dT, "models": "/".join(sorted(models)), "n": len(scored)}


def _exposure(text: str):
    """``--exposure-s``: a number of seconds or ``auto``."""
    if text == "auto":
        return "auto"
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: a number of seconds or 'auto'") from None


def main(argv=None) -> list:
    from pipescan.detect import make_detector

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=int, default=3)
    ap.add_argument("--width", type=int, default=320)
    ap.add_argument("--height", type=int, default=240)
    ap.add_argument("--spp", type=int, default=2)
    ap.add_argument("--offsets", type=float, nargs="+", default=[0, 2, 5])
    ap.add_argument("--tilts", type=float, nargs="+", default=[0, 1, 2])
    ap.add_argument("--walls", nargs="+", default=["polished_steel", "mill_scale_steel", "rusted_steel"])
    ap.add_argument("--out", default="out/accuracy_robustness")
    ap.add_argument("--tof-only", action="store_true", help="render and score the ToF ring only (minutes instead of an hour)")
    ap.add_argument("--spacing-m", type=float, default=0.2, help="frame spacing along the pipe, m")
    ap.add_argument("--average-m", type=float, default=0.0, help="score the pose averaged over this much straight pipe (0: each frame's own)")
    ap.add_argument("--exposure-s", type=_exposure, default=None,
                    help="camera.exposure_s, seconds or 'auto' (metered on each case's first frame; default: the "
                         "camera's 0.033 s; IMX477 dots on mill scale and rust clip there)")
    ap.add_argument("--dots", type=int, default=127, help="ring_head.count: laser dots (and ToF beams)")
    ap.add_argument("--tof-integration-s", type=float, default=None,
                    help="tof.optics.integration_time_s: the ToF integration time, s (default: the preset's; "
                         "VL53L4CD 0.01, its timing budget 10-200 ms)")
    ap.add_argument("--cone-tilts", type=float, nargs="+", default=[30.0], help="ring_head.tilt_deg: one cone angle, or several (cycled by slot)")
    ap.add_argument("--reference-bore-mm", type=float, default=None,
                    help="calibrate beam-residual's range offset in a reference bore of this diameter (the centred case as a jig)")
    ap.add_argument("--footprint-wall", default=None,
                    help="beam-residual's footprint_wall: the wall's BRDF in its footprint model (lambertian, the preset's, or a material name)")
    args = ap.parse_args(argv)
    root = Path(args.out)
    rows = []
    print(f"{args.frames} frames per case, {args.width} x {args.height}, {args.dots} dots, spp {args.spp}, cone tilts {args.cone_tilts} deg; errors are the worst over the frames")
    print("| wall | offset mm | tilt deg | detector | straight | dD mm | d offset mm | d tilt deg | model |")
    print("|---|---|---|---|---|---|---|---|---|")
    for wall in args.walls:
        t0 = time.perf_counter()
        cam = not args.tof_only
        base = render_case(root, wall, 0.0, 0.0, args.frames, args.width, args.height, args.spp, camera=cam, cone_tilts=args.cone_tilts,
                           spacing_m=args.spacing_m, exposure_s=args.exposure_s, dots=args.dots,
                           tof_integration_s=args.tof_integration_s)
        fw = {} if args.footprint_wall is None else {"footprint_wall": args.footprint_wall}
        dets = {"ring": make_detector("ring"), "beam-residual": make_detector("beam-residual", **fw)}
        if cam:
            dets["ring"].calibrate([f.camera for f in base])
        dets["beam-residual"].calibrate([f.tof for f in base], reference_diameter_mm=args.reference_bore_mm)
        systems = (("ring", "camera"), ("beam-residual", "tof")) if cam else (("beam-residual", "tof"),)
        for off, tilt in itertools.product(args.offsets, args.tilts):
            frames = base if off == 0 and tilt == 0 else render_case(root, wall, off, tilt, args.frames, args.width, args.height, args.spp, camera=cam,
                                                                     cone_tilts=args.cone_tilts, spacing_m=args.spacing_m,
                                                                     exposure_s=args.exposure_s, dots=args.dots,
                                                                     tof_integration_s=args.tof_integration_s)
            for name, kind in systems:
                s = score(dets[name], frames, kind, off, tilt, args.average_m)
                rows.append({"wall": wall, "offset_mm": off, "tilt_deg": tilt, "detector": name, **s})
                print(f"| {wall} | {off:g} | {tilt:g} | {name} | {100 * s['straight']:.0f} % | {s['dD']:.2f} | {s['dO']:.2f} | {s['dT']:.2f} | {s['models']} |", flush=True)
        print(f"({wall}: {time.perf_counter() - t0:.0f} s)")
    return rows


if __name__ == "__main__":
    main()
