"""``ring``'s dot choice (pipescan/detect/dots.py): first hit along the laser ray, continuity around
the ring, against planted specular ghosts and speckle; and dots found on rendered walls of every
shipped pipe material, scored against the ray-cast beam hits projected into the image.

Synthetic geometry: 640x480, 100 deg, camera 0.15 m behind the ring, 127 dots (sigma 0.7 px,
amplitude 200 over 8). A ghost is a spot of the same shape farther along the dot's band (larger
range: larger image radius here), brighter than the dot, as the light reflected by a polished wall
shows (issue 14: 3620 DN of speckle against a 2219 DN dot).
"""

from pathlib import Path

import cv2
import numpy as np
import pytest

from pipescan.detect import make_detector
from pipescan.detect.dots import _circular_nanmedian, candidates, range_sign, red_site_mask
from pipescan.detect.synthetic import PipeScene, SyntheticCamera, render_spots
from pipescan.frames import CameraFrame
from pipescan.ringhead import RingHead
from helpers import straight_spec


@pytest.fixture(scope="module")
def cam():
    return SyntheticCamera(ring=RingHead())


def planted(cam, emitters, shift_px, gain, noise=0.0, seed=0):
    """A straight-pipe frame with a spot ``gain`` x the dot's amplitude ``shift_px`` along each listed
    emitter's band (radially, away from the projected axis: > 0 = farther along the laser ray)."""
    fr, tr = cam.frame(PipeScene(0.05), noise_sigma=noise, rng=np.random.default_rng(seed))
    det = make_detector("ring")
    centre = det._geometry(_g(fr)).centre
    uv = tr["uv"][emitters]
    d = uv - centre
    ghost = uv + shift_px * d / np.linalg.norm(d, axis=1, keepdims=True)
    add = render_spots(fr.image.shape[:2], ghost, gain * tr["amplitude"][emitters], cam.sigma_px)
    img = fr.image.astype(np.float64)
    img[..., 0] += add
    return CameraFrame(np.clip(np.round(img), 0, 255).astype(np.uint8), fr.meta), tr


def _g(fr):
    from pipescan.detect.base import validate_camera_frame

    return validate_camera_frame(fr)


GHOSTS = list(range(3, 127, 9))  # 14 emitters spread around the ring


def test_brighter_ghosts_farther_along_the_band_are_not_taken(cam):
    fr, tr = planted(cam, GHOSTS, 9.0, 1.2)
    det = make_detector("ring")
    m = det.measure(fr)
    err = np.hypot(*(m["uv"] - tr["uv"]).T)
    assert m["n_dots"] == 127
    # the true dots (a ghost 9 px away would be 9 px off)
    assert np.nanmax(err[GHOSTS]) < 0.3, np.nanmax(err[GHOSTS])  # clean frame: <= 0.26 px (uint8 spots)
    assert det.detect(fr).label == "straight"


def test_brightest_pixel_rule_would_take_them(cam):
    """The test above can fail: taking the band's brightest pixel (the rule before issue 14) lands on
    every ghost."""
    fr, tr = planted(cam, GHOSTS, 9.0, 1.2)
    det = make_detector("ring", dot_continuity_px=1e-6, dot_strong_rel=1.0)  # = strongest candidate only
    m = det.measure(fr)
    err = np.hypot(*(m["uv"] - tr["uv"]).T)
    assert np.sum(m["found"][GHOSTS] & (err[GHOSTS] > 5)) >= len(GHOSTS) - 2  # measured: 13 of 14


def test_nearer_isolated_speckle_loses_to_continuity(cam):
    """Speckle before the dot (nearer along the band) is the first hit, but off the ring's smooth
    curve: the candidate on the curve is taken."""
    fr, tr = planted(cam, GHOSTS, -6.0, 0.8)
    m = make_detector("ring").measure(fr)
    err = np.hypot(*(m["uv"] - tr["uv"]).T)
    assert m["n_dots"] == 127 and np.nanmax(err[GHOSTS]) < 0.3


def test_ghosts_under_noise(cam):
    fr, tr = planted(cam, GHOSTS, 9.0, 1.5, noise=40.0 / 5, seed=3)  # dot SNR 25
    m = make_detector("ring").measure(fr)
    err = np.hypot(*(m["uv"] - tr["uv"]).T)
    assert m["found"][GHOSTS].sum() >= len(GHOSTS) - 1
    assert np.nanmax(np.where(m["found"][GHOSTS], err[GHOSTS], 0)) < 0.5


