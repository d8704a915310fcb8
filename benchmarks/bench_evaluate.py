"""Evaluation overhead: what ``pipescan.evaluate`` adds to the time of the detectors themselves.

Run by hand:  .venv/bin/python benchmarks/bench_evaluate.py [DATASET] [--repeats 3]

Without a dataset it renders ``examples/quickstart.yaml`` into a temporary folder first. The
frames are loaded once; then, in the same run and alternating, it times

- the detectors alone: ``calibrate`` on the calibration frames and ``detect`` on every frame, for
  the four detectors (``ring``, ``study-pattern``, ``beam-residual``, ``study-quadrant``);
- the evaluation of the same detectors on the same loaded frames: the visibility truth (recorded in
  the dataset by the renderer), frame truths, the same calibrations and detections, the tracker
  and every metric (:func:`pipescan.evaluate.evaluate_detector`).

The overhead is (evaluation - detectors) / detectors, best of ``--repeats`` each (goal: < 10 %).
Report writing (JSON, Markdown, PNG plots) is timed apart: it is once per report, not per frame.
"""

from __future__ import annotations

import argparse
import os
import shutil
import tempfile
import time
from pathlib import Path


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dataset", nargs="?")
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args(argv)
    from pipescan import evaluate as E
    from pipescan.detect import make_detector

    tmp = None
    load0 = os.getloadavg()[0]
    if a.dataset is None:
        from pipescan.config import load_config
        from pipescan.render import prepare, run

        tmp = Path(tempfile.mkdtemp(prefix="pipescan-bench-eval-"))
        run(prepare(load_config("examples/quickstart.yaml")), tmp / "ds", progress=False)
        a.dataset = str(tmp / "ds")
    try:
        view = E.DatasetView(a.dataset)
        dets = list(E.DEFAULT_DETECTORS)
        vis = E.visibility(view)
        cal, skip, desc = E.calibration_frames(view, vis, None, E.MAX_CALIBRATION_FRAMES)

        def detectors_alone():
            for name in dets:
                system = E.SYSTEM_OF[name]
                d = make_detector(name)
                d.calibrate([E._sensor_input(f, system) for f in cal if E.has_data(f, system)])
                for f in view.frames:
                    if E.has_data(f, system):
                        d.detect(E._sensor_input(f, system))

        def evaluation():
            v = E.visibility(view)
            c, sk, ds = E.calibration_frames(view, v, None, E.MAX_CALIBRATION_FRAMES)
            return {name: E.evaluate_detector(name, view, v, c, sk, ds) for name in dets}

        t_det, t_eval = [], []
        for _ in range(a.repeats):
            t0 = time.perf_counter()
            detectors_alone()
            t_det.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            secs = evaluation()
            t_eval.append(time.perf_counter() - t0)
        rep = E.evaluate([a.dataset], dets)
        out = Path(tempfile.mkdtemp(prefix="pipescan-bench-report-")) / "r"
        t0 = time.perf_counter()
        E.write_report(rep, out)
        t_write = time.perf_counter() - t0
        shutil.rmtree(out.parent, ignore_errors=True)
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)
    best_det, best_eval = min(t_det), min(t_eval)
    res = {"frames": len(view.frames), "detectors_s": best_det, "evaluation_s": best_eval,
           "overhead": (best_eval - best_det) / best_det, "report_write_s": t_write,
           "load_start": load0, "load_end": os.getloadavg()[0], "sections": list(secs)}
    print(f"pipescan evaluation benchmark: {res['frames']} frames of {a.dataset}, {os.cpu_count()} CPUs, "
          f"load avg {load0:.2f} at start, {res['load_end']:.2f} at end")
    print(f"detectors alone (calibrate + detect, 4 detectors): {best_det:.3f} s; full evaluation of them: "
          f"{best_eval:.3f} s; overhead {res['overhead']:+.1%} (best of {a.repeats})")
    print(f"report writing (JSON, Markdown, plots), once per report: {t_write:.2f} s")
    return res


if __name__ == "__main__":
    main()
