"""The claims of the study, as rules on the replication sweeps' results (:mod:`pipescan.replication`).

Each claim is a function of the finished sweeps that returns one table row: the claim and its
section, the study's figure (quoted from the paper), pipescan's figure (computed here from the
sweep tables and reports, with the spread over seeds), the verdict by a stated rule, and the
reason, chosen by what the figures show and naming the plot that backs it. Nothing here is a
hand-typed pipescan number.
"""

from __future__ import annotations

import json
import math
from collections import Counter
from pathlib import Path

from .report import STUDY_KINDS, study_cell

KIND_LABELS = dict(STUDY_KINDS)
CAMERA_DETS = ("study-pattern", "ring")
TOF_DETS = ("study-quadrant", "beam-residual")


# ------------------------------------------------------------------------------ small helpers
def _mean(v):
    v = [x for x in v if x is not None and not (isinstance(x, float) and math.isnan(x))]
    return sum(v) / len(v) if v else None


def _std(v):
    v = [x for x in v if x is not None]
    if len(v) < 2:
        return 0.0
    m = sum(v) / len(v)
    return math.sqrt(sum((x - m) ** 2 for x in v) / (len(v) - 1))


def _ms(v, fmt="{:.2f}", unit=""):
    """'mean ± std (n)' of the non-missing values, or 'n/a'."""
    v = [x for x in v if x is not None and not (isinstance(x, float) and math.isnan(x))]
    if not v:
        return "n/a"
    s = fmt.format(_mean(v)) + unit
    if len(v) > 1:
        s += " ± " + fmt.format(_std(v)) + unit
    return s + f" (n={len(v)})"


def _f(x, fmt="{:.2f}"):
    return "n/a" if x is None else fmt.format(x)


def _sec(point, det):
    return point[2]["report"].get(det) or {"error": "missing"}


def cell_counts(points, det, kind) -> Counter:
    """The study-style cell (:func:`pipescan.report.study_cell`) of ``kind`` over the points' seeds."""
    return Counter(study_cell(_sec(p, det), KIND_LABELS[kind]) for p in points)


def majority(c: Counter) -> str:
    if not c:
        return "NA"
    order = ("detected", "not always", "not detected", "NA")
    return sorted(c.items(), key=lambda kv: (-kv[1], order.index(kv[0]) if kv[0] in order else 9))[0][0]


def cell_text(c: Counter) -> str:
    n = sum(c.values())
    m = majority(c)
    return m if c[m] == n else f"{m} ({c[m]}/{n} seeds; " + ", ".join(f"{k} {v}" for k, v in c.items() if k != m) + ")"


def read_as(points, det, truth_labels) -> Counter:
    """Over the points' seeds: what the detector said on the scored frames whose truth is one of
    ``truth_labels`` (from the confusion matrices)."""
    c = Counter()
    for p in points:
        sec = _sec(p, det)
        conf = sec.get("confusion")
        if not conf:
            continue
        labels = conf["labels"]
        for i, t in enumerate(labels):
            if t in truth_labels:
                for j, n in enumerate(conf["matrix"][i]):
                    if n:
                        c[labels[j]] += n
    return c


def read_as_text(c: Counter, top=3) -> str:
    n = sum(c.values())
    if not n:
        return "no scored frames"
    return ", ".join(f"{k} {v}/{n}" for k, v in c.most_common(top))


def detection_distances(points, det, label, index=None) -> list:
    """Per seed: the detection distance (m before the feature starts) of the features of ``label``
    (the ``index``-th such feature, or the mean over them), None where never named."""
    out = []
    for p in points:
        sec = _sec(p, det)
        ds = [d for d in sec.get("detection_distance_m") or [] if d["label"] == label and d["reached"]]
        if index is not None:
            ds = ds[index:index + 1]
        v = [d["detection_distance_m"] for d in ds if d["detection_distance_m"] is not None]
        out.append(_mean(v) if v and len(v) == len(ds) else (None if not v else _mean(v)))
    return out


def geometric_limits(points, det, label) -> list:
    out = []
    for p in points:
        ds = [d["geometric_limit_m"] for d in _sec(p, det).get("detection_distance_m") or []
              if d["label"] == label and d["geometric_limit_m"] is not None]
        if ds:
            out.append(_mean(ds))
    return out


def metric(rows, det, name, **values) -> list:
    """A metric column of a sweep table, for one detector and the rows matching ``values``."""
    want = {k.replace("__", "."): v for k, v in values.items()}
    return [r.get(name) for r in rows if r["detector"] == det and all(r.get(k) == v for k, v in want.items())]


def fails_at(r: dict, sw) -> str:
    """A minimum-count result's first failing count, or that none failed down to the search's floor."""
    b = r.get("failing_below")
    return str(b) if b is not None else f"none down to {sw.count['min']}"


def _spec(sw) -> dict:
    from .config import read_yaml

    net = sw.base["network"]
    p = Path(net)
    if not p.is_file():
        from .paths import find_scene

        p = find_scene(net)
    return read_yaml(p, "network spec")


def cracks_text(sw) -> str:
    cs = [f for seg in _spec(sw)["segments"] for f in (seg.get("features") or []) if f.get("kind") == "crack"]
    return ", ".join(f"a {c.get('orientation', 'axial')} crack {c['length_mm']} mm long and {c['width_mm']} mm wide "
                     f"at {c['angle_deg']} deg" for c in cs) or "no crack"


def network_bore_m(sw) -> float:
    from .config import read_yaml

    net = sw.base["network"]
    p = Path(net)
    if not p.is_file():
        from .paths import find_scene  # a name in scenes/

        p = find_scene(net)
    return float(read_yaml(p, "network spec")["bore_mm"]) / 1000.0


def head_geometry(sw) -> dict:
    rh = sw.base.get("ring_head") or {}
    r0, tilt = float(rh.get("radius_m", 0.015)), float(rh.get("tilt_deg", 30))
    R = network_bore_m(sw) / 2
    return {"R": R, "r0": r0, "tilt": tilt, "reach_m": (R - r0) / math.tan(math.radians(tilt)),
            "count": int(rh.get("count", 127))}


# ------------------------------------------------------------------------------ plots
def _plt():
    from .report_plots import _plt as p

    return p()


def _save(fig, path: Path):
    from .io import atomic_path

    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=80, format="png")
    _plt().close(fig)


