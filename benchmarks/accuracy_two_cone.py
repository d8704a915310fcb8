"""The two-cone ring head's ToF figures in docs/detectors.md ("Two cone angles", "Per-unit ToF offsets").

Run by hand:
  .venv/bin/python benchmarks/accuracy_two_cone.py spread [--cones 30 45] [--wall mill_scale_steel] [--preset vl53l4cd]
  .venv/bin/python benchmarks/accuracy_two_cone.py elbow  [--cones 30 45] [--beams 127]
  .venv/bin/python benchmarks/accuracy_two_cone.py matrix [--cones 20 60] [--wall rusted_steel] [--footprint-model off]
  .venv/bin/python benchmarks/accuracy_two_cone.py matrix --wall mill_scale_steel --plot docs/footprint_tilt.png

``spread``: a straight 100 mm pipe, ToF only, 20 frames 5 cm apart per pose (offset 0 / 2 / 5 mm
split between left and up, tilt 0 / 1 / 2 degrees split between yaw and pitch, as
``accuracy_robustness.py`` moves the robot). ``beam-residual`` is calibrated per unit on the first 5
centred frames as in a jig of known bore (``reference_diameter_mm=100``); for each pose it prints
how many frames read straight, the tilt's bias (the mean error) and its spread (the standard
deviation over the frames) per axis, the same for the offset, the reported ``tilt_sigma_deg`` and
the mean diameter error. ``--preset ideal`` gives the geometry's own error (exact ranges).

``matrix``: the robustness matrix of issue 14 (offset 0 / 2 / 5 mm x tilt 0 / 1 / 2 degrees) for
``beam-residual`` alone, ToF only, 25 frames 5 cm apart per case: calibrated per unit on the first
10 centred frames as in a jig, the other 15 and every moved case scored. Per case: frames read
straight, the tilt error's mean and standard deviation per axis, the worst frame's tilt and offset
error and diameter error (the figures of docs/detectors.md, "Session of 2026-12-18").

``elbow``: the 45 degree left elbow scene (``elbow_left_45``), ToF only, 40 frames 2 cm apart,
``beam-residual`` calibrated on the first 8 straight frames three ways (one offset with the jig,
per unit with the jig, and the default: per unit and relative on a multi-cone head, no jig) and
run through ``PoseHold`` as ``evaluate`` does; it prints each frame that is not straight-and-read-
straight, with the segment it is in (``~``: the elbow starts within 8 cm).

``dots``: where ``ring``'s tilt error on rendered frames comes from. A straight 100 mm mill-scale
pipe, 640 x 480, 2 frames per pose (centred, for the calibration; 5 mm off; tilted 2 degrees),
rendered with ``--power-mw`` of laser, the ``--sensor`` preset and ``--max-depth`` (2: direct
light only). It prints each frame's tilt error and, for the first frame of each pose, how far the
found dot centroids lie from the projection of their true wall points (radial and tangential mean
and sd, px) and the first harmonic of the radial error around each cone's ring.

Renders go to ``out/accuracy_two_cone`` (kept: a second run only scores).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
import accuracy_robustness as ar


def spread(args) -> None:
    from pipescan.detect import make_detector

    root = Path(args.out)
    kw = dict(camera=False, cone_tilts=tuple(args.cones), spacing_m=0.05, tof_preset=args.preset)
    base = ar.render_case(root, args.wall, 0.0, 0.0, 20, **kw)
    det = make_detector("beam-residual")
    det.calibrate([f.tof for f in base[:5]], reference_diameter_mm=100)
    for off, tilt in ((0, 0), (2, 1), (5, 2)):
        frames = base if off == 0 and tilt == 0 else ar.render_case(root, args.wall, off, tilt, 20, **kw)
        o, t = off / math.sqrt(2), tilt / math.sqrt(2)
        T, O, S, D, n_st = [], [], [], [], 0
        for f in frames:
            d = det.detect(f.tof)
            n_st += d.label == "straight"
            D.append(d.diameter_mm - 100.0)
            T.append(np.array(d.axis_tilt_deg) - t if d.axis_tilt_deg is not None else [np.nan, np.nan])
            O.append(np.array(d.axis_offset_mm) - o)
            S.append(d.details.get("tilt_sigma_deg", np.nan))
        T, O = np.array(T), np.array(O)
        print(f"cones {args.cones} {args.wall} {args.preset}: offset {off} mm, tilt {tilt} deg: straight {n_st}/{len(frames)}; "
              f"tilt bias ({np.nanmean(T[:, 0]):.2f}, {np.nanmean(T[:, 1]):.2f}) sd ({np.nanstd(T[:, 0]):.2f}, {np.nanstd(T[:, 1]):.2f}) deg; "
              f"offset bias ({O[:, 0].mean():.2f}, {O[:, 1].mean():.2f}) sd ({O[:, 0].std():.2f}, {O[:, 1].std():.2f}) mm; "
              f"reported sigma {np.nanmedian(S):.2f} deg; dD {np.mean(D):.2f} mm", flush=True)


def matrix(args) -> None:
    if args.plot:
        return matrix_plot(args)
    from pipescan.detect import make_detector

    root = Path(args.out)
    kw = dict(camera=False, cone_tilts=tuple(args.cones), spacing_m=0.05, tof_preset=args.preset)
    base = ar.render_case(root, args.wall, 0.0, 0.0, 25, **kw)
    det = make_detector("beam-residual", footprint_model=args.footprint_model == "on")
    det.calibrate([f.tof for f in base[:10]], reference_diameter_mm=100)
    print(f"cones {args.cones}, {args.wall}, {args.preset}, footprint model {args.footprint_model}")
    print("| offset mm | tilt deg | straight | tilt error mean (yaw, pitch) deg | sd | worst |d tilt| | worst |d offset| mm | worst |dD| mm |")
    print("|---|---|---|---|---|---|---|---|")
    for off in (0, 2, 5):
        for tilt in (0, 1, 2):
            frames = base[10:] if off == 0 and tilt == 0 else ar.render_case(root, args.wall, off, tilt, 25, **kw)
            o, t = off / math.sqrt(2), tilt / math.sqrt(2)
            dT, dO, dD, n_st = [], [], [], 0
            for f in frames:
                d = det.detect(f.tof)
                n_st += d.label == "straight"
                tl = d.axis_tilt_deg or (0.0, 0.0)
                of = d.axis_offset_mm or (math.nan, math.nan)
                dT.append((tl[0] - t, tl[1] - t))
                dO.append((of[0] - o, of[1] - o))
                dD.append(abs(d.diameter_mm - 100.0) if d.diameter_mm is not None else math.inf)
            dT, dO = np.array(dT), np.array(dO)
            print(f"| {off} | {tilt} | {n_st}/{len(frames)} | ({dT[:, 0].mean():.2f}, {dT[:, 1].mean():.2f}) | "
                  f"({dT[:, 0].std():.2f}, {dT[:, 1].std():.2f}) | {np.hypot(*dT.T).max():.2f} | {np.nanmax(np.hypot(*dO.T)):.2f} | {max(dD):.2f} |", flush=True)


def _tilt_errors(cones, wall, preset, root, footprint: bool) -> np.ndarray:
    """(frames, 2) tilt errors (yaw, pitch), deg, over the matrix's 9 cases (as ``matrix`` scores)."""
    from pipescan.detect import make_detector

    kw = dict(camera=False, cone_tilts=tuple(cones), spacing_m=0.05, tof_preset=preset)
    base = ar.render_case(root, wall, 0.0, 0.0, 25, **kw)
    det = make_detector("beam-residual", footprint_model=footprint)
    det.calibrate([f.tof for f in base[:10]], reference_diameter_mm=100)
    out = []
    for off in (0, 2, 5):
        for tilt in (0, 1, 2):
            frames = base[10:] if off == 0 and tilt == 0 else ar.render_case(root, wall, off, tilt, 25, **kw)
            t = tilt / math.sqrt(2)
            for f in frames:
                tl = det.detect(f.tof).axis_tilt_deg or (0.0, 0.0)
                out.append((tl[0] - t, tl[1] - t))
    return np.array(out)


