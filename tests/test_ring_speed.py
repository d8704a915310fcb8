"""``ring``'s speed work (issue 14) must not change what it finds.

The detector was made faster (benchmarks/bench_detect.py) by restructuring its array work, never
its rules. These tests pin its outputs on a fixed set of frames to the values of the code before
that work (commit 80756fb; see below for the records changed on purpose since): label, sides, diameter (1e-6 mm), the set of dots found (exactly) and
their centroids (two weighted sums over the found dots, 1e-6 px: a change of any one centroid by
more than 1e-6 px moves at least one of them by as much). Synthetic frames always; rendered frames
(slow) only while the renderer still produces the same pixels (their hash is pinned too, so that a
renderer change skips rather than fails: it changes the input, not the detector).

Regenerate (only for an intended change of behaviour, and say so in the commit):
``PYTHONPATH=<checkout> .venv/bin/python tests/test_ring_speed.py`` prints the tables below.
"""

from __future__ import annotations

import hashlib

import numpy as np
import pytest

from pipescan.detect import make_detector
from pipescan.detect.synthetic import PipeScene, SyntheticCamera
from pipescan.frames import CameraFrame
from pipescan.ringhead import RingHead

R = 0.05


def synthetic_frames() -> dict:
    cam = SyntheticCamera(ring=RingHead())
    rng = np.random.default_rng
    F = {
        "straight": cam.frame(PipeScene(R))[0],
        "tee_right": cam.frame(PipeScene(R, "tee", sides=("right",), feature_x_m=0.06))[0],
        "straight_n40": cam.frame(PipeScene(R), noise_sigma=40.0, rng=rng(0))[0],
        "straight_n8": cam.frame(PipeScene(R), noise_sigma=8.0, rng=rng(1))[0],
        "tee_up_n4": cam.frame(PipeScene(R, "tee", sides=("up",), feature_x_m=0.06), noise_sigma=4.0, rng=rng(2))[0],
        "tee_lr": cam.frame(PipeScene(R, "tee", sides=("left", "right"), feature_x_m=0.06))[0],
        "bend_left": cam.frame(PipeScene(R, "bend", side="left", feature_x_m=0.03))[0],
        "bend_right_n4": cam.frame(PipeScene(R, "bend", side="right", feature_x_m=0.04), noise_sigma=4.0, rng=rng(3))[0],
        "crack": cam.frame(PipeScene(R, "crack"))[0],
        "dent": cam.frame(PipeScene(R, "dent", feature_x_m=0.06))[0],
        "obstacle": cam.frame(PipeScene(R, "obstacle", feature_x_m=0.06))[0],
        "ovality": cam.frame(PipeScene(R, "ovality", ovality=0.05))[0],
        "cap": cam.frame(PipeScene(R, "cap", feature_x_m=0.05))[0],
        "off_tilt_n6": cam.frame(PipeScene(R, robot_offset_m=(0.002, 0.002), robot_tilt_deg=(0.7, 0.7)), noise_sigma=6.0, rng=rng(4))[0],
        "off5_n2": cam.frame(PipeScene(R, robot_offset_m=(-0.0035, 0.0035)), noise_sigma=2.0, rng=rng(5))[0],
        "drop": cam.frame(PipeScene(R), drop=(5, 6, 40, 90))[0],
        "u16": cam.frame(PipeScene(R), dtype=np.uint16, noise_sigma=3.0, rng=rng(6))[0],
        "gray": cam.frame(PipeScene(R), rgb=False)[0],
    }
    b = cam.frame(PipeScene(R), noise_sigma=3.0, rng=rng(7))[0]
    F["bayer_flag"] = CameraFrame(b.image, {**b.meta, "sensor": {**(b.meta.get("sensor") or {}), "bayer": True}})
    return F


def detectors(calib_frames) -> dict:
    dets = {"plain": make_detector("ring"), "cal": make_detector("ring"), "raw": make_detector("ring", bayer_raw=True)}
    dets["cal"].calibrate(calib_frames)
    return dets


