"""Monte Carlo noise of the default camera render against the sensor's temporal noise, per material.

Run by hand: ``.venv/bin/python benchmarks/accuracy_render_noise.py [--spp 1 4 16] [--width 640] [--estimator split] [--exposure-s auto] [--glossy-paths G] [--light-paths N]``.
Scene: straight 100 mm pipe of each shipped material, 127 dots (r0 15 mm, tilt 30 deg, 1 mW, 1 mrad),
camera 0.15 m behind the ring, 90 deg FoV, ptracer, IMX477 (red sites). Two renders with different
seeds: render sigma^2 = var(A - B)/2 per pixel, in DN through the EMVA slope, against the EMVA
temporal sigma at that signal (pipescan.camera.render.render_noise). Prints, per material and spp,
the RMS ratio render/sensor in the dots and the background, its 99.9th percentile, and frames/s.
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time
from pathlib import Path

MATERIALS = ("polished_steel", "machined_steel", "mill_scale_steel", "rusted_steel", "pvc", "lambertian_grey", "lambertian_white")


def renderer_for(material: str, width: int, height: int, spp, max_depth: int, tmp: Path, estimator: str = "ptracer",
                 extra: dict | None = None):
    from pipescan import backend
    from pipescan.render import build_sensors, prepare
    from pipescan.trajectory import frames

    spec = tmp / f"straight_{material}.yaml"
    spec.write_text(f"name: straight_{material}\nbore_mm: 100\nwall_mm: 4\nmaterial: {material}\n"
                    "segments:\n  - {kind: straight, length_mm: 2000}\n")
    render = {"max_depth": max_depth, "estimator": estimator} | ({} if spp is None else {"spp": spp}) | (extra or {})
    cfg = {"network": str(spec), "chord_tol_mm": 0.2, "seed": 5, "trajectory": {"start_m": 0.5, "max_frames": 1},
           "ring_head": {"count": 127, "radius_m": 0.015, "tilt_deg": 30},
           "camera": {"fov_x_deg": 90, "distance_behind_ring_m": 0.15, "width": width, "height": height},
           "render": render, "sensor": {"preset": "imx477"}}
    setup = prepare(cfg)
    backend.select_variant(*setup.backend)
    renderer, _ = build_sensors(setup)
    _k, _s, T, _truth = next(iter(frames(setup.network, setup.trajectory)))
    return renderer, setup.sensor, T


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--spp", type=int, nargs="*", default=None, help="spp values (default: the render default)")
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=480)
    ap.add_argument("--max-depth", type=int, default=8)
    ap.add_argument("--materials", nargs="*", default=list(MATERIALS))
    ap.add_argument("--estimator", default="ptracer", choices=("ptracer", "split"))
    ap.add_argument("--exposure-s", default=None, help="the sensor's exposure, s, or 'auto' (metered on the first render); default the camera's 33 ms")
    ap.add_argument("--glossy-paths", type=int, default=None, help="split estimator: render.glossy_paths (default 1)")
    ap.add_argument("--light-paths", type=int, default=None, help="split estimator: render.light_paths (default: the render default)")
    args = ap.parse_args(argv)
    extra = {} if args.glossy_paths is None else {"glossy_paths": args.glossy_paths}
    if args.light_paths is not None:
        extra["light_paths"] = args.light_paths
    exposure = args.exposure_s if args.exposure_s in (None, "auto") else float(args.exposure_s)
    from pipescan.camera.render import render_noise

    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, load avg {os.getloadavg()}, "
          f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}")
    print(f"{args.width}x{args.height}, max_depth {args.max_depth}, estimator {args.estimator}; ratio = RMS render sigma / RMS sensor sigma (goal <= 1/3)")
    print(f"{'material':18s} {'spp':>4s} {'dots':>7s} {'p99.9':>7s} {'bg':>7s} {'p99.9':>7s} {'dot DN':>7s} {'bg DN':>7s} {'fps':>6s}")
    with tempfile.TemporaryDirectory() as d:
        for mat in args.materials:
            r, sensor, T = renderer_for(mat, args.width, args.height, None, args.max_depth, Path(d), args.estimator, extra)
            r.render(T, seed=0)  # compile
            for spp in args.spp or [r.spp]:
                m = render_noise(r, sensor, T, seeds=(11, 12), spp=spp, exposure_s=exposure)
                dd, bb = m["dots"], m["background"]
                print(f"{mat:18s} {spp:4d} {dd['ratio']:7.3f} {dd['ratio_p999']:7.3f} {bb['ratio']:7.3f} {bb['ratio_p999']:7.3f} "
                      f"{dd['mean_signal_dn']:7.1f} {bb['mean_signal_dn']:7.2f} {1 / m['seconds_per_frame']:6.2f}  exposure {1e3 * m['exposure_s']:.3g} ms"
                      f"  load {os.getloadavg()[0]:.1f}" + (f"  parts {r._split.stats}" if r._split else ""), flush=True)


if __name__ == "__main__":
    main()
