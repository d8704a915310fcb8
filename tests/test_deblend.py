"""Crowded dots share their pixels (``ring.deblend``, :func:`pipescan.detect.dots.share_crowded`).

Two cones' image circles lie ~5 px apart at 320 x 240 with 64 dots: a plain centroid window holds
the neighbour's tail and the two centroids pull toward each other. Checked against truth: a pure
two-spot image with known positions, and synthetic ring frames against their projected dots.
"""

import numpy as np
import pytest

from pipescan.detect import make_detector
from pipescan.detect.dots import share_crowded
from pipescan.detect.synthetic import CameraSetup, PipeScene, SyntheticCamera
from pipescan.errors import ConfigError
from pipescan.ringhead import RingHead


def _two_spots(sep_px: float, sigma: float = 1.2, amp=(1000.0, 700.0)):
    """Window pixels (9 x 9 box around each true centre) of an image of two Gaussian spots along x."""
    true = np.array([[20.0, 20.0], [20.0 + sep_px, 20.3]])
    y, x = np.mgrid[0:40, 0:40].astype(float)
    img = sum(a * np.exp(-((x - u) ** 2 + (y - v) ** 2) / (2 * sigma**2)) for a, (u, v) in zip(amp, true))
    e, px, py, wt = [], [], [], []
    for k, (u, v) in enumerate(true):
        iy, ix = np.mgrid[int(v) - 4:int(v) + 5, int(u) - 4:int(u) + 5]
        val = img[iy, ix].ravel()
        keep = val > 20.0  # above a threshold, as the ring's window weights are
        e.append(np.full(keep.sum(), k))
        px.append(ix.ravel()[keep].astype(float))
        py.append(iy.ravel()[keep].astype(float))
        wt.append(val[keep] - 20.0)
    e, px, py, wt = (np.concatenate(a) for a in (e, px, py, wt))
    S = np.bincount(e, wt)
    plain = np.stack([np.bincount(e, wt * px) / S, np.bincount(e, wt * py) / S], 1)
    return true, plain, np.asarray(amp), e, px, py, wt


def test_shared_centroids_recover_two_overlapping_spots():
    true, plain, amp, e, px, py, wt = _two_spots(4.5)
    pull = np.hypot(*(plain - true).T)
    assert pull.min() > 0.9  # the plain centroids are pulled toward each other (0.94 and 1.95 px)
    got, n = share_crowded(plain, amp, e, px, py, wt, sigma_px=1.2, radius_px=8.0)
    assert n == 2
    err = np.hypot(*(got - true).T)
    # (measured 0.018 and 0.085 px: the thresholded weights are not exactly the spot's shape)
    assert err.max() < 0.1, (pull, err)


def test_only_crowded_dots_of_other_cones_move():
    true, plain, amp, e, px, py, wt = _two_spots(4.5)
    got, n = share_crowded(plain, amp, e, px, py, wt, sigma_px=1.2, radius_px=1.0)  # nothing within 1 px (the pulled centroids are 1.6 px apart)
    assert n == 0 and got is plain
    got, n = share_crowded(plain, amp, e, px, py, wt, sigma_px=1.2, radius_px=8.0, cone=np.array([0.5, 0.5]))  # one cone
    assert n == 0 and got is plain
    lone = plain.copy()
    lone[1] = np.nan  # the neighbour was not found: nothing to share with
    got, n = share_crowded(lone, amp, e, px, py, wt, sigma_px=1.2, radius_px=8.0)
    assert n == 0


@pytest.mark.parametrize("offset_m", [0.0, 0.004])
def test_crowded_two_cone_frame_ranges_against_truth(offset_m):
    """320 x 240, 64 dots on 30/45 deg cones, spots of sigma 1 px (a demosaiced dot's width): the
    shared centroids put the ranges nearer the truth, and never farther by more than noise."""
    ring = RingHead(count=64, radius_m=0.015, tilt_deg=[30.0, 45.0])
    cam = SyntheticCamera(ring=ring, setup=CameraSetup(320, 240, 90.0, 0.15), sigma_px=1.0)
    scene = PipeScene(0.05, robot_offset_m=(offset_m, 0.0))
    frame = cam.frame(scene)[0]
    truth = cam.truth(scene)["range_m"]
    rms = {}
    for deblend in (False, True):
        det = make_detector("ring", deblend=deblend, spot_sigma_px=1.0)
        m = det.measure(frame)
        assert m["found"].all()
        err = (m["range_m"] - truth) * 1e3
        rms[deblend] = float(np.sqrt(np.mean(err**2)))
        if deblend:
            assert m["stats"]["n_deblended"] == 64
            assert np.abs(err).max() < 0.35
    assert rms[True] < 0.5 * rms[False], rms  # measured 0.17 -> 0.05 and 0.27 -> 0.09 mm


def test_single_cone_frames_are_untouched():
    """One cone: neighbours lie across the band, nothing is shared (the outputs stay bit-identical)."""
    cam = SyntheticCamera(ring=RingHead(), setup=CameraSetup(640, 480, 100.0, 0.15))
    frame = cam.frame(PipeScene(0.05))[0]
    a = make_detector("ring", deblend=False).measure(frame)
    b = make_detector("ring", deblend=True).measure(frame)
    assert b["stats"]["n_deblended"] == 0
    np.testing.assert_array_equal(a["uv"], b["uv"])


def test_deblend_must_be_a_bool():
    with pytest.raises(ConfigError, match="deblend"):
        make_detector("ring", deblend="yes")
