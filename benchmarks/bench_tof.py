"""Benchmark the ToF ring: frames/s for direct and multipath returns vs the ray-cast ceiling.

Run by hand:  .venv/bin/python benchmarks/bench_tof.py [--frames 300] [--preset vl53l4cd] [--json out.json]

Modes: one frame per call (frozen with ``dr.freeze`` or not), ``simulate_batch`` of ``--batch``
frames per wavefront, and ``simulate_many`` (wavefronts of ``--batch`` frames, the next one running
on Dr.Jit's thread pool while this thread does the current one's noise and firmware). Figures are per
frame. "trace-only" is ``ReturnTracer.trace_batch`` alone: the Dr.Jit wavefront (sub-rays,
BSDF, shadow rays, histogram deposit) and the pulse mapping to bins, without noise or firmware.

Scene: a 100 mm bore, 3 m triangle-mesh tube (rough steel), the 127-slot ring head, 64 sub-rays per
beam (8,128 sub-rays + 127 central truth rays per frame). The robot advances 1 mm per frame, so
every frame has a new pose. Figures are measured in the same run, since the machine is shared:
the ray-cast ceiling is ``scene.ray_intersect_preliminary`` on the same number of rays, evaluated
on its own (one kernel per frame), and "fraction of ceiling" = achieved frames/s / ceiling frames/s.
A direct return needs two rays per sub-ray (the incident ray and the shadow ray to the receiver),
so the "2-ray" ceiling adds ``scene.ray_test`` of as many rays, from the wall hits to the receivers.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np


def _pose(k):
    T = np.eye(4)
    T[0, 3] = 0.001 * (k % 1000)
    return T


def _time_frames(fn, frames, warm=5):
    for k in range(warm):
        fn(k)
    t0 = time.perf_counter()
    for k in range(frames):
        fn(warm + k)
    return (time.perf_counter() - t0) / frames


def ceilings(sc, g, frames_per_kernel: int, n_calls: int) -> dict:
    """Raw ray-cast times per frame for the rays of ``frames_per_kernel`` frames in one kernel.

    ``prelim``: ``ray_intersect_preliminary`` of every sub-ray and truth ray (the faster of
    Embree's coherent and incoherent modes; incoherent won here). ``full_si``: ``ray_intersect``
    (a surface interaction). ``shadow``: ``ray_test`` from each wall hit to its receiver, the
    second ray a direct return needs. The 2-ray ceiling is ``prelim + shadow``.
    """
    import drjit as dr
    import mitsuba as mi

    ray = mi.Ray3f(g["o"], g["d"])

    def moved(k):
        return mi.Vector3f(dr.opaque(mi.Float, 0.001 * (k % 1000)), 0, 0)

    def prelim(k, coherent=False):
        pi = sc.ray_intersect_preliminary(
            mi.Ray3f(ray.o + moved(k), ray.d), coherent=coherent
        )
        dr.eval(pi.t, pi.prim_index, pi.shape)
        dr.sync_thread()

    def full_si(k):
        si = sc.ray_intersect(mi.Ray3f(ray.o + moved(k), ray.d))
        dr.eval(si.t, si.p, si.n, si.wi)
        dr.sync_thread()

    si0 = sc.ray_intersect(ray)
    hit_p = mi.Point3f(dr.select(si0.is_valid(), si0.p, ray.o))
    dr.eval(hit_p)

    def shadow(k):
        d = g["rx"] - hit_p
        occ = sc.ray_test(mi.Ray3f(hit_p + moved(k) + d * 1e-4, d, 0.9998))
        dr.eval(occ)
        dr.sync_thread()

    n = max(1, n_calls)
    t_pre = (
        min(_time_frames(prelim, n), _time_frames(lambda k: prelim(k, True), n))
        / frames_per_kernel
    )
    t_si = _time_frames(full_si, n) / frames_per_kernel
    # the exact models cast one ray per beam and no shadow ray: their 2-ray ceiling is prelim
    t_sh = _time_frames(shadow, n) / frames_per_kernel if "rx" in g else 0.0
    n_rays = dr.width(g["o"]) // frames_per_kernel
    return {
        "frames_per_kernel": frames_per_kernel,
        "prelim_ms": t_pre * 1e3,
        "prelim_rays_per_s": n_rays / t_pre,
        "prelim_frames_per_s": 1 / t_pre,
        "full_si_ms": t_si * 1e3,
        "full_si_frames_per_s": 1 / t_si,
        "shadow_ms": t_sh * 1e3,
        "two_ray_ms": (t_pre + t_sh) * 1e3,
        "two_ray_frames_per_s": 1 / (t_pre + t_sh),
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--preset", default="vl53l4cd")
    ap.add_argument("--sub-rays", type=int, default=64)
    ap.add_argument(
        "--batch", type=int, default=16, help="frames per wavefront in batch mode"
    )
    ap.add_argument(
        "--threads", type=int, default=0, help="Dr.Jit worker threads (0: leave as is)"
    )
    ap.add_argument(
        "--firing-slots",
        type=int,
        default=0,
        help="ring time slots (0: each sensor alone; 1: all at once, full crosstalk)",
    )
    ap.add_argument("--crosstalk-reach-deg", type=float, default=60.0)
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)

    from pipescan.backend import select_variant

    info = select_variant()
    import drjit as dr

    from pipescan.ringhead import RingHead
    from pipescan.tof import ToFSimulator, load_preset
    from pipescan.tof import scenes as S

    if args.threads:
        dr.set_thread_count(args.threads)
    ring = RingHead(count=127, radius_m=0.015, tilt_deg=30.0)
    sc = S.scene(
        pipe=S.tube_mesh(
            0.05, x0=-0.5, x1=3.0, segments=256, rings=2, bsdf=S.rough_steel(0.2)
        )
    )
    res = {
        "machine": {
            "cpus": os.cpu_count(),
            "loadavg_start": os.getloadavg(),
            "platform": platform.platform(),
            "variant": info.variant,
            "drjit_threads": dr.thread_count(),
            "mitsuba": info.mitsuba_version,
            "drjit": info.drjit_version,
        },
        "rays_per_frame": None,
        "modes": {},
    }

    # --- ceilings: raw ray casts of the same rays, same run, one frame and B frames per kernel
    geom_sim = ToFSimulator(
        sc,
        ring,
        load_preset(args.preset, beam={"sub_rays": args.sub_rays}, max_bounces=1),
    )
    n_rays = geom_sim.tracer.rays_per_frame
    res["rays_per_frame"] = n_rays
    res["ceiling"] = {
        "1": ceilings(sc, geom_sim.tracer._g(1), 1, args.frames),
        str(args.batch): ceilings(
            sc, geom_sim.tracer._g(args.batch), args.batch, args.frames // args.batch
        ),
    }

    B = args.batch
    for label, mb in (("direct", 1), ("multipath-2", 2), ("multipath-3", 3)):
        for frozen, batch, many in (
            (True, 1, False),
            (False, 1, False),
            (True, B, False),
            (True, B, True),
        ):
            p = load_preset(
                args.preset,
                beam={"sub_rays": args.sub_rays},
                max_bounces=mb,
                firing={
                    "slots": args.firing_slots,
                    "crosstalk_reach_deg": args.crosstalk_reach_deg,
                },
            )
            sim = ToFSimulator(sc, ring, p, freeze=frozen)
            t_first = time.perf_counter()
            sim(_pose(0), 0)
            t_first = time.perf_counter() - t_first
            poses = np.stack([_pose(k) for k in range(batch)])
            n_calls = max(1, args.frames // batch)
            t_trace = (
                _time_frames(
                    lambda k, sim=sim, poses=poses: sim.tracer.trace_batch(
                        poses + 0.0001 * k, list(range(k, k + len(poses)))
                    ),
                    n_calls,
                )
                / batch
            )
            if (
                many
            ):  # one call for the whole run: the pipeline needs a stream of wavefronts
                run_poses = np.stack([_pose(k) for k in range(n_calls * batch)])
                t0 = time.perf_counter()
                for _ in sim.simulate_many(
                    run_poses, list(range(len(run_poses))), batch=batch
                ):
                    pass
                t_frame = (time.perf_counter() - t0) / len(run_poses)
            else:
                t_frame = (
                    _time_frames(
                        lambda k, sim=sim, poses=poses: sim.simulate_batch(
                            poses + 0.0001 * k, list(range(k, k + len(poses)))
                        ),
                        n_calls,
                        warm=2,
                    )
                    / batch
                )
            # kernels per frame, and compilations in steady state, counted in a separate pass:
            # switching on the kernel history changes the JIT flags, which re-records a frozen
            # function once (so the two warm-up calls), and that must not fall into the timing
            one = lambda k, sim=sim, poses=poses: sim.simulate_batch(
                poses + 0.0001 * k, list(range(k, k + len(poses)))
            )
            dr.set_flag(dr.JitFlag.KernelHistory, True)
            one(10_000)
            one(10_001)
            dr.kernel_history()
            n_hist = 4
            for k in range(n_hist):
                one(20_000 + k)
            hist = dr.kernel_history()
            dr.set_flag(dr.JitFlag.KernelHistory, False)
            jit = [h for h in hist if h.get("type") == dr.KernelType.JIT]
            misses = sum(1 for h in jit if not h.get("cache_hit", True))
            key = (
                label
                + ("" if frozen else " (not frozen)")
                + (f" batch {batch}" if batch > 1 and not many else "")
                + (f" pipelined {batch}" if many else "")
            )
            cb = res["ceiling"][str(batch)]  # the ceiling at the same wavefront size
            res["modes"][key] = {
                "max_bounces": mb,
                "frozen": frozen,
                "batch": batch,
                "first_frame_s": t_first,
                "trace_ms": t_trace * 1e3,
                "frame_ms": t_frame * 1e3,
                "frames_per_s": 1 / t_frame,
                "trace_frames_per_s": 1 / t_trace,
                "ceiling_frames_per_kernel": cb["frames_per_kernel"],
                "fraction_of_prelim_ceiling": (1 / t_frame) / cb["prelim_frames_per_s"],
                "fraction_of_two_ray_ceiling": (1 / t_frame)
                / cb["two_ray_frames_per_s"],
                "trace_fraction_of_two_ray_ceiling": (1 / t_trace)
                / cb["two_ray_frames_per_s"],
                "jit_kernels_per_call": len(jit) / n_hist,
                "kernel_cache_misses_steady_state": misses,
            }
    res["machine"]["loadavg_end"] = os.getloadavg()

    print(
        f"pipescan ToF benchmark: {info.variant}, {res['machine']['cpus']} CPUs, Dr.Jit threads "
        f"{res['machine']['drjit_threads']}, load avg at start {res['machine']['loadavg_start'][0]:.2f}, "
        f"end {res['machine']['loadavg_end'][0]:.2f}"
    )
    print(
        f"rays per frame: {n_rays} ({ring.n} beams x {args.sub_rays} sub-rays + {ring.n} truth rays), preset {args.preset}, firing slots {args.firing_slots} (reach {args.crosstalk_reach_deg:g} deg)"
    )
    for c in res["ceiling"].values():
        print(
            f"ceiling, {c['frames_per_kernel']} frame(s) per kernel: ray_intersect_preliminary "
            f"{c['prelim_ms']:.3f} ms/frame = {c['prelim_rays_per_s'] / 1e6:.1f} Mrays/s = "
            f"{c['prelim_frames_per_s']:.0f} frames/s; full ray_intersect {c['full_si_ms']:.3f} ms; "
            f"shadow rays {c['shadow_ms']:.3f} ms; 2-ray ceiling {c['two_ray_frames_per_s']:.0f} frames/s"
        )
    print(
        f"{'mode':34s} {'frames/s':>9s} {'trace-only/s':>12s} {'of prelim':>9s} {'of 2-ray':>9s} "
        f"{'trace of 2-ray':>14s} {'kern/call':>9s} {'misses':>6s} {'first s':>7s}"
    )
    for k, m in res["modes"].items():
        print(
            f"{k:34s} {m['frames_per_s']:9.0f} {m['trace_frames_per_s']:12.0f} {m['fraction_of_prelim_ceiling']:9.1%} "
            f"{m['fraction_of_two_ray_ceiling']:9.1%} {m['trace_fraction_of_two_ray_ceiling']:14.1%} "
            f"{m['jit_kernels_per_call']:9.1f} {m['kernel_cache_misses_steady_state']:6d} {m['first_frame_s']:7.2f}"
        )
    if args.json:
        from pipescan.io import write_json

        write_json(args.json, res)
    return res


if __name__ == "__main__":
    main()
