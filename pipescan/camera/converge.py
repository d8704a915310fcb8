"""Converged renders: independent passes until the Monte Carlo noise is below the sensor's (``render.spp: auto``).

Why
---
A rendered frame is an estimate; the sensor model then adds the camera's own temporal noise. A
dataset is only a sensor's data if the first noise is small against the second: here, the render's
sigma at most ``render.noise_target`` (1/3 by default) of the EMVA 1288 temporal sigma, in the dots
and in the background (:func:`pipescan.camera.render.render_noise` measures the same ratio from
two renders). How many samples that takes depends on the wall: on rust one split render is 50x
below the sensor, on polished steel it is 2x above. So the run measures it, frame by frame.

How
---
* Pass ``i`` is one render of the frame at the configured estimator, with sampler seed
  :func:`pass_seed` ``(seed, i)`` (pass 0 uses the frame's own seed, so its first pass is the frame
  a fixed-``spp`` run renders).
* After each pass from the second on, the per-pixel variance of the mean of ``n`` passes is the
  sample variance over the passes over ``n``, taken to DN (red site, EMVA slope, clipped at the
  full well as the sensor clips). Per region, ``ratio`` = RMS render sigma / RMS sensor sigma at
  the mean (:func:`noise_ratios`, regions of :func:`dot_regions`). The frame stops when both
  regions are at or below the target, or at ``max_passes``; then it is recorded as not converged
  and a warning names the ratios.
* The frame is the mean of its passes (an unbiased estimate when each pass is).

Stopping on an estimated variance favours a draw that happened to look quiet; with at least two
passes and hundreds of pixels per region the estimate is tight except where rare fireflies have
not yet been seen (polished steel): the figures in ``docs/camera.md`` come from renders with
fresh seeds. The number of passes, and so the frame, is a pure function of (scene, config, seed).
"""

from __future__ import annotations

import logging
import time

import numpy as np

from ..errors import ConfigError
from ..rng import child_int

log = logging.getLogger(__name__)

DEFAULT_NOISE_TARGET = 1 / 3  # render sigma / sensor sigma (issue 14: render noise 3x below the sensor's)
DEFAULT_MAX_PASSES = 128  # polished steel: 36-38 passes at 640x480, 54 at 320x240 (docs/camera.md); a bound on the cost, with margin
MIN_PASSES = 2  # a variance needs two


def pass_seed(seed: int, i: int) -> int:
    """Sampler seed of pass ``i`` of a frame whose seed is ``seed`` (pass 0: the seed itself)."""
    return int(seed) if i == 0 else child_int(int(seed), "pass", int(i))


def check_options(target, max_passes, where: str = "render") -> tuple[float, int]:
    """``render.noise_target`` (0 < t <= 1) and ``render.max_passes`` (>= 2), checked by name."""
    if isinstance(target, bool) or not isinstance(target, (int, float)) or not (0 < float(target) <= 1):
        raise ConfigError(where, "noise_target", target, "a number in (0, 1]: render sigma / sensor sigma to reach (1/3 by default)")
    if isinstance(max_passes, bool) or not isinstance(max_passes, int) or max_passes < MIN_PASSES:
        raise ConfigError(where, "max_passes", max_passes, f"an integer >= {MIN_PASSES} (passes a frame may take)")
    return float(target), int(max_passes)


def dot_regions(renderer, shape, dot_radius_px: float = 3.0, guard_px: float = 4.0) -> dict:
    """Boolean masks ``dots`` (within ``dot_radius_px`` of a projected beam hit, the ray-cast
    truth at the renderer's current pose) and ``background`` (farther than ``guard_px`` from all)."""
    hits = renderer.beam_hits()
    uv = renderer.project(hits["points"][hits["valid"]])
    h, w = shape
    ys, xs = np.mgrid[0:h, 0:w]
    dmin = np.full((h, w), np.inf)
    for u, v in uv:  # 127 dots: a few ms
        if np.isfinite(u):
            np.minimum(dmin, np.hypot(xs - u, ys - v), out=dmin)
    return {"dots": dmin <= dot_radius_px, "background": dmin > guard_px}


