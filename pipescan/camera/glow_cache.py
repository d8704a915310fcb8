"""Glow cache for the split estimator: the diffuse walls' multi-bounce glow, computed once per block of pixels.

Why
---
With the split estimator (:mod:`.direct`) the dots and the light of one bounce off the lit spots
(depth 3) are nearly exact, but each pixel still samples the glow of the longer paths (depths
4 .. ``max_depth``) with one camera path. On a diffuse wall that one direction decides whether the
path meets the bright band of lit wall around the ring or the dim wall elsewhere, so the glow's
per-pixel noise stays near its own size (Lambertian white, 320 x 240: depths 4-8 each 1.2-1.5x the
sensor's noise in the background, 5x summed; docs/camera.md). The light that a diffuse lobe sends
to the camera after that bounce is the wall's irradiance from the glow, a smooth function of the
surface point (the kernel ``cos cos / r^2`` between two points of a cylinder's wall is bounded). So
it is computed where it is cheap to make precise and read everywhere else: Ward's irradiance cache
(Ward, Rubinstein and Clear, "A ray tracing solution for diffuse interreflection", SIGGRAPH 1988,
doi:10.1145/54852.378490), here on a regular grid of the image.

How
---
* **Cache points**: the first camera hit through the centre of each ``spacing_px`` x
  ``spacing_px`` block of the film. At each, ``paths`` directions (a jittered square grid through
  the cosine map, so the hemisphere is stratified) each start the estimator's own camera-side path:
  the next hit gathers the lit spots (depth 4) and the path goes on to ``max_depth`` exactly as a
  pixel's would (BSDF sampling, ``deep_vpls`` spots a vertex). The cache holds
  ``C(x) = integral f_d(n, w) / f_d(n, n) L(x, w) cos dw``, the glow's irradiance weighted by the
  shape of the diffuse lobe in ``w`` (1 for a Lambertian lobe; the rough plastic's Fresnel
  transmission in and out is separable, ``f_d(wi, wo) = a(wi) b(wo)``, so this is exact for it too).
* **A pixel** adds ``f_d(wi, n) C(x)``, with ``C`` interpolated (in its logarithm) between the
  four cache points around it on the image grid. A cache point counts only if it lies on the
  pixel's own smooth surface and near enough: normals within ``MAX_NORMAL_DEG``, the pixel's
  point within ``MAX_PLANE_DEG`` of the cache point's tangent plane, and no farther from it than
  the cache point's harmonic mean distance to the walls its directions hit (Ward's validity
  radius: without it, cache points on one line of the far wall, 0.1-1 m apart, were blended
  into a visible bow-tie at the image's centre). A pixel with no such cache point (a silhouette,
  the rim of a branch, the far wall) is made a cache point of its own, with 1/16 of the
  directions (64: Lambertian white's background 0.113 against 0.111 with 256, 640 x 480).
* The pixel's path then samples only its first vertex's other lobes (glossy, specular).

Bias: the interpolation of ``C`` (second order in the spacing on a smooth wall, and within the
validity radius), and nothing else: every light path the uncached estimator counts is counted once. Tested against the uncached
split estimator's mean and for its noise (``tests/test_glow_cache.py``); figures in docs/camera.md.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError

DEFAULT_SPACING_PX = 16
DEFAULT_PATHS = 1024  # 32 x 32 directions: Lambertian white's background 0.26x the sensor noise (320 x 240)
AUTO_POINTS_ACROSS = 20  # "auto" spacing: 1/20 of the width (16 px at 320 x 240, 32 px at 640 x 480)
MAX_NORMAL_DEG = 25.0  # a 100 mm bore turns 25 deg in 22 mm of wall
MAX_DIST_HARMONIC = 1.0  # a cache point serves pixels within this many of its harmonic mean distances (Ward's radius)
MAX_PLANE_DEG = 12.0  # the chord to a point of the same cylinder leaves the tangent plane at s / 2R rad


@dataclass
class CacheField:
    """One frame's cache: points on the image grid and their weighted glow irradiance."""

    xs: np.ndarray  # (nx,) film x of the cache columns, pixels (the first and last pixel centres included)
    ys: np.ndarray  # (ny,)
    p: np.ndarray  # (ny * nx, 3) m
    n: np.ndarray  # (ny * nx, 3) geometric normals
    valid: np.ndarray  # (ny * nx,) the ray hit a wall
    C: np.ndarray  # (ny * nx, 3) W m^-2 (weighted irradiance, per channel)
    harmonic: np.ndarray | None = None  # (ny * nx,) m, Ward's harmonic mean distance (None: no distance test)

    def lookup(self, p, n, X, Y, valid):
        """Bilinear ``C`` at film positions ``(X, Y)`` (pixels) of points ``p`` with normals ``n``.

        Returns ``(glow (N, 3), need (N,))``: ``need`` marks valid points with no agreeing cache point."""
        i0, i1, fx = _cell(self.xs, np.asarray(X, np.float64))
        j0, j1, fy = _cell(self.ys, np.asarray(Y, np.float64))
        nx = len(self.xs)
        cos_n = math.cos(math.radians(MAX_NORMAL_DEG))
        sin_plane = math.sin(math.radians(MAX_PLANE_DEG))
        logC = np.log(np.maximum(self.C, 1e-300))
        pos = self.C > 0
        lin, log_ = np.zeros((len(fx), 3)), np.zeros((len(fx), 3))
        all_pos = np.ones((len(fx), 3), bool)
        tot = np.zeros(len(fx))
        for i, j, w in ((i0, j0, (1 - fx) * (1 - fy)), (i1, j0, fx * (1 - fy)), (i0, j1, (1 - fx) * fy), (i1, j1, fx * fy)):
            k = j * nx + i
            d = p - self.p[k]
            dist = np.sqrt(np.einsum("ij,ij->i", d, d))
            ok = valid & self.valid[k] & (np.einsum("ij,ij->i", n, self.n[k]) > cos_n)
            ok &= np.abs(np.einsum("ij,ij->i", d, self.n[k])) <= sin_plane * dist + 1e-7
            if self.harmonic is not None:  # no farther than the scale the glow varies on (a far wall's nodes lie far apart)
                ok &= dist <= MAX_DIST_HARMONIC * self.harmonic[k]
            w = np.where(ok, w, 0.0)
            lin += w[:, None] * self.C[k]
            log_ += w[:, None] * logC[k]
            all_pos &= pos[k] | ~ok[:, None]
            tot += w
        has = tot > 1e-9
        lin[has] /= tot[has, None]
        log_[has] /= tot[has, None]
        # the glow falls off roughly exponentially away from the lit band: interpolate its logarithm
        # (exact for an exponential in the image coordinates; linear where a corner is 0)
        glow = np.where(all_pos & has[:, None], np.exp(log_), lin)
        return glow, np.asarray(valid, bool) & ~has


