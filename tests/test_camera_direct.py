"""The split estimator (``render.estimator: split``, pipescan/camera/direct.py) against ptracer and by hand.

* the spot's power at 1 mrad (Mitsuba's float32 cone emitted 0.717 P before the renderer's scaling);
* the exact direct image: flux by hand on a Lambertian wall, flux against ptracer at depth 2 in a
  pipe, centroids against the cv2 projection of the ray-cast hits;
* the camera-side gather against ptracer's depth-3 light, the same-seed residual >= 0, the full
  image's mean against ptracer's;
* one kernel set for every frame (no recompilation per seed or pose).
Small scenes (a 160x120 pipe with 32 dots); the noise against the sensor is tests/test_render_noise.py.
"""

from __future__ import annotations

import numpy as np
import pytest

from pipescan.camera.lasers import LaserConfig, mitsuba_spot_power_factor
from pipescan.camera.optics import CameraConfig, film_filter, pixel_solid_angle
from pipescan.camera.render import DotRingRenderer, cylinder_pipe, diffuse_bsdf, plane_wall, steel_blend_bsdf
from pipescan.ringhead import RingHead

from helpers import no_registry_churn

pytestmark = pytest.mark.usefixtures("variant")

RHO = 0.5
WALL_X = 0.2
CAM_D = 0.1
ONE_BEAM = RingHead(count=1, radius_m=0.0, tilt_deg=1e-6)


def _flux_by_hand(power_W: float, half_angle: float, n: int = 200) -> float:
    """(rho / pi) sum dP cos(th_c) / r_c^2 over a polar grid of the uniform cone on the wall x = WALL_X,
    camera at (-CAM_D, 0, 0): sum(L dOmega_pixel) of a dot on a Lambertian wall at normal incidence."""
    ct = 1 - (np.arange(n) + 0.5) / n * (1 - np.cos(half_angle))
    ph = 2 * np.pi * (np.arange(n) + 0.5) / n
    CT, PH = np.meshgrid(ct, ph)
    ST = np.sqrt(1 - CT**2)
    d = np.stack([CT, ST * np.cos(PH), ST * np.sin(PH)], -1).reshape(-1, 3)
    x = d * (WALL_X / d[:, 0])[:, None]
    to_cam = np.array([-CAM_D, 0.0, 0.0]) - x
    rc = np.linalg.norm(to_cam, axis=1)
    cos_c = -to_cam[:, 0] / rc
    return RHO / np.pi * np.sum(power_W / len(d) * cos_c / rc**2)


def _wall_renderer(estimator: str, spp: int = 1, divergence_mrad: float = 1.0, true_spot_power=True):
    cam = CameraConfig(width=64, height=48, fov_x_deg=30.0, distance_behind_ring_m=CAM_D)
    wall = {"wall": plane_wall([WALL_X, 0.0, 0.0], [-1.0, 0.0, 0.0], 0.5, diffuse_bsdf(RHO))}
    return DotRingRenderer(wall, ONE_BEAM, LaserConfig(power_mW=1.0, divergence_mrad=divergence_mrad), cam, spp=spp,
                           max_depth=2, estimator=estimator, true_spot_power=true_spot_power)


def _flux(r, img):
    return float(np.sum(img[..., 0].astype(np.float64) * pixel_solid_angle(r.K, r.camera.width, r.camera.height)))


def test_mitsuba_spot_power_factor_is_measured():
    """Mitsuba's float32 cone at 0.5 mrad half-angle: cos theta has 3 values, a quarter of the rays
    get falloff 0 and the pdf is 4.7 % high, so the spot emits 0.717 of I * Omega."""
    assert mitsuba_spot_power_factor(0.5e-3) == pytest.approx(0.717, abs=0.003)
    assert mitsuba_spot_power_factor(0.05) == pytest.approx(1.0, abs=1e-3)