def plot_hough(radii: dict, width: int, path: Path):
    plt = _plt()
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.4))
    allr = [r for v in radii.values() for _, r in v if r is not None]
    med = sorted(allr)[len(allr) // 2] if allr else 1.0
    for seed, v in sorted(radii.items()):
        xs = [s for s, r in v if r is not None]
        ys = [r for _, r in v if r is not None]
        ax[0].plot(xs, ys, "o-", ms=3, label=f"seed {seed}")
        miss = [s for s, r in v if r is None]
        if miss:
            ax[0].plot(miss, [med * 0.5] * len(miss), "x", color="k")
    ax[0].set_xlabel("path position of the ring s (m), straight-truth frames")
    ax[0].set_ylabel(f"Hough radius (px, image {width} px wide)")
    ax[0].legend(fontsize=7)
    ax[0].set_title("study-pattern HoughCircles radius (x: no circle)", fontsize=9)
    if allr:
        ax[1].hist([r / med for r in allr], bins=30, color="C0", alpha=0.8, label="pipescan (r / median)")
    ax[1].axvspan(0.9, 1.1, color="C3", alpha=0.15, label="study: 90-110 px of ~100 px (5.1)")
    ax[1].set_xlabel("radius / median radius")
    ax[1].set_ylabel("frames")
    ax[1].legend(fontsize=7)
    fig.tight_layout()
    _save(fig, path)


def plot_counts(dots, beams, beam_counts, path: Path):
    plt = _plt()
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.4))
    for det, m, ls in (("study-pattern", "per_kind.straight.recall", "o-"), ("ring", "per_kind.straight.recall", "s-"),
                       ("study-pattern", "events.recall", "o--"), ("ring", "events.recall", "s--")):
        pts = sorted((r["ring_head.keep"], r[m]) for r in dots.rows if r["detector"] == det and r[m] is not None)
        if pts:
            ax[0].plot(*zip(*pts), ls, ms=4, label=f"{det}: {m}")
    ax[0].axvline(97, color="C3", ls=":", label="study: 97 dots (5.1)")
    ax[0].set_xlabel("dots kept (evenly spread), minimum-count search points")
    ax[0].set_ylabel("recall")
    ax[0].legend(fontsize=6)
    for det, mk in (("study-quadrant", "o"), ("beam-residual", "s")):
        for src, m, ls in ((beam_counts, "events.recall", "-"), (beam_counts, "accuracy", "--")):
            by = {}
            for r in src.rows:
                if r["detector"] == det and r[m] is not None:
                    by.setdefault(r["ring_head.keep"], []).append(r[m])
            xs = sorted(by)
            if xs:
                ax[1].errorbar(xs, [_mean(by[x]) for x in xs], yerr=[_std(by[x]) for x in xs], fmt=mk + ls, ms=4,
                               capsize=3, label=f"{det}: {m}")
        pts = sorted((r["ring_head.keep"], r["events.recall"]) for r in beams.rows
                     if r["detector"] == det and r["events.recall"] is not None)
        if pts:
            ax[1].plot(*zip(*pts), mk, mfc="none", ms=7, alpha=0.6, label=f"{det}: search points (events.recall)")
    ax[1].axvline(30, color="C3", ls=":", label="study: 30 LIDARs (5.2)")
    ax[1].axvline(8, color="C1", ls=":", label="study: 8, less accurate")
    ax[1].set_xscale("log")
    ax[1].set_xlabel("beams kept (evenly spread)")
    ax[1].set_ylabel("recall / accuracy (mean ± std over seeds)")
    ax[1].legend(fontsize=6)
    fig.tight_layout()
    _save(fig, path)


def plot_distance(res, axis, label, dets, reach_fn, xlabel, path: Path, study_line=None):
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.5, 3.4))
    xs = sorted({p[0][axis] for p in res.points})
    for det in dets:
        m, s = [], []
        for x in xs:
            v = [d for d in detection_distances([p for p in res.points if p[0][axis] == x], det, label) if d is not None]
            m.append(_mean(v) if v else float("nan"))
            s.append(_std(v))
        ax.errorbar(xs, m, yerr=s, fmt="o-", capsize=3, label=f"{det}: first correct report")
    lim = [reach_fn(x) for x in xs]
    ax.plot(xs, lim, "k--", label="where the beams/dots meet the wall: (R - r0) / tan(tilt)")
    if study_line is not None:
        ax.axhline(study_line, color="C3", ls=":", label=f"study: {study_line} m (5.2)")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(f"{label}: detection distance (m)")
    ax.legend(fontsize=7)
    fig.tight_layout()
    _save(fig, path)


def plot_confusion(res, dets, path: Path):
    plt = _plt()
    kinds = [k for k, _ in STUDY_KINDS]
    fig, axes = plt.subplots(1, len(dets), figsize=(3.2 * len(dets), 3.2), sharey=True)
    for ax, det in zip(axes, dets):
        said = {}
        for k in kinds:
            said[k] = read_as(res.points, det, KIND_LABELS[k])
        labels = sorted({l for c in said.values() for l in c})
        bottom = [0.0] * len(kinds)
        for i, lab in enumerate(labels):
            frac = [said[k][lab] / max(1, sum(said[k].values())) for k in kinds]
            ax.bar(range(len(kinds)), frac, bottom=bottom, label=lab, color=f"C{i % 10}")
            bottom = [b + f for b, f in zip(bottom, frac)]
        ax.set_xticks(range(len(kinds)), [f"{k}\n({sum(said[k].values())})" for k in kinds], fontsize=7)
        ax.set_title(det, fontsize=9)
        ax.legend(fontsize=6)
    axes[0].set_ylabel("share of scored frames, by label given")
    fig.suptitle("What each detector said, per truth kind (all seeds; frame counts under the kinds)", fontsize=9)
    fig.tight_layout()
    _save(fig, path)