def test_a_branch_mouth_keeps_its_step(cam):
    """Continuity must not pull a real opening back onto the wall: a tee still reads as a tee."""
    fr, _ = cam.frame(PipeScene(0.05, "tee", sides=("right",), feature_x_m=0.06))
    d = make_detector("ring").detect(fr)
    assert d.label == "t_junction" and "right" in d.sides


def test_candidates_and_median_helpers(cam):
    fr, tr = cam.frame(PipeScene(0.05))
    det = make_detector("ring")
    geo = det._geometry(_g(fr))
    g = cv2.GaussianBlur(fr.image[..., 0].astype(np.float32)[geo.roi[1]:geo.roi[3], geo.roi[0]:geo.roi[2]], (0, 0), 0.8)
    v = g.ravel()[geo.band_index]
    R, A = candidates(v, geo, 20.0, 4, 4.0)
    # every dot is its band's strongest candidate, within a radial bin (1 px) of the truth
    rho_true = np.hypot(*(tr["uv"] - geo.centre).T)
    assert np.nanmax(np.abs(R[:, 0] - rho_true)) < 1.0
    assert np.all(range_sign(geo) == 1.0)  # camera behind the ring: radius grows with range
    x = np.arange(10, dtype=float)
    x[4] = np.nan
    med = _circular_nanmedian(x, np.arange(10), 3)
    assert med[0] == pytest.approx(np.median([9, 0, 1])) and med[4] == pytest.approx(4.0)
    M = red_site_mask((4, 4), "RGGB", 1, 0)
    assert M[0, 1] == 1 and M[0, 0] == 0 and M[1, 1] == 0 and M.sum() == 4


# --- rendered walls --------------------------------------------------------------------------
MATERIALS = ("polished_steel", "machined_steel", "mill_scale_steel", "rusted_steel", "pvc")
# Measured on these frames (2026-12-17; 64 dots, 320x240, spp 1, max_depth 6, IMX477): dots found
# within 1 px of the true beam hit with the dot choice / with the brightest-pixel rule: polished 62 / 59,
# machined 60 / 60 (2 / 3 found elsewhere), mill scale, rust and PVC 64 / 64. Floors: one below,
# so that polished fails with the old rule.
MIN_CORRECT = {"polished_steel": 61, "machined_steel": 59, "mill_scale_steel": 63, "rusted_steel": 63, "pvc": 63}


def _truth_uv(fr):
    m = fr.camera.meta
    P = np.asarray(m["beam_truth"]["point"], float)
    T = np.asarray(m["T_world_from_robot"], float) @ np.asarray(m.get("T_robot_from_camera_true", m["T_robot_from_camera"]), float)
    Tc = np.linalg.inv(T)
    rv, _ = cv2.Rodrigues(Tc[:3, :3])
    uv, _ = cv2.projectPoints(P.reshape(-1, 1, 3), rv, Tc[:3, 3], np.asarray(m["K"], float), np.asarray(m["dist"], float))
    return uv.reshape(-1, 2)


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    from pipescan.dataset import load_run
    from pipescan.render import prepare, run

    root = tmp_path_factory.mktemp("walls")
    out = {}
    for mat in MATERIALS:
        spec = straight_spec(root, mat)
        cfg = {"network": str(spec), "chord_tol_mm": 0.2, "seed": 7,
               "trajectory": {"start_m": 0.5, "max_frames": 1}, "ring_head": {"count": 64},
               "camera": {"width": 320, "height": 240, "fov_x_deg": 90}, "render": {"spp": 1, "max_depth": 6},
               "sensor": {"preset": "imx477"}}
        run(prepare(cfg), root / mat, progress=False)
        out[mat] = load_run(root / mat)[0]
    return out


@pytest.mark.slow
@pytest.mark.parametrize("mat", MATERIALS)
def test_dots_on_rendered_walls(rendered, mat):
    fr = rendered[mat]
    m = make_detector("ring").measure(fr.camera)
    err = np.hypot(*(m["uv"] - _truth_uv(fr)).T)
    correct = m["found"] & (err < 1.0)
    wrong = m["found"] & ~(err < 1.0)
    assert correct.sum() >= MIN_CORRECT[mat], (correct.sum(), wrong.sum())
    assert wrong.sum() <= 2
    # Bayer frame, demosaiced: the centroid's error on the true dots (measured median 0.17-0.25 px)
    assert np.median(err[correct]) < 0.35


