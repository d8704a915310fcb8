"""Benchmark raw ray casting: Mrays/s by ray set and shape, the ceiling every sensor model works under.

Run by hand:  .venv/bin/python benchmarks/bench_raycast.py [--rays 262144] [--repeats 20] [--json out.json]

It backs the figure quoted in ``docs/tof.md`` and ``docs/benchmarks.md`` ("17-30 Mrays/s on
triangle meshes whatever the rays; only the analytic cylinder is much faster"). Each cell is
``scene.ray_intersect_preliminary`` on the same number of rays, evaluated on its own and waited
for, the faster of Embree's coherent and incoherent modes, best of ``--repeats`` (the machine is
shared, so the best is the least disturbed; the median is printed too).

Ray sets (all from inside a 100 mm bore, 3 m long, along world +x):

- ``random``: origins uniform in the bore's inner half, directions uniform on the sphere;
- ``camera grid``: a 640 x 480-like pinhole grid from a point on the axis, 90 deg field of view;
- ``ring sub-rays``: the 127-beam VL53L4CD ring head's sub-ray pattern (64 sub-rays per beam,
  18 deg cone), repeated over robot positions 1 mm apart.

Shapes: ``tube mesh`` (the ToF benchmark's 256-segment tube), ``network mesh`` (the ``straight``
scene's wall mesh from the CSG builder at 0.05 mm chord tolerance) and the analytic ``cylinder``.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np


def ray_sets(n: int, rng: np.random.Generator) -> dict:
    R = 0.05
    # random: origins in the inner half of the bore, directions on the unit sphere
    r = 0.5 * R * np.sqrt(rng.random(n))
    a = 2 * np.pi * rng.random(n)
    o_rand = np.stack([0.2 + 2.5 * rng.random(n), r * np.cos(a), r * np.sin(a)], 1)
    d_rand = rng.normal(size=(n, 3))
    d_rand /= np.linalg.norm(d_rand, axis=1, keepdims=True)
    # camera grid: a pinhole on the axis looking along +x, 90 deg horizontal field of view
    w = int(np.sqrt(n * 4 / 3))
    h = max(1, n // w)
    u, v = np.meshgrid((np.arange(w) + 0.5) / w * 2 - 1, ((np.arange(h) + 0.5) / h * 2 - 1) * h / w)
    d_cam = np.stack([np.ones(u.size), -u.ravel(), -v.ravel()], 1)
    d_cam /= np.linalg.norm(d_cam, axis=1, keepdims=True)
    o_cam = np.tile([0.1, 0.0, 0.0], (len(d_cam), 1))
    # the ToF ring's sub-rays, robot advanced 1 mm per repetition
    from pipescan.ringhead import RingHead
    from pipescan.tof import load_preset
    from pipescan.tof.beam import beam_geometry

    g = beam_geometry(RingHead(count=127, radius_m=0.015, tilt_deg=30.0), load_preset("vl53l4cd").beam)
    reps = max(1, n // len(g["origins"]))
    shift = np.repeat(0.2 + 0.001 * np.arange(reps), len(g["origins"]))
    o_ring = np.tile(g["origins"], (reps, 1))
    o_ring[:, 0] += shift
    d_ring = np.tile(g["dirs"], (reps, 1))
    return {"random": (o_rand, d_rand), "camera grid": (o_cam, d_cam), "ring sub-rays": (o_ring, d_ring)}


def shapes() -> dict:
    from pipescan.raycast import mitsuba_mesh
    from pipescan.scene.network import load_network
    from pipescan.tof import scenes as S

    net = load_network("straight", chord_tol_m=5e-5)
    return {
        "tube mesh": {"pipe": S.tube_mesh(0.05, x0=-0.5, x1=3.0, segments=256, rings=2)},
        "network mesh": {"pipe": mitsuba_mesh("wall", net.mesh.vertices, net.mesh.faces)},
        "cylinder": {"pipe": S.cylinder_pipe(0.05, x0=-0.5, x1=3.0)},
    }


def time_cast(scene, o, d, repeats: int) -> dict:
    import drjit as dr
    import mitsuba as mi

    best, times = {}, {}
    for coherent in (False, True):
        ray = mi.Ray3f(mi.Point3f(o.T.astype(np.float32)), mi.Vector3f(d.T.astype(np.float32)))
        dr.eval(ray.o, ray.d)
        ts = []
        for k in range(repeats + 2):
            # a new opaque offset each call: a fresh evaluation, the same kernel
            shift = mi.Vector3f(dr.opaque(mi.Float, 1e-6 * k), 0, 0)
            t0 = time.perf_counter()
            pi = scene.ray_intersect_preliminary(mi.Ray3f(ray.o + shift, ray.d), coherent=coherent)
            dr.eval(pi.t, pi.prim_index)
            dr.sync_thread()
            ts.append(time.perf_counter() - t0)
        ts = ts[2:]  # the first calls compile
        times[coherent] = ts
        best[coherent] = min(ts)
    mode = min(best, key=best.get)
    n = len(o)
    return {
        "mrays_per_s": n / best[mode] / 1e6,
        "median_mrays_per_s": n / float(np.median(times[mode])) / 1e6,
        "mode": "coherent" if mode else "incoherent",
        "hit_fraction": None,
    }


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rays", type=int, default=262_144)
    ap.add_argument("--repeats", type=int, default=20)
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)

    from pipescan.backend import select_variant

    info = select_variant()
    import drjit as dr
    import mitsuba as mi

    load0 = os.getloadavg()[0]
    sets = ray_sets(args.rays, np.random.default_rng(0))
    res = {"machine": {"cpus": os.cpu_count(), "platform": platform.platform(), "variant": info.variant,
                       "drjit_threads": dr.thread_count(), "loadavg_start": load0}, "cells": {}}
    for sname, sdict in shapes().items():
        scene = mi.load_dict({"type": "scene", **sdict})
        for rname, (o, d) in sets.items():
            res["cells"][f"{sname} / {rname}"] = time_cast(scene, o, d, args.repeats) | {"rays": len(o)}
    res["machine"]["loadavg_end"] = os.getloadavg()[0]
    print(f"pipescan ray-cast benchmark: {info.variant}, {res['machine']['cpus']} CPUs, Dr.Jit threads "
          f"{res['machine']['drjit_threads']}, load avg {load0:.2f} at start, {res['machine']['loadavg_end']:.2f} at end")
    print(f"{'shape / ray set':34s} {'rays':>8s} {'best Mrays/s':>12s} {'median':>8s}  mode")
    for k, c in res["cells"].items():
        print(f"{k:34s} {c['rays']:8d} {c['mrays_per_s']:12.1f} {c['median_mrays_per_s']:8.1f}  {c['mode']}")
    if args.json:
        from pipescan.io import write_json

        write_json(args.json, res)
    return res


if __name__ == "__main__":
    main()
