"""Converged renders (``render.spp: auto``, the default) per material: passes, cost, and the noise checked from outside.

Run by hand: ``.venv/bin/python benchmarks/accuracy_converged.py [--width 640 --height 480] [--materials ...] [--exposure-s auto]``.
Scene as ``accuracy_render_noise.py`` (straight 100 mm pipe, 127 dots, camera 0.15 m back, 90 deg,
IMX477, depth 8), the run's default estimator (split) and default target (1/3) and pass cap. Per
material, two converged frames from different seeds (21, 22), each rendered by
``pipescan.camera.converge.render_converged`` as a run renders its frames, the exposure metered on
each frame's mean as a run's first frame is (``--exposure-s auto``) or fixed. Printed: passes, the
noise each frame claims (dots / background, render sigma / sensor sigma), the noise of the two
frames' difference (var(A - B) / 2: the independent measurement), and seconds a frame.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from accuracy_render_noise import MATERIALS  # noqa: E402


def setup_for(material: str, width: int, height: int, tmp: Path, extra: dict):
    from pipescan import backend
    from pipescan.render import build_sensors, prepare
    from pipescan.trajectory import frames

    spec = tmp / f"straight_{material}.yaml"
    spec.write_text(f"name: straight_{material}\nbore_mm: 100\nwall_mm: 4\nmaterial: {material}\n"
                    "segments:\n  - {kind: straight, length_mm: 2000}\n")
    cfg = {"network": str(spec), "chord_tol_mm": 0.2, "seed": 5, "trajectory": {"start_m": 0.5, "max_frames": 1},
           "ring_head": {"count": 127, "radius_m": 0.015, "tilt_deg": 30},
           "camera": {"fov_x_deg": 90, "distance_behind_ring_m": 0.15, "width": width, "height": height},
           "render": {"max_depth": 8} | extra, "sensor": {"preset": "imx477"}}
    setup = prepare(cfg)
    backend.select_variant(*setup.backend)
    renderer, _ = build_sensors(setup)
    _k, _s, T, _truth = next(iter(frames(setup.network, setup.trajectory)))
    return setup, renderer, T


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=480)
    ap.add_argument("--materials", nargs="*", default=list(MATERIALS))
    ap.add_argument("--exposure-s", default="auto", help="'auto' (metered on each frame's mean, the default) or seconds")
    ap.add_argument("--max-passes", type=int, default=None)
    ap.add_argument("--seeds", type=int, nargs=2, default=(21, 22))
    args = ap.parse_args(argv)
    import numpy as np

    from pipescan.camera.converge import dot_regions, noise_ratios, render_converged
    from pipescan.camera.render import dn_per_radiance
    from pipescan.render import auto_exposure_for

    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, load avg {os.getloadavg()}, "
          f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}")
    print(f"{args.width}x{args.height}; ratio = RMS render sigma / RMS sensor sigma, dots / background (target <= 1/3)")
    print(f"{'material':18s} {'estimator':9s} {'passes':>7s} {'claimed A':>13s} {'claimed B':>13s} {'independent':>13s} {'s/frame':>8s}")
    extra = {} if args.max_passes is None else {"max_passes": args.max_passes}
    with tempfile.TemporaryDirectory() as d:
        for mat in args.materials:
            setup, r, T = setup_for(mat, args.width, args.height, Path(d), extra)
            sensor = setup.sensor
            if args.exposure_s == "auto":
                def exposure_of(m):
                    return auto_exposure_for(setup, m)["exposure_s"]
            else:
                sensor, exposure_of = dataclasses.replace(sensor, exposure_s=float(args.exposure_s)), None
            r.render(T, seed=0)  # compile
            outs, secs = [], []
            for s in args.seeds:
                t0 = time.perf_counter()
                outs.append(render_converged(r, sensor, s, exposure_of, setup.render["noise_target"],
                                             setup.render["max_passes"], pose=T))
                secs.append(time.perf_counter() - t0)
            c = [o["meta"]["convergence"] for o in outs]
            sens = dataclasses.replace(sensor, exposure_s=c[0]["exposure_s"])
            a, b = (np.asarray(o["radiance"][..., 0], np.float64) for o in outs)
            g = dn_per_radiance(sens, r.camera.f_number, r.laser.wavelength_nm * 1e-9)
            ind = noise_ratios(0.5 * (a + b), 0.5 * ((a - b) * g) ** 2, r, sens, dot_regions(r, a.shape))
            fmt = lambda x: f"{x['dots']['ratio']:.3f}/{x['background']['ratio']:.3f}"  # noqa: E731
            print(f"{mat:18s} {setup.render['estimator']:9s} {c[0]['passes']:3d},{c[1]['passes']:3d} {fmt(c[0]):>13s} {fmt(c[1]):>13s} "
                  f"{fmt(ind):>13s} {np.mean(secs):8.1f}  exposure {1e3 * c[0]['exposure_s']:.3g} ms"
                  f"{'' if all(x['converged'] for x in c) else '  NOT CONVERGED'}  load {os.getloadavg()[0]:.1f}", flush=True)


if __name__ == "__main__":
    main()