# --- polished steel (issue 14): reflections nearer along the band, in runs --------------------
RUN = list(range(40, 46))  # six neighbouring emitters


def test_a_run_of_weaker_nearer_reflections_is_not_taken(cam):
    """On polished steel the wall mirrors the ring of dots onto the wall farther down the pipe: light
    that falls nearer along a dot's band (smaller image radius) than the dot, weaker than it, and on
    several neighbouring bands at once (measured on the rendered 320 x 240 frames: runs of 4-6
    emitters at 14-70 % of the dot). Such a run, taken as first hits, used to pull the continuity
    median (7 emitters) onto itself; the dots are taken now (first hit >= 0.5 x the band's
    strongest, median over 15 emitters)."""
    fr, tr = planted(cam, RUN, -7.0, 0.4)
    m = make_detector("ring").measure(fr)
    err = np.hypot(*(m["uv"] - tr["uv"]).T)
    assert m["found"][RUN].all() and np.nanmax(err[RUN]) < 0.3, err[RUN]
    old = make_detector("ring", dot_strong_rel=0.2, dot_continuity_window=7).measure(fr)  # the rule before
    assert np.sum(~old["found"][RUN] | (np.hypot(*(old["uv"] - tr["uv"]).T)[RUN] > 1.0)) >= 4


def test_dim_dots_of_a_bayer_frame_pass_the_contrast_test(cam):
    """After demosaicing, a dot on a green or blue site peaks at 30-50 % of one on a red site; on a
    frame marked Bayer the contrast floor is bayer_min_rel_contrast (0.3) x the median dot's."""
    fr, tr = cam.frame(PipeScene(0.05))
    img = fr.image.astype(np.float64)
    dim = np.arange(0, 127, 4)  # one in four dots at 40 %
    mask = render_spots(fr.image.shape[:2], tr["uv"][dim], tr["amplitude"][dim], cam.sigma_px)
    img[..., 0] -= 0.6 * mask
    img = np.clip(np.round(img), 0, 255).astype(np.uint8)
    bay = CameraFrame(img, {**fr.meta, "sensor": {**(fr.meta.get("sensor") or {}), "bayer": True}})
    assert make_detector("ring").measure(bay)["found"][dim].all()
    lost = ~make_detector("ring", bayer_min_rel_contrast=0.6).measure(bay)["found"][dim]  # the floor before (0.6)
    assert lost.sum() >= 8, lost.sum()  # measured: 15 of 32


# --- Bayer: the spot fit on the red sites (dots.fit_spots_on_sites) ---------------------------------
def _bayer_spots(uv, amp, sigma, shape=(96, 96), bg=50.0, noise=3.0, seed=0, sat=np.inf):
    """A raw RGGB mosaic of Gaussian spots (the red laser: full QE on R sites, 0.1 elsewhere),
    demosaiced by OpenCV as the sensor model does; the red channel and the red-site mask."""
    rng = np.random.default_rng(seed)
    ys, xs = np.mgrid[0:shape[0], 0:shape[1]]
    spot = bg + sum(a * np.exp(-((xs - u) ** 2 + (ys - v) ** 2) / (2 * sigma * sigma)) for (u, v), a in zip(uv, amp))
    M = red_site_mask(shape, "RGGB")
    raw = np.minimum(spot * np.where(M > 0, 1.0, 0.1) + rng.normal(0.0, noise, shape), sat)
    rgb = cv2.cvtColor(np.clip(raw, 0, 65535).astype(np.uint16), cv2.COLOR_BayerBG2RGB)
    return rgb[..., 0].astype(np.float32), M