def fingerprint(det, frame) -> tuple:
    """(label, sides, diameter mm, found as hex, sum w1 u, sum w2 v) of one frame."""
    m = det.measure(frame)
    d = det.detect(frame)
    k = np.arange(len(m["found"]))
    w1, w2 = 1.0 + np.mod(k * 0.6180339887, 1.0), 1.0 + np.mod(k * 0.4142135624, 1.0)
    f = m["found"]
    bits = hex(int("".join("1" if x else "0" for x in f[::-1]) or "0", 2))
    uv = m["uv"]
    return (d.label, tuple(d.sides), None if d.diameter_mm is None else round(float(d.diameter_mm), 9), bits,
            round(float(np.sum(w1[f] * uv[f, 0])), 9), round(float(np.sum(w2[f] * uv[f, 1])), 9))


def synthetic_records() -> dict:
    F = synthetic_frames()
    dets = detectors([F["straight"], F["straight_n8"]])
    return {(name, dn): fingerprint(det, fr) for name, fr in F.items() for dn, det in dets.items()}


# fingerprints from this file's __main__: those of commit 80756fb (before the speed work), except
# the records the dot-choice change for polished steel (issue 14, dot_strong_rel 0.5, continuity
# window 15, bayer_min_rel_contrast 0.3) changed on purpose: ('straight_n40', *) (SNR 5: 'crack'
# right, D 99.959967361 -> 'crack' up) and the rendered polished frames ('t_junction' left and
# 'crack' down with 12 / 8 dots lost -> 't_junction' left and 'straight' with all 127), and
# ('bayer_flag', 'raw'): the least-squares spot fit on the red sites of Bayer frames (bayer_fit, issue 14).
SYNTHETIC = {
    ('straight', 'plain'): ('straight', (), 99.998682093, '0x7fffffffffffffffffffffffffffffff', 60634.02921709, 45533.136499772),
    ('straight', 'cal'): ('straight', (), 99.998682093, '0x7fffffffffffffffffffffffffffffff', 60634.02921709, 45533.136499772),
    ('straight', 'raw'): ('straight', (), 99.998682093, '0x7fffffffffffffffffffffffffffffff', 60634.02921709, 45533.136499772),
    ('tee_right', 'plain'): ('t_junction', ('right',), 100.011384435, '0x7ffffffffffffffffffffffe0000', 42327.078732717, 33633.364534584),
    ('tee_right', 'cal'): ('t_junction', ('right',), 100.011384435, '0x7ffffffffffffffffffffffe0000', 42327.078732717, 33633.364534584),
    ('tee_right', 'raw'): ('t_junction', ('right',), 100.011384435, '0x7ffffffffffffffffffffffe0000', 42327.078732717, 33633.364534584),
    ('straight_n40', 'plain'): ('crack', ('up',), 99.938287634, '0x7ffffffffffffffdfffffffffffeffff', 59640.289204412, 44749.801558441),
    ('straight_n40', 'cal'): ('crack', ('up',), 99.950805041, '0x7ffffffffffffffdfffffffffffeffff', 59640.289204412, 44749.801558441),
    ('straight_n40', 'raw'): ('crack', ('up',), 99.938287634, '0x7ffffffffffffffdfffffffffffeffff', 59640.289204412, 44749.801558441),
    ('straight_n8', 'plain'): ('straight', (), 100.004249005, '0x7fffffffffffffffffffffffffffffff', 60634.145548324, 45532.134691575),
    ('straight_n8', 'cal'): ('straight', (), 100.004249005, '0x7fffffffffffffffffffffffffffffff', 60634.145548324, 45532.134691575),
    ('straight_n8', 'raw'): ('straight', (), 100.004249005, '0x7fffffffffffffffffffffffffffffff', 60634.145548324, 45532.134691575),
    ('tee_up_n4', 'plain'): ('t_junction', ('up',), 100.014008228, '0x7ffffffffffffffffffc000000005fff', 43581.086320726, 35682.009226781),
    ('tee_up_n4', 'cal'): ('t_junction', ('up',), 100.014008228, '0x7ffffffffffffffffffc000000005fff', 43581.086320726, 35682.009226781),
    ('tee_up_n4', 'raw'): ('t_junction', ('up',), 100.014008228, '0x7ffffffffffffffffffc000000005fff', 43581.086320726, 35682.009226781),
    ('tee_lr', 'plain'): ('unknown', (), 118.055946988, '0x5ffffffffffffa005ffffffffffffa0', 49993.785286058, 37233.520176872),
    ('tee_lr', 'cal'): ('t_junction', ('left', 'right'), 100.238913733, '0x5ffffffffffffa005ffffffffffffa0', 49993.785286058, 37233.520176872),
    ('tee_lr', 'raw'): ('unknown', (), 118.055946988, '0x5ffffffffffffa005ffffffffffffa0', 49993.785286058, 37233.520176872),
    ('bend_left', 'plain'): ('bend_left', ('left',), 98.158632076, '0x7fffffffffffc0000003ffffffffffff', 49336.626476301, 35349.455901949),
    ('bend_left', 'cal'): ('bend_left', ('left',), 98.158632076, '0x7fffffffffffc0000003ffffffffffff', 49336.626476301, 35349.455901949),
    ('bend_left', 'raw'): ('bend_left', ('left',), 98.158632076, '0x7fffffffffffc0000003ffffffffffff', 49336.626476301, 35349.455901949),
    ('bend_right_n4', 'plain'): ('bend_right', ('right',), 99.370947023, '0x1ffffffffffffffffffffffffffff80', 53487.617811375, 41066.634899389),
    ('bend_right_n4', 'cal'): ('bend_right', ('right',), 99.370947023, '0x1ffffffffffffffffffffffffffff80', 53487.617811375, 41066.634899389),
    ('bend_right_n4', 'raw'): ('bend_right', ('right',), 99.370947023, '0x1ffffffffffffffffffffffffffff80', 53487.617811375, 41066.634899389),
    ('crack', 'plain'): ('crack', ('right',), 99.998843089, '0x1ffffffffffffffffffffffffffffff8', 57959.854311567, 43807.384716107),
    ('crack', 'cal'): ('crack', ('right',), 99.998843089, '0x1ffffffffffffffffffffffffffffff8', 57959.854311567, 43807.384716107),
    ('crack', 'raw'): ('crack', ('right',), 99.998843089, '0x1ffffffffffffffffffffffffffffff8', 57959.854311567, 43807.384716107),
    ('dent', 'plain'): ('diameter_change', ('right',), 99.941704978, '0x7fffffffffffffffffffffffffffffff', 60589.49986957, 45533.177293168),
    ('dent', 'cal'): ('diameter_change', ('right',), 99.941704978, '0x7fffffffffffffffffffffffffffffff', 60589.49986957, 45533.177293168),
    ('dent', 'raw'): ('diameter_change', ('right',), 99.941704978, '0x7fffffffffffffffffffffffffffffff', 60589.49986957, 45533.177293168),
    ('obstacle', 'plain'): ('obstacle', ('right',), 99.990779769, '0x7fffffffffffffffffffffffffffffff', 60473.82942368, 45533.082667114),
    ('obstacle', 'cal'): ('obstacle', ('right',), 99.990779769, '0x7fffffffffffffffffffffffffffffff', 60473.82942368, 45533.082667114),
    ('obstacle', 'raw'): ('obstacle', ('right',), 99.990779769, '0x7fffffffffffffffffffffffffffffff', 60473.82942368, 45533.082667114),
    ('ovality', 'plain'): ('diameter_change', (), 99.587788975, '0x7fffffffffffffffffffffffffffffff', 60638.338145002, 45533.801508458),
    ('ovality', 'cal'): ('diameter_change', (), 99.936304486, '0x7fffffffffffffffffffffffffffffff', 60638.338145002, 45533.801508458),
    ('ovality', 'raw'): ('diameter_change', (), 99.587788975, '0x7fffffffffffffffffffffffffffffff', 60638.338145002, 45533.801508458),
    ('cap', 'plain'): ('straight', (), 87.733009699, '0x7fffffffffffffffffffffffffffffff', 60638.491824304, 45533.352987941),
    ('cap', 'cal'): ('diameter_change', (), 87.733009699, '0x7fffffffffffffffffffffffffffffff', 60638.491824304, 45533.352987941),
    ('cap', 'raw'): ('straight', (), 87.733009699, '0x7fffffffffffffffffffffffffffffff', 60638.491824304, 45533.352987941),
    ('off_tilt_n6', 'plain'): ('straight', (), 100.050664382, '0x7fffffffffffffffffffffffffffffff', 60832.260817701, 45621.741482456),
    ('off_tilt_n6', 'cal'): ('straight', (), 100.050664382, '0x7fffffffffffffffffffffffffffffff', 60832.260817701, 45621.741482456),
    ('off_tilt_n6', 'raw'): ('straight', (), 100.050664382, '0x7fffffffffffffffffffffffffffffff', 60832.260817701, 45621.741482456),
    ('off5_n2', 'plain'): ('straight', (), 99.999245673, '0x7fffffffffffffffffffffffffffffff', 60389.512156481, 45784.709414454),
    ('off5_n2', 'cal'): ('straight', (), 99.999245673, '0x7fffffffffffffffffffffffffffffff', 60389.512156481, 45784.709414454),
    ('off5_n2', 'raw'): ('straight', (), 99.999245673, '0x7fffffffffffffffffffffffffffffff', 60389.512156481, 45784.709414454),
    ('drop', 'plain'): ('crack', ('right',), 99.999013515, '0x7ffffffffbfffffffffffeffffffff9f', 58570.153021252, 44296.192203212),
    ('drop', 'cal'): ('crack', ('right',), 99.999013515, '0x7ffffffffbfffffffffffeffffffff9f', 58570.153021252, 44296.192203212),
    ('drop', 'raw'): ('crack', ('right',), 99.999013515, '0x7ffffffffbfffffffffffeffffffff9f', 58570.153021252, 44296.192203212),
    ('u16', 'plain'): ('straight', (), 100.004881015, '0x7fffffffffffffffffffffffffffffff', 60634.254951354, 45532.785753767),
    ('u16', 'cal'): ('straight', (), 100.004881015, '0x7fffffffffffffffffffffffffffffff', 60634.254951354, 45532.785753767),
    ('u16', 'raw'): ('straight', (), 100.004881015, '0x7fffffffffffffffffffffffffffffff', 60634.254951354, 45532.785753767),
    ('gray', 'plain'): ('straight', (), 99.998682093, '0x7fffffffffffffffffffffffffffffff', 60634.02921709, 45533.136499772),
    ('gray', 'cal'): ('straight', (), 99.998682093, '0x7fffffffffffffffffffffffffffffff', 60634.02921709, 45533.136499772),
    ('gray', 'raw'): ('straight', (), 99.998682093, '0x7fffffffffffffffffffffffffffffff', 60634.02921709, 45533.136499772),
    ('bayer_flag', 'plain'): ('straight', (), 100.022867149, '0x7fffffffffffffffffffffffffffffff', 60635.335603398, 45532.782807087),
    ('bayer_flag', 'cal'): ('straight', (), 100.022867149, '0x7fffffffffffffffffffffffffffffff', 60635.335603398, 45532.782807087),
    ('bayer_flag', 'raw'): ('crack', ('down',), 99.933014241, '0x2abfeffd7affdfffffffffffefbffffb', 52988.727065921, 40035.054455059),
}


