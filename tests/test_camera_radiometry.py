"""Radiometry: a dot on a Lambertian wall carries the flux that I cos(theta) / r^2 predicts; linearity."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from pipescan.camera.lasers import LaserConfig, LedRingConfig
from pipescan.camera.optics import CameraConfig, pixel_solid_angle
from pipescan.camera.render import (
    DotRingRenderer,
    cylinder_pipe,
    diffuse_bsdf,
    plane_wall,
)
from pipescan.ringhead import RingHead

pytestmark = pytest.mark.usefixtures("variant")

RHO = 0.5
WALL_X = 0.2  # wall centre, m ahead of the ring; the beam runs along robot +x from the origin
CAM_D = 0.1
ONE_BEAM = RingHead(count=1, radius_m=0.0, tilt_deg=1e-6)  # one beam, straight ahead along the axis


def _wall(tilt_deg: float) -> dict:
    a = np.deg2rad(tilt_deg)  # wall normal tilted about z: incidence angle = tilt
    return {"wall": plane_wall([WALL_X, 0.0, 0.0], [-np.cos(a), np.sin(a), 0.0], 0.5, diffuse_bsdf(RHO))}


def _predicted_flux_per_sr(laser: LaserConfig, tilt_deg: float, n: int = 400) -> float:
    """sum(L * dOmega_pixel) for a pinhole camera at (-CAM_D, 0, 0): (rho / pi) * sum dP cos(th_c) / r_c^2.

    dP: the beam's power, split over a deterministic polar grid of directions inside the uniform cone
    (equal solid angle per cell), each hitting the tilted plane at its own point.
    """
    a = np.deg2rad(tilt_deg)
    nrm = np.array([-np.cos(a), np.sin(a), 0.0])
    half = laser.half_angle_rad
    # equal-solid-angle cells: cos(theta) uniform in [cos(half), 1], phi uniform
    ct = 1 - (np.arange(n) + 0.5) / n * (1 - np.cos(half))
    ph = 2 * np.pi * (np.arange(n) + 0.5) / n
    CT, PH = np.meshgrid(ct, ph)
    ST = np.sqrt(1 - CT**2)
    d = np.stack([CT, ST * np.cos(PH), ST * np.sin(PH)], -1).reshape(-1, 3)
    p0 = np.array([WALL_X, 0.0, 0.0])
    t = (p0 @ nrm) / (d @ nrm)
    x = d * t[:, None]
    cam = np.array([-CAM_D, 0.0, 0.0])
    to_cam = cam - x
    rc = np.linalg.norm(to_cam, axis=1)
    cos_c = (to_cam @ nrm) / rc
    dP = 1e-3 * laser.power_mW / len(d)  # the optical power in W, by hand (not laser.powers_W)
    return RHO / np.pi * np.sum(dP * cos_c / rc**2)


@pytest.mark.parametrize("tilt_deg", [0.0, 40.0])
def test_dot_flux_matches_inverse_square_cosine(tilt_deg):
    laser = LaserConfig(power_mW=1.0, divergence_mrad=100.0)
    cam = CameraConfig(width=64, height=48, fov_x_deg=30.0, distance_behind_ring_m=CAM_D)
    r = DotRingRenderer(_wall(tilt_deg), ONE_BEAM, laser, cam, spp=64, max_depth=2)
    img = r.render(seed=2)["radiance"][..., 0].astype(np.float64)
    assert img[0].max() == 0 and img[-1].max() == 0  # the whole dot is inside the image
    measured = np.sum(img * pixel_solid_angle(r.K, cam.width, cam.height))
    predicted = _predicted_flux_per_sr(laser, tilt_deg)
    # measured <= 1.6e-4 off (spp 8 and 64, seeds 2 and 3, 0 and 40 deg); a 0.2 % error in the
    # laser's intensity or power fails
    assert abs(measured / predicted - 1) < 1e-3, (measured, predicted)

    # the radiance at the dot centre: L = rho E / pi with E = I cos(theta) / r^2, and
    # I = P / Omega written out: a uniform cone of half-angle 50 mrad, Omega = 2 pi (1 - cos 0.05)
    I = 1e-3 / (2 * np.pi * (1 - np.cos(0.05)))
    assert abs(I - 0.1274) < 1e-4  # W/sr
    a = np.deg2rad(tilt_deg)
    r_hit = WALL_X  # the plane passes through (WALL_X, 0, 0), where the axis meets it
    L_pred = RHO * I * np.cos(a) / r_hit**2 / np.pi
    uv = r.project(r.beam_hits()["points"])[0]
    # a 3x3 patch centred exactly on the projected hit (bilinear): E varies ~3 %/px across a tilted dot
    L_meas = cv2.getRectSubPix(img.astype(np.float32), (3, 3), (float(uv[0]), float(uv[1]))).mean()
    assert abs(L_meas / L_pred - 1) < 0.01, (L_meas, L_pred)  # measured <= 0.51 % (spp 64)


def test_ptracer_and_path_agree():
    laser = LaserConfig(power_mW=1.0, divergence_mrad=150.0)
    cam = CameraConfig(width=32, height=24, fov_x_deg=40.0, distance_behind_ring_m=CAM_D)
    sums = []
    for integ, spp in (("ptracer", 64), ("path", 64)):
        r = DotRingRenderer(_wall(20.0), ONE_BEAM, laser, cam, spp=spp, max_depth=2, integrator=integ)
        sums.append(r.render(seed=1)["radiance"][..., 0].sum())
    assert abs(sums[0] / sums[1] - 1) < 0.02, sums


def test_linearity_in_power():
    cam = CameraConfig(width=48, height=36, fov_x_deg=60.0, distance_behind_ring_m=0.1)
    shapes = {"pipe": cylinder_pipe(0.05, -0.5, 1.0, diffuse_bsdf(0.6))}
    imgs = []
    for p in (1.0, 2.0):
        r = DotRingRenderer(shapes, RingHead(count=12), LaserConfig(power_mW=p, divergence_mrad=20.0), cam, spp=4, max_depth=5)
        imgs.append(r.render(seed=9)["radiance"])
    a, b = imgs
    assert a.max() > 0
    assert np.allclose(b, 2 * a, rtol=1e-4, atol=1e-5 * b.max())
    assert a[..., 1:].max() == 0  # lasers light the R channel only


def test_thin_lens_conserves_flux_and_defocus_blurs():
    laser = LaserConfig(power_mW=1.0, divergence_mrad=30.0)
    out = {}
    lenses = {
        "pinhole": {},
        "focused": {"model": "thinlens", "f_number": 1.0, "focus_distance_m": WALL_X + CAM_D},
        "defocused": {"model": "thinlens", "f_number": 1.0, "focus_distance_m": 0.05},
    }
    for name, kw in lenses.items():
        cam = CameraConfig(width=64, height=48, fov_x_deg=30.0, distance_behind_ring_m=CAM_D, sensor_width_mm=30.0, **kw)
        r = DotRingRenderer(_wall(0.0), ONE_BEAM, laser, cam, spp=32, max_depth=2)
        img = r.render(seed=3)["radiance"][..., 0].astype(np.float64)
        v, u = np.mgrid[: img.shape[0], : img.shape[1]]
        w = img / img.sum()
        spread = np.sqrt((w * ((u - (w * u).sum()) ** 2 + (v - (w * v).sum()) ** 2)).sum())
        out[name] = (np.sum(img * pixel_solid_angle(r.K, 64, 48)), spread)
    assert abs(out["focused"][0] / out["pinhole"][0] - 1) < 0.03
    assert abs(out["focused"][1] / out["pinhole"][1] - 1) < 0.1
    assert out["defocused"][1] > 1.5 * out["pinhole"][1]


def test_led_ring_lights_all_channels():
    cam = CameraConfig(width=32, height=24, fov_x_deg=60.0, distance_behind_ring_m=0.1)
    shapes = {"pipe": cylinder_pipe(0.05, -0.5, 1.0, diffuse_bsdf(0.6))}
    led = LedRingConfig(enabled=True, count=4, radius_m=0.02, x_m=-0.09, power_mW=5.0)
    r = DotRingRenderer(shapes, RingHead(count=6), LaserConfig(), cam, spp=4, max_depth=3, led=led)
    img = r.render(seed=0)["radiance"]
    g, b = img[..., 1].mean(), img[..., 2].mean()
    assert g > 0 and abs(g / b - 1) < 0.2  # white: equal power per channel
    assert img[..., 0].mean() > g  # the red dots add to R
    # Without the LED ring (a fresh scene), G and B are dark: the dots are the only light.
    dark = DotRingRenderer(shapes, RingHead(count=6), LaserConfig(), cam, spp=4, max_depth=3).render(seed=0)["radiance"]
    assert dark[..., 1].max() == 0 and dark[..., 2].max() == 0 and dark[..., 0].max() > 0


def test_spectral_variant_narrow_band_flux(variant):
    """Spectral variants: a narrow band at the wavelength; the band radiance carries the same flux."""
    import mitsuba as mi

    from pipescan.backend import select_variant

    if "llvm_ad_spectral" not in mi.variants() and "cuda_ad_spectral" not in mi.variants():
        pytest.skip("no spectral JIT variant")
    try:
        select_variant(variant.backend, "spectral")
        laser = LaserConfig(power_mW=1.0, divergence_mrad=100.0, wavelength_nm=650.0, bandwidth_nm=2.0)
        cam = CameraConfig(width=64, height=48, fov_x_deg=30.0, distance_behind_ring_m=CAM_D)
        r = DotRingRenderer(_wall(0.0), ONE_BEAM, laser, cam, spp=32, max_depth=2)
        out = r.render(seed=2)
        assert out["meta"]["variant"].endswith("spectral")
        band = out["laser_band_radiance"].astype(np.float64)
        measured = np.sum(band * pixel_solid_angle(r.K, cam.width, cam.height))
        assert abs(measured / _predicted_flux_per_sr(laser, 0.0) - 1) < 0.02
        assert out["radiance"][..., 0].sum() > 10 * abs(out["radiance"][..., 1].sum())  # it looks red
    finally:
        select_variant(variant.variant)