def test_spot_fit_on_red_sites_removes_the_mosaic_s_pull():
    """Spots of sigma 0.76 px (the default lens PSF with the pixel box) at random sub-pixel positions:
    a weighted centroid of the demosaiced red channel is pulled toward the red sites, 2 px apart
    (0.15 px rms per axis here); the least-squares fit of the spot to the red sites is not."""
    from pipescan.detect.dots import fit_spots_on_sites

    rng = np.random.default_rng(4)
    sg = np.sqrt(0.7**2 + 1 / 12)
    err_fit, err_cen = [], []
    for k in range(60):
        u, v = rng.uniform(20, 76, 2)
        red, M = _bayer_spots([(u, v)], [1000.0], sg, seed=k)
        start = np.array([[u, v]]) + rng.normal(0, 0.3, 2)  # a centroid-like start
        fit, ok = fit_spots_on_sites(red, M, start, 0.76)
        assert ok.all()
        err_fit.append(fit[0] - (u, v))
        i, j = int(round(v)), int(round(u))
        win = np.maximum(cv2.GaussianBlur(red, (0, 0), 1.2)[i - 3:i + 4, j - 3:j + 4] - 60.0, 0)
        yy, xx = np.mgrid[i - 3:i + 4, j - 3:j + 4]
        err_cen.append(((win * xx).sum() / win.sum() - u, (win * yy).sum() / win.sum() - v))
    rms_fit, rms_cen = np.sqrt(np.mean(np.square(err_fit), 0)), np.sqrt(np.mean(np.square(err_cen), 0))
    assert np.all(rms_fit < 0.03), rms_fit
    assert np.all(rms_cen > 0.1), rms_cen  # what the fit removes


def test_spot_fit_keeps_clipped_and_crowded_dots():
    """A clipped dot and a pair 4 px apart keep their start; an isolated dot nearby is fitted."""
    from pipescan.detect.dots import fit_spots_on_sites

    uv = [(30.3, 30.6), (60.2, 30.1), (64.1, 30.4), (70.5, 70.5)]
    red, M = _bayer_spots(uv, [5000.0, 1000.0, 1000.0, 1000.0], 0.76, sat=3000.0)
    start = np.array(uv) + [(0.2, 0.1), (0.2, 0.1), (0.2, 0.1), (0.2, -0.2)]
    fit, ok = fit_spots_on_sites(red, M, start, 0.76, saturation=3000.0)
    assert ok.tolist() == [False, False, False, True]
    assert np.array_equal(fit[:3], start[:3])
    assert np.hypot(*(fit[3] - uv[3])) < 0.05


def test_bayer_frames_fit_unclipped_dots_only_when_enabled(cam):
    """``bayer_fit`` acts on frames marked Bayer only, and ``bayer_fit: false`` is the centroid."""
    fr, tr = cam.frame(PipeScene(0.05), noise_sigma=3.0, rng=np.random.default_rng(7))
    plain = make_detector("ring").measure(fr)["uv"]
    off = make_detector("ring", bayer_fit=False).measure(fr)["uv"]
    assert np.array_equal(plain, off, equal_nan=True)  # not Bayer: no fit
    from pipescan.errors import ConfigError

    for field, bad in (("spot_sigma_px", 0.0), ("spot_sigma_px", "a"), ("bayer_fit", "yes"), ("bayer_raw", 1),
                       ("pose_fit", "no")):
        with pytest.raises(ConfigError, match=field):
            make_detector("ring", **{field: bad})
    with pytest.raises(ConfigError, match="pose_fit"):
        make_detector("beam-residual", pose_fit="no")


def test_ring_fits_the_dots_of_a_bayer_frame():
    """A 32-dot ring (dots ~13 px apart, none crowded) as an RGGB sensor sees the red laser: full
    signal on the red sites, 0.1 on the others, demosaiced by OpenCV (edge-aware, as the sensor
    model does), the frame marked Bayer. ``ring`` with ``bayer_fit`` finds every dot within 0.05 px
    rms of its truth; the centroid (``bayer_fit: false``) is pulled toward the red sites."""
    cam = SyntheticCamera(ring=RingHead(count=32), sigma_px=float(np.sqrt(0.7**2 + 1 / 12)), amplitude=3000.0)
    fr, tr = cam.frame(PipeScene(0.05), dtype=np.uint16, noise_sigma=4.0, rng=np.random.default_rng(11))
    H, W = fr.image.shape[:2]
    M = red_site_mask((H, W), "RGGB")
    raw = np.round(fr.image[..., 0].astype(float) * np.where(M > 0, 1.0, 0.1)).astype(np.uint16)
    rgb = cv2.cvtColor(raw, cv2.COLOR_BayerBG2RGB_EA)
    bay = CameraFrame(rgb, {**fr.meta, "sensor": {**(fr.meta.get("sensor") or {}), "bayer": "RGGB"}})
    err = {}
    for fit in (True, False):
        m = make_detector("ring", bayer_fit=fit).measure(bay)
        assert m["found"].all()
        err[fit] = np.sqrt(np.mean(np.sum((m["uv"] - tr["uv"]) ** 2, 1)))
    assert err[True] < 0.05 and err[False] > 0.1, err