def noise_ratios(mean_r, var_dn, renderer, sensor, regions: dict) -> dict:
    """Per region: RMS render sigma (``var_dn``, DN^2 a pixel) over RMS sensor sigma at the mean red
    radiance ``mean_r`` (W m^-2 sr^-1), leaving out pixels whose mean is above the full well."""
    from .render import dn_per_radiance, sensor_temporal_sigma_dn

    lam = renderer.laser.wavelength_nm * 1e-9
    f = renderer.camera.f_number
    g = dn_per_radiance(sensor, f, lam)
    unsat = mean_r * g < sensor.total_gain_dn_per_e * sensor.full_well_e
    s_sens = sensor_temporal_sigma_dn(mean_r, sensor, f, lam)
    out = {}
    for name, m0 in regions.items():
        m = m0 & unsat
        rr, ss = np.sqrt(var_dn[m]), s_sens[m]
        rs, sss = float(np.sqrt(np.mean(rr ** 2))) if m.any() else 0.0, float(np.sqrt(np.mean(ss ** 2))) if m.any() else 1.0
        out[name] = {"pixels": int(m.sum()), "saturated_pixels": int((m0 & ~unsat).sum()), "render_sigma_dn": rs,
                     "sensor_sigma_dn": sss, "ratio": rs / sss,
                     "ratio_p999": float(np.percentile(rr / ss, 99.9)) if m.any() else float("nan"),
                     "mean_signal_dn": float(np.mean(mean_r[m]) * g) if m.any() else 0.0}
    return out


def _red(a) -> np.ndarray:
    """The laser band of a frame: R of (H, W, C), or a spectral run's (H, W) band radiance."""
    a = np.asarray(a, np.float64)
    return a if a.ndim == 2 else a[..., 0]


def render_converged(renderer, sensor, seed: int, exposure_of=None, target: float = DEFAULT_NOISE_TARGET,
                     max_passes: int = DEFAULT_MAX_PASSES, pose=None, T_robot_from_camera=None, on_pass=None) -> dict:
    """Render passes of one frame until its render noise is ``target`` of ``sensor``'s or less.

    ``exposure_of(mean_radiance) -> seconds`` gives the exposure the sensor will use (a run's auto
    exposure meters its first frame); None: ``sensor.exposure_s``. Returns :meth:`render`'s dict
    (the mean of the passes) with ``meta["spp"]`` = passes x the renderer's spp and
    ``meta["convergence"]`` = ``{passes, converged, target, max_passes, dots, background, exposure_s,
    seconds}``. ``on_pass(n, ratios)`` is called after each pass from the second (progress).
    """
    import dataclasses

    target, max_passes = check_options(target, max_passes)
    t0 = time.perf_counter()
    first = renderer.render(pose, seed=pass_seed(seed, 0), T_robot_from_camera=T_robot_from_camera)
    keys = [k for k in ("radiance", "laser_band_radiance") if k in first]
    sums = {k: np.asarray(first[k], np.float64).copy() for k in keys}
    chan = "laser_band_radiance" if "laser_band_radiance" in first else "radiance"
    reds = [_red(first[chan])]  # the red sites' channel, as the criterion sees it
    regions = dot_regions(renderer, reds[0].shape)
    lam, f = renderer.laser.wavelength_nm * 1e-9, renderer.camera.f_number
    from .render import dn_per_radiance

    n, ratios, sens = 1, None, sensor
    while n < max_passes:
        img = renderer.render(None, seed=pass_seed(seed, n))  # the pose is the first pass's
        for k in keys:
            sums[k] += img[k]
        reds.append(_red(img[chan]))
        n += 1
        mean_r = _red(sums[chan]) / n
        mean = sums[chan] / n
        t = sensor.exposure_s if exposure_of is None else float(exposure_of(mean if mean.ndim == 3 else mean[..., None]))
        sens = dataclasses.replace(sensor, exposure_s=t)
        g = dn_per_radiance(sens, f, lam)
        sat = sens.total_gain_dn_per_e * sens.full_well_e
        stack = np.minimum(np.stack(reds) * g, sat)
        ratios = noise_ratios(mean_r, stack.var(axis=0, ddof=1) / n, renderer, sens, regions)
        log.debug("pass %d: render/sensor sigma dots %.3f background %.3f", n, ratios["dots"]["ratio"],
                  ratios["background"]["ratio"])
        if on_pass is not None:
            on_pass(n, ratios)
        if ratios["dots"]["ratio"] <= target and ratios["background"]["ratio"] <= target:
            break
    converged = ratios["dots"]["ratio"] <= target and ratios["background"]["ratio"] <= target
    if not converged:
        log.warning("render not converged after %d passes: render/sensor sigma dots %.3f, background %.3f "
                    "(render.noise_target %.3f; raise render.max_passes or the target)",
                    n, ratios["dots"]["ratio"], ratios["background"]["ratio"], target)
    out = dict(first)
    for k in keys:
        out[k] = (sums[k] / n).astype(np.float32)
    dt = time.perf_counter() - t0
    meta = dict(first["meta"])
    meta["spp"] = n * renderer.spp
    meta["convergence"] = {"passes": n, "converged": bool(converged), "target": target, "max_passes": max_passes,
                           "dots": ratios["dots"], "background": ratios["background"],
                           "exposure_s": float(sens.exposure_s), "pass_seeds": [pass_seed(seed, i) for i in range(n)],
                           "seconds": dt}
    meta["timing_s"] = dict(meta["timing_s"], render=dt, total=dt)
    out["meta"] = meta
    return out
