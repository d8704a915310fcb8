"""A thin example of the Python API: score the four detectors on a rendered run and print, per
frame, what the camera's rays could see next to each detector's label and the ring's diameter.

    .venv/bin/python examples/detect_run.py out/demo/quickstart [--calibrate 2]

For the real thing (report.json, report.md with plots, comparisons) use
``python -m pipescan.evaluate RUN --out REPORT`` (see docs/evaluation.md).
"""

from __future__ import annotations

import argparse

from pipescan.evaluate import DEFAULT_DETECTORS, evaluate


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run_dir")
    ap.add_argument("--calibrate", type=int, default=2, help="straight frames at the start used to calibrate")
    args = ap.parse_args(argv)
    report = evaluate([args.run_dir], list(DEFAULT_DETECTORS), calibrate_on=f"0:{args.calibrate}")
    dets = {name: sec for name, sec in report["detectors"].items() if "frames_detail" in sec}
    first = next(iter(dets.values()))["frames_detail"]
    print(f"{'frame':>5} {'s_m':>6} {'truth':16s} " + " ".join(f"{n:>16s}" for n in dets) + "   ring D (mm)")
    for k, fr in enumerate(first):
        labels = []
        for sec in dets.values():
            d = sec["frames_detail"][k]
            lab = d["label"] or "no-data"
            if lab == "t_junction" and d["sides"]:
                lab += f"({','.join(d['sides'])})"
            labels.append(f"{lab:>16s}")
        ring = dets.get("ring", {}).get("frames_detail", [{}] * len(first))[k]
        diam = f"{ring['diameter_mm']:7.2f}" if ring.get("diameter_mm") else ""
        print(f"{fr['frame']:5d} {fr['s_m']:6.2f} {fr['truth']:16s} " + " ".join(labels) + "   " + diam)
    for name, sec in report["detectors"].items():
        if "error" in sec:
            print(f"{name}: {sec['error']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