def test_the_continuity_line_follows_an_off_centre_slope_past_ghosts():
    """An off-centre robot puts a slope on the dots' band radii (8 px over 15 emitters of a cone at
    640 x 480, 5 mm off); with 4 ghosts farther along their bands in one window, a running median
    sits 2-3 px off the dots (past continuity_px, 2 px), the repeated-median line on them."""
    from pipescan.detect.dots import _circular_line_median, _window_index

    n = 64
    order = np.arange(n)
    x = 85.0 - 0.55 * (np.arange(n) - 20.0)  # a ramp through the window of emitter 20
    truth = x.copy()
    x[[19, 20, 23, 27]] = [112.5, 130.7, 202.7, 168.6]  # ghosts, as on the rendered polished frame
    idx = _window_index(order, 15)
    line = _circular_line_median(x, 15, idx)
    med = _circular_nanmedian(x, order, 15, idx)
    assert abs(med[20] - truth[20]) > 2.0  # the old reference: the dot is out of reach
    assert abs(line[20] - truth[20]) < 0.5 and abs(line[19] - truth[19]) < 0.5
    # NaN (a missing dot) is skipped, and a step (an opening's edge) is kept
    x[21] = np.nan
    assert abs(_circular_line_median(x, 15, idx)[20] - truth[20]) < 0.5
    step = np.where(np.arange(n) < 32, 85.0, 120.0)
    ls = _circular_line_median(step, 15, _window_index(order, 15))
    assert abs(ls[28] - 85.0) < 1e-9 and abs(ls[35] - 120.0) < 1e-9


def test_a_tail_masks_nothing():
    """Two cones interleaved (a, b, a): a bright dot of emitter 0 leaves a tail in band 1 that is
    brighter than emitter 2's own dot at the same radius. The tail must not mask that dot (it did:
    the dot was lost, or taken at a ghost); the tail itself is still masked."""
    from pipescan.detect.dots import neighbour_tails

    R = np.array([[88.4, 77.5], [88.5, 76.5], [86.5, 75.5]])
    A = np.array([[9100.0, 1076.0], [5289.0, 3130.0], [2667.0, 1348.0]])
    cones = np.array([45.0, 30.0, 45.0])
    t = neighbour_tails(R, A, np.arange(3), cones, 2.0)
    assert t[1, 0]  # band 1's candidate at 88.5 is emitter 0's dot
    assert not t[2, 0]  # emitter 2's dot stands
    assert t[2, 1] and t[0, 1]  # and band 1's own dot at ~76 shows in its neighbours' bands as a tail


def test_only_a_neighbours_own_dot_masks():
    """At 33 ms on polished steel the dots are saturated: band 20 (30 deg cone) holds its own dot at
    78.5 and, as bright as a dot, the tail of emitter 21's at 90.5, 2 px from emitter 19's dot at
    88.5. Any candidate of band 20 masking would take 19's dot away (it was then taken at a ghost
    65 px along its band: t_junction); band 20's own dot, its first hit, is the only master."""
    from pipescan.detect.dots import _first_hits, neighbour_tails

    R = np.array([[88.5, 153.5, 78.6], [78.5, 90.5, 63.4], [90.5, 77.4, 200.3]])
    A = np.array([[15685.0, 12166.0, 4269.0], [14122.0, 26749.0, 1010.0], [22481.0, 5298.0, 3324.0]])
    cones = np.array([45.0, 30.0, 45.0])
    order = np.arange(3)
    assert neighbour_tails(R, A, order, cones, 2.0)[0, 0]  # any candidate masking: 19's dot is lost
    v1 = ~neighbour_tails(R, A, order, cones, 2.0)
    first, has = _first_hits(R, A, v1, 0.5, np.ones(3))
    assert has.all() and first[1] == 0  # band 20's first hit: its own dot at 78.5
    masters = np.zeros(R.shape, bool)
    masters[np.arange(3), first] = True
    t = neighbour_tails(R, A, order, cones, 2.0, masters=masters)
    assert not t[0, 0]  # 19's dot stands
    assert t[0, 2] and t[2, 1]  # band 20's dot still masks its tails in 19's and 21's bands
