"""Detector throughput on one core (run by hand: ``.venv/bin/python benchmarks/bench_detect.py``).

Inputs are synthetic (pipescan.detect.synthetic): 640x480 RGB uint8 laser-dot images of a 100 mm
straight pipe and a T-junction, 127 dots; range tables of 127 beams. Prints frames/s per detector
(median of ``--repeats`` timing runs) and the machine conditions.

``--baseline DIR`` (a checkout of another commit, e.g. ``git worktree add /tmp/old <commit>``) also
times that commit's ``ring`` in the same process, interleaved with this one in bursts of 30 frames
(CPU time), so that both see the same load on a shared machine: the old/new ratio is then
meaningful even where the absolute rates are not.

``--ring-loop N`` only runs ``ring`` on the three frames N times (after calibration and two
warm-up rounds), untimed: for counting instructions, which no load changes, e.g.
``valgrind --tool=callgrind python benchmarks/bench_detect.py --ring-loop 20`` minus the same with
``--ring-loop 0``, divided by 60, is the instructions per frame.
"""

from __future__ import annotations

import argparse
import importlib
import os
import platform
import time

import cv2
import numpy as np

from pipescan.detect import make_detector
from pipescan.detect.synthetic import PipeScene, SyntheticCamera, range_frame
from pipescan.ringhead import RingHead

GOALS = {"ring": 300, "beam-residual": 10_000}


CPU_RATES: dict = {}


def rate(fn, frames, seconds: float, repeats: int, key=None) -> float:
    """Median frames/s over ``repeats`` runs of wall time; the CPU-time rate (process_time, which
    excludes time the process was descheduled on a busy machine) goes to ``CPU_RATES[key]``."""
    fn(frames[0])
    rates, cpu = [], []
    for _ in range(repeats):
        n, t0, c0 = 0, time.perf_counter(), time.process_time()
        while time.perf_counter() - t0 < seconds:
            for f in frames:
                fn(f)
            n += len(frames)
        rates.append(n / (time.perf_counter() - t0))
        cpu.append(n / max(time.process_time() - c0, 1e-9))
    CPU_RATES[key] = float(np.median(cpu))
    return float(np.median(rates))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seconds", type=float, default=1.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--baseline", help="a checkout of another commit: time its ring interleaved with this one")
    ap.add_argument("--rounds", type=int, default=40, help="bursts per version with --baseline")
    ap.add_argument("--ring-loop", type=int, default=None, metavar="N", help="only run ring N times over the three frames, untimed (for callgrind)")
    args = ap.parse_args(argv)
    cv2.setNumThreads(1)
    ring = RingHead()
    cam = SyntheticCamera(ring=ring)
    straight, tee = PipeScene(0.05), PipeScene(0.05, "tee", sides=("right",), feature_x_m=0.06)
    imgs = [cam.frame(straight)[0], cam.frame(tee)[0], cam.frame(straight, noise_sigma=40.0, rng=np.random.default_rng(0))[0]]
    tabs = [range_frame(straight, ring), range_frame(tee, ring), range_frame(straight, ring, sigma_m=1e-3, rng=np.random.default_rng(0))]
    noisy_tabs = [range_frame(straight, ring, sigma_m=1e-3, rng=np.random.default_rng(s)) for s in range(1, 11)]
    if args.ring_loop is not None:
        det = make_detector("ring")
        det.calibrate([imgs[0]])
        for _ in range(2):
            for f in imgs:
                det.detect(f)
        for _ in range(args.ring_loop):
            for f in imgs:
                det.detect(f)
        return None
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} logical CPUs, load avg {os.getloadavg()}")
    print(f"python {platform.python_version()}, numpy {np.__version__}, opencv {cv2.__version__}, cv2 threads {cv2.getNumThreads()}")
    if args.baseline:
        return compare_ring(args.baseline, imgs, args.rounds)
    rows = []
    cases = (("ring", imgs), ("study-pattern", imgs[:2]), ("beam-residual", tabs), ("study-quadrant", tabs))
    for name, frames in cases:
        det = make_detector(name)
        det.calibrate(noisy_tabs if name in ("beam-residual", "study-quadrant") else [frames[0]])
        r = rate(det.detect, frames, args.seconds, args.repeats, key=name)
        goal = GOALS.get(name)
        rows.append((name, r, goal))
        mark = "" if goal is None else (" (goal %d: %s)" % (goal, "met" if r >= goal else "NOT met"))
        print(f"{name:15s} {r:10.0f} frames/s  {1e3 / r:8.3f} ms/frame (CPU time: {CPU_RATES[name]:.0f} frames/s){mark}")
    det = make_detector("beam-residual")
    det.calibrate(noisy_tabs)
    batch = (noisy_tabs + [tabs[0]]) * 100
    r = rate(lambda fs: det.detect_batch(fs), [batch], args.seconds, args.repeats, key="batch") * len(batch)
    CPU_RATES["batch"] *= len(batch)
    print(f"{'beam-residual':15s} {r:10.0f} frames/s  {1e3 / r:8.3f} ms/frame (CPU time: {CPU_RATES['batch']:.0f} frames/s)  (detect_batch of 1100 straight frames, 1 mm noise; goal 10000: {'met' if r >= 10000 else 'NOT met'})")
    r = rate(det.detect, noisy_tabs, args.seconds, args.repeats, key="single-straight")
    print(f"{'beam-residual':15s} {r:10.0f} frames/s  {1e3 / r:8.3f} ms/frame  (detect() one at a time on straight frames, 1 mm noise)")
    r = rate(det.detect, [tabs[1]], args.seconds, args.repeats, key="single-tee")
    print(f"{'beam-residual':15s} {r:10.0f} frames/s  {1e3 / r:8.3f} ms/frame  (detect() on a T-junction frame: the full sector analysis)")
    # the study's Hough step on a noisy image (SNR 5): its edge map is dense and HoughCircles slows down
    det = make_detector("study-pattern")
    det.calibrate([imgs[0]])
    t0 = time.perf_counter()
    det.detect(imgs[2])
    print(f"{'study-pattern':15s} {1 / (time.perf_counter() - t0):10.2f} frames/s  on one SNR-5 noisy frame")
    return rows


