"""Benchmark: the dataset pipeline against the bare sensors, in one process on one config.

Run:  .venv/bin/python benchmarks/bench_dataset.py [CONFIG] [--frames N] [--set KEY=VALUE ...]

1. Sensors alone: per frame, the camera render, PSF and sensor model, and the ToF ring (what the
   sensor benchmarks time), with nothing written.
2. The dataset pipeline: ``pipescan.render.run`` into a temporary folder: the same work plus the
   ground truth, the EXR/PNG/NPZ/JSON writes, the manifest and the Parquet tables.
3. Sensors alone again, and so on for ``--rounds`` pipeline runs: the machine may be shared, so
   each pipeline run is compared with the sensor runs that bracket it.

Steady state = the median frame time after the first frame. The issue's target: the pipeline
reaches at least 80 % of the sensors' per-frame rate.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def sensors_only(setup, frame_list) -> list[float]:
    from pipescan.camera.sensor import simulate
    from pipescan.render import _sensor_wavelengths, build_sensors
    from pipescan.rng import child_int, child_rng, child_seed

    renderer, tof_sim = build_sensors(setup)
    times = []
    for k, _s, T, _truth in frame_list:
        t = time.perf_counter()
        if renderer is not None:
            img = renderer.render(T, seed=child_int(setup.seed, "render", k))
            rad = img["radiance"]  # the film's filter has applied the lens PSF
            rad = rad if rad.ndim == 3 else rad[..., None]
            radiance_in = rad if setup.sensor.bayer or len(setup.sensor.qe) == 3 else rad[..., 0]
            simulate(radiance_in, setup.sensor, setup.camera.f_number, _sensor_wavelengths(setup),
                     child_rng(setup.seed, "sensor", k))
        if tof_sim is not None:
            tof_sim(T, child_seed(setup.seed, "tof", k))
        times.append(time.perf_counter() - t)
    return times


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("config", nargs="?", default=str(ROOT / "examples" / "quickstart.yaml"))
    ap.add_argument("--frames", type=int, default=12)
    ap.add_argument("--set", action="append", default=[])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--json")
    args = ap.parse_args(argv)
    from pipescan import backend
    from pipescan.config import apply_overrides, load_config
    from pipescan.render import prepare, run
    from pipescan.trajectory import frames

    cfg = apply_overrides(load_config(args.config), args.set + [f"trajectory.max_frames={args.frames}",
                                                               "trajectory.spacing_m=0.02"])
    setup = prepare(cfg)
    backend.select_variant(*setup.backend)
    frame_list = list(frames(setup.network, setup.trajectory))
    sensors, pipes, walls = [], [], []
    # Interleaved rounds (sensors, pipeline, sensors, ...): on a shared machine the load drifts, so
    # each pipeline round is compared with the sensor rounds either side of it.
    sensors.append(float(np.median(sensors_only(setup, frame_list)[1:])))
    for r in range(args.rounds):
        with tempfile.TemporaryDirectory() as d:
            t = time.perf_counter()
            stats = run(setup, Path(d) / "run", progress=False)
            walls.append(time.perf_counter() - t)
        pipes.append(stats["steady_frame_s"])
        sensors.append(float(np.median(sensors_only(setup, frame_list)[1:])))
    ratios = [0.5 * (sensors[i] + sensors[i + 1]) / pipes[i] for i in range(args.rounds)]
    res = {"config": args.config, "frames": len(frame_list), "device": backend._ACTIVE.as_dict().get("variant"),
           "sensors_steady_s": sensors, "pipeline_steady_s": pipes, "pipeline_wall_s": walls,
           "pipeline_load_s": stats["load_s"], "rate_ratios": ratios, "rate_ratio": float(np.median(ratios)),
           "load_average": os.getloadavg()}
    print(f"{len(frame_list)} frames of {Path(args.config).name} ({res['device']}), {args.rounds} rounds, "
          f"load average {res['load_average'][0]:.2f}:")
    print("  sensors alone    steady s/frame: " + "  ".join(f"{x:.3f}" for x in sensors))
    print("  dataset pipeline steady s/frame: " + "  ".join(f"{x:.3f}" for x in pipes))
    print(f"  pipeline / sensors rate per round: " + "  ".join(f"{100 * x:.0f} %" for x in ratios)
          + f"; median {100 * res['rate_ratio']:.0f} %  (target >= 80 %)")
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