@pytest.mark.parametrize("estimator", ["ptracer", "split"])
def test_dot_flux_at_1_mrad_matches_hand(estimator):
    """A 1 mW, 1 mrad dot on a Lambertian wall carries the flux the inverse-square cosine law gives:
    both estimators, at the project's default divergence, with the renderer's defaults
    (``true_spot_power`` scales the spot's intensity by 1 / 0.717; with it off, Mitsuba's own
    spot, the dot has 0.717 of the flux)."""
    r = _wall_renderer(estimator, spp=16 if estimator == "ptracer" else 1, true_spot_power=None)
    measured = _flux(r, r.render(seed=2)["radiance"])
    predicted = _flux_by_hand(1e-3, 0.5e-3)
    if estimator == "ptracer":  # switched off, Mitsuba's loss
        r0 = _wall_renderer("ptracer", spp=16, true_spot_power=False)
        assert _flux(r0, r0.render(seed=2)["radiance"]) / predicted == pytest.approx(0.717, abs=0.01)
    # measured: ptracer 0.996-0.999 (each path's falloff is 0 or 1/0.717: 0.3 % noise at 16 spp),
    # split 0.99995 (16 stratified sub-rays)
    assert measured == pytest.approx(predicted, rel=1e-2 if estimator == "ptracer" else 1e-3), (measured, predicted)


def test_tiny_divergence_is_refused():
    from pipescan.errors import ConfigError

    with pytest.raises(ConfigError, match="divergence_mrad"):
        _wall_renderer("ptracer", divergence_mrad=0.1)


# --- a pipe of mill-scale-like steel: the split parts against ptracer --------------------------------
@pytest.fixture(scope="module")
def pipe():
    from pipescan.backend import select_variant

    select_variant(None, "rgb")
    from pipescan.camera.direct import SplitEstimator

    cam = CameraConfig(width=160, height=120, fov_x_deg=90.0, distance_behind_ring_m=0.15)
    ring = RingHead(count=32, radius_m=0.015, tilt_deg=30.0)
    shapes = {"pipe": cylinder_pipe(0.05, -1.0, 2.0, bsdf=steel_blend_bsdf(0.6, 0.45, 0.3))}
    T = np.eye(4)
    T[:3, 3] = [0.5, 0.0, 0.0]
    r = DotRingRenderer(shapes, ring, LaserConfig(), cam, spp=1, max_depth=8, pose=T, true_spot_power=True)
    est = SplitEstimator(r, subrays=16, camera_depth=3)
    import mitsuba as mi

    ptr = {d: mi.load_dict({"type": "ptracer", "max_depth": d}) for d in (2, 3)}
    ref = {d: np.array(mi.render(r.scene, integrator=ptr[d], seed=77, spp=256), np.float64)[..., 0] for d in (2, 3)}
    return r, est, ref, ptr


def test_direct_flux_matches_ptracer_depth_2(pipe):
    r, est, ref, _ = pipe
    D = est.direct(5)[..., 0]
    assert D.sum() == pytest.approx(ref[2].sum(), rel=0.01)
    # seeds move 16 points inside a 0.07 mm dot, no more: each point's splat (the PSF, film_filter)
    # shifts by a few hundredths of a pixel (1.2e-3 of the flux here; a new dot elsewhere would be ~1)
    assert np.abs(est.direct(6)[..., 0] - D).sum() < 3e-3 * D.sum()


def test_direct_centroids_match_projected_hits(pipe):
    """Each dot in the direct image is the film's PSF splat (optics.film_filter) at the cv2 projection of
    its ray-cast hit: the 3x3 centroid of the render equals the 3x3 centroid of a Gaussian of the
    filter's sigma at that projection (the window's truncation bias is the same in both). A dot
    smaller than a pixel thus keeps its sub-pixel position; a box film put it in one pixel (up to
    0.5 px off per axis: 0.2 px mean here), and blurring afterwards cannot move it back."""
    r, est, _, _ = pipe
    D = est.direct(5)[..., 0]
    hits = r.beam_hits()
    uv = r.project(hits["points"][hits["valid"]])
    sg = np.sqrt(r.camera.psf_sigma_px**2 + 1 / 12)  # the lens PSF with the pixel box (0.76 px)
    ys, xs = np.mgrid[0:D.shape[0], 0:D.shape[1]]  # array index = OpenCV pixel centre

    def c3(img, i, j):
        win, y, x = (a[i - 1:i + 2, j - 1:j + 2] for a in (img, ys, xs))
        return np.array([(win * x).sum(), (win * y).sum()]) / win.sum()

    errs = []
    for u, v in uv:
        i, j = int(round(v)), int(round(u))
        splat = np.exp(-((xs - u) ** 2 + (ys - v) ** 2) / (2 * sg * sg))
        errs.append(np.linalg.norm(c3(D, i, j) - c3(splat, i, j)))
    assert len(errs) == 32 and max(errs) < 0.03 and np.mean(errs) < 0.01, (max(errs), np.mean(errs))


