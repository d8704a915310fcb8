"""Scene assembly and the dot-ring renderer: load a trajectory's scene once, move camera and lasers per frame.

Scene
-----
``shapes`` (Mitsuba shape dicts of the pipe, with their BSDFs) + one ``spot`` emitter per laser dot
(:mod:`.lasers`) + optionally the LED ring + the camera (:mod:`.optics`). Nothing else emits: the
pipe is dark.

Integrator
----------
``ptracer`` (light tracing) at 1 spp by default, chosen by measurement
(``benchmarks/bench_camera.py``, ``docs/camera.md``): a scene lit only by tiny spots is what light
tracing is good at. Every light path starts in a dot and is connected to the camera at each bounce,
while a camera path tracer (``path``) must hit a sub-millimetre spot by chance. In a 100 mm steel
pipe with 127 dots at 640 x 480, ``ptracer`` at 1 spp has 0.15 of the reference's RMS as RMSE;
``path`` at 256 spp still has 5.9 and would need >= 4e5 spp. ``path`` stays available for
cross-checks. ``max_depth`` (default :data:`DEFAULT_MAX_DEPTH`) keeps interreflections on: the metal
glow and ghost dots are half the light in the image there, and depth 5 still misses 2.4%.
``estimator="split"`` (:mod:`.direct`, not the default) renders the dots exactly and gathers the
interreflections from the camera: 4-13x less background noise on the metals at 640 x 480, ~50x
slower, still above the sensor-noise goal (docs/camera.md).

Spot power
----------
Mitsuba samples a spot's cone in float32, and at mrad divergences that loses power (0.717 P at
1 mrad: :func:`.lasers.mitsuba_spot_power_factor`). ``true_spot_power`` (the default, and always
with the split estimator) scales each laser spot's intensity by the measured factor's inverse, so
the dots carry their configured power; below ~0.5 mrad the cone collapses and such a config is
refused. ``true_spot_power=False`` keeps Mitsuba's loss (as renders before 2026-12-17 had it).

Per-frame updates
-----------------
:meth:`DotRingRenderer.render` writes the new ``to_world`` of the sensor and of every emitter into
``mi.traverse(scene)`` and calls ``params.update()``; the scene is never reloaded. The render kernel
has the same structure every frame, so Dr.Jit compiles it once (``stats["kernels_compiled"]`` counts
cache misses when ``track_kernels=True``). Loaded transforms are kernel literals and written ones
opaque variables, so the load pose is also written through ``traverse`` once: frame 0 then compiles
the kernel that later frames reuse. Only the ``to_world`` keys are kept in the parameter map, so an
update touches ~130 values. The same code runs on the CUDA variants.

Output
------
``render(T_world_from_robot, seed)`` returns ``{"radiance": (H, W, 3) float32, "meta": dict}``:
linear radiance in W m^-2 sr^-1 (RGB variants: R = the laser band; see :mod:`.lasers`). Spectral
variants develop the film to linear sRGB (CIE 1931), so there ``radiance`` is that sRGB image and
``laser_band_radiance`` (H, W) = channel / gain (:func:`.lasers.spectral_band_gain`; R at 650 nm) is the band radiance in
W m^-2 sr^-1 (exact when only the lasers light the scene). Then the
metadata of :class:`pipescan.frames.CameraFrame` (``K``, ``dist``, ``width``, ``height``,
``T_robot_from_camera``, ``T_world_from_robot``, ``ring_head``, ``exposure_s``, ``seed``) plus
``laser``, ``led_ring``, ``camera``, ``integrator``, ``spp``, ``max_depth``, ``variant``,
``radiance_units``, ``timing_s``.
"""

from __future__ import annotations

import time

import numpy as np

from .. import backend
from ..errors import ConfigError, require
from ..ringhead import RingHead
from . import lasers as L
from . import optics as O