def _same(got, want, where):
    assert got[:2] == want[:2], (where, got, want)
    assert got[3] == want[3], (where, "found dots differ")
    if want[2] is None:
        assert got[2] is None, where
    else:
        assert abs(got[2] - want[2]) <= 1e-6, (where, got[2], want[2])
    assert abs(got[4] - want[4]) <= 1e-6 and abs(got[5] - want[5]) <= 1e-6, (where, got[4:], want[4:])


def test_outputs_unchanged_on_synthetic_frames():
    got = synthetic_records()
    assert set(got) == set(SYNTHETIC)
    for key, want in SYNTHETIC.items():
        _same(got[key], want, key)


# --- rendered (slow): the robustness benchmark's 320 x 240 frames -----------------------------
RENDERED_CASES = (("mill_scale_steel", 5.0, 2.0), ("rusted_steel", 2.0, 1.0), ("polished_steel", 0.0, 0.0))


def _image_hash(frames) -> str:
    h = hashlib.sha256()
    for f in frames:
        h.update(np.ascontiguousarray(f.camera.image).tobytes())
    return h.hexdigest()[:16]


def rendered_records(root, cases=RENDERED_CASES) -> dict:
    import importlib.util
    from pathlib import Path

    spec = importlib.util.spec_from_file_location("acc", Path(__file__).parent.parent / "benchmarks" / "accuracy_robustness.py")
    acc = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(acc)
    from pipescan.backend import render_threads

    out = {}
    for wall, off, tilt in cases:
        with render_threads(1):  # bitwise-reproducible pixels (the light tracer's atomics in one order)
            base = acc.render_case(Path(root), wall, 0.0, 0.0, frames=2)
            case = base if off == 0 and tilt == 0 else acc.render_case(Path(root), wall, off, tilt, frames=2)
        det = make_detector("ring")
        det.calibrate([f.camera for f in base])
        out[(wall, off, tilt, "hash")] = _image_hash(base + case)
        for i, f in enumerate(case):
            out[(wall, off, tilt, i)] = fingerprint(det, f.camera)
    return out