def plot_conditions(groups: list, dets, path: Path):
    """groups: [(title, [(condition label, points)])]; accuracy per detector and condition."""
    plt = _plt()
    fig, axes = plt.subplots(1, len(groups), figsize=(4.6 * len(groups), 3.4), sharey=True, squeeze=False)
    for ax, (title, conds) in zip(axes[0], groups):
        w = 0.8 / len(dets)
        for j, det in enumerate(dets):
            m = [_mean([_sec(p, det).get("accuracy") for p in pts]) for _, pts in conds]
            s = [_std([_sec(p, det).get("accuracy") for p in pts if _sec(p, det).get("accuracy") is not None]) for _, pts in conds]
            ax.bar([i + j * w for i in range(len(conds))], [float("nan") if x is None else x for x in m], w, yerr=s,
                   capsize=2, label=det)
        ax.set_xticks([i + 0.4 - w / 2 for i in range(len(conds))], [c for c, _ in conds], fontsize=7, rotation=15)
        ax.set_title(title, fontsize=9)
    axes[0][0].set_ylabel("accuracy on scored frames (mean ± std over seeds)")
    axes[0][-1].legend(fontsize=6)
    fig.tight_layout()
    _save(fig, path)


def plot_all_features(res, dets, labels, path: Path):
    plt = _plt()
    import numpy as np

    M = np.full((len(dets), len(labels)), np.nan)
    for i, det in enumerate(dets):
        for j, lab in enumerate(labels):
            v = [((_sec(p, det).get("per_kind") or {}).get(lab) or {}).get("recall") for p in res.points]
            v = [x for x in v if x is not None]
            if v:
                M[i, j] = sum(v) / len(v)
    fig, ax = plt.subplots(figsize=(1.0 * len(labels) + 2.5, 0.5 * len(dets) + 1.6))
    im = ax.imshow(M, vmin=0, vmax=1, cmap="viridis", aspect="auto")
    for i in range(len(dets)):
        for j in range(len(labels)):
            ax.text(j, i, "-" if np.isnan(M[i, j]) else f"{M[i, j]:.2f}", ha="center", va="center", fontsize=7,
                    color="w" if not np.isnan(M[i, j]) and M[i, j] < 0.6 else "k")
    ax.set_xticks(range(len(labels)), labels, fontsize=7, rotation=30)
    ax.set_yticks(range(len(dets)), dets, fontsize=7)
    fig.colorbar(im, ax=ax, label="frame recall (mean over seeds)")
    ax.set_title("Every feature kind in every direction: per-label frame recall", fontsize=9)
    fig.tight_layout()
    _save(fig, path)


# ------------------------------------------------------------------------------ the rows
def row(section, claim, study, pipescan, agree, reason, fig=None):
    return {"section": section, "claim": claim, "study": study, "pipescan": pipescan,
            "verdict": "agree" if agree else "disagree", "reason": reason, "fig": fig}