INTEGRATORS = ("ptracer", "path")
ESTIMATORS = ("ptracer", "split")
DEFAULT_ESTIMATOR = "ptracer"
DEFAULT_SPP = 1
DEFAULT_MAX_DEPTH = 8
SENSOR_KEY = "sensor"
RADIANCE_UNITS = "W m^-2 sr^-1 (RGB variants: R channel = laser band radiance)"
SPECTRAL_UNITS = "linear sRGB of the spectral radiance (CIE 1931); laser_band_radiance in W m^-2 sr^-1"


class DotRingRenderer:
    """Renders the red dot ring in a pipe scene, one frame per robot pose.

    Parameters
    ----------
    shapes : dict
        ``{name: Mitsuba shape dict}`` of the pipe (each with its ``bsdf``), in world metres.
    ring : RingHead
    laser : LaserConfig
    camera : CameraConfig
    spp : int
        Samples per pixel (for ``ptracer``: light paths per pixel of the film).
    max_depth : int
        Longest path, Mitsuba convention (2 = direct light only; -1 = unbounded).
    integrator : {"ptracer", "path"}
    led : LedRingConfig, optional
    pose : (4, 4) array, optional
        ``T_world_from_robot`` the scene is loaded at (identity by default).
    track_kernels : bool
        Record Dr.Jit's kernel history to count compilations per frame (small overhead).
    write_load_pose : bool
        Write the load pose once more through ``mi.traverse`` (default), so that frame 0 uses the
        kernel all later frames reuse. False keeps the pose exactly as ``load_dict`` set it.

    Attributes
    ----------
    scene, params
        The Mitsuba scene and its ``mi.traverse`` map, reduced to the ``to_world`` keys.
    stats : dict
        The last frame's timings (s) and, with ``track_kernels``, ``kernels`` / ``kernels_compiled`` / ``kernel_hashes``.
    """

    def __init__(self, shapes: dict, ring: RingHead, laser: L.LaserConfig | None = None,
                 camera: O.CameraConfig | None = None, spp: int = DEFAULT_SPP, max_depth: int = DEFAULT_MAX_DEPTH,
                 integrator: str = "ptracer", led: L.LedRingConfig | None = None, pose=None,
                 track_kernels: bool = False, write_load_pose: bool = True, estimator: str = DEFAULT_ESTIMATOR,
                 subrays: int = 4096, gather: bool = True, camera_depth: int | None = None, deep_vpls: int = 8,
                 min_dist_m: float = 1e-3, true_spot_power: bool | None = None, glow_cache_px: int = 0,
                 glow_cache_paths: int | None = None, ghost_spots: int = 0,
                 glossy_paths: int = 1, light_paths: int = 0):
        w = "renderer"
        require(isinstance(ring, RingHead), w, "ring", type(ring).__name__, "a pipescan.ringhead.RingHead")
        require(isinstance(spp, (int, np.integer)) and spp >= 1, w, "spp", spp, "an integer >= 1")
        require(isinstance(max_depth, (int, np.integer)) and (max_depth == -1 or max_depth >= 2), w, "max_depth",
                max_depth, "-1 (unbounded) or an integer >= 2 (2 = direct light only)")
        require(integrator in INTEGRATORS, w, "integrator", integrator, f"one of {INTEGRATORS}")
        require(estimator in ESTIMATORS, w, "estimator", estimator, f"one of {ESTIMATORS}")
        require(estimator == "ptracer" or integrator == "ptracer", w, "estimator", estimator,
                "'ptracer' with integrator 'path' (the split estimator's residual is light tracing)")
        require(isinstance(shapes, dict) and len(shapes) > 0, w, "shapes", type(shapes).__name__,
                "a non-empty dict of Mitsuba shape dicts")
        for name in shapes:
            if name == SENSOR_KEY or name.startswith(("laser_", "led_")) or name == "integrator":
                raise ConfigError(w, f"shapes.{name}", name, "a shape name other than 'sensor', 'integrator', 'laser_*', 'led_*'")
        self.ring, self.laser = ring, laser or L.LaserConfig()
        self.camera, self.led = camera or O.CameraConfig(), led or L.LedRingConfig()
        self.spp, self.max_depth, self.integrator_name = int(spp), int(max_depth), integrator
        self.track_kernels = track_kernels
        self.info = backend.active(_mode_of_active())
        import drjit as dr
        import mitsuba as mi

        self._mi, self._dr = mi, dr
        self.mode = self.info.mode
        self.geom = O.render_geometry(self.camera)
        self.K = self.camera.K()
        self.T_robot_from_camera = self.camera.T_robot_from_camera()
        pose = np.eye(4) if pose is None else _check_pose(pose)

        scene = {"type": "scene"}
        scene.update(shapes)
        # Mitsuba's float32 cone sampling emits too little at mrad divergences (0.717 P at 1 mrad).
        # true_spot_power (the default) scales the intensity so that the dots carry their configured
        # power; False keeps Mitsuba's loss (renders made before 2026-12-17 16:00 UTC had it).
        self.true_spot_power = True if true_spot_power is None else bool(true_spot_power)
        require(estimator != "split" or self.true_spot_power, w, "true_spot_power", true_spot_power,
                "True with estimator 'split' (its direct image carries the configured power)")
        self.spot_power_factor = L.mitsuba_spot_power_factor(self.laser.half_angle_rad)
        if self.true_spot_power:
            require(self.spot_power_factor > 0.5, "laser", "divergence_mrad", self.laser.divergence_mrad,
                    "a divergence Mitsuba's float32 spot can sample (>= about 0.5 mrad; it emits "
                    f"{self.spot_power_factor:.2f} of the power here)")
        s_power = 1.0 / self.spot_power_factor if self.true_spot_power else 1.0
        scene.update({k: L.scaled_spot(d, s_power) for k, d in L.laser_emitters(ring, self.laser, pose, self.mode).items()})
        scene.update(L.led_emitters(self.led, pose, self.mode))
        scene[SENSOR_KEY] = O.sensor_dict(self.camera, self.geom, self._sensor_to_world(pose), self.spp, self.mode)
        scene["integrator"] = {"type": integrator, "max_depth": int(max_depth)}
        t0 = time.perf_counter()
        self.scene = mi.load_dict(scene)
        self.params = mi.traverse(self.scene)
        self.load_s = time.perf_counter() - t0
        self._laser_keys = [f"{L.laser_key(i)}.to_world" for i in range(ring.n)]
        self._led_keys = [f"{L.led_key(i)}.to_world" for i in range(self.led.count)] if self.led.enabled else []
        # keep only the poses: params.update() then schedules ~130 values instead of every parameter
        self.params.keep([f"{SENSOR_KEY}.to_world", *self._laser_keys, *self._led_keys])
        # Write the pose once through traverse: the loaded transforms are kernel literals, the
        # written ones opaque variables, so this gives frame 0 the kernel every later frame reuses.
        self._pose = pose
        self._cam_pose = self.T_robot_from_camera
        if write_load_pose:
            self._write_pose(pose)
        self._band_gain = L.spectral_band_gain(self.laser) if self.mode == "spectral" else (0, 1.0)
        self.frames_rendered = 0
        self.stats: dict = {}
        self.estimator = estimator
        self._split = None
        if estimator == "split":
            from .direct import SplitEstimator

            self._split = SplitEstimator(self, subrays=subrays, gather=gather, camera_depth=camera_depth,
                                         deep_vpls=deep_vpls, min_dist_m=min_dist_m, glow_cache_px=glow_cache_px,
                                         glow_cache_paths=glow_cache_paths, ghosts=ghost_spots, glossy_paths=glossy_paths,
                                         light_paths=light_paths)

    # --- poses ------------------------------------------------------------------------------
    def _sensor_to_world(self, T_world_from_robot: np.ndarray) -> np.ndarray:
        return O.mitsuba_camera_to_world(T_world_from_robot @ self.T_robot_from_camera)

    def set_pose(self, T_world_from_robot, T_robot_from_camera=None) -> None:
        """Move the camera and every emitter to a new robot pose (``params.update``, no reload).

        ``T_robot_from_camera`` (4, 4), optional: this frame's camera pose on the robot (a
        path-following mount or a mounting error, :mod:`pipescan.camera.mounts`); default the
        configured rigid pose.
        """
        T = _check_pose(T_world_from_robot)
        C = self.T_robot_from_camera if T_robot_from_camera is None else _check_pose(T_robot_from_camera)
        if not (np.array_equal(T, self._pose) and np.array_equal(C, self._cam_pose)):
            self._write_pose(T, C)

    def _write_pose(self, T: np.ndarray, C: np.ndarray | None = None) -> None:
        mi, p = self._mi, self.params
        C = self.T_robot_from_camera if C is None else C
        self._set(f"{SENSOR_KEY}.to_world", mi.ScalarTransform4f(O.mitsuba_camera_to_world(T @ C).tolist()))
        self._cam_pose = C
        for key, M in zip(self._laser_keys, L.laser_transforms(self.ring, T)):
            self._set(key, mi.ScalarTransform4f(M.tolist()))
        if self._led_keys:
            for key, M in zip(self._led_keys, L.led_transforms(self.led, T)):
                self._set(key, mi.ScalarTransform4f(M.tolist()))
        p.update()
        self._pose = T

    def _set(self, key: str, value) -> None:
        """``params[key] = value`` without its "unchanged?" test, which launches one small kernel
        per key (8 ms for 128 keys here). Falls back to the public path if the internals differ."""
        p = self.params
        try:
            cur, value_type, _node, _flags = p.properties[key]
            p.set_dirty(key)
            if value_type is None:
                p.set_property(cur, value)
            else:
                p.set_property(cur, value_type, value)
        except (AttributeError, TypeError, ValueError, KeyError):
            p[key] = value

    # --- rendering --------------------------------------------------------------------------
    def render(self, pose_T_world_from_robot=None, seed: int = 0, T_robot_from_camera=None) -> dict:
        """Render one frame.

        Parameters
        ----------
        pose_T_world_from_robot : (4, 4) array, optional
            Robot pose; None keeps the current one.
        T_robot_from_camera : (4, 4) array, optional
            This frame's true camera pose on the robot (see :meth:`set_pose`); the metadata's
            ``T_robot_from_camera`` is then this pose too (callers that model a mounting error
            overwrite it with the nominal one the detectors should use).
        seed : int
            Monte Carlo seed (0 .. 2**32 - 1): the same seed and pose give the same image.

        Returns
        -------
        dict
            ``radiance``: (H, W, 3) float32 linear radiance, W m^-2 sr^-1 (mono: (H, W, 1));
            ``meta``: dict (see the module docstring).
        """
        require(isinstance(seed, (int, np.integer)) and 0 <= seed < 2**32, "render", "seed", seed,
                "an integer in 0 .. 2**32 - 1")
        mi, dr = self._mi, self._dr
        t0 = time.perf_counter()
        if pose_T_world_from_robot is not None or T_robot_from_camera is not None:
            self.set_pose(self._pose if pose_T_world_from_robot is None else pose_T_world_from_robot, T_robot_from_camera)
        t1 = time.perf_counter()
        if self.track_kernels:
            dr.set_flag(dr.JitFlag.KernelHistory, True)
            dr.kernel_history_clear()
        if self._split is not None:
            rad = self._split.render(int(seed), self.spp)
        else:
            img = mi.render(self.scene, spp=self.spp, seed=int(seed))
            rad = np.array(img, dtype=np.float32)  # waits for the kernel
        t2 = time.perf_counter()
        if self.track_kernels:
            jit = [k for k in dr.kernel_history() if k["type"] == dr.KernelType.JIT]
            self.stats["kernels"] = len(jit)
            self.stats["kernels_compiled"] = sum(1 for k in jit if not k.get("cache_hit", 0))
            # the hashes say whether a frame ran the same kernels as the last, whatever the disk cache held
            self.stats["kernel_hashes"] = tuple(str(k["hash"]) for k in jit)
            dr.set_flag(dr.JitFlag.KernelHistory, False)
        rad = O.apply_distortion(rad, self.geom)
        if rad.ndim == 2:
            rad = rad[..., None]
        meta = self.meta(seed)
        out = {"radiance": rad, "meta": meta}
        if self.mode == "spectral":
            out["laser_band_radiance"] = rad[..., self._band_gain[0]] / self._band_gain[1]
        t3 = time.perf_counter()
        timing = {"pose_update": t1 - t0, "render": t2 - t1, "post": t3 - t2, "total": t3 - t0}
        meta["timing_s"] = timing
        self.stats.update(timing)
        self.frames_rendered += 1
        return out

    def meta(self, seed: int) -> dict:
        cam = self.camera
        return {
            "K": self.K.copy(),
            "dist": np.asarray(cam.dist, float),
            "width": cam.width,
            "height": cam.height,
            "T_robot_from_camera": self._cam_pose.copy(),
            "T_world_from_robot": self._pose.copy(),
            "ring_head": self.ring.as_dict(),
            "laser": self.laser.as_dict(),
            "led_ring": self.led.as_dict(),
            "camera": cam.as_dict(),
            "exposure_s": cam.exposure_s,
            "integrator": self.integrator_name,
            "estimator": self.estimator,
            "true_spot_power": self.true_spot_power,
            "spp": self.spp,
            "max_depth": self.max_depth,
            "variant": self.info.variant,
            "seed": int(seed),
            "radiance_units": RADIANCE_UNITS if self.mode != "spectral" else SPECTRAL_UNITS,
            "render_size": (self.geom.width, self.geom.height),
            "spectral_band_gain": self._band_gain if self.mode == "spectral" else None,
        }

    # --- ground truth -----------------------------------------------------------------------
    def beam_hits(self, pose_T_world_from_robot=None) -> dict:
        """Ray-cast each laser beam's axis: ``points`` (n, 3) world, ``range_m`` (n,), ``valid`` (n,)."""
        mi = self._mi
        T = self._pose if pose_T_world_from_robot is None else _check_pose(pose_T_world_from_robot)
        o = (T[:3, :3] @ self.ring.origins().T).T + T[:3, 3]
        d = (T[:3, :3] @ self.ring.directions().T).T
        ray = mi.Ray3f(mi.Point3f(*[o[:, k].astype(np.float32) for k in range(3)]),
                       mi.Vector3f(*[d[:, k].astype(np.float32) for k in range(3)]))
        si = self.scene.ray_intersect(ray)
        t = np.array(si.t, dtype=np.float64)
        valid = np.array(si.is_valid(), dtype=bool)
        pts = o + d * np.where(valid, t, np.nan)[:, None]
        return {"points": pts, "range_m": np.where(valid, t, np.inf), "valid": valid}

    def project(self, points_world: np.ndarray, pose_T_world_from_robot=None) -> np.ndarray:
        """Pixel coordinates (n, 2) of world points through ``K``, ``dist`` and the camera pose (cv2)."""
        import cv2

        T = self._pose if pose_T_world_from_robot is None else _check_pose(pose_T_world_from_robot)
        T_cam_from_world = np.linalg.inv(T @ self.T_robot_from_camera)
        rvec, _ = cv2.Rodrigues(T_cam_from_world[:3, :3])
        uv, _ = cv2.projectPoints(np.asarray(points_world, float).reshape(-1, 1, 3), rvec, T_cam_from_world[:3, 3],
                                  self.K, np.asarray(self.camera.dist, float))
        return uv.reshape(-1, 2)


