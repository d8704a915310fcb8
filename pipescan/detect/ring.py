"""``ring``: the laser-dot camera detector that uses the physics of the ring head.

Pipeline (one frame, all vectorized; no Python loop over dots)
--------------------------------------------------------------
1. **Channel and smoothing.** The red channel (RGB order; grey images as they are) as float32,
   smoothed by a Gaussian of ``blur_sigma_px`` (a matched filter for small spots), inside the
   bounding box of the search bands.
2. **Search bands** (per camera and ring, cached). Each emitter's dot lies on the image of its laser
   ray, for a range in ``[min_range_m, max_range_m]`` on a segment of it. For a camera on the robot
   axis that segment is part of a radial line through the projected axis (the vanishing point of
   robot ``+x``) at the emitter's angle. The band: pixels nearer to that line than to any other
   emitter's (a look-up table on image angle), within ``gate_px`` of it and within the segment's
   radial extent padded by ``band_pad_px``, sorted by emitter and radius. Nothing else is looked
   at; in particular not the wall between camera and ring, which at a narrow FoV and a camera far
   behind fills most of the frame and glows (interreflections, the light tracer's speckle).
3. **Peak, window, thresholds.** Per emitter the brightest band pixel (the centre of the plateau
   around it: saturated dots are flat-topped) and a window of ``peak_window_px`` along the line
   around it. Background and noise = median and 1.4826 MAD of the band pixels (every
   ``noise_stride``-squared-th) more than two windows from every peak; threshold = background +
   max(``k_sigma`` noise, ``rel_threshold`` (peak - background), ``abs_threshold``). Local
   background = mean of the band between one and two windows from the peak; where it is above the
   threshold (glow) the dot's pixels are those more than ``local_rel`` of the way from it to the peak.
4. **Sub-pixel centroids**: intensity-weighted over the window (weights = smoothed value -
   threshold, which goes to zero at the spot's edge and so keeps the centroid of a symmetric spot
   unbiased). No connected components: touching and merged dots (127 dots at 2-5 px pitch; saturated
   dots merge into one band) are split by the bands. A dot is rejected when its centroid is more
   than ``max_offset_px`` off its line (a neighbour's tail), its summed weight is below
   ``min_dot_weight`` (threshold - background) or ``min_rel_weight`` x the median dot's, or its peak
   stands less than ``min_rel_contrast`` x the median dot's above its local background (glow or
   speckle where the dot itself is hidden, e.g. in a branch mouth). On a head with several cone
   angles (``deblend``), a dot with a dot of another cone within the window plus three spot
   widths shares each window pixel with it in proportion to their spot models
   (:func:`pipescan.detect.dots.share_crowded`): the two cones' image circles lie a few px apart at
   low resolution, and plain windows pull such a pair toward each other. Undistorted with
   ``cv2.undistortPoints`` when ``dist`` is non-zero.
5. **Circle and ellipse in the image**: RANSAC over well-spread triplets, then Gauss-Newton
   geometric refinement on the inliers; ``cv2.fitEllipseDirect`` on the inliers. These are the
   quantities the study's Hough step measured (centre, radius in px).
6. **Per-dot triangulation**: the camera ray through each centroid (``K``, ``dist``,
   ``T_robot_from_camera``) against the emitter's laser ray (``ring_head``): closest approach of the
   two lines. The point on the laser ray is the wall point (the laser ray is the better known of the
   two); the gap between the rays is a consistency check (``gap_max_mm``). Its parameter ``t`` is
   the range along the beam, so the dots give exactly what a ToF ring gives.
7. **Sectors**: :func:`pipescan.detect.sectors.analyse` on the triangulated ranges (missing dots =
   no return) and wall points, giving the label, side, angle and distance ahead. With ``pose_fit``
   the wall is judged against a cylinder fitted to the wall points
   (:func:`pipescan.detect.sectors.fit_pipe_pose`: the robot's offset and tilt in the pipe, in
   ``Detection.axis_offset_mm`` / ``axis_tilt_deg``) where it puts more dots on the wall than the
   robot axis does; the diameter is then the fitted one, else 2 x the mean radial distance of the
   straight-wall points from the robot axis. ``detect(frame, axis=...)`` judges against a held axis.
8. **Local profile**: ``cv2.fitEllipseDirect`` on the 3D wall points projected on the ring plane
   (relative to the fitted axis at each point's station, where there is one): ``Dmax``, ``Dmin``,
   ovality ``(Dmax - Dmin) / Dnom`` and the deepest inward deviation (dent).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import cv2
import numpy as np

from ..errors import ConfigError
from .base import Detector, as_gray_float, unknown, validate_camera_frame
from .sectors import (
    IGNORE,
    _median,
    MISSING,
    OK,
    VALID,
    SectorThresholds,
    analyse,
    calibrated,
    to_detection,
)


@dataclass(frozen=True)
class RingConfig(SectorThresholds):
    channel: str
    blur_sigma_px: float
    bayer_blur_sigma_px: float
    bayer_raw: bool
    bayer_pattern: str
    bayer_fit: bool
    spot_sigma_px: float
    deblend: bool
    dot_candidates: int
    dot_strong_rel: float
    dot_continuity_window: int
    dot_continuity_px: float
    noise_stride: int
    k_sigma: float
    rel_threshold: float
    abs_threshold: float
    min_range_m: float
    max_range_m: float
    band_pad_px: float
    peak_window_px: float
    local_rel: float
    gate_px: float
    max_offset_px: float
    min_rel_weight: float
    min_rel_contrast: float
    bayer_min_rel_contrast: float
    min_radius_px: float
    min_dot_weight: float
    ref_range_m: float
    ransac_trials: int
    ransac_threshold_px: float
    ransac_seed: int
    min_dots: int
    gap_max_mm: float

    def __post_init__(self):
        w = "detector 'ring'"
        self.check_sector_fields(w)
        if self.channel not in ("red", "gray", "max"):
            raise ConfigError(w, "channel", self.channel, "red, gray or max")
        if self.bayer_pattern not in ("RGGB", "BGGR", "GRBG", "GBRG"):
            raise ConfigError(w, "bayer_pattern", self.bayer_pattern, "RGGB, BGGR, GRBG or GBRG")
        for f in ("bayer_fit", "bayer_raw", "deblend"):
            if not isinstance(getattr(self, f), bool):
                raise ConfigError(w, f, getattr(self, f), "true or false")
        if not (isinstance(self.spot_sigma_px, (int, float)) and not isinstance(self.spot_sigma_px, bool)
                and np.isfinite(self.spot_sigma_px) and 0.1 <= self.spot_sigma_px <= 10):
            raise ConfigError(w, "spot_sigma_px", self.spot_sigma_px, "a dot image sigma of 0.1 to 10 px")
        if not (isinstance(self.dot_candidates, int) and self.dot_candidates >= 1):
            raise ConfigError(w, "dot_candidates", self.dot_candidates, "an integer >= 1")
        if not (0 <= self.dot_strong_rel <= 1):
            raise ConfigError(w, "dot_strong_rel", self.dot_strong_rel, "a fraction in [0, 1]")
        if not (isinstance(self.dot_continuity_window, int) and self.dot_continuity_window >= 3):
            raise ConfigError(w, "dot_continuity_window", self.dot_continuity_window, "an integer >= 3 (emitters)")
        if not self.dot_continuity_px > 0:
            raise ConfigError(w, "dot_continuity_px", self.dot_continuity_px, "a tolerance > 0 px")
        if self.noise_stride < 1:
            raise ConfigError(w, "noise_stride", self.noise_stride, "an integer >= 1")
        if not (0 <= self.min_range_m < self.max_range_m):
            raise ConfigError(w, "max_range_m", self.max_range_m, f"a range > min_range_m = {self.min_range_m} >= 0")
        if self.peak_window_px <= 0:
            raise ConfigError(w, "peak_window_px", self.peak_window_px, "a window > 0 px")
        if not (0 <= self.local_rel < 1):
            raise ConfigError(w, "local_rel", self.local_rel, "a fraction in [0, 1)")
        if self.min_dots < 3:
            raise ConfigError(w, "min_dots", self.min_dots, "at least 3 (a circle needs 3 points)")


# --------------------------------------------------------------------------- geometry helpers


def circle_through(p1, p2, p3):
    """Circumcentres (m, 2) and radii (m,) of triangles given as (m, 2) arrays (NaN if degenerate)."""
    ax, ay = p1[:, 0], p1[:, 1]
    bx, by = p2[:, 0], p2[:, 1]
    cx, cy = p3[:, 0], p3[:, 1]
    d = 2 * (ax * (by - cy) + bx * (cy - ay) + cx * (ay - by))
    with np.errstate(divide="ignore", invalid="ignore"):
        a2, b2, c2 = ax * ax + ay * ay, bx * bx + by * by, cx * cx + cy * cy
        ux = (a2 * (by - cy) + b2 * (cy - ay) + c2 * (ay - by)) / d
        uy = (a2 * (cx - bx) + b2 * (ax - cx) + c2 * (bx - ax)) / d
    return np.stack([ux, uy], 1), np.hypot(ax - ux, ay - uy)


def kasa_circle(pts):
    """Algebraic (Kasa) circle fit: centre (2,), radius."""
    x, y = pts[:, 0], pts[:, 1]
    mx, my = x.mean(), y.mean()
    u, v = x - mx, y - my
    suu, svv, suv = float(u @ u), float(v @ v), float(u @ v)
    z = u * u + v * v
    b0, b1 = 0.5 * float(u @ z), 0.5 * float(v @ z)
    det = suu * svv - suv * suv  # the 2 x 2 normal equations by Cramer's rule
    c = np.array([(b0 * svv - b1 * suv) / det, (suu * b1 - suv * b0) / det])
    r = np.sqrt(c @ c + (suu + svv) / len(x))
    return c + (mx, my), float(r)


def refine_circle(pts, c, r, iters: int = 3):
    """Gauss-Newton geometric circle fit from (c, r); returns centre, radius, rms residual."""
    cx, cy, r = float(c[0]), float(c[1]), float(r)
    P = pts.T  # (2, m)
    m = P.shape[1]
    for _ in range(iters):
        d = P - np.array([[cx], [cy]])
        d0, d1 = d
        rho = np.sqrt(d0 * d0 + d1 * d1)  # (= einsum("ij,ij->j", d, d): 0 + d0^2 + d1^2)
        rho = np.where(rho > 0, rho, 1e-12)
        res = rho - r
        # J = -(dx / rho, dy / rho, 1): the 3 x 3 normal equations J^T J step = -J^T res
        u = d / rho
        (a11, a12), (_, a22) = (u @ u.T).tolist()
        a13, a23 = u.sum(1).tolist()
        b1, b2 = (u @ res).tolist()
        b3, a33 = float(res.sum()), float(m)
        c11, c12, c13 = a22 * a33 - a23 * a23, a13 * a23 - a12 * a33, a12 * a23 - a13 * a22
        det = a11 * c11 + a12 * c12 + a13 * c13
        c22, c23, c33 = a11 * a33 - a13 * a13, a12 * a13 - a11 * a23, a11 * a22 - a12 * a12
        s0 = (c11 * b1 + c12 * b2 + c13 * b3) / det
        s1 = (c12 * b1 + c22 * b2 + c23 * b3) / det
        s2 = (c13 * b1 + c23 * b2 + c33 * b3) / det
        cx, cy, r = cx + s0, cy + s1, r + s2
        if max(abs(s0), abs(s1), abs(s2)) < 1e-7:
            break
    d0, d1 = P[0] - cx, P[1] - cy
    res = np.sqrt(d0 * d0 + d1 * d1) - r
    return np.array([cx, cy]), float(r), float(np.sqrt((res * res).sum() / m))


@functools.lru_cache(maxsize=64)
def _triplets(m: int, trials: int, seed: int):
    """RANSAC's triplets of angle-sorted indices for ``m`` points (a pure function of its
    arguments, cached: creating the generator costs more than the draw)."""
    rng = np.random.default_rng(seed)
    i = rng.integers(0, m, trials)
    j = i + rng.integers(max(1, m // 6), max(2, m // 2), trials)
    k = j + rng.integers(max(1, m // 6), max(2, m // 2), trials)
    out = (i % m, j % m, k % m)
    for a in out:
        a.flags.writeable = False
    return out


def fit_circle_ransac(pts: np.ndarray, order: np.ndarray, trials: int, thr: float, seed: int):
    """Robust circle: RANSAC over triplets spread around the ring, then geometric refinement.

    ``pts`` (m, 2), ``order`` the indices sorting them by angle. Returns centre (2,), radius,
    inlier mask (m,), rms of the inliers.
    """
    m = len(pts)
    i, j, k = _triplets(m, trials, seed)
    # (circle_through's arithmetic on contiguous coordinate arrays: the same values, without
    # numpy's buffered iteration over strided columns; the three corners stacked as rows (a, b, c),
    # each sum added in circle_through's order)
    x, y = np.ascontiguousarray(pts[:, 0]), np.ascontiguousarray(pts[:, 1])
    ijk = order.take(np.concatenate([i, j, k]))
    X, Y = x.take(ijk).reshape(3, -1), y.take(ijk).reshape(3, -1)
    Yd = Y[[1, 2, 0]] - Y[[2, 0, 1]]  # (by - cy, cy - ay, ay - by)
    Xd = X[[2, 0, 1]] - X[[1, 2, 0]]  # (cx - bx, ax - cx, bx - ax)
    p = X * Yd
    d = 2 * (p[0] + p[1] + p[2])
    S = X * X + Y * Y  # (a2, b2, c2)
    qy, qx = S * Yd, S * Xd
    with np.errstate(divide="ignore", invalid="ignore"):
        ux = (qy[0] + qy[1] + qy[2]) / d
        uy = (qx[0] + qx[1] + qx[2]) / d
    rad = np.hypot(X[0] - ux, Y[0] - uy)
    good = np.isfinite(rad)
    if not good.all():
        ux, uy, rad = ux[good], uy[good], rad[good]
    if len(rad) == 0:
        return None
    dx, dy = x[None, :] - ux[:, None], y[None, :] - uy[:, None]
    dist = np.abs(np.sqrt(dx * dx + dy * dy) - rad[:, None])
    score = np.count_nonzero(dist < thr, axis=1)
    best = int(np.argmax(score))
    inl = dist[best] < thr
    c, r = kasa_circle(pts[inl])
    # the minimal-sample circle is noisy: alternate inlier selection and refinement until stable
    fitted = None
    for _ in range(4):
        new = np.abs(np.hypot(x - c[0], y - c[1]) - r) < thr
        if np.count_nonzero(new) < 3:
            break
        c, r, rms = refine_circle(pts[new], c, r)
        if (new == inl).all():
            fitted = rms  # refined on the final inlier set already
            break
        inl = new
    if fitted is None:
        c, r, rms = refine_circle(pts[inl], c, r)
    return c, r, inl, rms


def closest_points(C, d, o, l):
    """Closest approach of rays ``C + s d`` (d (m, 3)) and ``o + t l`` (o, l (m, 3), unit).

    Returns ``s``, ``t``, the point on the second ray (m, 3) and the gap (m,).
    """
    w0 = C - o
    b = np.einsum("ij,ij->i", d, l)
    dd = np.einsum("ij,ij->i", d, w0)
    e = np.einsum("ij,ij->i", l, w0)
    den = 1.0 - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s = (b * e - dd) / den
        t = (e - b * dd) / den
    P2 = o + t[:, None] * l
    P1 = C + s[:, None] * d
    return s, t, P2, np.linalg.norm(P2 - P1, axis=1)


def _runs(lo: np.ndarray, hi: np.ndarray):
    """:func:`_slices` where ``hi >= lo`` everywhere, and the slices' lengths."""
    ln = hi - lo
    cs = np.cumsum(ln)
    tot = int(cs[-1]) if len(cs) else 0
    return np.repeat(lo - cs + ln, ln) + np.arange(tot), ln


