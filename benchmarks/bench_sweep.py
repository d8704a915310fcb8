"""Sweep throughput: points per minute of the local and Ray back ends against the ideal.

Run by hand:  .venv/bin/python benchmarks/bench_sweep.py [--points 8] [--ray]

Each point renders and evaluates a small dataset (the study's course, 12 frames, camera 320 x 240
at 1 spp and a VL53L4CD ring, ``ring`` and ``beam-residual``), each point with its own seed, in a
fresh cache, so every point does the full work. The ideal is the single-point time (one point in
one worker process, one Dr.Jit thread, measured first) times the number of cores; the local back
end's fraction of it is the issue's figure (goal: >= 80 %). With ``--ray`` the same points run as
Ray tasks on a local Ray instance; Ray's start-up (``ray.init``) is timed apart.
"""

from __future__ import annotations

import argparse
import os
import shutil
import tempfile
import time
from pathlib import Path

import yaml

BASE = {
    "network": "study_course", "chord_tol_mm": 0.2, "seed": 1,
    "trajectory": {"start_m": 0.25, "spacing_m": 0.1, "max_frames": 12},
    "ring_head": {"count": 127, "radius_m": 0.015, "tilt_deg": 30},
    "camera": {"distance_behind_ring_m": 0.15, "fov_x_deg": 90, "width": 320, "height": 240},
    "render": {"spp": 1, "max_depth": 6}, "sensor": {"preset": "imx477"}, "tof": {"preset": "vl53l4cd"},
}


def sweep_file(root: Path, seeds) -> Path:
    (root / "base.yaml").write_text(yaml.safe_dump(BASE))
    doc = {"base": "base.yaml", "mode": "grid", "axes": {"ring_head.tilt_deg": [30]}, "seeds": list(seeds),
           "detectors": ["ring", "beam-residual"], "metrics": ["accuracy"]}
    p = root / "sweep.yaml"
    p.write_text(yaml.safe_dump(doc))
    return p


def timed(args) -> float:
    from pipescan import sweep as S

    t0 = time.perf_counter()
    assert S.main(args) == 0
    return time.perf_counter() - t0


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--points", type=int, default=8)
    ap.add_argument("--ray", action="store_true")
    a = ap.parse_args(argv)
    cores = os.cpu_count() or 1
    load0 = os.getloadavg()[0]
    root = Path(tempfile.mkdtemp(prefix="pipescan-bench-sweep-"))
    try:
        one = timed([str(sweep_file(root, [1000])), "--out", str(root / "o1"), "--cache", str(root / "c1"), "--quiet", "--workers", "1"])
        # the ideal's unit: one point in a spawned worker with one Dr.Jit thread, as the pool runs it
        single = timed([str(sweep_file(root, [1001])), "--out", str(root / "o1b"), "--cache", str(root / "c1b"), "--quiet", "--workers", "2"])
        seeds = list(range(1, a.points + 1))
        t_local = timed([str(sweep_file(root, seeds)), "--out", str(root / "ol"), "--cache", str(root / "cl"), "--quiet", "--workers", str(cores)])
        res = {"cores": cores, "load_start": load0, "single_point_s_in_process": one, "single_point_s_spawned": single,
               "local_s": t_local, "points": a.points}
        ideal_ppm = 60.0 * cores / single
        res["local_points_per_min"] = 60.0 * a.points / t_local
        res["ideal_points_per_min"] = ideal_ppm
        res["local_fraction_of_ideal"] = res["local_points_per_min"] / ideal_ppm
        if a.ray:
            import ray

            t0 = time.perf_counter()
            ray.init(num_cpus=cores, include_dashboard=False, log_to_driver=False)
            res["ray_init_s"] = time.perf_counter() - t0
            t_ray = timed([str(sweep_file(root, seeds)), "--out", str(root / "or"), "--cache", str(root / "cr"), "--quiet", "--backend", "ray"])
            ray.shutdown()
            res["ray_s"] = t_ray
            res["ray_points_per_min"] = 60.0 * a.points / t_ray
            res["ray_fraction_of_ideal"] = res["ray_points_per_min"] / ideal_ppm
        res["load_end"] = os.getloadavg()[0]
    finally:
        shutil.rmtree(root, ignore_errors=True)
    print(f"pipescan sweep benchmark: {cores} cores, load avg {res['load_start']:.2f} at start, {res['load_end']:.2f} at end")
    print(f"single point: {res['single_point_s_in_process']:.1f} s in process, {res['single_point_s_spawned']:.1f} s in a spawned worker "
          f"(the ideal's unit)")
    print(f"local, {cores} workers, {a.points} points: {res['local_s']:.1f} s = {res['local_points_per_min']:.2f} points/min; "
          f"ideal {res['ideal_points_per_min']:.2f}; {res['local_fraction_of_ideal']:.0%} of ideal")
    if a.ray:
        print(f"ray: init {res['ray_init_s']:.1f} s; {a.points} points in {res['ray_s']:.1f} s = {res['ray_points_per_min']:.2f} "
              f"points/min; {res['ray_fraction_of_ideal']:.0%} of ideal")
    return res


if __name__ == "__main__":
    main()