def _check_pose(T) -> np.ndarray:
    T = np.asarray(T, dtype=np.float64)
    ok = T.shape == (4, 4) and np.all(np.isfinite(T))
    if ok:
        R = T[:3, :3]
        ok = np.allclose(R @ R.T, np.eye(3), atol=1e-6) and np.linalg.det(R) > 0 and np.allclose(T[3], [0, 0, 0, 1])
    require(ok, "render", "pose_T_world_from_robot", T.shape if T.shape != (4, 4) else "non-rigid matrix",
            "a (4, 4) rigid transform (rotation with det +1, last row 0 0 0 1)")
    return T


def _mode_of_active() -> str:
    """Colour mode of the variant already selected (``rgb`` if none yet)."""
    return backend._ACTIVE.mode if backend._ACTIVE is not None else "rgb"


# --- tiny scene helpers (tests, benchmarks, examples; real pipes come from the mesh builder) --------
def diffuse_bsdf(reflectance: float = 0.5) -> dict:
    """A grey Lambertian BSDF (one-sided: the shape's normal must face the camera)."""
    return {"type": "diffuse", "reflectance": {"type": "rgb", "value": [float(reflectance)] * 3}}


def steel_blend_bsdf(diffuse_weight: float = 0.5, alpha: float = 0.2, reflectance: float = 0.3) -> dict:
    """A small inline steel for tests and benchmarks (real walls use :mod:`pipescan.materials`): rough iron blended with diffuse.

    Iron's eta/k at roughly 650, 550, 450 nm (RGB), since Mitsuba has no ``Fe`` preset.
    """
    return {
        "type": "blendbsdf",
        "weight": float(diffuse_weight),
        "bsdf_0": {"type": "roughconductor", "alpha": float(alpha),
                   "eta": {"type": "rgb", "value": [2.87, 2.95, 2.65]},
                   "k": {"type": "rgb", "value": [3.0, 2.93, 2.81]}},
        "bsdf_1": diffuse_bsdf(reflectance),
    }


