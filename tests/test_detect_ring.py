"""ring detector: sub-pixel circle, triangulated diameter, labels, on synthetic dot images.

Per-dot SNR = peak dot amplitude / Gaussian noise sigma (see pipescan.detect.synthetic).
Geometry: 640x480, 100 deg horizontal FoV, camera 0.15 m behind the ring on the axis, ring radius
15 mm, tilt 30 deg, 127 emitters, dot sigma 0.7 px (a ~1 mm laser dot at ~0.2 m).
"""

import numpy as np
import pytest

from pipescan.detect import make_detector
from pipescan.detect.synthetic import PipeScene, SyntheticCamera, true_circle
from pipescan.ringhead import RingHead

BORES_M = (0.0325, 0.05, 0.0625)  # 65, 100, 125 mm


@pytest.fixture(scope="module")
def cam():
    return SyntheticCamera(ring=RingHead())


@pytest.mark.parametrize("R", BORES_M)
def test_circle_and_diameter_clean(cam, R):
    fr, tr = cam.frame(PipeScene(R))
    c, r = true_circle(tr["uv"])
    det = make_detector("ring")
    m = det.measure(fr)
    assert m["n_dots"] == 127
    # docs/detectors.md: <= 0.002 px and <= 0.006 mm on clean images (measured <= 0.0016 px and
    # <= 0.0052 mm over the three bores)
    assert np.max(np.abs(m["circle"]["centre_px"] - c)) <= 0.002
    assert abs(m["circle"]["radius_px"] - r) <= 0.002
    d = det.detect(fr)
    assert d.label == "straight"
    assert abs(d.diameter_mm - 2000 * R) <= 0.006


@pytest.mark.parametrize("R", BORES_M)
def test_circle_at_snr5(cam, R):
    _fr0, tr = cam.frame(PipeScene(R))
    c, r = true_circle(tr["uv"])
    det = make_detector("ring")
    # docs/detectors.md, SNR 5: centre <= 0.07 px, radius <= 0.035 px, diameter <= 0.17 mm with
    # >= 122 of 127 dots (measured over these seeds: 0.069 px, 0.032 px, 0.075 mm, 122 dots)
    for seed in range(3):
        rng = np.random.default_rng(seed)
        fr, _ = cam.frame(PipeScene(R), noise_sigma=cam.amplitude / 5.0, rng=rng, dtype=np.float32)
        m = det.measure(fr)
        assert m["n_dots"] >= 122
        assert np.max(np.abs(m["circle"]["centre_px"] - c)) <= 0.07
        assert abs(m["circle"]["radius_px"] - r) <= 0.035
        assert abs(det.detect(fr).diameter_mm - 2000 * R) <= 0.17


def test_uint16_and_grey_images(cam):
    fr, _tr = cam.frame(PipeScene(0.05), dtype=np.uint16, rgb=False)
    d = make_detector("ring").detect(fr)
    assert d.label == "straight" and abs(d.diameter_mm - 100) <= 0.006  # measured 0.0013 mm


def test_sixteen_dots_still_fit():
    ring = RingHead(keep=16)
    cam = SyntheticCamera(ring=ring)
    fr, tr = cam.frame(PipeScene(0.05))
    c, r = true_circle(tr["uv"])
    det = make_detector("ring")
    m = det.measure(fr)
    assert m["n_dots"] == 16
    # measured 0.0021 px (centre), 0.0018 px (radius), 0.0047 mm (docs/detectors.md)
    assert np.max(np.abs(m["circle"]["centre_px"] - c)) <= 0.0025 and abs(m["circle"]["radius_px"] - r) <= 0.0025
    d = det.detect(fr)
    assert d.label == "straight" and abs(d.diameter_mm - 100) <= 0.005


def test_missing_dots_and_outliers_do_not_bias_the_circle(cam):
    # 40 dots dropped at random and a tee displacing a third of the ring: RANSAC keeps the wall
    rng = np.random.default_rng(3)
    drop = rng.choice(127, 40, replace=False)
    fr, _tr = cam.frame(PipeScene(0.05), drop=drop)
    _c, r = true_circle(cam.frame(PipeScene(0.05))[1]["uv"])
    m = make_detector("ring").measure(fr)
    assert m["n_dots"] == 87
    assert abs(m["circle"]["radius_px"] - r) < 0.1
    fr, _ = cam.frame(PipeScene(0.05, "tee", sides=("right",), feature_x_m=0.06))
    m = make_detector("ring").measure(fr)
    assert abs(m["circle"]["radius_px"] - r) < 0.2


def test_distortion_is_undone(cam):
    import cv2

    fr, tr = cam.frame(PipeScene(0.05))
    meta = dict(fr.meta)
    dist = np.array([-0.05, 0.01, 0.0, 0.0, 0.0])
    meta["dist"] = dist
    # re-render the dots at their distorted positions
    from pipescan.detect.synthetic import render_spots

    pts = tr["points"]
    T = np.asarray(meta["T_robot_from_camera"])
    Xc = (pts - T[:3, 3]) @ T[:3, :3]
    uvd, _ = cv2.projectPoints(Xc.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), meta["K"], dist)
    img = render_spots((480, 640), uvd.reshape(-1, 2), tr["amplitude"], cam.sigma_px) + cam.background
    from pipescan.frames import CameraFrame

    d = make_detector("ring").detect(CameraFrame(np.clip(img, 0, 255).astype(np.uint8), meta))
    assert d.label == "straight" and abs(d.diameter_mm - 100) <= 0.01  # measured 0.0038 mm


