"""``python -m pipescan.report compare REPORT_A REPORT_B [...] --out DIR``: reports side by side.

Each ``REPORT`` is a report folder written by ``python -m pipescan.evaluate`` (or its
``report.json``). ``DIR/compare.md`` holds, per detector, the headline metrics of every report
with the change from the first one, overlaid plots (accuracy and false alarms per detector, the
detection distance of each feature), and the study-style summary table of each report.

The study-style table (features x detectors, as the study's Tables 5.x) is filled with this rule,
from the measured results: a feature kind is **detected** by a detector when, for every feature
of that kind in the course that the sensor's rays reached, at least one scored frame of it was
given the right label (for ``straight``: when most straight-truth frames were labelled
straight); **not always** when some of those features were and some were not; **not detected**
when none was; **NA** when the course has no such feature, or no ray of the sensor reached one.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from .errors import ConfigError

STUDY_KINDS = (("straight", ("straight",)), ("T-junction", ("t_junction",)),
               ("bend", ("bend_left", "bend_right", "bend_up", "bend_down")), ("crack", ("crack",)), ("obstacle", ("obstacle",)))


def load_report(path) -> dict:
    p = Path(path)
    p = p / "report.json" if p.is_dir() else p
    if not p.is_file():
        raise ConfigError("report compare", "REPORT", str(path), "a report folder from python -m pipescan.evaluate (holding report.json)")
    try:
        rep = json.loads(p.read_text())
    except (OSError, ValueError):
        raise ConfigError("report compare", "REPORT", str(p), "a readable report.json") from None
    if not isinstance(rep, dict) or "detectors" not in rep:
        raise ConfigError("report compare", "REPORT", str(p), "a report.json written by python -m pipescan.evaluate")
    rep["_path"] = str(p.parent)
    return rep


def study_cell(sec: dict, labels: tuple) -> str:
    """One cell of the study-style table (see the module docstring for the rule)."""
    if "error" in sec or sec.get("accuracy") is None:
        return "NA"
    if labels == ("straight",):
        k = sec["per_kind"].get("straight")
        if not k or not k["frames"]:
            return "NA"
        return "detected" if k["recall"] >= 0.5 else "not detected"
    inst = [d for d in sec["detection_distance_m"] if d["label"] in labels and d["reached"]]
    if not inst:
        return "NA"
    hit = [d["first_correct_s_m"] is not None for d in inst]
    return "detected" if all(hit) else ("not always" if any(hit) else "not detected")


def study_table(rep: dict) -> str:
    names = list(rep["detectors"])
    lines = ["| feature | " + " | ".join(f"{n} ({rep['detectors'][n]['system']})" for n in names) + " |",
             "|---|" + "---|" * len(names)]
    for kind, labels in STUDY_KINDS:
        lines.append(f"| {kind} | " + " | ".join(study_cell(rep["detectors"][n], labels) for n in names) + " |")
    return "\n".join(lines)


def _metric(sec, key):
    if "error" in sec:
        return None
    if key == "diameter_mean_mm":
        d = sec.get("diameter_error_mm")
        return None if d is None else d["mean"]
    if key == "centring_offset_rms_mm":
        c = sec.get("centring")
        return None if c is None else c["offset_error_mm"]["rms"]
    if key == "event_recall":
        return (sec.get("events") or {}).get("recall")
    return sec.get(key)


METRICS = (("accuracy", "{:.1%}", "{:+.1%}"), ("false_alarms_per_m", "{:.2f}", "{:+.2f}"),
           ("diameter_mean_mm", "{:+.2f}", "{:+.2f}"), ("centring_offset_rms_mm", "{:.2f}", "{:+.2f}"), ("event_recall", "{:.0%}", "{:+.0%}"), ("frames_per_s", "{:.0f}", "{:+.0f}"))


def compare(reports: list, out: Path) -> Path:
    from .evaluate import _umask  # noqa: F401  (same permission rules)
    from .io import write_text
    from .report_plots import _plt

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    names = []
    for r in reports:
        names += [n for n in r["detectors"] if n not in names]
    tags = [f"{chr(65 + i)}" for i in range(len(reports))]
    lines = ["# Comparison of evaluation reports", ""]
    lines += [f"- **{t}**: `{r['_path']}` ({r['network']['name']}, {', '.join(r['datasets'])})" for t, r in zip(tags, reports)]
    lines += ["", "Change columns are against report A.", ""]
    for key, fmt, dfmt in METRICS:
        lines += [f"## {key}", "", "| detector | " + " | ".join(tags) + " | " + " | ".join(f"{t} - A" for t in tags[1:]) + " |",
                  "|---|" + "---|" * (2 * len(tags) - 1)]
        for n in names:
            vals = [_metric(r["detectors"][n], key) if n in r["detectors"] else None for r in reports]
            cells = ["-" if v is None else fmt.format(v) for v in vals]
            deltas = ["-" if v is None or vals[0] is None else dfmt.format(v - vals[0]) for v in vals[1:]]
            lines.append(f"| {n} | " + " | ".join(cells) + (" | " + " | ".join(deltas) if deltas else "") + " |")
        lines.append("")
    # overlaid plots
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.6))
    w = 0.8 / len(reports)
    x = np.arange(len(names))
    for i, (t, r) in enumerate(zip(tags, reports)):
        acc = [_metric(r["detectors"].get(n, {"error": 1}), "accuracy") for n in names]
        fa = [_metric(r["detectors"].get(n, {"error": 1}), "false_alarms_per_m") for n in names]
        axes[0].bar(x + i * w, [np.nan if a is None else a for a in acc], w, label=t)
        axes[1].bar(x + i * w, [np.nan if a is None else a for a in fa], w, label=t)
    for ax, title in zip(axes, ("accuracy (scored frames)", "false alarms per metre")):
        ax.set_xticks(x + 0.4 - w / 2, names, fontsize=8, rotation=20)
        ax.set_title(title, fontsize=9)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "compare_metrics.png", dpi=110)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(10, 3.4))
    for t, r, m in zip(tags, reports, ("o", "s", "^", "D", "v", "x")):
        for n in names:
            sec = r["detectors"].get(n)
            if not sec or "error" in sec:
                continue
            pts = [(d["s_start_m"], d["detection_distance_m"]) for d in sec["detection_distance_m"] if d["detection_distance_m"] is not None]
            if pts:
                ax.plot(*zip(*pts), m, label=f"{t}: {n}", alpha=0.8)
    ax.set_xlabel("feature start s (m)")
    ax.set_ylabel("detection distance (m)")
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(out / "compare_detection_distance.png", dpi=110)
    plt.close(fig)
    lines += ["![metrics](compare_metrics.png)", "", "![detection distance](compare_detection_distance.png)", ""]
    rule = __doc__.split("The study-style table")[1].strip().replace("\n", " ")
    lines += ["## Study-style summary", "", "The study-style table " + rule, ""]
    for t, r in zip(tags, reports):
        lines += [f"### {t}: {r['network']['name']}", "", study_table(r), ""]
    write_text(out / "compare.md", "\n".join(lines) + "\n")
    return out / "compare.md"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pipescan.report", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("compare", help="set evaluation reports side by side")
    c.add_argument("reports", nargs="+")
    c.add_argument("--out", required=True)
    args = ap.parse_args(argv)
    try:
        reps = [load_report(p) for p in args.reports]
        page = compare(reps, Path(args.out))
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"comparison: {page}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