def test_film_filter_is_the_psf_times_the_pixel_box():
    assert film_filter(CameraConfig(psf_sigma_px=0.0)) == {"type": "box"}  # no PSF: each sample in one pixel
    f = film_filter(CameraConfig(psf_sigma_px=1.5))
    assert f["type"] == "gaussian" and f["stddev"] == pytest.approx(np.sqrt(2.25 + 1 / 12))


def test_gather_matches_ptracer_depth_3(pipe):
    """The camera-side depth-3 light (lit spots as point lights) against ptracer's D3 - D2 at 256 spp."""
    r, est, ref, _ = pipe
    G = est.gather(5)[..., 0]
    R = ref[3] - ref[2]
    assert G.sum() == pytest.approx(R.sum(), rel=0.02)
    from scipy.ndimage import uniform_filter

    a, b = uniform_filter(G, 9), uniform_filter(R, 9)
    m = b > 0.1 * b.max()
    assert np.median(a[m] / b[m]) == pytest.approx(1.0, abs=0.03)


def test_same_seed_residual_is_the_longer_paths(pipe):
    """ptracer(seed) - ptracer_depth3(seed) >= 0: the same random numbers give the same first bounces."""
    import mitsuba as mi

    r, _est, _ref, ptr = pipe
    F = np.array(mi.render(r.scene, seed=9, spp=1), np.float64)[..., 0]
    D = np.array(mi.render(r.scene, integrator=ptr[3], seed=9, spp=1), np.float64)[..., 0]
    assert (F - D).min() >= -1e-6 * F.max()
    assert (F - D).sum() > 0.05 * F.sum()


def test_split_image_mean_matches_ptracer(pipe):
    r, _est, _ref, _ = pipe
    import mitsuba as mi

    full = np.array(mi.render(r.scene, seed=78, spp=64), np.float64)[..., 0]
    from pipescan.camera.direct import SplitEstimator

    s = np.mean([SplitEstimator(r, camera_depth=8, deep_vpls=8).render(k, 1)[..., 0] for k in (1, 2)], axis=0)
    assert s.sum() == pytest.approx(full.sum(), rel=0.02)


def test_split_renders_compile_once():
    """Frames reuse every kernel across seeds and poses (numpy inputs go through aligned copies: Dr.Jit
    compiled a new kernel whenever a numpy buffer's alignment changed, i.e. most frames). The direct
    kernel compiles once more in the first frame whose inputs were all made by an earlier frame
    (frame 1 at a fixed pose, frame 2 here): its IR differs from frame 0's only in the order of its
    statements, because Dr.Jit emits them in variable-creation order and frame 0 created some inputs
    lazily. Equivalent kernels, one extra compile per process; none after that."""
    with no_registry_churn():
        rs = DotRingRenderer({"pipe": cylinder_pipe(0.05, bsdf=steel_blend_bsdf())}, RingHead(count=8), LaserConfig(),
                             CameraConfig(width=64, height=48, fov_x_deg=90.0), estimator="split", track_kernels=True)
        T = np.eye(4)
        compiled, hashes = [], []
        for k in range(6):
            T[:3, 3] = [0.01 * k, 0.0, 0.0]
            rs.render(T, seed=k + 1)
            compiled.append(rs.stats["kernels_compiled"])
            hashes.append(set(rs.stats["kernel_hashes"]))
            assert rs.stats["kernels"] > 0
    assert compiled[1] == 0 and compiled[2] <= 1 and compiled[3:] == [0, 0, 0], compiled
    # steady from frame 2 on, by kernel hash (a warm disk cache hides new kernels from the count)
    assert all(h == hashes[2] for h in hashes[3:]), hashes
    assert len(hashes[2] - hashes[0]) <= 1, "more than the one re-ordered kernel changed"