def _lobe_context(mi, bsdfs, mask: int):
    """A Radiance context that samples only the lobes in ``mask``.

    Where every BSDF has one such component, at one index, the context names it: ``blendbsdf``
    then samples that child in every lane, weighted by its share. A bare type mask would let the
    blend pick the other child and return nothing (2/3 of mill scale's glossy samples lost,
    measured: 3x the standard deviation). Otherwise the type mask, which is unbiased too."""
    idx = set()
    for b in bsdfs:
        comps = [i for i in range(b.component_count()) if int(b.flags(i)) & mask]
        idx.add(comps[0] if len(comps) == 1 else None)
    if len(idx) == 1 and None not in idx:
        return mi.BSDFContext(mi.TransportMode.Radiance, int(mi.BSDFFlags.All), idx.pop())
    return mi.BSDFContext(mi.TransportMode.Radiance, mask)


def _nodes(size: int, spacing: int) -> np.ndarray:
    """Pixel centres every ``spacing`` pixels, the last pixel's included: every pixel lies between two nodes."""
    k = -(-(size - 1) // spacing) + 1 if size > 1 else 1
    return np.minimum(np.arange(k) * spacing, size - 1) + 0.5


def _cell(nodes: np.ndarray, x: np.ndarray):
    """The two nodes around each ``x`` and the fraction of the way from the first to the second."""
    if len(nodes) == 1:
        z = np.zeros(len(x), np.int64)
        return z, z, np.zeros(len(x))
    i0 = np.clip(np.searchsorted(nodes, x, side="right") - 1, 0, len(nodes) - 2)
    f = np.clip((x - nodes[i0]) / (nodes[i0 + 1] - nodes[i0]), 0.0, 1.0)
    return i0, i0 + 1, f


def check_paths(paths, where: str = "render") -> int:
    """``glow_cache_paths``: a perfect square >= 1 (a jittered m x m grid of directions); returns m."""
    m = int(round(math.sqrt(paths))) if isinstance(paths, (int, np.integer)) and not isinstance(paths, bool) and paths > 0 else 0
    if m < 1 or m * m != paths:
        raise ConfigError(where, "glow_cache_paths", paths, "a perfect square >= 1 (a jittered m x m grid of directions)")
    return m


class GlowCache:
    """The cache's settings and the lobe contexts it needs, for one :class:`.direct.SplitEstimator`."""

    def __init__(self, split, spacing_px: int = DEFAULT_SPACING_PX, paths: int = DEFAULT_PATHS, vpls: int | None = None):
        mi = split.mi
        w = "render"
        if not (isinstance(spacing_px, (int, np.integer)) and not isinstance(spacing_px, bool) and spacing_px >= 1):
            raise ConfigError(w, "glow_cache_px", spacing_px, "an integer >= 1 (pixels between cache points; 0 = no cache)")
        m = check_paths(paths, w)
        self.spacing_px, self.paths, self.m = int(spacing_px), int(paths), m
        self.fallback_paths = max(1, int(round(math.sqrt(paths / 16)))) ** 2  # a pixel without agreeing cache points (its own)
        self.vpls = split.deep_vpls if vpls is None else int(vpls)
        F = mi.BSDFFlags
        diffuse, other = int(F.Diffuse), int(F.All) & ~int(F.Diffuse)
        bsdfs = [s.bsdf() for s in split.r.scene.shapes()]
        flags = [int(b.flags()) for b in bsdfs]
        self.diffuse_lobes = any(f & diffuse for f in flags)
        self.other_lobes = any(f & other for f in flags)
        self.ctx_diffuse = _lobe_context(mi, bsdfs, diffuse)
        self.ctx_other = _lobe_context(mi, bsdfs, other)
        self.mi, self.dr = mi, split.dr
        self.stats: dict = {}

    def diffuse_f(self, si, active):
        """``f_d(wi, n)``: the diffuse lobe toward ``si.wi`` for light along the normal (eval's cos is 1 there)."""
        mi = self.mi
        return si.bsdf().eval(self.ctx_diffuse, si, mi.Vector3f(0.0, 0.0, 1.0), active)

    def estimate(self, split, vp, seed: int) -> CacheField:
        """The cache points of this frame and their glow (``split``'s scene, pose and lit spots ``vp``)."""
        t0 = time.perf_counter()
        W, H = split.size
        xs, ys = _nodes(W, self.spacing_px), _nodes(H, self.spacing_px)
        px, py = (a.ravel() for a in np.meshgrid(xs / W, ys / H))
        p, n, valid, C, harmonic = self.glow_at(split, vp, seed, px, py, self.paths)
        self.stats = {"points": int(valid.sum()), "paths": self.paths, "seconds": time.perf_counter() - t0}
        return CacheField(xs, ys, p, n, valid, C, harmonic)

    def glow_at(self, split, vp, seed: int, px, py, paths: int):
        """``C`` at the first hits through film positions ``(px, py)`` (fractions), ``paths`` directions each.

        Returns ``(p, n, valid, C, harmonic)``: the points, their geometric normals, whether the ray
        hit, C, and the harmonic mean of the first-bounce distances (m)."""
        mi, dr = self.mi, self.dr
        P, m = int(paths), int(round(math.sqrt(paths)))
        lanes = len(px) * P
        half = np.full(lanes, 0.5)
        si, _ray, _beta, active = split._primary(np.repeat(px, P), np.repeat(py, P), half, half, half)
        dr.eval(si, active)  # once: each numpy read below would trace the rays again
        valid = np.array(active, bool)[::P]
        p, n = split._lanes_p(si)[::P], split._lanes_n(si)[::P]
        rng = np.random.default_rng([int(seed) & 0xFFFFFFFF, 0x6AB, len(px), P])
        g = np.tile(np.arange(P), len(px))
        u = (g % m + rng.random(lanes)) / m
        v = (g // m + rng.random(lanes)) / m
        from .direct import _f32

        wo = mi.warp.square_to_cosine_hemisphere(mi.Point2f(_f32(mi, u), _f32(mi, v)))
        bsdf = si.bsdf()
        si.wi = mi.Vector3f(0.0, 0.0, 1.0)  # the lobe's shape in w, seen along the normal
        f_nn = bsdf.eval(self.ctx_diffuse, si, mi.Vector3f(0.0, 0.0, 1.0), active)
        f_w = bsdf.eval(self.ctx_diffuse, si, wo, active)
        cos_o = dr.maximum(mi.Frame3f.cos_theta(wo), 1e-12)
        ratio = dr.select(f_nn > 0, f_w / (cos_o * dr.maximum(f_nn, 1e-30)), 0.0)
        beta = ratio * (math.pi / P)  # cosine sampling: pdf cos / pi
        wo_w = si.to_world(wo)
        active &= dr.dot(si.n, wo_w) > 0  # one-sided walls
        ray = si.spawn_ray(wo_w)
        si2 = split.r.scene.ray_intersect(ray, active)
        active &= si2.is_valid()
        dr.eval(si2, active)  # read here and walked from: traced once
        inv_t = np.array(dr.select(active, 1.0 / dr.maximum(si2.t, 1e-6), 0.0), np.float64).reshape(len(px), P)
        acc = split._walk(vp, si2, ray, beta, active, split.split_depth - 3, rng, dr.zeros(mi.Spectrum, lanes),
                          first_M=min(self.vpls, split.K))
        dr.eval(acc)
        # Ward's harmonic mean distance to the walls the point sees: the scale its glow varies on
        harmonic = P / np.maximum(inv_t.sum(axis=1), 1e-12)
        return p, n, valid, split._lanes(acc).reshape(len(px), P, 3).sum(axis=1), harmonic
