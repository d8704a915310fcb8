"""Scoring metrics on hand-built sequences with known answers."""

import numpy as np
import pytest

from pipescan.detect import Detection, FeatureTracker
from pipescan.scoring import FeatureInfo, FrameTruth, repeatability, score

SPACING = 0.01


def course():
    """10 m of path at 0.01 m: a right tee seen from 2.00 to 2.10 m (starts at 2.05), a left bend
    seen from 5.00 to 5.30 m (starts 5.05), the rest straight; the sensor first reaches each
    feature 0.05 m before its start."""
    s = np.round(np.arange(0, 10, SPACING), 9)
    feats = [FeatureInfo(0, "tee", "t_junction", ("right",), 2.05, 2.15, 2.00),
             FeatureInfo(1, "elbow", "bend_left", ("left",), 5.05, 5.35, 5.00)]
    truth = []
    for k, x in enumerate(s):
        if 2.0 <= x < 2.1 - 1e-9:
            t = FrameTruth(k, x, "t_junction", ("right",), 0, diameter_mm=None)
        elif 5.0 <= x < 5.3 - 1e-9:
            t = FrameTruth(k, x, "bend_left", (), 1)
        else:
            t = FrameTruth(k, x, "straight", (), -1, diameter_mm=100.0)
        truth.append(t)
    return s, truth, feats


def det_for(t, diameter=100.0):
    if t.label == "straight":
        return Detection("straight", 0.9, diameter_mm=diameter)
    return Detection(t.label, 0.9, diameter_mm=diameter, sides=t.sides, side=t.sides[0] if t.sides else None, distance_m=0.06)


def test_always_right():
    s, truth, feats = course()
    dets = [det_for(t) for t in truth]
    ev = FeatureTracker().track(dets, s)
    r = score(truth, dets, feats, ev)
    assert r["accuracy"] == 1.0
    assert r["per_kind"]["t_junction"] == {"frames": 10, "reported": 10, "precision": 1.0, "recall": 1.0, "side_accuracy": 1.0}
    assert r["per_kind"]["bend_left"]["recall"] == 1.0
    dd = {d["label"]: d for d in r["detection_distance_m"]}
    assert dd["t_junction"]["detection_distance_m"] == pytest.approx(0.05)
    assert dd["t_junction"]["geometric_limit_m"] == pytest.approx(0.05)
    assert r["false_alarms"] == 0 and r["false_alarms_per_m"] == 0.0
    assert r["diameter_error_mm"] == {"frames": 960, "mean": 0.0, "std": 0.0, "worst": 0.0}
    assert r["events"]["precision"] == 1.0 and r["events"]["recall"] == 1.0
    assert r["events"]["sequence"] == ["t_junction", "bend_left"]
    conf = np.array(r["confusion"]["matrix"])
    assert conf.trace() == conf.sum() == len(truth)


def test_always_straight():
    s, truth, feats = course()
    dets = [Detection("straight", 0.9, diameter_mm=101.0) for _ in truth]
    r = score(truth, dets, feats, FeatureTracker().track(dets, s))
    assert r["accuracy"] == pytest.approx(960 / 1000)
    assert r["per_kind"]["t_junction"]["recall"] == 0.0 and r["per_kind"]["t_junction"]["precision"] is None
    assert r["per_kind"]["straight"]["precision"] == pytest.approx(960 / 1000)
    assert all(d["detection_distance_m"] is None for d in r["detection_distance_m"])
    assert r["diameter_error_mm"]["mean"] == pytest.approx(1.0) and r["diameter_error_mm"]["worst"] == pytest.approx(1.0)
    assert r["events"]["recall"] == 0.0 and r["events"]["precision"] is None


@pytest.mark.parametrize("k", [1, 3])
def test_always_late_by_k_frames(k):
    s, truth, feats = course()
    dets = [det_for(truth[max(i - k, 0)]) for i in range(len(truth))]
    r = score(truth, dets, feats)
    # each feature's first k frames are missed, and k frames after it are false alarms
    assert r["accuracy"] == pytest.approx(1 - 4 * k / 1000)
    dd = {d["label"]: d for d in r["detection_distance_m"]}
    assert dd["t_junction"]["detection_distance_m"] == pytest.approx(0.05 - k * SPACING)
    assert dd["bend_left"]["detection_distance_m"] == pytest.approx(0.05 - k * SPACING)
    assert dd["t_junction"]["geometric_limit_m"] == pytest.approx(0.05)
    assert r["false_alarms"] == 2  # one late tail after each feature
    assert r["per_kind"]["t_junction"]["recall"] == pytest.approx(1 - k / 10)


def test_one_false_alarm_per_metre():
    s, truth, feats = course()
    dets = [det_for(t) for t in truth]
    for x in np.arange(0.5, 10, 1.0):  # a 2-frame crack report in every metre of straight path
        for j in (0, 1):
            i = int(round(x / SPACING)) + j
            if truth[i].label == "straight":
                dets[i] = Detection("crack", 0.9, side="up")
    r = score(truth, dets, feats)
    assert r["false_alarms"] == 10
    assert r["false_alarms_per_m"] == pytest.approx(10 / 9.6)  # 960 straight frames of 0.01 m
    assert r["per_kind"]["crack"] == {"frames": 0, "reported": 20, "precision": 0.0, "recall": None, "side_accuracy": None}


def test_no_data_and_not_scored_frames_are_set_apart():
    s, truth, feats = course()
    truth = [FrameTruth(t.index, t.s_m, t.label, t.sides, t.feature, no_data=t.index < 100, scored=t.index < 990,
                        diameter_mm=t.diameter_mm) for t in truth]
    dets = [Detection("bend_up", 0.9) if t.index < 100 else det_for(t) for t in truth]
    r = score(truth, dets, feats)
    assert r["accuracy"] == 1.0 and r["scored_frames"] == 890
    assert r["no_data_frames"] == list(range(100)) and r["not_scored_frames"] == list(range(990, 1000))


def test_tee_sides_compare_without_front():
    s, truth, feats = course()
    dets = [det_for(t) for t in truth]
    i = next(k for k, t in enumerate(truth) if t.label == "t_junction")
    dets[i] = Detection("t_junction", 0.9, side="right", sides=("right", "up"))
    r = score(truth, dets, feats)
    assert r["per_kind"]["t_junction"]["side_accuracy"] == pytest.approx(0.9)
    assert r["per_kind"]["t_junction"]["recall"] == 1.0


def test_repeatability():
    seqs = [["t_junction", "bend_right"]] * 9 + [["t_junction"]]
    r = repeatability(seqs)
    assert r["fraction"] == 0.9 and r["sequence"] == ["t_junction", "bend_right"] and r["runs"] == 10
