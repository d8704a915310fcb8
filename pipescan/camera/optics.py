"""Camera optics for the dot-ring renders: pinhole or thin lens, OpenCV intrinsics and distortion.

Conventions (see :mod:`pipescan.frames`)
----------------------------------------
* Camera frame: OpenCV, ``x`` right, ``y`` down, ``z`` forward. Pixel ``(u, v)`` has its centre at
  integer coordinates, ``(0, 0)`` the centre of the top-left pixel. A point ``X_cam`` projects to
  ``K @ X_cam / z`` and, with distortion, exactly as ``cv2.projectPoints(X, rvec, tvec, K, dist)``.
* Mitsuba's film uses continuous coordinates in which pixel ``i`` covers ``[i, i + 1)``, so its
  centre is at ``i + 0.5``: ``u_opencv = x_mitsuba - 0.5``. The principal point is the image
  centre, ``cx = (W - 1) / 2``, ``cy = (H - 1) / 2`` (Mitsuba's ``thinlens`` has no principal point
  offset, so both models keep it centred). Pixels are square: ``fx = fy = (W / 2) / tan(fov_x / 2)``.
* Mitsuba's camera looks along local ``+z`` with local ``x`` to the image *left* and ``y`` up
  (``look_at`` builds ``(left, up, forward)``). So ``to_world = T_world_from_cv @ diag(-1, -1, 1, 1)``
  (:func:`mitsuba_camera_to_world`).
* The camera sits on the robot axis ``distance_behind_ring_m`` behind the ring and looks along robot
  ``+x``: ``T_robot_from_camera = frames.camera_to_robot(d)``.

Models
------
``pinhole``
    Mitsuba ``perspective``: every pixel is in focus.
``thinlens``
    Mitsuba ``thinlens``: aperture radius ``f / (2 N)`` from the focal length ``f`` and the f-number
    ``N``, in focus at ``focus_distance_m`` (measured along the optical axis, as Mitsuba does).
    The focal length is ``focal_length_mm`` or follows from ``fov_x_deg`` and ``sensor_width_mm``.

Both measure radiance: a pixel's value is the mean radiance (W m^-2 sr^-1) arriving over its
footprint, independent of exposure and aperture. Turning radiance into electrons (exposure, pixel
area, f-number, QE) is the sensor model's job (:mod:`pipescan.camera.sensor`).

Auto exposure
-------------
``exposure_s: auto`` makes the run meter its first frame (frame index 0 of the trajectory, the
first one rendered) from that frame's radiance before the sensor: each sensor pixel's mean charge
rate (e-/s, the sensor model's own chain at 1 s: camera equation, QE per Bayer site, PRNU, dark
current), after isolated Monte Carlo fireflies are capped (:func:`peak_neighbour_ratio`); the
metered peak is the laser dot of rank ``auto_exposure_clip_frac`` among the brightest local maxima
(one per dot: a few glinting dots on polished steel may clip, the rest are exposed well), or with
``auto_exposure_clip_frac: 0`` the brightest pixel; and ``t = auto_exposure_target * saturation / peak`` clamped to ``[auto_exposure_min_s,
auto_exposure_max_s]`` (a black frame: the maximum). The run keeps that one exposure for every frame,
stores it in ``exposure.json`` and the manifest, and reads it back on ``--resume``
(:mod:`pipescan.render`). Every frame's metadata records the number, never ``"auto"``.

Distortion
----------
OpenCV coefficients ``(k1, k2, p1, p2, k3)``. The renderer draws an ideal pinhole image (padded so
that it covers every direction the distorted image sees) and remaps it with ``cv2.remap``: the output
pixel ``(u, v)`` takes the radiance of the direction ``cv2.undistortPoints`` gives for it. So the
saved ``K`` and ``dist`` reproduce the image through ``cv2.projectPoints``. Radiance is preserved
by the remap (the pixel solid angle is not: a distorted pixel sees a different solid angle).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import ConfigError, require
from ..frames import camera_to_robot

MODELS = ("pinhole", "thinlens")
_CV_FROM_MITSUBA = np.diag([-1.0, -1.0, 1.0, 1.0])


def _finite_number(v) -> bool:
    """A real, finite number (not a bool, not a string)."""
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
        return False
    try:
        return bool(np.isfinite(float(v)))
    except (OverflowError, ValueError):
        return False


@dataclass(frozen=True)
class CameraConfig:
    """Camera on the robot axis behind the ring.

    Parameters
    ----------
    width, height : int
        Resolution, pixels (default 640 x 480).
    fov_x_deg : float
        Horizontal field of view, degrees, in (0, 180). Ignored when ``focal_length_mm`` is given.
    focal_length_mm : float, optional
        Focal length, mm; with ``sensor_width_mm`` it sets the field of view.
    sensor_width_mm : float
        Width of the active area, mm (pixel pitch = width / ``width``). Default 3.68 mm (1/4").
    model : {"pinhole", "thinlens"}
    f_number : float
        Aperture f-number N (thin lens; also recorded for the sensor model's irradiance).
    focus_distance_m : float
        Focus distance along the optical axis, metres (thin lens).
    distance_behind_ring_m : float
        Distance d from the camera's centre of projection back from the ring plane, metres.
    dist : tuple of 5 float
        OpenCV distortion ``(k1, k2, p1, p2, k3)``; zeros for none.
    exposure_s : float or "auto"
        Exposure time, seconds (for the sensor model; radiance does not depend on it), or
        ``"auto"``: the run meters its first frame and picks one exposure for every frame
        (:func:`pipescan.camera.sensor.auto_exposure`; see "Auto exposure" below).
    auto_exposure_target : float
        With ``exposure_s: auto``, the fraction of the sensor's saturation charge (the full well or
        the ADC's largest DN, whichever is less) that the brightest metered pixel of the first frame
        should reach, 0 < x <= 1 (default 0.5: headroom for the other frames' brighter dots).
    auto_exposure_min_s, auto_exposure_max_s : float
        The limits of the chosen exposure, seconds (default 1e-5 and 0.033, the study's frame
        time at 30 fps); 0 < min <= max <= 3600.
    auto_exposure_clip_frac : float
        The fraction of the laser dots that may exceed the target, 0 <= x < 1 (default 0.25: the
        meter reads the dot of that rank among the brightest local maxima, so a few glinting dots
        on polished steel do not darken the rest; 0: the brightest pixel, no pixel clips).
    near_clip_m, far_clip_m : float
        Clip distances, metres.
    mount : {"rigid", "path"}
        ``rigid`` (default, the study's): fixed on the robot axis ``distance_behind_ring_m`` behind
        the ring; ``path``: an articulated robot's camera module on the centreline that distance
        behind the ring along the path (:mod:`pipescan.camera.mounts`).
    mount_offset_m : (float, float)
        Mounting error: the true camera's displacement from its nominal pose, (left, up), metres.
    mount_tilt_deg : (float, float)
        Mounting error: the true camera's rotation from its nominal pose, (yaw left, pitch down),
        degrees. Images are drawn from the true pose; detectors get the nominal one.
    psf_sigma_px : float
        Lens point-spread function as a Gaussian of this sigma, pixels, in the film's reconstruction
        filter (:func:`film_filter`: each light sample is splatted with it, convolved with the
        pixel box, at its continuous position). It stands for aberrations, diffraction and
        any optical low-pass filter. Without it a laser dot far smaller than a pixel lands on a
        single Bayer site and vanishes on the other colours. Default 0.7 px: an estimate for a small
        M12 lens at f/2 (diffraction alone gives 0.42 lambda N = 0.55 um, 0.1 px of 5.75 um).
    """

    width: int = 640
    height: int = 480
    fov_x_deg: float = 60.0
    focal_length_mm: float | None = None
    sensor_width_mm: float = 3.68
    model: str = "pinhole"
    f_number: float = 2.0
    focus_distance_m: float = 0.25
    distance_behind_ring_m: float = 0.15
    dist: tuple = field(default=(0.0, 0.0, 0.0, 0.0, 0.0))
    exposure_s: float | str = 0.033
    near_clip_m: float = 1e-3
    far_clip_m: float = 1e3
    psf_sigma_px: float = 0.7
    mount: str = "rigid"
    mount_offset_m: tuple = (0.0, 0.0)
    mount_tilt_deg: tuple = (0.0, 0.0)
    auto_exposure_target: float = 0.5
    auto_exposure_min_s: float = 1e-5
    auto_exposure_max_s: float = 0.033
    auto_exposure_clip_frac: float = 0.25

    def __post_init__(self):
        w = "camera"
        for name in ("width", "height"):
            v = getattr(self, name)
            require(isinstance(v, (int, np.integer)) and not isinstance(v, bool) and 1 <= v <= 16384,
                    w, name, v, "an integer number of pixels in 1..16384")
        require(self.model in MODELS, w, "model", self.model, f"one of {MODELS}")
        if self.focal_length_mm is not None:
            require(np.isfinite(self.focal_length_mm) and self.focal_length_mm > 0, w, "focal_length_mm",
                    self.focal_length_mm, "a focal length > 0 mm")
        else:
            require(np.isfinite(self.fov_x_deg) and 0 < self.fov_x_deg < 180, w, "fov_x_deg", self.fov_x_deg,
                    "a horizontal field of view 0 < fov < 180 degrees (a pinhole cannot see 180 or more)")
        require(np.isfinite(self.sensor_width_mm) and self.sensor_width_mm > 0, w, "sensor_width_mm",
                self.sensor_width_mm, "a sensor width > 0 mm")
        require(np.isfinite(self.f_number) and self.f_number > 0, w, "f_number", self.f_number, "an f-number > 0")
        require(np.isfinite(self.focus_distance_m) and self.focus_distance_m > 0, w, "focus_distance_m",
                self.focus_distance_m, "a focus distance > 0 m")
        require(np.isfinite(self.distance_behind_ring_m) and self.distance_behind_ring_m >= 0, w,
                "distance_behind_ring_m", self.distance_behind_ring_m, "a distance >= 0 m behind the ring")
        require(len(self.dist) == 5 and all(np.isfinite(c) for c in self.dist), w, "dist", self.dist,
                "5 finite OpenCV coefficients (k1, k2, p1, p2, k3)")
        e = self.exposure_s
        require(e == "auto" or (_finite_number(e) and 0 < e <= 3600), w, "exposure_s", e,
                "an exposure time 0 < t <= 3600 s, or 'auto' (metered on the first frame)")
        for name in ("auto_exposure_target", "auto_exposure_min_s", "auto_exposure_max_s", "auto_exposure_clip_frac"):
            require(_finite_number(getattr(self, name)), w, name, getattr(self, name), "a finite number")
        require(0 < self.auto_exposure_target <= 1, w, "auto_exposure_target", self.auto_exposure_target,
                "a fraction of the saturation signal, 0 < x <= 1")
        require(0 <= self.auto_exposure_clip_frac < 1, w, "auto_exposure_clip_frac", self.auto_exposure_clip_frac,
                "a fraction of the laser dots allowed above the target, 0 <= x < 1")
        require(0 < self.auto_exposure_max_s <= 3600, w, "auto_exposure_max_s", self.auto_exposure_max_s,
                "an exposure time 0 < t <= 3600 s")
        require(0 < self.auto_exposure_min_s <= self.auto_exposure_max_s, w, "auto_exposure_min_s",
                self.auto_exposure_min_s, f"an exposure time 0 < t <= auto_exposure_max_s ({self.auto_exposure_max_s:g} s)")
        require(0 < self.near_clip_m < self.far_clip_m, w, "near_clip_m", self.near_clip_m,
                "0 < near_clip_m < far_clip_m")
        require(np.isfinite(self.psf_sigma_px) and 0 <= self.psf_sigma_px <= 20, w, "psf_sigma_px", self.psf_sigma_px,
                "a Gaussian PSF sigma of 0 (ideal lens) to 20 pixels")
        from .mounts import MOUNTS

        require(self.mount in MOUNTS, w, "mount", self.mount, f"one of {MOUNTS}")
        for name, lim, unit in (("mount_offset_m", 0.05, "m"), ("mount_tilt_deg", 20.0, "deg")):
            v = getattr(self, name)
            require(isinstance(v, (tuple, list)) and len(v) == 2
                    and all(isinstance(a, (int, float)) and not isinstance(a, bool) and np.isfinite(a) and abs(a) <= lim for a in v),
                    w, name, v, f"two numbers, each within +-{lim:g} {unit}")

    @property
    def auto_exposure(self) -> bool:
        """Whether the run chooses the exposure (``exposure_s: auto``)."""
        return isinstance(self.exposure_s, str)

    # --- derived geometry -------------------------------------------------------------------
    @property
    def fov_x(self) -> float:
        """Horizontal field of view, radians."""
        if self.focal_length_mm is not None:
            return 2.0 * np.arctan(0.5 * self.sensor_width_mm / self.focal_length_mm)
        return np.deg2rad(self.fov_x_deg)

    @property
    def focal_length_m(self) -> float:
        return 0.5e-3 * self.sensor_width_mm / np.tan(self.fov_x / 2)

    @property
    def aperture_radius_m(self) -> float:
        return self.focal_length_m / (2.0 * self.f_number)

    @property
    def fx(self) -> float:
        return 0.5 * self.width / np.tan(self.fov_x / 2)

    @property
    def has_distortion(self) -> bool:
        return any(c != 0 for c in self.dist)

    def K(self) -> np.ndarray:
        """OpenCV intrinsics (3, 3), principal point at the image centre."""
        return np.array([[self.fx, 0.0, (self.width - 1) / 2], [0.0, self.fx, (self.height - 1) / 2], [0.0, 0.0, 1.0]])

    def T_robot_from_camera(self) -> np.ndarray:
        return camera_to_robot(self.distance_behind_ring_m)

    def as_dict(self) -> dict:
        d = dict(self.__dict__)
        for k in ("dist", "mount_offset_m", "mount_tilt_deg"):
            d[k] = list(getattr(self, k))
        return d


def mitsuba_camera_to_world(T_world_from_cv: np.ndarray) -> np.ndarray:
    """Mitsuba sensor ``to_world`` (4, 4) for an OpenCV camera pose ``T_world_from_cv``."""
    return np.asarray(T_world_from_cv, float) @ _CV_FROM_MITSUBA


def pixel_solid_angle(K: np.ndarray, width: int, height: int) -> np.ndarray:
    """Solid angle of each pixel of an ideal pinhole camera, (H, W) steradians.

    ``dOmega = du dv / (fx fy) * cos^3(theta)`` at the pixel centre, with ``theta`` the angle from
    the optical axis (exact to second order in the pixel size).
    """
    u, v = np.meshgrid(np.arange(width), np.arange(height))
    x = (u - K[0, 2]) / K[0, 0]
    y = (v - K[1, 2]) / K[1, 1]
    return (1.0 / (K[0, 0] * K[1, 1])) / (1.0 + x * x + y * y) ** 1.5


@dataclass(frozen=True)
class RenderGeometry:
    """What the renderer actually draws: an ideal image, padded when distortion needs it.

    ``width``, ``height``: the rendered (ideal, undistorted) image; its principal point is its centre
    and its focal length ``fx`` equals the output camera's. ``map_x``, ``map_y``: (H, W) float32
    ``cv2.remap`` maps from output pixels into the rendered image, or None without distortion.
    """

    width: int
    height: int
    fov_x_deg: float
    map_x: np.ndarray | None = None
    map_y: np.ndarray | None = None


def render_geometry(cam: CameraConfig, max_pad_factor: float = 3.0) -> RenderGeometry:
    """The ideal image to render for ``cam`` and, with distortion, the remap into the output image."""
    if not cam.has_distortion:
        return RenderGeometry(cam.width, cam.height, float(np.rad2deg(cam.fov_x)))
    import cv2

    K = cam.K()
    u, v = np.meshgrid(np.arange(cam.width, dtype=np.float64), np.arange(cam.height, dtype=np.float64))
    pts = np.stack([u.ravel(), v.ravel()], axis=1).reshape(-1, 1, 2)
    dist = np.asarray(cam.dist, float)
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-12)
    xy = cv2.undistortPoints(pts, K, dist, criteria=crit).reshape(-1, 2)
    target = pts.reshape(-1, 2)
    for _ in range(20):  # polish with cv2.projectPoints itself, so the two agree to ~1e-6 px
        obj = np.concatenate([xy, np.ones((len(xy), 1))], axis=1).reshape(-1, 1, 3)
        uv, _ = cv2.projectPoints(obj, np.zeros(3), np.zeros(3), K, dist)
        res = target - uv.reshape(-1, 2)
        if np.max(np.abs(res)) < 1e-6:
            break
        xy = xy + res / K[0, 0]
    fx = cam.fx
    half_w = np.max(np.abs(xy[:, 0])) * fx
    half_h = np.max(np.abs(xy[:, 1])) * fx
    # Rendered image centred on the optical axis, one spare pixel beyond the farthest sample point.
    w_r = max(cam.width, 2 * int(np.ceil(half_w)) + 3)
    h_r = max(cam.height, 2 * int(np.ceil(half_h)) + 3)
    if w_r > max_pad_factor * cam.width or h_r > max_pad_factor * cam.height:
        raise ConfigError("camera", "dist", cam.dist,
                          f"a distortion whose undistorted view fits within {max_pad_factor}x the image "
                          f"(this one needs {w_r}x{h_r} for {cam.width}x{cam.height})")
    map_x = (xy[:, 0] * fx + (w_r - 1) / 2).reshape(cam.height, cam.width).astype(np.float32)
    map_y = (xy[:, 1] * fx + (h_r - 1) / 2).reshape(cam.height, cam.width).astype(np.float32)
    fov_r = 2.0 * np.arctan(0.5 * w_r / fx)
    return RenderGeometry(w_r, h_r, float(np.rad2deg(fov_r)), map_x, map_y)


def pixel_pitch_m(cam: CameraConfig) -> float:
    """Pixel pitch of the output image, metres (sensor width / width in pixels)."""
    return cam.sensor_width_mm * 1e-3 / cam.width


def apply_psf(image: np.ndarray, sigma_px: float) -> np.ndarray:
    """Blur a pixel-integrated image with a normalised Gaussian PSF (energy preserving; edges reflected).

    For light that reaches the image outside the film's filter (the split estimator's camera-side
    gather, already a per-pixel box average): it is smooth, so blurring after the pixel box is
    exact enough there. Sub-pixel dots go through the film (:func:`film_filter`). (H, W[, C])."""
    if sigma_px <= 0:
        return image
    import cv2

    k = int(2 * np.ceil(4 * sigma_px) + 1)
    out = cv2.GaussianBlur(np.ascontiguousarray(image, np.float32), (k, k), sigma_px, borderType=cv2.BORDER_REFLECT)
    return out.reshape(image.shape)


def apply_distortion(image: np.ndarray, geom: RenderGeometry) -> np.ndarray:
    """Remap an ideal rendered image into the distorted output image (bilinear, zero outside)."""
    if geom.map_x is None:
        return image
    import cv2

    return cv2.remap(image, geom.map_x, geom.map_y, interpolation=cv2.INTER_LINEAR,
                     borderMode=cv2.BORDER_CONSTANT, borderValue=0)


def film_filter(cam: CameraConfig) -> dict:
    """The film's reconstruction filter: the lens PSF convolved with the pixel's box aperture.

    A light-tracer sample is splatted onto the pixels around its continuous image position with
    these weights (normalised: flux is preserved), so a dot smaller than a pixel keeps its sub-pixel
    position in the image. Blurring a box-filtered image afterwards cannot: the dot has already
    landed in one pixel, and its centroid is locked to that pixel's centre (up to 0.5 px off).
    PSF (x) box is approximated by one Gaussian of variance sigma^2 + 1/12 px^2 (the box's variance);
    ``psf_sigma_px: 0`` keeps the plain box (each sample in one pixel)."""
    if cam.psf_sigma_px <= 0:
        return {"type": "box"}
    return {"type": "gaussian", "stddev": float(np.sqrt(cam.psf_sigma_px**2 + 1.0 / 12.0))}


def peak_neighbour_ratio(cam: CameraConfig) -> float | None:
    """The most a pixel's radiance can exceed its brightest neighbour's through the lens, times 2.

    A point source at a pixel centre, drawn by the film's Gaussian (:func:`film_filter`, stddev
    ``s``), gives its neighbours ``exp(-1 / (2 s^2))`` of its centre value (0.42 at the default
    ``psf_sigma_px`` 0.7: a ratio of 2.4; real dots, wider, less); twice that ratio leaves room
    for the render's noise. A brighter isolated pixel is a Monte Carlo firefly, which metering
    ignores (:func:`pipescan.camera.sensor.firefly_guard`). None for a box film: there a dot may
    fill one pixel alone.
    """
    f = film_filter(cam)
    if f["type"] != "gaussian":
        return None
    return float(2.0 * np.exp(1.0 / (2.0 * f["stddev"] ** 2)))


def meter_exposure(cam: CameraConfig, radiance, sensor, wavelength_m, spots: int | None) -> dict:
    """``camera.exposure_s: auto``'s choice for one frame's radiance (as the sensor takes it):
    :func:`pipescan.camera.sensor.auto_exposure` with the camera's target, limits and dot metering
    (``spots`` laser dots; None: the brightest pixel) and its film's firefly guard."""
    from .sensor import auto_exposure

    return auto_exposure(radiance, sensor, cam.f_number, wavelength_m, cam.auto_exposure_target, cam.auto_exposure_min_s,
                         cam.auto_exposure_max_s, peak_neighbour_ratio(cam), spots=spots, clip_frac=cam.auto_exposure_clip_frac)


def sensor_dict(cam: CameraConfig, geom: RenderGeometry, to_world: np.ndarray, spp: int, mode: str = "rgb") -> dict:
    """Mitsuba sensor dict (perspective or thinlens) with a float32 film filtered by :func:`film_filter`."""
    import mitsuba as mi

    film = {
        "type": "hdrfilm",
        "width": int(geom.width),
        "height": int(geom.height),
        "rfilter": film_filter(cam),
        "pixel_format": "luminance" if mode == "mono" else "rgb",
        "component_format": "float32",
    }
    d = {
        "type": "perspective" if cam.model == "pinhole" else "thinlens",
        "fov": float(geom.fov_x_deg),
        "fov_axis": "x",
        "near_clip": float(cam.near_clip_m),
        "far_clip": float(cam.far_clip_m),
        "to_world": mi.ScalarTransform4f(np.asarray(to_world, dtype=np.float64)),
        "film": film,
        "sampler": {"type": "independent", "sample_count": int(spp)},
    }
    if cam.model == "thinlens":
        d["aperture_radius"] = float(cam.aperture_radius_m)
        d["focus_distance"] = float(cam.focus_distance_m)
    return d
