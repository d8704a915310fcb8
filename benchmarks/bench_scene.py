"""Benchmark: building networks of 10, 100 and 1000 segments (layout + CSG mesh).

Run by hand: ``python benchmarks/bench_scene.py [--tol-mm 0.01] [--sizes 10,100,1000]``.
The networks zig-zag (straight, elbow left, straight, elbow right, with a tee every 10 segments)
so they never cross themselves. Reports seconds, triangles and seconds per segment, and the
growth exponent between sizes (1.0 = linear). Layout includes the self-intersection check
(:mod:`pipescan.scene.collide`); mesh includes the check against the analytic bore. A two-segment
network is built first, untimed, so that imports do not count against the smallest size.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import time

from pipescan.scene.network import Network


def zigzag(n: int) -> dict:
    segs = []
    turn = "left"
    for i in range(n):
        k = i % 4
        if i % 10 == 9:
            segs.append({"kind": "tee", "branch": "up", "stub_length_mm": 100})
        elif k in (0, 2):
            segs.append({"kind": "straight", "length_mm": 300})
        else:
            segs.append({"kind": "elbow", "angle_deg": 90, "bend_radius_mm": 150, "turn": turn})
            turn = "right" if turn == "left" else "left"
    return {"name": f"zigzag{n}", "bore_mm": 100, "wall_mm": 4, "material": "mill_scale_steel", "segments": segs}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--tol-mm", type=float, default=0.01)
    ap.add_argument("--sizes", default="10,100,1000")
    args = ap.parse_args()
    sizes = [int(s) for s in args.sizes.split(",")]
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores; chord tol {args.tol_mm} mm")
    rows = []
    Network.from_dict(zigzag(2), chord_tol_m=args.tol_mm / 1000).mesh  # warm-up: imports, not timed
    for n in sizes:
        t0 = time.perf_counter()
        net = Network.from_dict(zigzag(n), chord_tol_m=args.tol_mm / 1000)
        t1 = time.perf_counter()
        mesh = net.mesh
        t2 = time.perf_counter()
        rows.append((n, t1 - t0, t2 - t1, len(mesh.faces)))
        print(f"{n:5d} segments: layout {t1 - t0:7.3f} s, mesh {t2 - t1:7.2f} s, {len(mesh.faces):9d} triangles, "
              f"{(t2 - t0) / n * 1e3:7.1f} ms/segment", flush=True)
    for (n0, a0, b0, _), (n1, a1, b1, _) in zip(rows, rows[1:]):
        print(f"growth {n0}->{n1}: exponent {math.log((a1 + b1) / (a0 + b0)) / math.log(n1 / n0):.2f} (1.0 = linear)")


if __name__ == "__main__":
    main()