def _slices(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Concatenated ``arange(lo[i], hi[i])`` for all i (empty where hi <= lo)."""
    ln = np.maximum(hi - lo, 0)
    tot = int(ln.sum())
    if tot == 0:
        return np.zeros(0, np.intp)
    return np.repeat(lo - np.cumsum(ln) + ln, ln) + np.arange(tot)


class _Geometry:
    """Everything about the camera and ring that does not change from frame to frame.

    Besides the camera model it holds the **search band** of every emitter: the pixels where its
    dot can appear at all. A dot lies on the image of its laser ray; for a range ``t`` in
    ``[min_range_m, max_range_m]`` that is a segment of the radial line through the projected axis
    at the emitter's image angle. Pixels within ``gate_px`` of the line (and nearer to it than to any
    other emitter's line) and within ``band_pad_px`` of the segment's radial extent form the band;
    they are stored sorted by emitter and by radius, so that a frame only gathers them.
    """

    LUT_PER_DEG = 20

    def __init__(self, K, dist, T, ring, width, height, cfg):
        self.K, self.dist, self.T, self.ring = K, dist, T, ring
        self.width, self.height = int(width), int(height)
        self.Kinv = np.linalg.inv(K)
        self.R, self.C = T[:3, :3], T[:3, 3]
        self.has_dist = bool(np.any(dist != 0))
        self.o, self.l = ring.origins(), ring.directions()
        # projected axis: the vanishing point of robot +x (the image of the axis for a camera on it)
        vp = K @ (self.R.T @ np.array([1.0, 0.0, 0.0]))
        if vp[2] > 1e-9:
            self.centre = vp[:2] / vp[2]
        else:
            self.centre = K[:2, 2].copy()
        uv = self.project(self.o + cfg.ref_range_m * self.l)
        dv = uv - self.centre
        self.theta = np.arctan2(-dv[:, 1], dv[:, 0])  # image angle of each emitter's epipolar line
        n = ring.n
        self.n = n
        # the ring's beam angles and tilt (RingHead is frozen; its properties recompute them)
        self.phi = ring.phi
        self.phi.flags.writeable = False
        self.alpha = ring.alpha
        # several cone angles: their dots lie on separate image circles, and may crowd (deblend)
        self.multi_cone = bool(np.ndim(ring.alpha) > 0 and np.ptp(ring.alpha) > 0)
        self.phi_order = np.argsort(self.phi)
        # nearest emitter line for every image angle (a look-up table, any n)
        size = 360 * self.LUT_PER_DEG
        grid = np.deg2rad((np.arange(size) + 0.5) / self.LUT_PER_DEG)
        th = np.mod(self.theta, 2 * np.pi)
        o = np.argsort(th)
        ths = th[o]
        k = np.searchsorted(ths, grid) % n
        cand = np.stack([o[k], o[(k - 1) % n]], 1)
        dd = np.abs(np.angle(np.exp(1j * (grid[:, None] - self.theta[cand]))))
        self.lut = cand[np.arange(size), np.argmin(dd, axis=1)].astype(np.int32)
        # the epipolar segment of each beam: radial extent of the images of t = min/max range
        tmin, tmax = max(cfg.min_range_m, 0.0), cfg.max_range_m
        ends = []
        for t in (tmin, tmax):
            P = self.o + t * self.l
            Xc = (P - self.C) @ self.R
            rho = np.full(n, np.inf if t == tmax else 0.0)
            front = Xc[:, 2] > 1e-9
            if front.any():
                q = self.project(P[front])
                rho[front] = np.hypot(*(q - self.centre).T)
            ends.append(rho)
        lo, hi = np.minimum(*ends), np.maximum(*ends)
        pad = cfg.band_pad_px
        self.rho_lo = np.maximum(lo - pad, cfg.min_radius_px)
        self.rho_hi = hi + pad
        # region of interest: the bounding box of all bands
        R = float(np.max(np.where(np.isfinite(self.rho_hi), self.rho_hi, np.hypot(width, height))))
        cx, cy = self.centre
        x0, y0 = int(max(0, np.floor(cx - R - 1))), int(max(0, np.floor(cy - R - 1)))
        x1, y1 = int(min(width, np.ceil(cx + R + 2))), int(min(height, np.ceil(cy + R + 2)))
        if x1 <= x0 or y1 <= y0:
            x0, y0, x1, y1 = 0, 0, 1, 1
        self.roi = (x0, y0, x1, y1)
        ys, xs = np.mgrid[y0:y1, x0:x1]
        xs, ys = xs.ravel(), ys.ravel()
        dx, dy = xs - cx, ys - cy
        tha = np.arctan2(-dy, dx)
        r = np.hypot(dx, dy)
        li = (np.mod(np.rad2deg(tha), 360.0) * self.LUT_PER_DEG).astype(np.int32) % size
        e = self.lut[li]
        dth = np.mod(tha - self.theta[e] + np.pi, 2 * np.pi) - np.pi
        keep = (np.abs(dth) * r <= cfg.gate_px) & (r >= self.rho_lo[e]) & (r <= self.rho_hi[e])
        flat = np.flatnonzero(keep)
        e, r = e[flat], r[flat]
        order = np.lexsort((r, e))
        flat, e, r = flat[order], e[order], r[order]
        self.band_index = flat.astype(np.intp)  # flat index into the ROI
        self.band_emitter = e.astype(np.intp)
        self.band_rho = r.astype(np.float32)
        # one sorted key per band pixel (emitter-major, radius within): a radial window around any
        # point of an emitter's segment is a contiguous slice found by searchsorted
        self.key_scale = float(np.ceil(r.max()) + 64.0) if len(r) else 1.0
        self.band_key = e * self.key_scale + r
        self.band_x = xs[flat].astype(float)
        self.band_y = ys[flat].astype(float)
        self.band_count = np.bincount(e, minlength=n)
        self.band_emitters = np.flatnonzero(self.band_count)  # emitters with a band in the image
        self.band_starts = np.searchsorted(e, self.band_emitters)
        self.band_end = np.searchsorted(e, self.band_emitters, side="right")
        self.band_emitters3 = np.tile(self.band_emitters, 3)

    def strided(self, step: int):
        """Every ``step``-th band pixel's emitter and radius (cached): the noise sample."""
        c = self.__dict__.setdefault("_strided", {})
        if step not in c:
            c[step] = (self.band_emitter[::step].copy(), self.band_rho[::step].copy())
        return c[step]

    def strided_index(self, step: int) -> np.ndarray:
        """Every ``step``-th band pixel's index into the ROI (cached)."""
        c = self.__dict__.setdefault("_strided_index", {})
        if step not in c:
            c[step] = self.band_index[::step].copy()
        return c[step]

    def in_image(self, t: float, margin_px: float = 1.0) -> np.ndarray:
        """(n,) bool: whether each emitter's dot at range ``t`` along its laser ray is in the image
        (in front of the camera, ``margin_px`` inside the borders)."""
        P = self.o + float(t) * self.l
        front = (P - self.C) @ self.R[:, 2] > 1e-9
        ok = np.zeros(len(P), bool)
        if front.any():
            q = self.project(P[front])
            ok[front] = ((q[:, 0] >= margin_px) & (q[:, 0] <= self.width - 1 - margin_px)
                         & (q[:, 1] >= margin_px) & (q[:, 1] <= self.height - 1 - margin_px))
        return ok

    def project(self, P):
        """Raw (distorted) pixel coordinates of robot-frame points (m, 3) in front of the camera."""
        Xc = (P - self.C) @ self.R
        if self.has_dist:
            img, _ = cv2.projectPoints(Xc.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), self.K, self.dist)
            return img.reshape(-1, 2)
        uv = Xc @ self.K.T
        return uv[:, :2] / uv[:, 2:3]

    def camera_rays(self, uv_undist):
        h = np.concatenate([uv_undist, np.ones((len(uv_undist), 1))], 1) @ self.Kinv.T
        d = h @ self.R.T
        return d / np.linalg.norm(d, axis=1, keepdims=True)