# regenerated 2026-12-17 16:05 UTC: the renderer's spots now carry their configured power (they carried
# 0.717 P); same detector, new input pixels. Regenerated 2026-12-17 23:50 UTC: the film's filter is
# the lens PSF (camera/optics.film_filter; the pixels changed), and Bayer frames' unclipped dots are
# fitted on the red sites (bayer_fit)
RENDERED = {
    ('mill_scale_steel', 5.0, 2.0, 'hash'): '6983f5f17abb191d',
    ('mill_scale_steel', 5.0, 2.0, 0): ('straight', (), 100.085341513, '0x7fffffffffffffffffffffffffffffff', 30479.930681187, 22805.475776663),
    ('mill_scale_steel', 5.0, 2.0, 1): ('straight', (), 100.075720471, '0x7fffffffffffffffffffffffffffffff', 30479.551151197, 22805.177717495),
    ('rusted_steel', 2.0, 1.0, 'hash'): '0234440192900d10',
    ('rusted_steel', 2.0, 1.0, 0): ('straight', (), 99.973272798, '0x7fffffffffffffffffffffffffffffff', 30364.403026443, 22743.427045384),
    ('rusted_steel', 2.0, 1.0, 1): ('straight', (), 99.968684701, '0x7fffffffffffffffffffffffffffffff', 30363.897799973, 22744.328137276),
    ('polished_steel', 0.0, 0.0, 'hash'): '2195c22a1803810b',
    ('polished_steel', 0.0, 0.0, 0): ('t_junction', ('left',), 99.915402181, '0x7fffffffffffffffffffffffffffffff', 30256.301445211, 22722.844382325),
    ('polished_steel', 0.0, 0.0, 1): ('t_junction', ('left',), 99.963277789, '0x7fffffffffffffffffffffffffffffff', 30261.320587579, 22723.995433407),
}


@pytest.mark.slow
def test_outputs_unchanged_on_rendered_frames(tmp_path):
    # The frames are rendered on one thread (backend.render_threads): on several, the light tracer's
    # float32 atomics add in a varying order, and with the PSF film filter nearly every render of a
    # case differs by a few ULP. The pixels' hash then changes only with the renderer.
    got = rendered_records(tmp_path)
    stale = [c for c in RENDERED_CASES if got[(*c, "hash")] != RENDERED[(*c, "hash")]]
    if stale:
        pytest.skip(f"the renderer's pixels changed ({[c[0] for c in stale]}): regenerate the fingerprints "
                    "(this file's __main__ with --rendered) with the detector before your change")
    for key, want in RENDERED.items():
        if key[-1] != "hash":
            _same(got[key], want, key)


if __name__ == "__main__":
    import sys
    import tempfile

    print("SYNTHETIC = {")
    for k, v in synthetic_records().items():
        print(f"    {k!r}: {v!r},")
    print("}")
    if "--rendered" in sys.argv:
        with tempfile.TemporaryDirectory() as d:
            print("RENDERED = {")
            for k, v in rendered_records(d).items():
                print(f"    {k!r}: {v!r},")
            print("}")