def compare_ring(baseline: str, imgs, rounds: int):
    """Median CPU-time frames/s of this checkout's ``ring`` and of ``baseline``'s, interleaved."""
    import sys
    import tempfile
    from pathlib import Path

    link = Path(tempfile.mkdtemp()) / "pipescan_baseline"
    link.symlink_to(Path(baseline).resolve() / "pipescan")
    sys.path.insert(0, str(link.parent))
    old_detect = importlib.import_module("pipescan_baseline.detect")  # its relative imports stay inside it
    old_frames = importlib.import_module("pipescan_baseline.frames")
    frames = {"this": imgs, "baseline": [old_frames.CameraFrame(f.image, dict(f.meta)) for f in imgs]}
    dets = {"this": make_detector("ring"), "baseline": old_detect.make_detector("ring")}
    for k, d in dets.items():
        d.calibrate([frames[k][0]])
        for f in frames[k]:
            d.detect(f)
    t = {k: [] for k in dets}
    for r in range(rounds):
        for k in (("baseline", "this") if r % 2 else ("this", "baseline")):
            c0 = time.process_time()
            for _ in range(10):
                for f in frames[k]:
                    dets[k].detect(f)
            t[k].append((time.process_time() - c0) / (10 * len(imgs)))
    for k, v in t.items():
        print(f"ring ({k}{'' if k == 'this' else ': ' + baseline}): {1 / np.median(v):.0f} frames/s of CPU time (median of {rounds} bursts of {10 * len(imgs)} frames), best {1 / min(v):.0f}")
    ratio = float(np.median(np.array(t["baseline"]) / np.array(t["this"])))
    print(f"speed-up over the baseline: {ratio:.2f} (median of the per-pair ratios)")
    return t


if __name__ == "__main__":
    main()