class RingDetector(Detector):
    name = "ring"
    Config = RingConfig

    def __init__(self, **params):
        super().__init__(**params)
        self._floor = self.config
        self._geo_cache = {}

    # -- geometry cache ------------------------------------------------------------------------
    _GEO_FIELDS = ("ref_range_m", "min_range_m", "max_range_m", "band_pad_px", "gate_px", "min_radius_px")

    def _geometry(self, g: dict) -> _Geometry:
        cfg = self.config
        key = (g["K"].tobytes(), g["dist"].tobytes(), g["T"].tobytes(), id(g["ring"]), g["width"], g["height"],
               tuple(getattr(cfg, f) for f in self._GEO_FIELDS))
        geo = self._geo_cache.get(key)
        if geo is None:
            if len(self._geo_cache) > 16:
                self._geo_cache.clear()
            geo = _Geometry(g["K"], g["dist"], g["T"], g["ring"], g["width"], g["height"], cfg)
            self._geo_cache[key] = geo
        return geo

    # -- step 1-4: dots ------------------------------------------------------------------------
    def centroids(self, image: np.ndarray, geo: _Geometry, bayer: bool | str = False):
        """Per-emitter sub-pixel centroids (n, 2) in raw pixels, found mask (n,), weights, stats.

        ``bayer``: the image was demosaiced from a colour mosaic (True: ``bayer_pattern``; or the
        pattern's name). With ``bayer_raw`` and the red channel, the pre-filter is the matched
        filter on the red sites alone (:func:`pipescan.detect.dots.bayer_matched_filter`): a
        dot's filtered peak then does not depend on where it sits on the mosaic, and its centroid
        comes from measured samples only. Otherwise the pre-filter is widened to at least
        ``bayer_blur_sigma_px``. Each dot is chosen among the local maxima of its band by first
        hit along the laser ray and continuity around the ring (:mod:`pipescan.detect.dots`).
        """
        from . import dots as D

        cfg = self.config
        x0, y0, x1, y1 = geo.roi
        n = geo.n
        stats = {}
        def empty():
            return np.full((n, 2), np.nan), np.zeros(n, bool), np.zeros(n), stats

        if len(geo.band_index) == 0:
            stats.update(background=np.nan, noise=np.nan, threshold=np.inf, peak=-np.inf)
            return empty()
        pattern = (bayer if isinstance(bayer, str) else cfg.bayer_pattern) if bayer else None
        raw = bool(pattern) and cfg.bayer_raw and cfg.channel == "red" and image.ndim == 3 and cfg.blur_sigma_px > 0
        if raw:
            g = as_gray_float(image[y0:y1, x0:x1], cfg.channel, "camera frame")
            ck = ("bayer", pattern, g.shape, cfg.blur_sigma_px)
            cache = geo.__dict__.setdefault("_dots_bayer", {})
            if ck not in cache:
                M = D.red_site_mask(g.shape, pattern, x0, y0)
                cache.clear()
                cache[ck] = (M, D.bayer_denominator(M, cfg.blur_sigma_px), np.flatnonzero(M.ravel()[geo.band_index] > 0))
            M, den, red_band = cache[ck]
            # background of the measured red samples (black level + glow), then the matched filter
            sb = np.ascontiguousarray(g).ravel()[geo.band_index[red_band[:: cfg.noise_stride]]]
            b = D.bayer_matched_filter(g - float(np.median(sb)), M, cfg.blur_sigma_px, den)
            pre_sigma = cfg.blur_sigma_px
        else:
            sigma = max(cfg.blur_sigma_px, cfg.bayer_blur_sigma_px) if bayer else cfg.blur_sigma_px
            if image.ndim == 2 or cfg.channel == "red":
                # (as_gray_float's values: a contiguous copy of the channel first, then the cast,
                # which is a vectorised loop on contiguous input)
                g = np.ascontiguousarray(image[y0:y1, x0:x1] if image.ndim == 2 else image[y0:y1, x0:x1, 0]).astype(np.float32, copy=False)
            else:
                g = as_gray_float(image[y0:y1, x0:x1], cfg.channel, "camera frame")
            b = cv2.GaussianBlur(g, (0, 0), sigma) if sigma > 0 else g
            pre_sigma = sigma
        # the band: every pixel where some dot can be, grouped by emitter, sorted by radius
        # (np.take with mode "wrap" (the indices are in range) is the cheapest gather)
        # (the band's values are never gathered whole: each step gathers what it needs from the
        # image, through the band's index)
        flat = np.ascontiguousarray(b).ravel()
        bi = geo.band_index
        rho = geo.band_rho
        ne, st, en = geo.band_emitters, geo.band_starts, geo.band_end
        w = cfg.peak_window_px
        step = cfg.noise_stride * cfg.noise_stride
        # candidates: local maxima of each band's radial profile above a first threshold (dots are
        # a few % of the band, so its median and MAD are the background and noise)
        sub0 = flat.take(geo.strided_index(step), mode="wrap")  # (= v[::step], v the band's values)
        bg0 = _median(sub0)
        thr0 = bg0 + max(cfg.k_sigma * 1.4826 * _median(np.abs(sub0 - bg0)), cfg.abs_threshold)
        R, A = D.candidates(None, geo, thr0, cfg.dot_candidates, w, flat=flat)
        rc, ac = D.choose(R, A, geo, bg0, cfg.dot_strong_rel, cfg.dot_continuity_window, cfg.dot_continuity_px)
        pk = ac.astype(np.float32)
        has = np.isfinite(rc)
        # the centre of the plateau around the chosen maximum (a saturated dot is flat-topped)
        rcf = np.where(has, rc, -1e9)
        # (only the band within ~w of each chosen maximum can qualify: contiguous slices, with a
        # margin, then the exact test)
        hn = ne[has[ne]]
        b0 = hn * geo.key_scale + rc[hn]
        lo_hi = np.searchsorted(geo.band_key, np.concatenate([b0 - (w + 0.01), b0 + (w + 0.01)]))
        near, ln_near = _runs(lo_hi[: len(hn)], lo_hi[len(hn):])
        en_ = np.repeat(hn, ln_near)  # the emitter of each (= e[near])
        rn = rho.take(near, mode="wrap")
        at = (flat.take(bi.take(near, mode="wrap"), mode="wrap") >= pk.take(en_, mode="wrap")) & (np.abs(rn - rcf.take(en_, mode="wrap")) <= w)
        e_at = en_[at]
        cnt_at = np.bincount(e_at, minlength=n)
        rpn = np.where(cnt_at > 0, np.bincount(e_at, rn[at], minlength=n) / np.maximum(cnt_at, 1), np.where(has, rc, 0.0))
        rp = rpn[ne]
        # the window |rho - rp| <= w and the local-background ring w < |rho - rp| <= 2w of each
        # emitter are contiguous slices of the band (sorted by emitter, then radius)
        base = ne * geo.key_scale + rp
        # (one search: side "right" of x is side "left" of the next double above x)
        q = np.concatenate([base - 2 * w, base - w, np.nextafter(base + w, np.inf), np.nextafter(base + 2 * w, np.inf)])
        c0, c1, c2, c3 = np.minimum(np.maximum(np.searchsorted(geo.band_key, q).reshape(4, -1), st), en)  # (np.clip's values)
        # one pass over the slices: the ring below, the ring above (together the local-background
        # ring, in the order bincount sums them), then the window
        sl, ln_sl = _runs(np.concatenate([c0, c2, c1]), np.concatenate([c1, c3, c2]))
        e_sl = np.repeat(geo.band_emitters3, ln_sl)
        v_sl = flat.take(bi.take(sl, mode="wrap"), mode="wrap")
        n_ring = int(ln_sl[: 2 * len(ne)].sum())
        # background and noise: median and MAD of the band away from every candidate dot
        step = cfg.noise_stride * cfg.noise_stride
        rpf = np.zeros(n, np.float32)
        rpf[ne] = rp
        es_, rs_ = geo.strided(step)
        sub = sub0[np.abs(rs_ - rpf[es_]) > 2 * w]
        if len(sub) < 16:
            sub = sub0
        bg = _median(sub)
        noise = 1.4826 * _median(np.abs(sub - bg))
        peak = float(pk.max())  # of the chosen dots, not of the speckle elsewhere in the bands
        thr = bg + max(cfg.k_sigma * noise, cfg.rel_threshold * (peak - bg), cfg.abs_threshold)
        stats.update(background=bg, noise=noise, threshold=thr, peak=peak)
        if peak <= thr:
            return empty()
        # local background: the band just outside the window. Where it is above the threshold
        # (interreflection glow) the dot is the part ``local_rel`` of the way from it to the peak
        er = e_sl[:n_ring]
        cnt = np.bincount(er, minlength=n)
        lb = np.where(cnt > 0, np.bincount(er, v_sl[:n_ring], minlength=n) / np.maximum(cnt, 1), bg)
        T = np.where(lb > thr, lb + cfg.local_rel * (pk - lb), thr).astype(np.float32)
        T[~has] = np.inf  # no candidate: nothing to weigh
        ew = e_sl[n_ring:]
        wt = v_sl[n_ring:] - T.take(ew, mode="wrap")
        pos = wt > 0
        es, ws, sel = ew[pos], wt[pos].astype(float), sl[n_ring:][pos]
        S = np.bincount(es, ws, minlength=n)
        Sx = np.bincount(es, ws * geo.band_x.take(sel, mode="wrap"), minlength=n)
        Sy = np.bincount(es, ws * geo.band_y.take(sel, mode="wrap"), minlength=n)
        found = (pk > thr) & (S > cfg.min_dot_weight * max(thr - bg, 1e-12))
        fi = np.flatnonzero(found)  # S > 0 there
        Sf = S[fi]
        ux, uy = Sx[fi] / Sf, Sy[fi] / Sf
        uv = np.full((n, 2), np.nan)
        uv[fi, 0] = ux
        uv[fi, 1] = uy
        # a real dot is centred on its epipolar line; the tails of a neighbour's spot in the wedge
        # of a missing dot are not
        dcx, dcy = ux - geo.centre[0], uy - geo.centre[1]
        off = np.abs(np.mod(np.arctan2(-dcy, dcx) - geo.theta[fi] + np.pi, 2 * np.pi) - np.pi) * np.hypot(dcx, dcy)
        found[fi[~(off <= cfg.max_offset_px)]] = False
        # the symmetric tails of two neighbours are centred but faint next to a real dot
        if found.any():
            found &= S >= cfg.min_rel_weight * _median(S[found])
        # a dot stands out of its local background (interreflection glow, the light tracer's
        # speckle in it) as much as the typical dot does
        # (on a demosaiced Bayer frame a dot's peak depends on the site it falls on: on a blue site
        # it is 30-50 % of one on a red site (a green site in between), so the floor is bayer_min_rel_contrast)
        mrc = cfg.bayer_min_rel_contrast if bayer and not raw else cfg.min_rel_contrast
        if found.any() and mrc > 0:
            con = pk - lb
            found &= con >= mrc * _median(con[found])
        uv[~found] = np.nan
        stats["n_deblended"] = 0
        if cfg.deblend and geo.multi_cone and found.sum() > 1:
            # crowded dots (a neighbour of another cone within the window plus three spot widths)
            # share each window pixel by their spot models: no pull toward each other (dots.share_crowded)
            # (the spot's variance: the dot image, the pre-filter, and on a demosaiced frame the
            # bilinear interpolation between red sites 2 px apart, a tent of variance 2/3 px^2)
            s_spot = float(np.sqrt(cfg.spot_sigma_px ** 2 + pre_sigma ** 2 + (2 / 3 if bayer and not raw else 0.0)))
            uv, stats["n_deblended"] = D.share_crowded(uv, pk - bg, es, geo.band_x.take(sel, mode="wrap"), geo.band_y.take(sel, mode="wrap"),
                                                       ws, s_spot, w + 3 * s_spot, cone=geo.alpha)
        if pattern and cfg.bayer_fit and cfg.channel == "red" and image.ndim == 3 and found.any():
            # the red sites undersample a dot: fit its known shape to them (dots.fit_spots_on_sites)
            red = image[y0:y1, x0:x1, 0]  # (a view: the fit reads ~49 samples a dot)
            sat = 0.98 * np.iinfo(red.dtype).max if np.issubdtype(red.dtype, np.integer) else np.inf
            mk = ("fit_mask", pattern, red.shape, x0, y0)
            M = geo.__dict__.get("_dots_fit_mask")
            if M is None or M[0] != mk:
                M = geo.__dict__["_dots_fit_mask"] = (mk, D.red_site_mask(red.shape, pattern, x0, y0))
            fi = np.flatnonzero(found)
            fit, _ok = D.fit_spots_on_sites(red, M[1], uv[fi] - (x0, y0), cfg.spot_sigma_px, saturation=sat)
            uv[fi] = fit + (x0, y0)
        return uv, found, S, stats

    # -- the whole frame -------------------------------------------------------------------------
    def measure(self, frame) -> dict:
        """All intermediate results for one frame (centroids, circle, ellipse, wall points, ranges)."""
        g = validate_camera_frame(frame)
        geo = self._geometry(g)
        cfg = self.config
        sensor = frame.meta.get("sensor") or {}
        uv, found, _weight, stats = self.centroids(g["image"], geo, bayer=bool(sensor.get("bayer")))
        out = {"uv": uv, "found": found, "stats": stats, "geometry": geo}
        idx = np.flatnonzero(found)
        out["n_dots"] = len(idx)
        if len(idx) < cfg.min_dots:
            return out
        pts = uv[idx]
        if geo.has_dist:
            pts = cv2.undistortPoints(pts.reshape(-1, 1, 2), geo.K, geo.dist, P=geo.K).reshape(-1, 2)
        uvu = np.full_like(uv, np.nan)
        uvu[idx] = pts
        out["uv_undistorted"] = uvu
        # image circle (what the study's Hough step measured), on undistorted pixels
        ang_order = np.argsort(geo.theta[idx])
        fit = fit_circle_ransac(pts, ang_order, cfg.ransac_trials, cfg.ransac_threshold_px, cfg.ransac_seed)
        if fit is not None:
            c, r, inl, rms = fit
            out["circle"] = {"centre_px": c, "radius_px": r, "inliers": int(inl.sum()), "rms_px": rms}
            if inl.sum() >= 5:
                (ex, ey), (ea, eb), ang = cv2.fitEllipseDirect(pts[inl].astype(np.float32))
                out["ellipse"] = {"centre_px": (ex, ey), "axes_px": (ea, eb), "angle_deg": ang}
        # triangulation
        d = geo.camera_rays(pts)
        s, t, P, gap = closest_points(geo.C, d, geo.o[idx], geo.l[idx])
        ok = (gap <= cfg.gap_max_mm * 1e-3) & (t > 0) & (s > 0) & np.isfinite(t)
        n = geo.n
        rng = np.full(n, np.nan)
        wall = np.full((n, 3), np.nan)
        gaps = np.full(n, np.nan)
        rng[idx[ok]] = t[ok]
        wall[idx[ok]] = P[ok]
        gaps[idx] = gap
        out.update(range_m=rng, wall_points=wall, gap_m=gaps)
        return out

    def _codes(self, m) -> np.ndarray:
        """Per-dot input codes: a triangulated dot is VALID; a dot not found is MISSING (light that
        went through an opening), unless where the wall would put it lies outside the image: then
        it says nothing (IGNORE). A camera close behind the ring with a narrow field of view, or a
        tilted one, does not see every dot, and those are not openings."""
        t = m["range_m"]
        found = np.isfinite(t)
        code = np.where(found, VALID, MISSING).astype(np.int8)
        if found.any() and not found.all():
            unseen = ~m["geometry"].in_image(_median(t[found]))  # (np.median's value)
            code[~found & unseen] = IGNORE
        return code

    def detect(self, frame, axis=None):
        """The :class:`Detection` of one camera frame. ``axis``: a pipe axis held from earlier
        frames (:func:`pipescan.detect.sectors.held_axis`), judged against instead of a fit."""
        m = self.measure(frame)
        cfg = self.config
        geo = m["geometry"]
        ring = geo.ring
        if m["n_dots"] < cfg.min_dots:
            det = unknown(f"only {m['n_dots']} dots found (min_dots = {cfg.min_dots})", method=self.name, n_dots=m["n_dots"], **m["stats"])
            self.say("Decision Making Required")
            return det
        code = self._codes(m)
        W = m["wall_points"]
        res = analyse(geo.phi, m["range_m"], code, ring.radius_m, geo.alpha, cfg, cfg.nominal_diameter_mm, order=geo.phi_order,
                      points=W if cfg.pose_fit else None, axis=axis)
        extra = {"method": self.name, "n_dots": m["n_dots"], "circle": m.get("circle"), "ellipse": m.get("ellipse"), "range_m": m["range_m"], **m["stats"]}
        if "beam_class" in res:
            okm = res["beam_class"] == OK
            if not res.get("reference", "").startswith("pose") and okm.sum() >= 3:
                # on the robot axis: 2 x the mean radial distance of the straight-wall points
                # (with a pose fit the diameter is the fitted cylinder's)
                rad = np.hypot(W[okm, 1], W[okm, 2])
                res["diameter_mm"] = 2e3 * float(rad.mean())
            extra["profile"] = self.profile(W, res, cfg)
        det = to_detection(res, **extra)
        self.say(f"{det.label} sides={det.sides} D={det.diameter_mm} mm conf={det.confidence:.2f}")
        return det

    @staticmethod
    def profile(W: np.ndarray, res: dict, cfg) -> dict | None:
        """Ellipse fit to the wall points on the ring plane: Dmax, Dmin (mm), ovality, dent depth.

        With a fitted pipe pose (``res['pose']``) each point is first taken relative to the fitted
        axis at its own station (``P - (q + a x / a_x)``), so a decentred or tilted robot does not
        read as an oval or dented bore; ``centre_mm`` is then relative to the fitted axis."""
        v = np.isfinite(W[:, 0]) & (res["beam_class"] != 1)
        if v.sum() < 6:
            return None
        pose = res.get("pose")
        Wv = W[v]
        if pose is not None and pose.get("ok") and res.get("reference", "").startswith("pose"):
            q, a = pose["point_m"], pose["direction"]
            Wv = Wv - (q + np.outer(Wv[:, 0] / a[0], a))
        yz = (Wv[:, 1:] * 1e3).astype(np.float32)
        (cy, cz), (a, b), _ang = cv2.fitEllipseDirect(yz)
        dmax, dmin = max(a, b), min(a, b)
        dnom = cfg.nominal_diameter_mm or res["diameter_mm"]
        rad = np.hypot(yz[:, 0], yz[:, 1])
        r_ref = res["diameter_mm"] / 2
        return {
            "dmax_mm": float(dmax),
            "dmin_mm": float(dmin),
            "ovality": float((dmax - dmin) / dnom),
            "centre_mm": (float(cy), float(cz)),
            "dent_depth_mm": float(max(0.0, r_ref - rad.min())),
        }

    def calibrate(self, frames) -> None:
        """Nominal diameter and thresholds from camera frames of a straight pipe."""
        frames = list(frames)
        if not frames:
            raise ConfigError("ring calibrate", "frames", [], "at least one straight-pipe CameraFrame")
        self.config = self._floor
        D, res = [], []
        for fr in frames:
            m = self.measure(fr)
            if m["n_dots"] < self.config.min_dots:
                raise ConfigError("ring calibrate", "frames", f"{m['n_dots']} dots", "straight-pipe frames with visible dots")
            ring = m["geometry"].ring
            code = self._codes(m)
            r = analyse(ring.phi, m["range_m"], code, ring.radius_m, ring.alpha, self.config, None,
                        points=m["wall_points"] if self.config.pose_fit else None)
            if r["diameter_mm"] is None or "residual_mm" not in r:
                raise ConfigError("ring calibrate", "frames", f"{r.get('label')}, {r.get('reason')}", "straight-pipe frames")
            D.append(r["diameter_mm"])
            res.append(r["residual_mm"])
        # The ring keeps its preset diameter-change threshold: its diameter comes from many dots at once.
        self.config, sigma = calibrated(self._floor, D, res, len(frames), diameter_change=False)
        self.calibration = {"sigma_mm": sigma, "diameter_mm": float(np.median(D)), "n_frames": len(frames)}


from . import register

register("ring")(RingDetector)