def matrix_plot(args) -> None:
    """The tilt errors of every frame of the matrix, footprint model off and on, for two heads
    (30/45 and 20/60 degrees) on ``--wall``: one panel per head."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    root = Path(args.out)
    fig, axes = plt.subplots(1, 2, figsize=(9, 4.4), sharex=True, sharey=True)
    for ax, cones in zip(axes, ((30.0, 45.0), (20.0, 60.0))):
        for on, colour in ((False, "tab:red"), (True, "tab:blue")):
            e = _tilt_errors(cones, args.wall, args.preset, root, on)
            worst = np.hypot(*e.T).max()
            ax.scatter(e[:, 0], e[:, 1], s=7, alpha=0.6, color=colour,
                       label=f"footprint model {'on' if on else 'off'}: mean ({e[:, 0].mean():+.2f}, {e[:, 1].mean():+.2f}), worst {worst:.2f} deg")
        ax.add_patch(plt.Circle((0, 0), 0.2, fill=False, ls="--", color="k", lw=0.8))
        ax.axhline(0, color="0.8", lw=0.5)
        ax.axvline(0, color="0.8", lw=0.5)
        ax.set_title(f"cones {cones[0]:g} / {cones[1]:g} deg")
        ax.set_xlabel("yaw error (deg)")
        ax.set_aspect("equal")
        ax.legend(fontsize=7, loc="upper left")
    axes[0].set_ylabel("pitch error (deg)")
    fig.suptitle(f"beam-residual, {args.preset} on {args.wall}: tilt error of each frame, offset 0/2/5 mm x tilt 0/1/2 deg "
                 "(dashed: the 0.2 deg goal)", fontsize=9)
    fig.tight_layout()
    fig.savefig(args.plot, dpi=110, bbox_inches="tight")
    print(f"wrote {args.plot}")


def elbow(args) -> None:
    from pipescan.dataset import load_run
    from pipescan.detect import make_detector
    from pipescan.detect.pose_hold import PoseHold
    from pipescan.render import prepare, run

    cones = [float(c) for c in args.cones]
    out = Path(args.out) / f"elbow_left_45_{args.beams}_{'-'.join(f'{c:g}' for c in cones)}"
    cfg = {"network": "elbow_left_45", "chord_tol_mm": 0.5, "seed": 2,
           "trajectory": {"start_m": 0.3, "spacing_m": 0.02, "max_frames": 40},
           "ring_head": {"count": args.beams, "radius_m": 0.015, "tilt_deg": cones if len(cones) > 1 else cones[0]},
           "tof": {"preset": "vl53l4cd"}}
    if not (out / "manifest.json").exists():
        run(prepare(cfg), out, progress=False)
    frames = load_run(out)
    seg = [f.truth["segment_kind"] + ("~" if f.truth["distance_to_next_m"] is not None and f.truth["distance_to_next_m"] <= 0.08 else "")
           for f in frames]
    cal = [f.tof for f, s in zip(frames, seg) if s == "straight"][:8]
    bore = 1e3 * frames[0].truth["diameter_m"]
    for name, kw in (("one offset, jig", dict(reference_diameter_mm=bore, per_unit=False)),
                     ("per unit, jig", dict(reference_diameter_mm=bore, per_unit=True)),
                     ("default (no jig)", {})):
        det = make_detector("beam-residual")
        det.calibrate(cal, **kw)
        hold = PoseHold(det)
        rows = []
        for f, s in zip(frames, seg):
            d = hold.detect(f.tof, f.s_m)
            if s != "straight" or d.label != "straight":
                rows.append(f"{f.s_m:.2f} m {s}: {d.label}{'' if d.side is None else ' ' + d.side}")
        print(f"cones {cones}, {args.beams} beams, {name}: sigma {det.calibration['sigma_mm']:.2f} mm, tol {det.config.tol_mm:.2f} mm")
        for r in rows:
            print("   ", r)


def dots(args) -> None:
    from pipescan.dataset import load_run
    from pipescan.detect import make_detector
    from pipescan.detect.synthetic import PipeScene, wall_points
    from pipescan.render import prepare, run

    cones = [float(c) for c in args.cones]
    root = Path(args.out) / f"dots_{'-'.join(f'{c:g}' for c in cones)}_{args.power_mw:g}mW_{args.sensor}_d{args.max_depth}"
    root.mkdir(parents=True, exist_ok=True)
    spec = root / "straight.yaml"
    spec.write_text(ar.SPEC.format(wall="mill_scale_steel"))

    def case(off, tilt):
        out = root / f"o{off:g}_t{tilt:g}"
        if not (out / "manifest.json").exists():
            o, t = off / 1e3 / math.sqrt(2), tilt / math.sqrt(2)
            cfg = {"network": str(spec), "chord_tol_mm": 0.2, "seed": 5,
                   "trajectory": {"start_m": 0.5, "spacing_m": 0.2, "max_frames": 2, "offset_m": [o, o], "tilt_deg": [t, t]},
                   "ring_head": {"count": 127, "radius_m": 0.015, "tilt_deg": cones if len(cones) > 1 else cones[0]},
                   "camera": {"fov_x_deg": 90, "distance_behind_ring_m": 0.15, "width": 640, "height": 480},
                   "laser": {"power_mW": args.power_mw}, "render": {"spp": 2, "max_depth": args.max_depth},
                   "sensor": {"preset": args.sensor}}
            run(prepare(cfg), out, progress=False)
        return load_run(out)

    det = make_detector("ring")
    det.calibrate([f.camera for f in case(0, 0)])
    for off, tilt in ((0, 0), (5, 0), (0, 2)):
        o, t = off / math.sqrt(2), tilt / math.sqrt(2)
        for i, f in enumerate(case(off, tilt)):
            d = det.detect(f.camera)
            err = None if d.axis_tilt_deg is None else np.round(np.array(d.axis_tilt_deg) - t, 3).tolist()
            line = f"{root.name}: offset {off} mm, tilt {tilt} deg, frame {i}: {d.label}, tilt error {err} deg"
            if i == 0:
                m = det.measure(f.camera)
                geo = m["geometry"]
                head = geo.ring
                _, P = wall_points(PipeScene(0.05, robot_offset_m=(o / 1e3, o / 1e3), robot_tilt_deg=(t, t)), head)
                truth = geo.project(P)
                dv = m["uv"] - truth
                ok = np.isfinite(dv).all(1)
                rn = (truth - geo.centre) / np.linalg.norm(truth - geo.centre, axis=1, keepdims=True)
                rad = np.einsum("ij,ij->i", dv, rn)
                tan = rn[:, 0] * dv[:, 1] - rn[:, 1] * dv[:, 0]
                line += (f"; centroid - truth: radial {rad[ok].mean():.3f} +- {rad[ok].std():.3f} px, "
                         f"tangential {tan[ok].mean():.3f} +- {tan[ok].std():.3f} px")
                for c in np.unique(head.tilts_deg):
                    k = ok & (head.tilts_deg == c)
                    A = np.stack([np.ones(k.sum()), np.cos(head.phi[k]), np.sin(head.phi[k])], 1)
                    h = np.linalg.lstsq(A, rad[k], rcond=None)[0]
                    line += f"; {c:g} deg cone radial (mean, cos, sin) ({h[0]:.3f}, {h[1]:.3f}, {h[2]:.3f}) px"
            print(line, flush=True)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("what", choices=["spread", "elbow", "dots", "matrix"])
    ap.add_argument("--cones", type=float, nargs="+", default=[30.0, 45.0])
    ap.add_argument("--wall", default="mill_scale_steel")
    ap.add_argument("--preset", default="vl53l4cd")
    ap.add_argument("--beams", type=int, default=127)
    ap.add_argument("--power-mw", type=float, default=1.0, help="dots: laser power per dot, mW")
    ap.add_argument("--sensor", default="imx477", help="dots: the camera sensor preset")
    ap.add_argument("--max-depth", type=int, default=6, help="dots: path depth (2: direct light only)")
    ap.add_argument("--footprint-model", choices=["on", "off"], default="on", help="matrix: beam-residual's footprint_model")
    ap.add_argument("--plot", default=None, help="matrix: draw every frame's tilt error, the model off and on, 30/45 and 20/60 deg heads, into this PNG")
    ap.add_argument("--out", default="out/accuracy_two_cone")
    args = ap.parse_args(argv)
    {"spread": spread, "elbow": elbow, "dots": dots, "matrix": matrix}[args.what](args)


if __name__ == "__main__":
    main()
