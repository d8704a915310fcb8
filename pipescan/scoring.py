"""Scoring detectors against what their sensor could see: pure functions of sequences.

The rule (the same for every detector and sensory system)
---------------------------------------------------------
- **Truth per frame** is the label of the first feature along the path that any of the sensor's
  rays reaches (:mod:`pipescan.visibility`), or ``straight`` when no ray reaches one. A detector is
  not wrong for missing a feature that no ray has reached yet, nor for still reporting ``straight``
  while the robot is inside a feature its rays have already passed.
- **No data**: frames where the sensor is outside the pipe (the camera behind an open entrance or
  off the bore on a rigid boom) or gave no valid data (no ToF beam valid, no image) are counted
  apart, not scored.
- **Not scored**: frames whose truth has no label a detector could give (an ``open_end``: the rays
  leave the pipe) are counted apart too.
- **Sides** are compared on the sides a sensor can report: ``left``, ``right``, ``up``, ``down``
  (a tee's ``front``, its straight-on run, is dropped). A tee's side is right when the reported open
  sides equal the truth's; a crack's or obstacle's when the reported side equals the truth's; a
  bend's side is in its label.
- **Diameter** is compared on frames whose truth is ``straight``, against the nominal bore where the
  sensor's wall hits are (``truth_diameter_mm``).

Metrics (:func:`score`): ``accuracy`` per scored frame; ``confusion`` over :data:`LABELS`;
``per_kind`` precision / recall / side accuracy per truth label; ``detection_distance_m`` per
feature (how far before its start it was first correctly reported, beside the geometric limit: the
distance at the first frame any ray reached it); ``false_alarms_per_m`` (runs of consecutive
straight-truth frames reported as a feature, per metre of scored straight path); ``diameter_error_mm``
(mean, std, worst |error|); ``centring`` (:func:`centring`: on straight-truth frames, the fitted pipe
axis of a pose-aware detector against the robot's true offset and tilt in the pipe, mm and deg);
``events`` (tracker events matched to features: precision and recall);
``no_data_frames``; ``not_scored_frames``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .labels import LABELS, SIDES

FEATURE_LABELS = tuple(x for x in LABELS if x not in ("straight", "unknown"))
EVENT_TOL_M = 0.15  # an event matches a feature when its position lies this close to the feature's extent


@dataclass(frozen=True)
class FeatureInfo:
    """A feature on the path, for scoring: its index, truth label, sides, extent, and the path
    position of the first frame in which any ray of the sensor reached it (None: never)."""

    index: int
    kind: str
    label: str
    sides: tuple
    s_start: float
    s_end: float
    first_reach_s: float | None = None
    angle_deg: float | None = None  # an elbow's turn, degrees


@dataclass(frozen=True)
class FrameTruth:
    """What one sensor could see in one frame."""

    index: int
    s_m: float
    label: str  # "straight" or the label of the first reached feature
    sides: tuple  # reportable sides (no "front")
    feature: int  # index of that feature, -1 when straight
    no_data: bool = False
    scored: bool = True
    diameter_mm: float | None = None
    # the robot's true pose against the pipe axis (straight pipe only): (left, up) mm, (yaw, pitch) deg
    axis_offset_mm: tuple | None = None
    axis_tilt_deg: tuple | None = None


def reportable_sides(sides) -> tuple:
    return tuple(sorted(s for s in sides if s in SIDES))


def side_correct(truth: FrameTruth, det) -> bool | None:
    """Whether the detection's side(s) match the truth's (None where the label has no side)."""
    if truth.label == "t_junction":
        return reportable_sides(det.sides) == tuple(sorted(truth.sides))
    if truth.label in ("crack", "obstacle") and truth.sides:
        return det.side == truth.sides[0]
    return None


def score(truth: list, dets: list, features: list, events=None) -> dict:
    """Score detections ``dets`` (one :class:`~pipescan.detect.Detection` or None per frame)
    against ``truth`` (:class:`FrameTruth` per frame); ``features``: :class:`FeatureInfo` list;
    ``events``: the tracker's :class:`~pipescan.detect.FeatureEvent` list (optional)."""
    assert len(truth) == len(dets), "one detection per frame"
    lab_idx = {l: i for i, l in enumerate(LABELS)}
    conf = np.zeros((len(LABELS), len(LABELS)), int)
    scored = [(t, d) for t, d in zip(truth, dets) if t.scored and not t.no_data and d is not None]
    no_data = [t.index for t in truth if t.no_data]
    not_scored = [t.index for t in truth if not t.no_data and not t.scored]
    correct = []
    for t, d in scored:
        conf[lab_idx[t.label], lab_idx[d.label]] += 1
        correct.append(d.label == t.label)
    n = len(scored)
    per_kind = {}
    for lab in LABELS:
        if lab == "unknown":
            continue
        tp = int(conf[lab_idx[lab], lab_idx[lab]])
        n_true = int(conf[lab_idx[lab]].sum())
        n_pred = int(conf[:, lab_idx[lab]].sum())
        if n_true == 0 and n_pred == 0:
            continue
        sides = [side_correct(t, d) for t, d in scored if t.label == lab and d.label == lab]
        sides = [x for x in sides if x is not None]
        per_kind[lab] = {
            "frames": n_true,
            "reported": n_pred,
            "precision": tp / n_pred if n_pred else None,
            "recall": tp / n_true if n_true else None,
            "side_accuracy": float(np.mean(sides)) if sides else None,
        }
    # detection distance: first correct report of each feature vs the geometric limit
    dist = []
    for f in features:
        hits = [t.s_m for t, d in scored if t.feature == f.index and d.label == t.label]
        dist.append({
            "feature": f.index, "kind": f.kind, "label": f.label, "s_start_m": f.s_start,
            "first_correct_s_m": min(hits) if hits else None,
            "detection_distance_m": f.s_start - min(hits) if hits else None,
            "geometric_limit_m": f.s_start - f.first_reach_s if f.first_reach_s is not None else None,
            "reached": f.first_reach_s is not None,
        })
    # false alarms: runs of straight-truth frames called a feature, per metre of straight path
    straight = [(t, d) for t, d in scored if t.label == "straight"]
    fa_mask = np.array([d.label in FEATURE_LABELS for _t, d in straight], bool)
    s_str = np.array([t.s_m for t, _d in straight])
    steps = np.diff(np.array([t.s_m for t in truth])) if len(truth) > 1 else np.array([0.0])
    spacing = float(np.median(steps)) if len(steps) else 0.0
    length_m = len(straight) * spacing
    # a run is broken where the straight-truth frames are not consecutive along the path
    fa_runs = 0
    if len(straight):
        gap = np.r_[True, np.diff(s_str) > 1.5 * spacing + 1e-9] if spacing > 0 else np.ones(len(straight), bool)
        starts = fa_mask & (gap | np.r_[True, ~fa_mask[:-1]])
        fa_runs = int(starts.sum())
    # diameter on straight-truth frames
    errs = np.array([d.diameter_mm - t.diameter_mm for t, d in straight
                     if d.diameter_mm is not None and t.diameter_mm is not None], float)
    diam = ({"frames": int(len(errs)), "mean": float(errs.mean()), "std": float(errs.std()),
             "worst": float(np.max(np.abs(errs)))} if len(errs) else None)
    out = {
        "centring": centring(straight),
        "frames": len(truth),
        "scored_frames": n,
        "accuracy": float(np.mean(correct)) if n else None,
        "confusion": {"labels": list(LABELS), "matrix": conf.tolist()},
        "per_kind": per_kind,
        "detection_distance_m": dist,
        "false_alarms": fa_runs,
        "false_alarms_per_m": fa_runs / length_m if length_m > 0 else None,
        "straight_path_m": length_m,
        "diameter_error_mm": diam,
        "no_data_frames": no_data,
        "not_scored_frames": not_scored,
    }
    if events is not None:
        out["events"] = match_events(events, features)
    return out


