"""Crosstalk between the ring's ToF sensors: range error, signal, openings and speed per firing schedule.

Run by hand:  .venv/bin/python benchmarks/accuracy_tof_crosstalk.py [--frames 64] [--bounces 2]

It backs the firing-schedule table in ``docs/tof.md``. 127 VL53L4CDs on the study's ring head
(r0 15 mm, 30 deg tilt), a 100 mm rough-steel (GGX alpha 0.2) tube mesh, ``--bounces`` scattering
vertices, ``--frames`` frames each through :meth:`ToFSimulator.simulate_many`, for three schedules:
each sensor alone (``slots: 0``), 8 slots and all at once (``slots: 1``), reach 60 deg.

Columns:

- connections per vertex: receivers each scattering vertex is connected to (own + co-firing
  neighbours within reach);
- straight: the median of ``range_m - analytic range`` over every valid beam and frame;
- signal: the median signal (counts) of the valid beams in the straight pipe;
- opening: a 90 deg wall opening (phi 45..135 deg, from 20 mm ahead of the ring to 0.4 m): of the
  beams whose central ray leaves through it (truth ``nothing``), the fraction still reporting a
  valid range;
- frames/s of the straight run (the machine is shared: the load average is printed).
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np


def main(argv=None) -> list:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=64)
    ap.add_argument("--bounces", type=int, default=2)
    ap.add_argument("--reach-deg", type=float, default=60.0)
    args = ap.parse_args(argv)

    from pipescan.backend import select_variant

    info = select_variant()
    from pipescan.ringhead import RingHead
    from pipescan.tof import ToFSimulator, load_preset
    from pipescan.tof import scenes as S

    load0 = os.getloadavg()[0]
    ring = RingHead(count=127, radius_m=0.015, tilt_deg=30.0)
    steel = S.rough_steel(0.2)
    straight = S.scene(pipe=S.tube_mesh(0.05, segments=256, bsdf=steel))
    opening = S.scene(pipe=S.tube_mesh(0.05, segments=360, bsdf=steel, hole=(0.02, 0.4, 45.0, 135.0)))
    expect = ring.straight_range_m(0.05)
    poses = np.tile(np.eye(4), (args.frames, 1, 1))
    poses[:, 0, 3] = 0.0005 * np.arange(args.frames)  # 0.5 mm apart: new poses, same geometry
    seeds = list(range(args.frames))
    rows = []
    for name, slots in (("each alone (slots: 0)", 0), ("slots: 8", 8), ("all at once (slots: 1)", 1)):
        p = load_preset("vl53l4cd", max_bounces=args.bounces,
                        firing={"slots": slots, "crosstalk_reach_deg": args.reach_deg})
        sim = ToFSimulator(straight, ring, p)
        list(sim.simulate_many(poses[:2], seeds[:2], batch=2))  # compile
        t0 = time.perf_counter()
        frames = list(sim.simulate_many(poses, seeds, batch=min(64, args.frames)))
        fps = len(frames) / (time.perf_counter() - t0)
        st = np.stack([f.table["status"] for f in frames])
        rng_m = np.stack([f.table["range_m"] for f in frames])
        sig = np.stack([f.table["signal"] for f in frames])
        valid = st == "valid"
        err_mm = np.median((rng_m - expect)[valid]) * 1e3
        sim_o = ToFSimulator(opening, ring, p)
        fo = list(sim_o.simulate_many(poses, seeds, batch=min(64, args.frames)))
        into = np.stack([f.table["hit_kind"] for f in fo]) == "nothing"
        still = (np.stack([f.table["status"] for f in fo]) == "valid") & into
        conn = 1 + int((sim.tracer.neighbours >= 0).sum(axis=1).mean().round()) if sim.tracer.neighbours.size else 1
        rows.append({"firing": name, "connections": conn, "median_error_mm": float(err_mm),
                     "signal": float(np.median(sig[valid])), "opening_valid": float(still.sum() / max(into.sum(), 1)),
                     "frames_per_s": fps})
    print(f"pipescan ToF crosstalk: {info.variant}, {os.cpu_count()} CPUs, load avg {load0:.2f} at start, "
          f"{os.getloadavg()[0]:.2f} at end; 127 x vl53l4cd, {args.bounces} bounces, {args.frames} frames, reach {args.reach_deg:g} deg")
    print(f"{'firing':24s} {'conn/vertex':>11s} {'straight err mm':>15s} {'signal':>8s} {'opening valid':>13s} {'frames/s':>8s}")
    for r in rows:
        print(f"{r['firing']:24s} {r['connections']:11d} {r['median_error_mm']:15.1f} {r['signal']:8.0f} "
              f"{r['opening_valid']:13.1%} {r['frames_per_s']:8.0f}")
    return rows


if __name__ == "__main__":
    main()
