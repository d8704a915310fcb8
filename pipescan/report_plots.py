"""Figures and Markdown pages for evaluation reports (matplotlib, Agg; PNG files).

:func:`evaluation_figures` draws, from a ``report.json`` dict: a timeline strip along the path
(what each sensor could see, and each detector's label per frame), one confusion matrix per
detector, the diameter against distance travelled, and each feature's detection distance beside
its geometric limit. :func:`evaluation_markdown` writes the readable page around them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .labels import LABELS

COLOURS = {
    "straight": "#d9d9d9", "t_junction": "#1f77b4", "bend_left": "#2ca02c", "bend_right": "#98df8a",
    "bend_up": "#9467bd", "bend_down": "#c5b0d5", "crack": "#d62728", "obstacle": "#ff7f0e",
    "diameter_change": "#8c564b", "unknown": "#ffffff", None: "#000000",
}


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _ok(report):
    return {k: v for k, v in report["detectors"].items() if "error" not in v and v.get("status") != "no data"}


def timeline(report: dict, path: Path) -> None:
    plt = _plt()
    dets = _ok(report)
    rows = []
    seen = set()
    for name, sec in dets.items():
        if sec["system"] not in seen:
            seen.add(sec["system"])
            rows.append((f"{sec['system']} could see", [(f["s_m"], f["truth"] if not f["no_data"] else None) for f in sec["frames_detail"]]))
        rows.append((name, [(f["s_m"], f["label"]) for f in sec["frames_detail"]]))
    fig, ax = plt.subplots(figsize=(11, 0.5 * len(rows) + 1.6))
    for r, (_name, cells) in enumerate(rows):
        s = np.array([c[0] for c in cells])
        w = np.median(np.diff(s)) if len(s) > 1 else 0.05
        for x, lab in cells:
            ax.barh(r, w, left=x - w / 2, color=COLOURS.get(lab, "#000000"), edgecolor="none", height=0.8)
    for f in report["network"]["features"]:
        ax.axvspan(f["s_start_m"], max(f["s_end_m"], f["s_start_m"] + 0.01), color="k", alpha=0.08)
        ax.text(f["s_start_m"], len(rows) - 0.3, f["kind"], fontsize=7, va="bottom")
    ax.set_yticks(range(len(rows)), [r[0] for r in rows])
    ax.invert_yaxis()
    ax.set_xlabel("distance travelled s (m)")
    used = sorted({c[1] for _n, cells in rows for c in cells if c[1] is not None}, key=lambda x: LABELS.index(x))
    handles = [plt.Rectangle((0, 0), 1, 1, color=COLOURS[u], ec="k", lw=0.3) for u in used] + [plt.Rectangle((0, 0), 1, 1, color="k")]
    ax.legend(handles, used + ["no data"], ncol=6, fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.22))
    ax.set_title("truth (what each sensor's rays reached) and each detector's label per frame; grey bands: features")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def confusion(name: str, sec: dict, path: Path) -> None:
    plt = _plt()
    labels = sec["confusion"]["labels"]
    m = np.array(sec["confusion"]["matrix"])
    keep = [i for i in range(len(labels)) if m[i].sum() or m[:, i].sum()]
    m = m[np.ix_(keep, keep)]
    lab = [labels[i] for i in keep]
    fig, ax = plt.subplots(figsize=(1.0 + 0.6 * len(lab), 0.8 + 0.55 * len(lab)))
    norm = m / np.maximum(m.sum(axis=1, keepdims=True), 1)
    ax.imshow(norm, cmap="Blues", vmin=0, vmax=1)
    for i in range(len(lab)):
        for j in range(len(lab)):
            if m[i, j]:
                ax.text(j, i, str(m[i, j]), ha="center", va="center", fontsize=8, color="w" if norm[i, j] > 0.6 else "k")
    ax.set_xticks(range(len(lab)), lab, rotation=45, ha="right", fontsize=8)
    ax.set_yticks(range(len(lab)), lab, fontsize=8)
    ax.set_xlabel("reported")
    ax.set_ylabel("truth")
    ax.set_title(f"{name}: frames (row-normalised colour)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def diameter(report: dict, path: Path) -> bool:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(9, 3.2))
    any_d = False
    truth_drawn = False
    for name, sec in _ok(report).items():
        fr = [f for f in sec["frames_detail"] if f["diameter_mm"] is not None]
        if not fr:
            continue
        any_d = True
        ax.plot([f["s_m"] for f in fr], [f["diameter_mm"] for f in fr], ".", ms=4, label=name)
        if not truth_drawn:
            tr = [f for f in sec["frames_detail"] if f["truth_diameter_mm"] is not None]
            ax.plot([f["s_m"] for f in tr], [f["truth_diameter_mm"] for f in tr], "k-", lw=1, label="bore at the wall hits (truth)")
            truth_drawn = True
    ax.set_xlabel("distance travelled s (m)")
    ax.set_ylabel("diameter (mm)")
    if any_d:
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return any_d


def detection_distance(report: dict, path: Path) -> None:
    plt = _plt()
    dets = _ok(report)
    feats = None
    for sec in dets.values():
        feats = [d for d in sec["detection_distance_m"] if d["label"] not in ("unknown",)]
        break
    if not feats:
        return
    fig, ax = plt.subplots(figsize=(max(5, 1.4 * len(feats)), 3.4))
    width = 0.8 / (len(dets) + 1)
    x = np.arange(len(feats))
    lim = [d["geometric_limit_m"] if d["geometric_limit_m"] is not None else np.nan for d in feats]
    ax.bar(x, lim, width, color="k", alpha=0.25, label="geometric limit (first ray to reach it)")
    for j, (name, sec) in enumerate(dets.items(), start=1):
        dd = {d["feature"]: d for d in sec["detection_distance_m"]}
        v = [dd[f["feature"]]["detection_distance_m"] if dd[f["feature"]]["detection_distance_m"] is not None else np.nan for f in feats]
        ax.bar(x + j * width, v, width, label=name)
    ax.set_xticks(x + 0.4 - width / 2, [f"{f['kind']}\n@{f['s_start_m']:.2f} m" for f in feats], fontsize=8)
    ax.set_ylabel("distance before the feature (m)")
    ax.set_title("first correct report, before each feature's start (missing bar: never)", fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def evaluation_figures(report: dict, out: Path) -> dict:
    out = Path(out)
    figs = {"timeline": "timeline.png"}
    timeline(report, out / figs["timeline"])
    for name, sec in _ok(report).items():
        fn = f"confusion_{name}.png"
        confusion(name, sec, out / fn)
        figs[f"confusion {name}"] = fn
    if diameter(report, out / "diameter.png"):
        figs["diameter"] = "diameter.png"
    detection_distance(report, out / "detection_distance.png")
    if (out / "detection_distance.png").exists():
        figs["detection distance"] = "detection_distance.png"
    return figs


def _f(x, fmt="{:.1%}"):
    return "-" if x is None else fmt.format(x)


def _diam(de) -> str:
    return "-" if de is None else f"{de['mean']:+.2f} ± {de['std']:.2f}, {de['worst']:.2f}"


def _render_quality_lines(q) -> list:
    if not q:
        return []
    est = ", ".join(q["estimator"])
    if q["mode"] == "fixed":
        return [f"Camera render: a fixed {'/'.join(map(str, q['spp']))} spp ({est}), a preview: its Monte Carlo noise "
                "was not checked against the sensor's (render.spp: auto converges it).", ""]
    return [f"Camera render: converged ({est}, render.spp auto): {q['converged']} of {q['frames']} frames reached render noise "
            f"<= {q['target']:.2f} of the sensor's; {q['passes_min']}-{q['passes_max']} passes (median {q['passes_median']:g}); "
            f"worst render/sensor noise {q['worst_dots']:.2f} in the dots, {q['worst_background']:.2f} in the background.", ""]


def evaluation_markdown(report: dict, figs: dict) -> str:
    net = report["network"]
    lines = [f"# Evaluation: {net['name']}", "",
             f"Datasets: {', '.join(report['datasets'])}. Path {net['path_length_m']:.2f} m, features: "
             + ", ".join(f"{f['kind']} ({'/'.join(f['side'])}) at {f['s_start_m']:.2f} m" for f in net["features"]) + ".", "",
             f"Scoring rule: {report['scoring_rule']}.", ""] + _render_quality_lines(report.get("render_quality")) + [
             "| detector | system | accuracy | scored | no data | false alarms / m | diameter error mm (mean ± std, worst) | events (precision, recall) | frames/s | calibration |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for name, sec in report["detectors"].items():
        if "error" in sec:
            lines.append(f"| {name} | {sec['system']} | {sec['error']} | | | | | | | {sec['calibration']['on']} |")
            continue
        de = sec["diameter_error_mm"]
        ev = sec.get("events", {})
        lines.append(
            f"| {name} | {sec['system']} | {_f(sec['accuracy'])} | {sec['scored_frames']} | {len(sec['no_data_frames'])} | "
            f"{_f(sec['false_alarms_per_m'], '{:.2f}')} | "
            f"{_diam(de)} | "
            f"{' → '.join(ev.get('sequence') or []) or '-'} ({_f(ev.get('precision'), '{:.0%}')}, {_f(ev.get('recall'), '{:.0%}')}) | "
            f"{_f(sec['frames_per_s'], '{:.0f}')} | {sec['calibration']['on']} |")
    lines += ["", "## Per feature kind (frames)", "", "| detector | label | frames | reported | precision | recall | side accuracy |", "|---|---|---|---|---|---|---|"]
    for name, sec in _ok(report).items():
        for lab, k in sec["per_kind"].items():
            lines.append(f"| {name} | {lab} | {k['frames']} | {k['reported']} | {_f(k['precision'])} | {_f(k['recall'])} | {_f(k['side_accuracy'])} |")
    lines += ["", "## Detection distance (m before the feature's start)", "", "| detector | feature | at | first correct | geometric limit |", "|---|---|---|---|---|"]
    for name, sec in _ok(report).items():
        for d in sec["detection_distance_m"]:
            lines.append(f"| {name} | {d['kind']} | {d['s_start_m']:.2f} | {_f(d['detection_distance_m'], '{:.3f}')} | {_f(d['geometric_limit_m'], '{:.3f}')} |")
    cen = [(name, sec["centring"]) for name, sec in _ok(report).items() if sec.get("centring")]
    if cen:
        lines += ["", "## Centring (straight-truth frames: the fitted pipe axis against the robot's true pose)", "",
                  "| detector | frames | offset error mm (rms, p95, worst) | tilt error deg (rms, p95, worst) | largest true offset mm, tilt deg | frames without a pose |",
                  "|---|---|---|---|---|---|"]
        for name, c in cen:
            o, t = c["offset_error_mm"], c["tilt_error_deg"]
            lines.append(f"| {name} | {c['frames']} | {o['rms']:.2f}, {o['p95']:.2f}, {o['worst']:.2f} | {t['rms']:.2f}, {t['p95']:.2f}, {t['worst']:.2f} | "
                         f"{c['largest_true_offset_mm']:.2f}, {c['largest_true_tilt_deg']:.2f} | {c['frames_without_pose']} |")
    bends = [(name, e) for name, sec in _ok(report).items() for e in sec.get("events", {}).get("list", []) if "bend_angle_deg" in e]
    if bends:
        lines += ["", "## Bend angles (degrees; the robot's heading change over the event)", "",
                  "| detector | event | at (m) | measured | spec |", "|---|---|---|---|---|"]
        for name, e in bends:
            lines.append(f"| {name} | {e['label']} | {e['position_s_m']:.2f} | {_f(e['bend_angle_deg'], '{:.1f}')} | {_f(e['truth_angle_deg'], '{:.1f}')} |")
    if "repeatability" in report:
        lines += ["", "## Repeatability", "", "| detector | runs | same event sequence | sequence |", "|---|---|---|---|"]
        for name, r in report["repeatability"].items():
            lines.append(f"| {name} | {r['runs']} | {_f(r['fraction'])} | {' → '.join(r['sequence'] or [])} |")
    lines.append("")
    for title, fn in figs.items():
        lines += [f"## {title.capitalize()}", "", f"![{title}]({fn})", ""]
    return "\n".join(lines)