def claim_hough(R, figdir, pre, radii):
    course = R["course"]
    width = int(course.sw.base["camera"]["width"])
    spreads, allr, missing = [], [], 0
    for seed, v in radii.items():
        rr = [r for _, r in v if r is not None]
        missing += sum(r is None for _, r in v)
        allr += rr
        if rr:
            med = sorted(rr)[len(rr) // 2]
            spreads.append((max(rr) - min(rr)) / med)
    fig = "hough_radius.png"
    plot_hough(radii, width, figdir / fig)
    ring_std = metric(course.rows, "ring", "diameter_error_mm.std")
    if not allr:
        return row("5.1", "The Hough radius of the ring jitters between 90 and 110 px on a straight pipe",
                   "90-110 px (range ~20 % of ~100 px); straight band 100-112 px", "no circle found on any straight frame",
                   False, f"HoughCircles found no circle on the {missing} straight frames (plot {pre}/{fig}).", fig)
    med = sorted(allr)[len(allr) // 2]
    rel = _mean(spreads)
    pip = (f"{min(allr):.1f}-{max(allr):.1f} px (median {med:.1f} px at {width} px wide); range/median "
           f"{_ms(spreads, '{:.1%}')} over seeds; {len(allr)} straight frames, {missing} without a circle. "
           f"ring detector's diameter std {_ms(ring_std, '{:.3f}', ' mm')}")
    agree = rel is not None and 0.1 <= rel <= 0.4
    if agree:
        why = (f"HoughCircles on the dilated/eroded dot ring (4.3.4 steps) varies by {rel:.0%} of its radius from frame "
               f"to frame, as the study's did: the accumulator's peak moves between the ring and the glow around it (plot "
               f"{pre}/{fig}). The sub-pixel ring fit on the same frames holds the diameter to {_ms(ring_std, '{:.3f}', ' mm')}.")
    elif rel < 0.1:
        why = (f"On a bore lit only by the dots, the dilated/eroded ring is one clean circle and HoughCircles returns it "
               f"within {rel:.1%} of its radius (plot {pre}/{fig}). The study blames its jitter on the pipe's own circular "
               f"structure being found (its Fig. 5.1b) and on V-REP light sources that sometimes emitted nothing (5.1); "
               f"pipescan's lasers always emit and the unlit wall gives HoughCircles no second circle.")
    else:
        why = (f"HoughCircles jumps by {rel:.0%} of the radius, more than the study's 20 %: in some straight frames it "
               f"locks onto another circle (the glow of interreflections on the wall around the dots) (plot {pre}/{fig}).")
    return row("5.1", "The Hough radius of the ring jitters between 90 and 110 px on a straight pipe",
               "90-110 px (range ~20 % of ~100 px); straight band 100-112 px", pip, agree, why, fig)


def claim_dots(R, figdir, pre, radii):
    dots = R["dots"]
    s = dots.search or {}
    sp, rg = s.get("study-pattern") or {}, s.get("ring") or {}
    m = sp.get("minimum")
    full = sp.get("full_value")
    allr = [r for v in radii.values() for _, r in v if r is not None]
    med = sorted(allr)[len(allr) // 2] if allr else None
    key = dots.sw.count["key"]
    fig = "counts.png"
    plot_counts(dots, R["beams"], R["beam_counts"], figdir / fig)
    pip = (f"study-pattern: minimum {m} of {dots.sw.count['max']} dots (straight recall {_f(full)} at the full ring, "
           f"{_f(sp.get('value_at_minimum'))} at {m}; fails at {fails_at(sp, dots.sw)}); ring: minimum "
           f"{rg.get('minimum')} (fails at {fails_at(rg, dots.sw)}); counts tried {', '.join(map(str, sp.get('evaluated', [])))}")
    # the study stepped by 30 dots (127, 97, 67): a minimum in (67, 127] is what its search could find
    agree = m is not None and 67 < m <= 127
    kern = 5  # the study-pattern preset's dilate_kernel (px)
    bad = sp.get("failing_below")
    gap_bad = None if (med is None or not bad) else 2 * math.pi * med / bad
    gap_m = None if (med is None or not m) else 2 * math.pi * med / m
    rec_bad = _mean(metric(dots.rows, "study-pattern", "per_kind.straight.recall", ring_head__keep=bad)) if bad else None
    if full is not None and full < 0.5:
        why = (f"Algorithm 1 calls only {full:.0%} of the straight frames straight even with every dot, so the count has "
               f"little to hold (plot {pre}/{fig}, left).")
    elif bad is None:
        why = (f"No count down to the search's floor ({dots.sw.count['min']}) loses the straight pipe: at {m} dots the "
               f"gap between dots is {_f(gap_m, '{:.1f}')} px on a {_f(med, '{:.0f}')} px ring, "
               f"{'within' if gap_m is not None and gap_m <= kern else 'beyond'} what the {kern} px dilation of 4.3.4 closes "
               f"(plot {pre}/{fig}, left).")
    elif gap_bad is not None and gap_bad > kern:
        after = (f"straight recall falls to {_f(rec_bad)}" if rec_bad is not None else
                 "HoughCircles finds no ring on the calibration frames (Algorithm 1 cannot even be calibrated)")
        why = (f"At {bad} dots the gaps ({gap_bad:.1f} px on a {med:.0f} px ring) are wider than the {kern} px dilation "
               f"of 4.3.4 closes; the ring breaks into blobs and {after} (plot {pre}/{fig}, left). The sub-pixel ring "
               f"detector needs no continuous circle: minimum {rg.get('minimum')}.")
    else:
        why = (f"At {bad} dots the gaps ({_f(gap_bad, '{:.1f}')} px on a {_f(med, '{:.0f}')} px ring) are still closed "
               f"by the {kern} px dilation, yet straight recall falls to {_f(rec_bad)}: the ring stays continuous and "
               f"what moves is the Hough radius against the narrow calibrated band (min..max of the calibration frames "
               f"+- 2 px; plots {pre}/{fig}, left, and {pre}/hough_radius.png).")
    return row("5.1", f"At least 97 of 127 dots are needed for Algorithm 1 ({key}, straight recall held within "
               f"{dots.sw.tolerance:g})", "97 (straight still detected, no other feature)", pip, agree, why, fig)


def claim_camera_distance(R, figdir, pre):
    cd = R["camera_distance"]
    ax = "camera.distance_behind_ring_m"
    xs = sorted({p[0][ax] for p in cd.points})
    near = min(xs, key=lambda x: abs(x - 0.5))
    far = min(xs, key=lambda x: abs(x - 1.5))
    g = head_geometry(cd.sw)
    fig = "camera_distance.png"
    plot_distance(cd, ax, "t_junction", CAMERA_DETS, lambda x: g["reach_m"], "camera distance behind the ring (m)",
                  figdir / fig)
    parts, verdicts = [], []
    spacing = float(cd.sw.base["trajectory"]["spacing_m"])
    for det in CAMERA_DETS:
        dn = detection_distances(cd.select(**{ax.replace(".", "__"): near}), det, "t_junction")
        df = detection_distances(cd.select(**{ax.replace(".", "__"): far}), det, "t_junction")
        parts.append(f"{det}: T first named {_ms(dn, '{:.2f}', ' m')} before its mouth at {near} m, "
                     f"{_ms(df, '{:.2f}', ' m')} at {far} m")
        mn, mf = _mean(dn), _mean(df)
        verdicts.append((mf is not None and (mn is None or mf >= mn + spacing)))
    pip = "; ".join(parts) + f"; the dots meet the wall {g['reach_m']:.3f} m ahead of the ring at every distance"
    agree = verdicts[0]
    if agree:
        why = (f"Algorithm 1 names the T earlier with the camera at {far} m than at {near} m (plot {pre}/{fig}); the dots "
               f"themselves meet the wall {g['reach_m']:.3f} m ahead of the ring at both distances, so the difference is "
               f"in how the image of the displaced dots reads, not in what they reach.")
    else:
        pre_txt = ""
        sp_all = [d for x in xs for d in detection_distances(cd.select(**{ax.replace(".", "__"): x}), "study-pattern", "t_junction")]
        if not any(d is not None for d in sp_all):
            pre_txt = "Algorithm 1 names the T at no camera distance (row 4), so only the ring detector can show an effect. "
        why = pre_txt + (f"Where the dots land is set by the ring head, (R - r0) / tan(tilt) = {g['reach_m']:.3f} m ahead of the "
               f"ring, whatever the camera distance; with the ring's image size held by the field of view, moving the "
               f"camera back only changes the viewing angle, and the T is first named at about the same path position "
               f"(plot {pre}/{fig}, the spread over seeds overlaps). Measured from the camera the warning is longer by "
               f"the camera distance itself, which may be what the study saw; it does not state where its pointers sat "
               f"('a little bit away' from the robot, 4.3.3).")
    return row("5.1", "A camera 0.5 m behind the ring sees features too late; 1.5 m works",
               "0.5 m: T and bend not detected until the robot is almost next to them; 1.5 m chosen", pip, agree, why, fig)


def claim_alg1_table(R, figdir, pre):
    course = R["course"]
    fig = "confusion.png"
    plot_confusion(course, ("study-pattern", "ring", "study-quadrant", "beam-residual"), figdir / fig)
    study = {"straight": "detected", "T-junction": "detected", "bend": "not always", "crack": "NA"}
    got = {k: cell_counts(course.points, "study-pattern", k) for k in study}
    pip = "; ".join(f"{k} {cell_text(c)}" for k, c in got.items())
    bad = []
    for k, want in study.items():
        m = majority(got[k])
        ok = m == want or (k == "crack" and m in ("NA", "not detected"))
        if not ok:
            bad.append(k)
    agree = not bad
    if agree:
        why = (f"As in the study, the T's branch mouth pushes one side of the ring out past the band and the blob rule "
               f"reads it; on the bend, frames read {read_as_text(read_as(course.points, 'study-pattern', KIND_LABELS['bend']))} "
               f"(plot {pre}/{fig}).")
    else:
        lines = []
        for k in bad:
            lines.append(f"{k} frames read {read_as_text(read_as(course.points, 'study-pattern', KIND_LABELS[k]))}")
        why = ("; ".join(lines) + f" (plot {pre}/{fig}). Algorithm 1 reads only the Hough radius and the a/b/c lines of "
               f"Fig. 4.8: a feature that leaves most of the ring in place keeps the straight radius, and one that removes "
               f"dots (a crack, a branch mouth) gives blobs whose side decides the label.")
    return row("5.1, Fig. 5.4", "Algorithm 1 (127 dots): straight and T detected, bend not always, cracks NA",
               "straight detected, T detected, bend not always, cracks NA", pip, agree, why, fig)


def claim_beams(R, figdir, pre):
    beams, bc = R["beams"], R["beam_counts"]
    s = beams.search or {}
    q, b = s.get("study-quadrant") or {}, s.get("beam-residual") or {}
    key = "ring_head.keep"
    counts = sorted({r[key] for r in bc.rows})
    full = max(counts)
    lo8 = min(counts, key=lambda x: abs(x - 8))
    acc = {n: _mean(metric(bc.rows, "study-quadrant", "accuracy", **{"ring_head__keep": n})) for n in counts}
    rec = {n: _mean(metric(bc.rows, "study-quadrant", "events.recall", **{"ring_head__keep": n})) for n in counts}
    accb = {n: _mean(metric(bc.rows, "beam-residual", "accuracy", **{"ring_head__keep": n})) for n in counts}
    pip = (f"study-quadrant: minimum {q.get('minimum')} beams hold events.recall {_f(q.get('full_value'))} "
           f"(fails at {fails_at(q, beams.sw)}); beam-residual: minimum {b.get('minimum')} (fails at {fails_at(b, beams.sw)}). "
           f"Accuracy at " + ", ".join(f"{n}: {_f(acc[n], '{:.1%}')}" for n in counts) + " (study-quadrant); "
           + ", ".join(f"{n}: {_f(accb[n], '{:.1%}')}" for n in counts) + " (beam-residual), mean over seeds")
    m = q.get("minimum")
    worse8 = lo8 != full and ((acc.get(lo8) is not None and acc.get(full) is not None and acc[lo8] < acc[full]) or
                              (rec.get(lo8) is not None and rec.get(full) is not None and rec[lo8] < rec[full]))
    agree = m is not None and m <= 30 and worse8
    fig = "counts.png"
    g = head_geometry(bc.sw)
    pitch = lambda n: 2 * math.pi * g["R"] / n * 1000  # noqa: E731  (mm of wall between beams)
    if m is not None and m > 30 and q.get("failing_below") is None:
        why = (f"Not settled by this run: the search stopped at its floor of {beams.sw.count['min']} beams without a "
               f"failure (plot {pre}/{fig}, right).")
    elif m is not None and m > 30:
        why = (f"Below {m} beams (wall pitch {pitch(m):.0f} mm) an event of the course is lost: events.recall drops from "
               f"{_f(q.get('full_value'))} (plot {pre}/{fig}, right); the course has {cracks_text(beams.sw)}, narrower than "
               f"the beam pitch at 30 beams ({pitch(30):.0f} mm), which falls between beams. The study's course had no "
               f"crack narrower than its beam pitch (its cracks were gaps between segments).")
    elif not worse8:
        why = (f"{lo8} beams (wall pitch {pitch(lo8):.0f} mm) score as well as {full}: every feature of this course "
               f"(tee mouths 100 mm wide, the bend's displaced arc, {cracks_text(beams.sw)}) spans or is hit by enough of "
               f"them in the frames that count, and the exact V-REP-style ranges carry no noise that more beams would "
               f"average out (plot {pre}/{fig}, right).")
    else:
        why = (f"With 30 beams the wall is sampled every {pitch(30):.0f} mm; the tee mouths (100 mm) and the bend's "
               f"displaced arc span several beams, so the same features are found as with 127; at {lo8} beams "
               f"({pitch(lo8):.0f} mm) accuracy drops (plot {pre}/{fig}, right).")
    return row("5.2", "30 LIDARs work as well as 127; 8 are less accurate",
               "30 give the same output as 127; 8 'if less accurate results are accepted'", pip, agree, why, fig)


def claim_lidar_distance(R, figdir, pre):
    course, tilt = R["course"], R["tilt"]
    g = head_geometry(course.sw)
    ax = "ring_head.tilt_deg"
    fig = "tilt.png"
    rr = head_geometry(tilt.sw)
    plot_distance(tilt, ax, "t_junction", TOF_DETS,
                  lambda t: (rr["R"] - rr["r0"]) / math.tan(math.radians(t)), "beam tilt from the axis (deg)",
                  figdir / fig, study_line=2.5)
    dt = detection_distances(course.points, "study-quadrant", "t_junction")
    db = detection_distances(course.points, "study-quadrant", "bend_right")
    tilts = sorted({p[0][ax] for p in tilt.points})
    by_tilt = {t: _mean(detection_distances(tilt.select(ring_head__tilt_deg=t), "study-quadrant", "t_junction")) for t in tilts}
    reach = [t for t in tilts if by_tilt[t] is not None and by_tilt[t] >= 2.4]
    pip = (f"study-quadrant at tilt {g['tilt']:g} deg: T {_ms(dt, '{:.3f}', ' m')}, bend {_ms(db, '{:.3f}', ' m')} before "
           f"the feature (the beams meet the wall {g['reach_m']:.3f} m ahead). Tilt sweep, T: "
           + ", ".join(f"{t:g} deg {_f(by_tilt[t], '{:.2f}')} m" for t in tilts))
    md = _mean([x for x in dt + db if x is not None])
    agree = md is not None and md >= 2.0
    if agree:
        why = f"The beams meet the wall {g['reach_m']:.2f} m ahead, so features are seen that far ahead (plot {pre}/{fig})."
    else:
        why = (f"A 1D beam sees a feature only where it meets the wall: (R - r0) / tan(tilt) = {g['reach_m']:.3f} m ahead at "
               f"{g['tilt']:g} deg. 2.5 m needs a tilt of {math.degrees(math.atan((g['R'] - g['r0']) / 2.5)):.2f} deg "
               f"({'reached in the sweep at ' + ', '.join(f'{t:g}' for t in reach) + ' deg' if reach else 'not reached by the tilts swept'}; "
               f"plot {pre}/{fig}). The study does not state its beams' tilt; 2.5 m implies beams almost along the axis, "
               f"which then see little of the wall near the robot.")
    return row("5.2", "The LIDAR ring detects T-junctions and bends 2.5 m ahead", "2.5 m", pip, agree, why, fig)


def claim_lidar_cracks(R, figdir, pre):
    course = R["course"]
    cq = cell_counts(course.points, "study-quadrant", "crack")
    cb = cell_counts(course.points, "beam-residual", "crack")
    rq = metric(course.rows, "study-quadrant", "per_kind.crack.recall")
    pip = (f"study-quadrant: {cell_text(cq)} (crack frame recall {_ms(rq)}); beam-residual: {cell_text(cb)} "
           f"(recall {_ms(metric(course.rows, 'beam-residual', 'per_kind.crack.recall'))})")
    agree = majority(cq) == "detected"
    fig = "confusion.png"
    spacing = float(course.sw.base["trajectory"]["spacing_m"])
    if majority(cq) == "NA":
        why = (f"No scored frame had a beam reaching the crack ({cracks_text(course.sw)}): with frames every {spacing} m a "
               f"discrete frame sees a slit only if its beams land on it, which the network places for 0.05 m frames "
               f"from s = 2.3 m; the study's robot moved continuously (plot {pre}/{fig}: no crack frames).")
    elif agree:
        why = (f"A beam through the slit returns nothing (the V-REP no-return value) while its neighbours read the wall: "
               f"the no-return run is narrow and contiguous, the 'second check' of 5.2 (plot {pre}/{fig}).")
    else:
        why = (f"Crack frames read {read_as_text(read_as(course.points, 'study-quadrant', ('crack',)))} (plot {pre}/{fig}): "
               f"the quadrant rule calls a crack only when the no-return beams are few, contiguous and every other beam is "
               f"in its band; the study placed an object at the crack as that second check (5.2), which a real pipe does "
               f"not offer.")
    return row("5.2, Fig. 5.11", "The LIDAR ring detects cracks", "cracks detected ('Crack in pipe detected')", pip, agree, why, fig)


def claim_repeat(R, figdir, pre):
    from .scoring import repeatability

    course = R["course"]
    parts, fr = [], {}
    for det in ("study-quadrant", "study-pattern", "beam-residual", "ring"):
        seqs = [(_sec(p, det).get("events") or {}).get("sequence") or [] for p in course.points if "error" not in _sec(p, det)]
        r = repeatability(seqs)
        fr[det] = r["fraction"]
        parts.append(f"{det} {r.get('same', 0)}/{r['runs']}")
    pip = "runs reproducing the most common event sequence: " + ", ".join(parts)
    n = len(course.points)
    agree = all(fr[d] is not None and fr[d] >= 0.8 for d in ("study-quadrant", "study-pattern"))
    tof = course.sw.base.get("tof", {}).get("preset")
    if agree:
        why = (f"Over {n} seeds the runs differ only in the camera's sampling noise (the {tof} model is an exact ray, the "
               f"same every run), so the event sequences repeat; the study's one odd run in ten came from its V-REP robot's "
               f"misalignment at junctions (5.2), which a kinematic trajectory does not have.")
    else:
        why = (f"Only {min(v for v in fr.values() if v is not None):.0%} of {n} runs repeat for one of the study's "
               f"algorithms: with the same exact {tof} ranges, the differences come from the camera frames' noise "
               f"flipping Algorithm 1's Hough result (plot {pre}/hough_radius.png).")
    note = " (few seeds: a quick run)" if n < 10 else ""
    return row("5.2, 6", "The run repeats 9 times in 10", "9 of 10 runs (both systems, 6)", pip + note, agree, why, None)


def conditions_rows(R, figdir, pre):
    """Beyond the study: the core claims (Alg. 1 detects T; Alg. 2 detects T, bend, crack) under each
    condition, with our detectors' accuracy beside them."""
    rows, groups = [], []
    pres = R["presets"]
    ax = list(pres.sw.axes)
    conds = []
    for vals in sorted({json.dumps(p[0], sort_keys=True) for p in pres.points}, key=lambda v: [json.loads(v)[a] for a in ax]):
        v = json.loads(vals)
        conds.append((f"{v['sensor.preset']} + {v['tof.preset']}", [p for p in pres.points if p[0] == v]))
    order = {json.dumps({a: pres.sw.axes[a][i] for a in ax}, sort_keys=True): i for i in range(len(pres.sw.axes[ax[0]]))}
    conds.sort(key=lambda c: order.get(json.dumps(c[1][0][0], sort_keys=True), 99))
    groups.append(("sensor presets (camera + ToF)", conds))
    mat = R["materials"]
    mconds = []
    for net in mat.sw.axes["network"]:
        name = Path(str(net)).stem.replace("study_replication_network", "").strip("_") or "mill_scale"
        mconds.append((name + " steel", mat.select(network=net)))
    groups.append(("wall material (IMX477 + VL53L4CD)", mconds))
    off = R["offcentre"]
    oconds = [(f"offset {1000 * o[0]:.0f} mm left", off.select(trajectory__offset_m=o)) for o in off.sw.axes["trajectory.offset_m"]]
    groups.append(("robot off centre (IMX477 + VL53L4CD)", oconds))
    fig = "conditions.png"
    plot_conditions(groups, ("study-pattern", "ring", "study-quadrant", "beam-residual", "fusion"), figdir / fig)
    for title, cs in groups:
        for label, pts in cs:
            if not pts:
                continue
            c = {("study-pattern", "T-junction"): cell_counts(pts, "study-pattern", "T-junction"),
                 ("study-quadrant", "T-junction"): cell_counts(pts, "study-quadrant", "T-junction"),
                 ("study-quadrant", "bend"): cell_counts(pts, "study-quadrant", "bend"),
                 ("study-quadrant", "crack"): cell_counts(pts, "study-quadrant", "crack")}
            acc = {d: _ms([_sec(p, d).get("accuracy") for p in pts], "{:.0%}") for d in ("ring", "beam-residual", "fusion")}
            pip = ("; ".join(f"{d} {k}: {cell_text(v)}" for (d, k), v in c.items())
                   + "; accuracy " + ", ".join(f"{d} {a}" for d, a in acc.items()))
            bad = [(d, k) for (d, k), v in c.items() if majority(v) != "detected"]
            if not bad:
                why = "Both of the study's algorithms keep their results under this condition (plot " + f"{pre}/{fig})."
            else:
                why = "; ".join(f"{d} on {k} frames said {read_as_text(read_as(pts, d, KIND_LABELS[k]))}" for d, k in bad)
                why += _condition_cause(title, label, pts) + f" (plot {pre}/{fig}, {pre}/confusion.png for the study-like case)."
            rows.append(row(f"beyond: {title}", f"{label}: Alg. 1 detects the T; Alg. 2 detects T, bend and crack (5.1, 5.2)",
                            "T (Alg. 1); T, bend, crack (Alg. 2), in V-REP", pip, not bad, why, fig))
    return rows


def _condition_cause(title, label, pts) -> str:
    nd = _mean([len(_sec(p, "study-quadrant").get("no_data_frames") or []) for p in pts])
    errs = Counter(_sec(p, d)["error"] for p in pts for d in ("study-pattern", "study-quadrant", "beam-residual")
                   if "error" in _sec(p, d))
    extra = ""
    if errs:
        extra = ". Calibration failed: " + "; ".join(f"{e.replace('calibration failed: ', '')[:150]} ({n}x)" for e, n in errs.most_common(2))
    if "tfmini" in label:
        return (extra + ". The TFmini-S has a 0.1 m blind zone (its preset's min_range_m); in a 100 mm bore a beam tilted "
                "30 deg from a 15 mm ring meets the wall (R - r0) / sin(tilt) = 70 mm away, inside it, so no beam returns")
    if "centre" in title and label.startswith("offset 0 "):
        title = "sensor"
    if "sensor" in title and "vrep" not in label:
        return (f". A real ToF unit reports a range with noise and status codes and integrates a cone instead of one "
                f"exact ray, so per-beam straight bands fitted on a few frames are exceeded or missed "
                f"({_f(nd, '{:.0f}')} frames without valid beams on average)" + extra)
    if "material" in title:
        return (". The wall's reflectance and roughness set the dots' brightness and the ToF return's strength and "
                "multipath" + extra)
    if "centre" in title:
        return (". Off the axis every beam's straight range changes (near wall shorter, far wall longer), and per-beam "
                "bands calibrated on the straight stretch hold only while the offset stays what it was then" + extra)
    return extra


def all_features_rows(R, figdir, pre):
    af = R["all_features"]
    dets = ("study-pattern", "ring", "study-quadrant", "beam-residual", "fusion")
    labels = ["t_junction", "bend_left", "bend_right", "bend_up", "bend_down", "crack", "obstacle"]
    fig = "all_features.png"
    plot_all_features(af, dets, labels, figdir / fig)
    rows = []
    for det in dets:
        rec = {}
        for lab in labels:
            v = [((_sec(p, det).get("per_kind") or {}).get(lab) or {}).get("recall") for p in af.points]
            rec[lab] = _mean([x for x in v if x is not None])
        side = _mean([((_sec(p, det).get("per_kind") or {}).get("t_junction") or {}).get("side_accuracy") for p in af.points])
        evr = _ms([(_sec(p, det).get("events") or {}).get("recall") for p in af.points])
        pip = ", ".join(f"{l} {_f(rec[l])}" for l in labels) + f"; T side accuracy {_f(side)}; event recall {evr}"
        missing = [l for l in labels if not rec[l]]
        agree = not missing
        if agree:
            why = f"Every kind in every direction is named in some frames (plot {pre}/{fig})."
        else:
            said = "; ".join(f"{l} read {read_as_text(read_as(af.points, det, (l,)), 2)}" for l in missing[:3])
            why = said
            if det == "study-quadrant":
                why += ("; the quadrant rule splits the ring into right (1, 4) and left (2, 3) only, so up/down features "
                        "have no side of their own")
            elif det == "study-pattern":
                why += "; the a/b/c lines of Fig. 4.8 look left, right and up only"
            why += f" (plot {pre}/{fig})."
        rows.append(row("beyond: every feature, both directions", f"{det} names T-junctions, bends, cracks and obstacles "
                        "in every direction", "only right-side T and bend tested (5.3: 'features on the right were the main focus')",
                        pip, agree, why, fig))
    acc = {d: _mean([_sec(p, d).get("accuracy") for p in af.points]) for d in dets}
    best = max((acc[d] or 0) for d in ("ring", "beam-residual"))
    agree = acc["fusion"] is not None and acc["fusion"] >= best
    why = ("Fusion votes the camera's and the ToF ring's labels with their confidences: where one system is unsure the "
           "other decides" if agree else
           f"Fusion ({_f(acc['fusion'], '{:.0%}')}) does not beat the better single system ({best:.0%}): its weighted vote "
           "follows the more confident system, so where the two disagree it takes the wrong label about as often as "
           "the right one")
    rows.append(row("beyond: every feature, both directions", "Combining both systems is better than either (5.3, A.1)",
                    "recommended, not tested", "accuracy " + ", ".join(f"{d} {_ms([_sec(p, d).get('accuracy') for p in af.points], '{:.0%}')}"
                                                                        for d in ("ring", "beam-residual", "fusion")),
                    agree, why + f" (plot {pre}/conditions.png, {pre}/{fig}).", fig))
    return rows


# ------------------------------------------------------------------------------ the page
def _esc(s: str) -> str:
    return str(s).replace("|", "\\|").replace("\n", " ")


def table_md(rows) -> list:
    out = ["| # | claim (section) | study | pipescan (spread over seeds) | verdict | physical reason |", "|---|---|---|---|---|---|"]
    for i, r in enumerate(rows, 1):
        out.append(f"| {i} | {_esc(r['claim'])} ({_esc(r['section'])}) | {_esc(r['study'])} | {_esc(r['pipescan'])} | "
                   f"**{r['verdict']}** | {_esc(r['reason'])} |")
    return out


def study_rows(R, figdir, pre):
    from .replication import hough_radii

    radii = {}
    first = R["course"].select(**{"sensor__preset": R["course"].sw.axes["sensor.preset"][0]})
    for values, seed, res in first:
        radii[seed] = hough_radii(res["dataset"], R["course"].sw.evaluate["max_calibration_frames"])
    return [claim_hough(R, figdir, pre, radii), claim_dots(R, figdir, pre, radii), claim_camera_distance(R, figdir, pre),
            claim_alg1_table(R, figdir, pre), claim_beams(R, figdir, pre), claim_lidar_distance(R, figdir, pre),
            claim_lidar_cracks(R, figdir, pre), claim_repeat(R, figdir, pre)]


def modelling(R) -> list:
    c = R["course"].sw.base
    g = head_geometry(R["course"].sw)
    tr, cam = c["trajectory"], c["camera"]
    ev = R["course"].sw.evaluate
    n = {k: len(v.points) for k, v in R.items()}
    return [
        "## Modelling choices",
        "",
        f"- **Robot geometry.** One ring head carries both systems: {g['count']} emitters on a ring of r0 = "
        f"{1000 * g['r0']:.0f} mm in a {2000 * g['R']:.0f} mm bore, the camera on the axis "
        f"{cam['distance_behind_ring_m']} m behind the ring on a rigid boom ({cam['width']} x {cam['height']} px, "
        f"{cam['fov_x_deg']} deg field of view, which gives the ring about the study's 100 px radius at 640 px). The "
        "study's V-REP robot was a wheeled box with the pointers and LIDARs 'a little bit away' from it (4.3.3, 5.3), the "
        "camera 1.4-1.5 m behind the pattern (5.1), the 127 emitters 'not all at the same level' (5.2); it did not follow "
        "the bend. Ours is a kinematic trajectory on the pipe's axis (no wheel slip, no misalignment at junctions) unless "
        "the off-centre rows move it.",
        f"- **Beam tilt.** {g['tilt']:g} deg from the axis for dots and beams alike (the study: 'placed at an angle', not "
        f"stated), so they meet the wall (R - r0) / tan(tilt) = {g['reach_m']:.3f} m ahead of the ring; the tilt sweep "
        f"varies it.",
        f"- **Frame spacing.** {tr['spacing_m']} m of path between frames from s = {tr['start_m']} to {tr['end_m']} m "
        "(the study's robot moved continuously at 100 deg/s of wheel for 8 min 34 s); the tracker's hysteresis is in "
        "metres of path, so events do not depend on it.",
        f"- **Calibration.** Every detector is calibrated on the first {ev['max_calibration_frames']} frames of the first "
        "straight stretch (before any ray reaches a feature), as the study set its bands on the straight pipe "
        "(100-112 px, 5.1; 'a range of distances', 5.2); those frames are not scored.",
        "- **Scoring rule.** A frame's truth is the first feature one of the sensor's own rays reaches, else straight; "
        "no-data frames apart ([docs/evaluation.md](evaluation.md)). A feature kind is *detected* when every such feature "
        "was named correctly in at least one scored frame, *not always* when some were, *NA* when none was reached "
        "(`pipescan.report.study_cell`). Detection distance: how far before a feature's start it was first named.",
        "- **Sensors.** The study-like rows use an ideal camera sensor and the V-REP proximity model (one exact ray, 5.0 "
        "on no return); the beyond rows use the EMVA 1288 presets (webcam_lowlight, IMX477) and the VL53L4CD / TFmini-S "
        "waveform models.",
        "- **The course.** The study's course (straight, T right, straight, T left, straight, right bend, 100 mm bore) "
        f"with a 3 m lead-in (so that a camera 1.5 m back is in the pipe) and {cracks_text(R['course'].sw)} between the "
        "tees, centred where the beams of a frame on the 0.05 m grid land (the study's cracks were gaps between segments, "
        "5.2): `examples/study_replication_network*.yaml`.",
        "- **Verdict rules** (in `pipescan/replication_claims.py`): Hough jitter agrees when range/median is 10-40 %; the "
        "dot minimum when it lies in (67, 127] (the study stepped by 30); camera distance when Algorithm 1 names the T at "
        "least one frame spacing earlier at 1.5 m than at 0.5 m; tables when the majority cell over seeds equals the "
        "study's (NA = not detected for Algorithm 1's cracks); 30/8 LIDARs when the minimum is <= 30 and 8 beams score "
        "lower than the full ring; 2.5 m when the mean detection distance is >= 2 m; repeatability when >= 8 in 10.",
        "",
        "Points per sweep (point x seed): " + ", ".join(f"{k} {v}" for k, v in n.items()) + ".",
    ]


def build_page(R: dict, figdir: Path, pre: str, mode: str, command: str, commit: str, elapsed_s: float, workers: int) -> str:
    import datetime
    import os

    figdir = Path(figdir)
    srows = study_rows(R, figdir, pre)
    brows = conditions_rows(R, figdir, pre) + all_features_rows(R, figdir, pre)
    c = R["course"].sw.base
    head = ["# The study replicated with physics", ""]
    when = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    try:
        load = os.getloadavg()[0]
    except OSError:
        load = float("nan")
    if mode != "full":
        head += [f"> **This is a {mode.upper()} run, not the full replication.** Made by `{command}` from commit "
                 f"`{commit}` on {when}: {c['camera']['width']} x {c['camera']['height']} px, "
                 f"{c['trajectory']['spacing_m']} m between frames, seeds {list(R['course'].sw.seeds)} on the study-like "
                 f"course. Its figures have few samples; `make replication` gives the full page.", ""]
    head += [f"Made by `{command}` (`make replication` runs the full one) from commit `{commit}`, {when}, in "
             f"{elapsed_s / 60:.1f} min with {workers} worker(s), load average {load:.1f} at the end; "
             f"{sum(r.n_rendered for r in R.values())} of {sum(len(r.points) for r in R.values())} sweep points rendered in "
             "this run, the others taken from the render cache (keyed by each point's resolved config). The study is "
             "`../shared/reference/` (V-REP, Algorithm 1: laser-dot ring + camera + OpenCV Hough; Algorithm 2: a ring of "
             "1D LIDARs). Every pipescan figure below comes from the sweeps `examples/study_replication_*.yaml` "
             "(tables `table.parquet` under `out/replication/`); the study's are quoted with their section.", ""]
    n_dis = sum(r["verdict"] == "disagree" for r in srows + brows)
    head += [f"{len(srows)} study claims, {len(brows)} beyond the study; {n_dis} disagree.", ""]
    body = ["## The study's claims", ""] + table_md(srows) + ["", "## Beyond the study", ""] + table_md(brows) + [""]
    figs = []
    seen = set()
    for r in srows + brows:
        if r["fig"] and r["fig"] not in seen:
            seen.add(r["fig"])
            figs += [f"![{r['fig']}]({pre}/{r['fig']})", ""]
    return "\n".join(head + body + modelling(R) + ["", "## Plots", ""] + figs) + "\n"