def _spread(x) -> dict:
    x = np.asarray(x, float)
    return {"mean": float(x.mean()), "rms": float(np.sqrt(np.mean(x * x))), "p95": float(np.percentile(x, 95)), "worst": float(x.max())}


def centring(pairs) -> dict | None:
    """The fitted pipe axis (``Detection.axis_offset_mm`` / ``axis_tilt_deg``) against the robot's
    true pose, over (FrameTruth, Detection) pairs of straight-truth frames with a truth pose: the
    size of the offset error vector (mm) and of the tilt error vector (deg; a tilt the detector did
    not fit, or found not significant, counts as 0). None where the detector reports no pose at all
    (the study's detectors); ``frames_without_pose`` counts the frames where a pose-aware one fell back."""
    cand = [(t, d) for t, d in pairs if t.axis_offset_mm is not None]
    posed = [(t, d) for t, d in cand if d.axis_offset_mm is not None]
    if not posed:
        return None
    eo = [math.hypot(d.axis_offset_mm[0] - t.axis_offset_mm[0], d.axis_offset_mm[1] - t.axis_offset_mm[1]) for t, d in posed]
    et = [math.hypot(*np.subtract(d.axis_tilt_deg if d.axis_tilt_deg is not None else (0.0, 0.0), t.axis_tilt_deg)) for t, d in posed]
    true_off = max(math.hypot(*t.axis_offset_mm) for t, _ in posed)
    true_tilt = max(math.hypot(*t.axis_tilt_deg) for t, _ in posed)
    return {"frames": len(posed), "frames_without_pose": len(cand) - len(posed), "offset_error_mm": _spread(eo),
            "tilt_error_deg": _spread(et), "largest_true_offset_mm": true_off, "largest_true_tilt_deg": true_tilt}


def match_events(events, features, tol_m: float = EVENT_TOL_M) -> dict:
    """Match tracker events to features by label and position (within ``tol_m`` of the extent)."""
    used, rows = set(), []
    for e in events:
        m = None
        for f in features:
            if f.index in used or f.label != e.label:
                continue
            if f.s_start - tol_m <= e.position_s_m <= f.s_end + tol_m:
                m = f.index
                break
        if m is not None:
            used.add(m)
        row = {"label": e.label, "sides": list(e.sides), "position_s_m": e.position_s_m,
               "start_s_m": e.start_s_m, "end_s_m": e.end_s_m, "feature": m}
        if getattr(e, "bend_angle_deg", None) is not None or e.label.startswith("bend"):
            truth = next((f.angle_deg for f in features if f.index == m), None)
            row.update(bend_angle_deg=getattr(e, "bend_angle_deg", None), truth_angle_deg=truth)
        rows.append(row)
    target = [f for f in features if f.label in FEATURE_LABELS and f.first_reach_s is not None]
    return {
        "list": rows,
        "precision": (sum(r["feature"] is not None for r in rows) / len(rows)) if rows else None,
        "recall": (len(used & {f.index for f in target}) / len(target)) if target else None,
        "sequence": [r["label"] for r in rows],
    }


def repeatability(sequences: list) -> dict:
    """Fraction of runs that reproduce the most common event sequence (the study: 9 of 10)."""
    from collections import Counter

    keys = [tuple(s) for s in sequences]
    if not keys:
        return {"runs": 0, "fraction": None, "sequence": None}
    seq, count = Counter(keys).most_common(1)[0]
    return {"runs": len(keys), "same": count, "fraction": count / len(keys), "sequence": list(seq)}