def cylinder_pipe(radius_m: float, x_min_m: float = -1.0, x_max_m: float = 2.0, bsdf: dict | None = None) -> dict:
    """A straight pipe along world ``x`` (axis through the origin), normals facing inward."""
    return {"type": "cylinder", "radius": float(radius_m), "p0": [float(x_min_m), 0.0, 0.0],
            "p1": [float(x_max_m), 0.0, 0.0], "flip_normals": True, "bsdf": bsdf or diffuse_bsdf()}


def plane_wall(center, normal, half_size_m: float = 1.0, bsdf: dict | None = None) -> dict:
    """A square ``rectangle`` of half-width ``half_size_m`` at ``center`` whose front faces ``normal``."""
    import mitsuba as mi

    T = L.frames_along(np.asarray(center, float)[None], np.asarray(normal, float)[None])[0]
    T[:3, :3] *= float(half_size_m)
    return {"type": "rectangle", "to_world": mi.ScalarTransform4f(T), "bsdf": bsdf or diffuse_bsdf()}


# --- Monte Carlo noise of a render against the sensor's temporal noise -------------------------------
def sensor_temporal_sigma_dn(radiance_r: np.ndarray, sensor, f_number: float, wavelength_m: float) -> np.ndarray:
    """EMVA 1288 temporal noise (DN rms) of a red-filtered pixel at the mean radiance ``radiance_r``.

    ``sigma_y^2 = K^2 (mu_e + mu_dark + sigma_r^2) + 1/12``: shot noise of the photo charge
    ``mu_e = QE_R mu_p``, dark shot noise, read noise at the analog gain, quantisation
    (``K`` = total gain in DN/e-). PRNU and DSNU are fixed patterns, not temporal noise.
    """
    from . import sensor as S

    mu_p = S.mean_photons_per_pixel(radiance_r, sensor.pixel_pitch_m, sensor.exposure_s, f_number, wavelength_m,
                                    sensor.lens_transmittance)
    mu_e = sensor.qe[0] * mu_p
    dark = S.dark_current_at(sensor) * sensor.exposure_s
    K = sensor.total_gain_dn_per_e
    return np.sqrt(K * K * (mu_e + dark + S.read_noise_at_gain(sensor) ** 2) + 1.0 / 12.0)


