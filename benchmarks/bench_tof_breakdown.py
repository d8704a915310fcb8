"""Where a ToF frame's time goes: the Dr.Jit wavefront and each step of the numpy read-out.

Run by hand:  .venv/bin/python benchmarks/bench_tof_breakdown.py [--frames 512] [--batch 64] [--bounces 1]

It backs the breakdown in ``docs/tof.md`` ("Where the time goes"). The scene and ring are those of
``benchmarks/bench_tof.py`` (127 VL53L4CD beams x 64 sub-rays, 100 mm rough-steel tube mesh). For
wavefronts of ``--batch`` frames it times, per frame, in one thread and one after the other:

- ``wavefront``: :meth:`ReturnTracer.launch` + :meth:`ReturnTracer.read` (the Dr.Jit kernel on all
  cores, waited for, copied to numpy): wall time, and core time = wall x Dr.Jit threads;
- ``pulse GEMM``: :meth:`ReturnTracer.finish` (fine nodes to bins);
- ``Poisson draws``: :func:`pipescan.tof.waveform.draw_counts` of each frame (exact per-bin counts);
- ``ambient estimate``: :func:`pipescan.tof.firmware.ambient_estimate` of each frame;
- ``firmware``: :func:`pipescan.tof.firmware.waveform_readout` of the wavefront;
- ``tables``: everything else :meth:`ToFSimulator._readout` does (the frame tables and metadata),
  as the full read-out's time minus the steps above.

The read-out steps are the ones ``_readout`` runs, called the same way; the full read-out is also
timed on its own, so the steps add up to it.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=512)
    ap.add_argument("--batch", type=int, default=64)
    ap.add_argument("--bounces", type=int, default=1)
    ap.add_argument("--preset", default="vl53l4cd")
    args = ap.parse_args(argv)

    from pipescan.backend import select_variant

    info = select_variant()
    import drjit as dr

    from pipescan.ringhead import RingHead
    from pipescan.tof import ToFSimulator, load_preset
    from pipescan.tof import scenes as S
    from pipescan.tof.firmware import ambient_estimate, waveform_readout
    from pipescan.tof.waveform import draw_counts

    load0 = os.getloadavg()[0]
    ring = RingHead(count=127, radius_m=0.015, tilt_deg=30.0)
    sc = S.scene(pipe=S.tube_mesh(0.05, x0=-0.5, x1=3.0, segments=256, rings=2, bsdf=S.rough_steel(0.2)))
    sim = ToFSimulator(sc, ring, load_preset(args.preset, max_bounces=args.bounces))
    p, tr, n, B = sim.preset, sim.tracer, ring.n, args.batch
    nb = p.waveform.n_bins
    acc = dict.fromkeys(["wavefront", "pulse GEMM", "Poisson draws", "ambient estimate", "firmware", "readout total"], 0.0)
    n_calls = max(1, args.frames // B)
    for call in range(n_calls + 2):
        T = np.tile(np.eye(4), (B, 1, 1))
        T[:, 0, 3] = 0.001 * (np.arange(B) + call * B) % 1.0
        Tc, seeds, mc = sim._check(T, list(range(call * B, (call + 1) * B)))
        t0 = time.perf_counter()
        raw = tr.read(tr.launch(Tc, mc))
        t1 = time.perf_counter()
        traced = tr.finish(raw)
        t2 = time.perf_counter()
        truth = sim._truth_batch(Tc, raw)
        # the read-out's steps, called as _readout calls them
        sig = traced["hist"] * sim.signal_per_fraction
        hists = np.empty_like(sig)
        amb = np.full((B, n), sim.ambient_mean)
        t_draw = t_amb = 0.0
        for k in range(B):
            rng = sim._noise_rng(seeds[1][k])
            ta = time.perf_counter()
            hists[k] = draw_counts(sig[k], sim.ambient_mean, rng)
            tb = time.perf_counter()
            amb[k] = ambient_estimate(sim.ambient_mean, nb, n, rng)
            t_draw += tb - ta
            t_amb += time.perf_counter() - tb
        tf0 = time.perf_counter()
        waveform_readout(hists.reshape(B * n, nb), None if traced["alias"] is None else traced["alias"] * sim.signal_per_fraction,
                         sig.reshape(B * n, nb), sim.ambient_mean, tr.sigma_bins, p, np.tile(sim.offset, B),
                         np.tile(sim.scale, B), None, sim.path_factor, ambient_est=amb.ravel())
        t_fw = time.perf_counter() - tf0
        tr0 = time.perf_counter()
        sim._readout(Tc, seeds, traced, truth)
        t_ro = time.perf_counter() - tr0
        if call >= 2:  # the first calls compile and warm the caches
            acc["wavefront"] += t1 - t0
            acc["pulse GEMM"] += t2 - t1
            acc["Poisson draws"] += t_draw
            acc["ambient estimate"] += t_amb
            acc["firmware"] += t_fw
            acc["readout total"] += t_ro
    frames = n_calls * B
    per = {k: v / frames * 1e3 for k, v in acc.items()}
    steps = per["Poisson draws"] + per["ambient estimate"] + per["firmware"]
    per["tables"] = max(per["readout total"] - steps, 0.0)
    threads = dr.thread_count()
    print(f"pipescan ToF breakdown: {info.variant}, {os.cpu_count()} CPUs, Dr.Jit threads {threads}, "
          f"load avg {load0:.2f} at start, {os.getloadavg()[0]:.2f} at end; preset {args.preset}, "
          f"{args.bounces} bounce(s), wavefronts of {B}, {frames} frames")
    print(f"{'step':18s} {'ms/frame':>9s}")
    print(f"{'wavefront':18s} {per['wavefront']:9.3f}   (= {per['wavefront'] * threads:.3f} core-ms on {threads} threads)")
    for k in ("pulse GEMM", "Poisson draws", "ambient estimate", "firmware", "tables"):
        print(f"{k:18s} {per[k]:9.3f}")
    ro = per["readout total"] + per["pulse GEMM"]
    print(f"{'read-out (1 core)':18s} {ro:9.3f}   (pulse GEMM + the numpy read-out)")
    ideal = (per["wavefront"] * threads + ro) / max(threads, 1)
    print(f"ideal overlap on {threads} cores: {ideal:.3f} ms/frame = {1e3 / ideal:.0f} frames/s; "
          f"one after the other: {per['wavefront'] + ro:.3f} ms/frame = {1e3 / (per['wavefront'] + ro):.0f} frames/s")
    return per


if __name__ == "__main__":
    main()