R = 0.05
SCENES = {
    "straight": (PipeScene(R), "straight", ()),
    "tee_right": (PipeScene(R, "tee", sides=("right",), feature_x_m=0.06), "t_junction", ("right",)),
    "tee_up": (PipeScene(R, "tee", sides=("up",), feature_x_m=0.06), "t_junction", ("up",)),
    "cross": (PipeScene(R, "tee", sides=("left", "right"), feature_x_m=0.06), "t_junction", ("left", "right")),
    "bend_right": (PipeScene(R, "bend", side="right", feature_x_m=0.02, bend_radius_m=3 * R), "bend_right", ("right",)),
    "bend_left": (PipeScene(R, "bend", side="left", feature_x_m=0.02, bend_radius_m=3 * R), "bend_left", ("left",)),
    "bend_up": (PipeScene(R, "bend", side="up", feature_x_m=0.02, bend_radius_m=3 * R), "bend_up", ("up",)),
    "bend_down": (PipeScene(R, "bend", side="down", feature_x_m=0.02, bend_radius_m=3 * R), "bend_down", ("down",)),
    "crack": (PipeScene(R, "crack", crack_phi_deg=(80, 100)), "crack", ("up",)),
    "obstacle": (PipeScene(R, "obstacle", side="left", feature_x_m=0.06), "obstacle", ("left",)),
    "closed_end": (PipeScene(R, "cap", feature_x_m=0.025), "obstacle", ()),
    "reducer": (PipeScene(R, "reducer", feature_x_m=0.0, bore2_radius_m=0.045, reducer_length_m=0.01), "diameter_change", ()),
    "dent": (PipeScene(R, "dent", side="up", feature_x_m=0.06, dent_depth_m=0.0015), "diameter_change", ("up",)),
    "ovality": (PipeScene(R, "ovality", ovality=0.03), "diameter_change", ()),
}


@pytest.fixture(scope="module")
def calibrated_ring(cam):
    det = make_detector("ring")
    det.calibrate([cam.frame(PipeScene(R))[0]])
    assert abs(det.config.nominal_diameter_mm - 100) < 0.05
    return det


@pytest.mark.parametrize("name", list(SCENES))
def test_labels(cam, calibrated_ring, name):
    scene, label, sides = SCENES[name]
    d = calibrated_ring.detect(cam.frame(scene)[0])
    assert d.label == label, d.details.get("reason")
    if sides:
        assert d.sides == sides
    assert 0 < d.confidence <= 1
    if label not in ("straight", "unknown", "diameter_change"):
        # a feature seen by the ring has a distance ahead of the ring plane
        assert d.distance_m is not None and 0 < d.distance_m < 0.2, d.distance_m


def test_feature_distance_and_side(cam, calibrated_ring):
    d = calibrated_ring.detect(cam.frame(SCENES["tee_right"][0])[0])
    look_ahead = (R - 0.015) / np.tan(np.deg2rad(30))
    assert abs(d.distance_m - look_ahead) < 1e-3
    assert abs(((d.angle_deg + 180) % 360) - 180) < 10  # centred on the right (0 deg)
    d = calibrated_ring.detect(cam.frame(SCENES["obstacle"][0])[0])
    assert d.distance_m < look_ahead


def test_profile_reports_ovality(cam, calibrated_ring):
    d = calibrated_ring.detect(cam.frame(SCENES["ovality"][0])[0])
    p = d.details["profile"]
    assert abs(p["ovality"] - 0.06) < 0.01  # (Dmax - Dmin) / Dnom = 2e
    assert abs(p["dmax_mm"] - 103) < 0.3 and abs(p["dmin_mm"] - 97) < 0.3


def test_garbage_is_unknown(cam, calibrated_ring):
    rng = np.random.default_rng(0)
    meta = cam.frame(PipeScene(R))[0].meta
    from pipescan.frames import CameraFrame

    for img in (rng.integers(0, 256, (480, 640, 3), dtype=np.uint8), np.zeros((480, 640, 3), np.uint8)):
        d = calibrated_ring.detect(CameraFrame(img, meta))
        assert d.label == "unknown"


def test_labels_at_snr5_after_calibration(cam):
    det = make_detector("ring")
    rng = np.random.default_rng(11)
    noisy = lambda sc: cam.frame(sc, noise_sigma=cam.amplitude / 5, rng=rng, dtype=np.float32)[0]
    det.calibrate([noisy(PipeScene(R)) for _ in range(3)])
    for name in ("straight", "tee_right", "obstacle"):
        scene, label, _ = SCENES[name]
        assert det.detect(noisy(scene)).label == label