def dn_per_radiance(sensor, f_number: float, wavelength_m: float) -> float:
    """Mean DN per W m^-2 sr^-1 above the black level on a red site (the EMVA chain's slope)."""
    from . import sensor as S

    p1 = float(S.mean_photons_per_pixel(1.0, sensor.pixel_pitch_m, sensor.exposure_s, f_number, wavelength_m,
                                        sensor.lens_transmittance))
    return sensor.total_gain_dn_per_e * sensor.qe[0] * p1


def render_noise(renderer: "DotRingRenderer", sensor, pose=None, seeds=(1, 2), spp: int | None = None,
                 dot_radius_px: float = 3.0, guard_px: float = 4.0, exposure_s=None) -> dict:
    """Monte Carlo noise of ``renderer`` against ``sensor`` temporal noise, in the dots and the background.

    Two renders of one scene with independent sampler seeds ``A``, ``B`` (R channel, through the
    camera PSF ``psf_sigma_px`` that the film's filter applies, as the sensor sees them): the per-pixel render variance is
    ``var(A - B) / 2`` (the two are independent and unbiased), the mean ``(A + B) / 2``. Both are
    taken to DN with the EMVA chain's slope (:func:`dn_per_radiance`, red site), and compared with
    :func:`sensor_temporal_sigma_dn` at that mean. Regions: **dots** = pixels within
    ``dot_radius_px`` of a projected beam hit (the ray-cast truth); **background** = the pixels
    farther than ``guard_px`` from every hit; pixels whose mean is above the full well are left out
    (the sensor clips them: no temporal noise, and the render's is clipped away). Per region, ``ratio`` = RMS render sigma / RMS sensor
    sigma (RMS over pixels, so isolated fireflies count with their full weight), ``ratio_p999`` =
    the 99.9th percentile of the per-pixel ratio.

    ``exposure_s``: the sensor's exposure for the comparison (default: ``sensor.exposure_s``), or
    ``"auto"``: metered on render ``A`` as ``camera.exposure_s: auto`` meters a run's first frame
    (:func:`pipescan.camera.sensor.auto_exposure`, the camera's target, limits and dot metering).
    The ratio depends on it: render noise in DN grows as the exposure, the sensor's shot noise as
    its square root, and its read noise not at all.

    Returns ``{"dots": {...}, "background": {...}, "spp", "seconds_per_frame", "exposure_s"}``.
    """
    spp = renderer.spp if spp is None else int(spp)
    old = renderer.spp
    renderer.spp = spp
    try:
        t0 = time.perf_counter()
        imgs = [renderer.render(pose, seed=int(s))["radiance"][..., 0] for s in seeds[:2]]
        dt = (time.perf_counter() - t0) / 2
    finally:
        renderer.spp = old
    A, B = (np.asarray(i, np.float64) for i in imgs)  # the film's filter has applied the PSF
    lam = renderer.laser.wavelength_nm * 1e-9
    f = renderer.camera.f_number
    if isinstance(exposure_s, str) and exposure_s == "auto":
        import dataclasses

        from .optics import meter_exposure

        red = dataclasses.replace(sensor, bayer=None, qe=(sensor.qe[0],))  # the red sites' chain, as compared here
        t = meter_exposure(renderer.camera, A, red, lam, len(renderer.ring.directions()))["exposure_s"]
        sensor = dataclasses.replace(sensor, exposure_s=t)
    elif exposure_s is not None:
        import dataclasses

        sensor = dataclasses.replace(sensor, exposure_s=float(exposure_s))
    from .converge import dot_regions, noise_ratios

    g = dn_per_radiance(sensor, f, lam)
    # the sensor clips at its full well: a pixel saturated in the mean shows neither noise
    sat_dn = sensor.total_gain_dn_per_e * sensor.full_well_e
    var_r = 0.5 * (np.minimum(A * g, sat_dn) - np.minimum(B * g, sat_dn)) ** 2
    regions = dot_regions(renderer, A.shape, dot_radius_px, guard_px)
    out = {"spp": spp, "seconds_per_frame": dt, "seeds": tuple(int(s) for s in seeds[:2]), "exposure_s": float(sensor.exposure_s)}
    out.update(noise_ratios(0.5 * (A + B), var_r, renderer, sensor, regions))
    return out
