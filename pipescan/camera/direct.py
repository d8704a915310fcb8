"""Split estimator for the dot-ring render: exact direct dots, interreflections gathered from the camera.

Why
---
Light tracing (``ptracer``) at 1 spp is 1.6-8x noisier than the sensor in the dots and 15-50x in
the background (``docs/camera.md``, "Render noise against sensor noise"). Each dot's share of
light paths is multinomial, and the glow that a glossy wall reflects reaches the camera only
through rare, bright splats. Here the light is split by path length (Mitsuba's depth: 2 = laser,
wall, camera) and each part gets the estimator that suits it:

* **depth 2, the dots themselves** (:meth:`SplitEstimator.direct`): per beam, ``subrays``
  stratified sub-rays across the uniform cone (a jittered grid, built in float64), ray cast, BSDF
  evaluated from the laser toward the camera, shadow ray, splat through
  ``sensor.sample_direction`` into the film (its reconstruction filter): ptracer's camera
  connection with every beam sampled every frame. Unbiased (stratified jitter); its variance is
  that of placing ``subrays`` points in a dot (seed to seed 7e-5 of the image here).
* **depth >= 3, the interreflections, from the camera** (:meth:`SplitEstimator.gather`): the
  lit spots are point lights of intensity ``I(w) = P f_r(w_laser, w) cos`` (virtual point lights,
  one random sub-ray hit of each beam per pixel). A camera path (BSDF sampling, so a glossy wall's
  lobe is sampled where light tracing could only evaluate it) gathers them at every vertex:
  ``L = sum_k P_k f_r,k cos_k f_r,x cos_x V / r^2``, with a shadow ray per pair. The first vertex
  (depth 3) gathers every beam; later ones ``deep_vpls`` beams by systematic sampling (each beam
  with probability ``M / K``, weight ``K / M``: unbiased). The glossy lobes at both ends are
  evaluated, never sampled. **Bias**: ``r^2`` is clamped at ``min_dist_m`` (1 mm): the flat facets
  of a mesh pipe let a spot light a neighbouring facet with ``cos cos / r^2`` unbounded as
  ``r -> 0``, a firefly source next to the dots at 640 x 480; clamping changed the gather's flux by
  <= 0.02 % (0.2 % of the dots' region) at 3 mm (measured, mill scale, 160 x 120).
* **longer paths** (only when ``camera_depth < max_depth``): ptracer at ``spp`` minus a same-seed
  ptracer at ``camera_depth``. The two draw the same random numbers for the first bounces, so the
  difference is exactly ptracer's light of the longer paths (tested >= -1e-6 of the maximum).
  Measured worse than the camera side (light tracing's glossy fireflies come back), so the default
  is ``camera_depth = max_depth``: no light tracing at all.

* **the glow cache** (:mod:`.glow_cache`, ``glow_cache_px``; ``auto`` with ``render.estimator:
  split``): the first vertex's diffuse lobe reads its light of depths >= 4 from an irradiance
  cache on an image grid; the pixel's path then samples only the other lobes.
* **ghost spots** (:meth:`SplitEstimator._ghosts`, ``ghosts``; 16 with the split): each lit
  spot's own lobe sampled to the wall (on a glossy wall the laser's specular reflection, a second
  bright spot) and gathered at the camera vertices, weighted against the camera path's own
  sampling of that segment by the balance heuristic (:meth:`SplitEstimator._nee`).
* **light paths** (:mod:`.light_paths`, ``light_paths`` a pixel; 4 with the split): the lit
  spots' light traced through the walls and joined to the camera, a third strategy for depths
  >= 4, weighted against the camera's two by the balance heuristic (the camera walk carries the
  light paths' density ratio ``Z``). They take the near-mirror chains whose last two lobes the
  camera's strategies can only evaluate.

Sum = an estimate of the same image as ``ptracer``, unbiased but for the clamp (and the glow
cache's interpolation) (tests compare the
means; on polished steel ptracer's own mean is too heavy-tailed for a tight check: 256 spp seeds
differ by 11 % in the background, and the split mean lies within them).
RGB and mono variants only (the laser band in R); the LED ring is not split (refused).
"""

from __future__ import annotations

import numpy as np

from ..backend import aligned_copy

from ..errors import ConfigError
from . import lasers as L

DEFAULT_SUBRAYS = 4096  # 64 x 64: at 640 x 480 a dot straddling a pixel edge splits by sub-ray count (16: dots 4.2x the sensor noise, 1024: 0.23, 4096: 0.09)
DEFAULT_DEEP_VPLS = 8
DEFAULT_MIN_DIST_M = 1e-3  # VPL clamp: see docs/camera.md (bias measured <= 0.2 % of the dots' gather flux at 3 mm)
DEFAULT_GHOST_SPOTS = 16  # ghost spots sampled a beam, a pool each pixel draws one from (render.ghost_spots)
DEFAULT_GHOST_MIN_M = 10e-3  # ghost spots nearer their own spot are left to the camera paths (both strategies then meet a 1/r^2)
DEFAULT_LIGHT_PATHS = 4  # light paths a pixel with render.estimator: split (render.light_paths; .light_paths): 640x480 polished background 3.9 -> 2.8 at 1, 1.8 at 4
FIRST_GHOSTS = 32  # beams whose ghosts the first vertex gathers (systematic sample): 640x480 machined 45 -> 41 s a frame, noise +1 % (127: every beam)
CAMERA_DEPTH_UNBOUNDED = 8  # camera-side paths for max_depth -1; ptracer keeps the longer ones


def _mis(p, *others):
    """The balance heuristic's weight of the strategy of density ``p`` against ``others`` (Veach 1997).
    The power heuristic was measured no better here (160 x 120, 4 light paths a pixel: polished
    background 2.35 against 2.15, machined 2.45 against 2.35)."""
    import drjit as dr

    w = p / dr.maximum(p + sum(others), 1e-30)
    return dr.select(dr.isnan(w), 0.0, w)  # inf / inf: another strategy's density overflowed, it takes the path


def _f32(mi, a):
    """``mi.Float`` of a numpy array through a 64-byte aligned copy (:func:`pipescan.backend.aligned_copy`)."""
    return mi.Float(aligned_copy(a, np.float32))


def _u32(mi, a):
    return mi.UInt32(aligned_copy(a, np.uint32))


class SplitEstimator:
    """The split estimator bound to one :class:`~pipescan.camera.render.DotRingRenderer`'s scene.

    Parameters
    ----------
    renderer : DotRingRenderer
    subrays : int
        Sub-rays per beam for the direct image (a perfect square: a jittered grid).
    gather : bool
        Gather the interreflections from the camera (else ptracer keeps all but the direct light).
    gather_spp : int
        Camera paths per pixel.
    camera_depth : int, optional
        Longest path from the camera side (default ``max_depth``; 8 when it is -1); longer
        paths come from the same-seed ptracer difference.
    deep_vpls : int
        Beams gathered at each camera vertex after the first (systematic sample).
    min_dist_m : float
        The clamp of ``r`` in the gather, m (the only bias).
    glossy_paths : int
        Independent continuations of each pixel's camera path past its first vertex (past its
        glossy lobes with the glow cache), each at ``1 / glossy_paths`` of the weight.
    light_paths : int
        Light paths a pixel (``light_paths * W * H`` a frame) traced from the lit spots and joined to
        the camera (:mod:`.light_paths`), weighted against the camera's strategies; 0 = none.
    glow_cache_px, glow_cache_paths : int
        The glow cache's spacing (pixels; 0 = none; ``"auto"``: 1/20 of the width) and directions per
        cache point (:mod:`.glow_cache`).
    """

    def __init__(self, renderer, subrays: int = DEFAULT_SUBRAYS, gather: bool = True, gather_spp: int = 1,
                 camera_depth: int | None = None, deep_vpls: int = DEFAULT_DEEP_VPLS,
                 min_dist_m: float = DEFAULT_MIN_DIST_M, glow_cache_px: int = 0, glow_cache_paths: int | None = None,
                 ghosts: int = 0, glossy_paths: int = 1, light_paths: int = 0):
        import drjit as dr
        import mitsuba as mi

        w = "render"
        q = int(round(np.sqrt(subrays)))
        if q * q != subrays or q < 1:
            raise ConfigError(w, "subrays", subrays, "a perfect square >= 1 (a jittered q x q grid)")
        if renderer.mode == "spectral":
            raise ConfigError(w, "estimator", "split", "an RGB or mono variant (the split estimator splats the laser band in R)")
        if renderer.led.enabled:
            raise ConfigError(w, "estimator", "split", "the LED ring off (its light is not split by the estimator)")
        self.r, self.mi, self.dr = renderer, mi, dr
        self.q, self.S = q, q * q
        self.gather_on, self.gather_spp = bool(gather), int(gather_spp)
        scene = renderer.scene
        ems = list(scene.emitters())
        ids = {e.id(): i for i, e in enumerate(ems)}
        self.laser_index = np.array([ids[L.laser_key(i)] for i in range(renderer.ring.n)], np.uint32)
        self.K = len(self.laser_index)
        md = renderer.max_depth
        self.deep_vpls = int(deep_vpls)
        self.min_dist_m = float(min_dist_m)
        if camera_depth is None:  # every path from the camera side (measured best; docs/camera.md)
            camera_depth = CAMERA_DEPTH_UNBOUNDED if md == -1 else md
        if not (isinstance(camera_depth, (int, np.integer)) and camera_depth >= 2):
            raise ConfigError(w, "camera_depth", camera_depth, "an integer >= 2 (2 = direct only from the beams)")
        self.split_depth = int(camera_depth) if self.gather_on else 2
        self.split_depth = self.split_depth if md == -1 else min(self.split_depth, md)
        # same-seed ptracer at the split depth: subtracting it leaves only the longer paths
        self.residual = md == -1 or md > self.split_depth
        self._ptr_split = mi.load_dict({"type": "ptracer", "max_depth": int(self.split_depth)}) if self.residual else None
        self.sensor = scene.sensors()[0]
        self.film = self.sensor.film()
        self.size = tuple(int(v) for v in self.film.crop_size())
        self.stats: dict = {}
        self.keep_vertices = None
        self.light_part = None  # the last gather's light-path image (film layout), added by render()
        if isinstance(ghosts, bool) or not isinstance(ghosts, (int, np.integer)) or ghosts < 0:
            raise ConfigError(w, "ghosts", ghosts, "an integer >= 0 (ghost spots sampled a beam; 0 = none)")
        self.ghosts = int(ghosts)
        self.ghost_min_m = DEFAULT_GHOST_MIN_M
        self.first_ghosts = self.K if FIRST_GHOSTS is None else min(self.K, FIRST_GHOSTS)  # beams whose ghosts the first vertex gathers
        if isinstance(glossy_paths, bool) or not isinstance(glossy_paths, (int, np.integer)) or glossy_paths < 1:
            raise ConfigError(w, "glossy_paths", glossy_paths, "an integer >= 1 (continuations of each pixel's path past its first glossy vertex)")
        self.glossy_paths = int(glossy_paths)
        if isinstance(light_paths, bool) or not isinstance(light_paths, (int, np.integer)) or light_paths < 0:
            raise ConfigError(w, "light_paths", light_paths, "an integer >= 0 (light paths from the lit spots a pixel; 0 = none)")
        if light_paths and renderer.camera.model != "pinhole":
            raise ConfigError(w, "light_paths", light_paths, "0 with a thin-lens camera (the light paths' weights need the pinhole's direction density)")
        self.light_paths = int(light_paths) if self.gather_on else 0  # a pixel, like ptracer's spp
        self.light_paths_total = self.light_paths * self.size[0] * self.size[1]
        self.glow_cache = None
        if glow_cache_px and self.gather_on:
            from .glow_cache import AUTO_POINTS_ACROSS, DEFAULT_PATHS, GlowCache

            if isinstance(glow_cache_px, str) and glow_cache_px == "auto":
                glow_cache_px = max(1, int(round(self.size[0] / AUTO_POINTS_ACROSS)))
            cache = GlowCache(self, glow_cache_px, DEFAULT_PATHS if glow_cache_paths is None else glow_cache_paths)
            self.glow_cache = cache if cache.diffuse_lobes else None  # no diffuse lobe: nothing to cache

    # --- depth 2 ------------------------------------------------------------------------------
    def _subrays(self, seed: int):
        """Stratified sub-rays of every beam: (ray, power, rng), K*S lanes.

        Directions are built in float64 (a uniform cone: a jittered q x q grid through the
        equal-area map ``cos theta = 1 - u (1 - cos a)``, ``phi = 2 pi v``), not by the spot's
        ``sample_ray``: in float32 its mrad cone has 3 values of ``cos theta`` and zero weight on
        a quarter of the rays (see :func:`.lasers.mitsuba_spot_power_factor`)."""
        mi = self.mi
        K, S, q = self.K, self.S, self.q
        r = self.r
        rng = np.random.default_rng([int(seed) & 0xFFFFFFFF, 0x5D1])
        gx, gy = np.arange(S) % q, np.arange(S) // q
        u = (gx[None, :] + rng.random((K, S))) / q
        v = (gy[None, :] + rng.random((K, S))) / q
        a = r.laser.half_angle_rad
        one_minus_cos = 2.0 * np.sin(0.5 * a) ** 2
        ct = 1.0 - u * one_minus_cos
        st = np.sqrt(np.maximum(u * one_minus_cos * (2.0 - u * one_minus_cos), 0.0))
        phi = 2.0 * np.pi * v
        M = L.laser_transforms(r.ring, r._pose)  # (K, 4, 4), local +z = beam axis
        d = (M[:, None, :3, 0] * (st * np.cos(phi))[..., None] + M[:, None, :3, 1] * (st * np.sin(phi))[..., None]
             + M[:, None, :3, 2] * ct[..., None]).reshape(-1, 3)
        o = np.repeat(M[:, :3, 3], S, axis=0)
        P = np.repeat(r.laser.powers_W(r.ring.n), S)
        f32 = lambda x: _f32(mi, x)
        ray = mi.Ray3f(mi.Point3f(f32(o[:, 0]), f32(o[:, 1]), f32(o[:, 2])),
                       mi.Vector3f(f32(d[:, 0]), f32(d[:, 1]), f32(d[:, 2])))
        power = mi.Spectrum(f32(P)) if r.mode == "mono" else mi.Spectrum(f32(P), 0.0, 0.0)
        return ray, power, rng

    def direct(self, seed: int) -> np.ndarray:
        """The depth-2 image (the dots as the camera sees them), film layout (H, W, C)."""
        mi, dr = self.mi, self.dr
        scene, sensor, film = self.r.scene, self.sensor, self.film
        ray, weight, rng = self._subrays(seed)
        si = scene.ray_intersect(ray)
        active = si.is_valid()
        n = self.K * self.S
        lens = mi.Point2f(_f32(mi, rng.random(n)), _f32(mi, rng.random(n)))
        ds, w_sensor = sensor.sample_direction(si, lens, active)
        active &= ds.pdf > 0
        active &= ~scene.ray_test(si.spawn_ray_to(ds.p), active)
        bsdf = si.bsdf(ray)
        wo = si.to_local(ds.d)
        # one-sided walls: light and camera on the side the geometric normal faces (ptracer's test)
        active &= (dr.dot(si.n, -ray.d) * mi.Frame3f.cos_theta(si.wi) > 0) & (dr.dot(si.n, ds.d) * mi.Frame3f.cos_theta(wo) > 0)
        f = bsdf.eval(mi.BSDFContext(mi.TransportMode.Importance), si, wo, active)
        # ptracer: N = spp * pixels paths of power sum(P) with sample_scale 1/spp, so one beam's
        # sub-ray of power P_k / S splats P_k / S * f * W * pixels
        npix = float(self.size[0] * self.size[1])
        value = weight * f * w_sensor * (npix / self.S)
        film.prepare([])
        block = film.create_block(mi.ScalarVector2u(0), True, False)
        block.set_offset(film.crop_offset())
        block.set_coalesce(False)
        block.put(ds.uv + mi.Vector2f(block.offset()), si.wavelengths, value, mi.Float(1.0), mi.Float(0.0), active)
        film.put_block(block)
        return np.array(film.develop(), dtype=np.float64)

    # --- depth 3 ------------------------------------------------------------------------------
    def _vpls(self, seed: int):
        """The lit spots: one point per sub-ray (position, normal, direction to the laser, power)."""
        mi, dr = self.mi, self.dr
        ray, weight, _ = self._subrays(seed + 0x9E3779B1 & 0xFFFFFFFF)
        si = self.r.scene.ray_intersect(ray)
        ok = si.is_valid() & (dr.dot(si.n, -ray.d) > 0)
        bsdf = si.bsdf(ray)
        vp = {"p": si.p, "n": si.n, "wi": -ray.d, "w": dr.select(ok, weight, 0.0), "bsdf": bsdf, "uv": si.uv}
        dr.eval(vp["p"], vp["n"], vp["wi"], vp["w"], vp["uv"])
        return vp

    def gather(self, seed: int) -> np.ndarray:
        """Depths 3 .. ``split_depth`` from the camera: the lit spots as point lights.

        A camera path (BSDF sampling, no Russian roulette) of ``split_depth - 2`` vertices; at its
        first vertex every beam is gathered (depth 3), at later ones ``deep_vpls`` beams by
        systematic sampling (each with probability ``M / K``, weight ``K / M``): unbiased.

        With a glow cache (:mod:`.glow_cache`) the light that reaches the first vertex's diffuse
        lobe after a bounce (depths >= 4) is read from the cache instead; the path then samples
        only the other lobes (glossy, specular).

        With light paths (:mod:`.light_paths`) their image is left in ``self.light_part`` (film
        layout, through the film's filter already); :meth:`render` adds it beside the direct dots."""
        mi, dr = self.mi, self.dr
        scene, sensor = self.r.scene, self.sensor
        W, H = self.size
        vp = self._vpls(seed)
        rng = np.random.default_rng([int(seed) & 0xFFFFFFFF, 0x6A7])
        spp = self.gather_spp
        n = W * H * spp
        idx = np.arange(n) // spp
        px = ((idx % W) + rng.random(n)) / W
        py = ((idx // W) + rng.random(n)) / H
        wav, ap_x, ap_y = rng.random(n), rng.random(n), rng.random(n)
        si, ray, beta, active = self._primary(px, py, wav, ap_x, ap_y)
        acc = dr.zeros(mi.Spectrum, n)
        cache = self.glow_cache if self.split_depth >= 4 else None
        gp = self._ghosts(vp, seed) if self.ghosts and self.split_depth >= 4 else None
        g = self.glossy_paths if self.split_depth >= 4 else 1
        lt = None
        if self.light_paths and self.split_depth >= 4 and (cache is None or cache.other_lobes):  # a cache of every lobe: nothing left to them
            lt = self._light_context(n, g)
        if cache is None and g == 1:
            acc = self._walk(vp, si, ray, beta, active, self.split_depth - 2, rng, acc, first_M=self.K, gp=gp, lt=lt)
            self.light_part = None if lt is None else self._light_image(vp, gp, seed, lt)
            return self._image(acc, H, W, spp)
        acc = self._walk(vp, si, ray, beta, active, 1, rng, acc, first_M=self.K)  # depth 3
        if cache is None or cache.other_lobes:
            # the first vertex's other lobes (all of them without the cache): ``glossy_paths``
            # independent continuations, each at 1/g of the weight (splitting: unbiased, variance / g)
            ctx = None if cache is None else cache.ctx_other
            done = None
            if gp is not None and g > 1:  # the first vertex's ghosts do not depend on the continuation: once
                lt0 = None if lt is None else (self._z_first(si, ray, active), None, lt["nL"] / lt["nc"], False)
                acc = self._ghosts_at(gp, si, ray, beta, active, self.first_ghosts, ctx, rng, acc, lt_rec=lt0)
                done = self.first_ghosts
            for _ in range(g):
                acc = self._walk(vp, si, ray, beta / g, active, self.split_depth - 2, rng, acc, first_M=0, first_ctx=ctx, gp=gp,
                                 first_ghosts_done=done, lt=lt)
                self.dr.eval(acc)  # one walk a kernel: g walks fused would be one huge kernel to compile
        img = self._image(acc, H, W, spp)
        self.light_part = None if lt is None else self._light_image(vp, gp, seed, lt)
        if cache is None:
            return img
        fd = beta * cache.diffuse_f(si, active)  # the first vertex's diffuse lobe toward the camera
        dr.eval(fd, si.p, si.n, active)  # one kernel for every numpy read below
        lanes = self._lanes(fd)
        glow, need = cache.estimate(self, vp, seed).lookup(self._lanes_p(si), self._lanes_n(si), px * W, py * H,
                                                            np.array(active, bool))
        fill = lanes * glow
        if need.any():  # no cache point agrees (a silhouette, a far wall seen edge on): the pixel is one of its own
            k = np.flatnonzero(need)
            _p, _n, _ok, own, _h = cache.glow_at(self, vp, seed, px[k], py[k], cache.fallback_paths)
            fill[k] = lanes[k] * own
        cache.stats["fallback_pixels"] = int(need.sum())
        ch = img.shape[-1]
        return img + fill[:, :ch].reshape(H, W, spp, ch).mean(axis=2)

    def _primary(self, px, py, wav, ap_x, ap_y):
        """Camera rays through film positions ``(px, py)`` (fractions) and their first hits."""
        mi = self.mi
        f32 = lambda a: _f32(mi, a)
        ray, w_ray = self.sensor.sample_ray(mi.Float(0.0), f32(wav), mi.Point2f(f32(px), f32(py)), mi.Point2f(f32(ap_x), f32(ap_y)))
        si = self.r.scene.ray_intersect(ray)
        return si, ray, mi.Spectrum(w_ray), si.is_valid()

    def _lanes(self, spec) -> np.ndarray:
        """A ``mi.Spectrum`` per lane as numpy ``(n, 3)`` (mono: the one channel, then zeros)."""
        if self.r.mode == "mono":
            a = np.array(spec[0], np.float64)
            return np.stack([a, np.zeros_like(a), np.zeros_like(a)], axis=-1)
        return np.stack([np.array(spec[c], np.float64) for c in range(3)], axis=-1)

    @staticmethod
    def _lanes_p(si) -> np.ndarray:
        return np.stack([np.array(si.p[c], np.float64) for c in range(3)], axis=-1)

    @staticmethod
    def _lanes_n(si) -> np.ndarray:
        return np.stack([np.array(si.n[c], np.float64) for c in range(3)], axis=-1)

    def _image(self, acc, H, W, spp) -> np.ndarray:
        self.dr.eval(acc)  # one kernel for all channels
        ch = 1 if self.r.mode == "mono" else 3
        out = np.stack([np.array(acc[c] if ch == 3 else acc[0], np.float64) for c in range(ch)], axis=-1)
        return out.reshape(H, W, spp, ch).mean(axis=2)

    def _ghosts_at(self, gp, si, ray, beta, active, M, ctx, rng, acc, lt_rec=None):
        """``acc`` plus the ghosts of ``M`` beams gathered at ``si`` through the lobes of ``ctx``, weighted
        against the next vertex's gather of the lit spots (``deep_vpls`` beams)."""
        mi, dr = self.mi, self.dr
        n = dr.width(active)
        ctx = mi.BSDFContext(mi.TransportMode.Radiance) if ctx is None else ctx
        sub2 = _u32(mi, np.minimum((rng.random(n) * gp["per_beam"]).astype(np.uint32), gp["per_beam"] - 1))
        c = beta * self._nee(gp, si, si.bsdf(ray), active, M, _f32(mi, rng.random(n)), sub2, ctx_x=ctx,
                             mis=("ghost", min(self.deep_vpls, self.K) / self.K, lt_rec))
        return acc + c

    def _walk(self, vp, si, ray, beta, active, vertices, rng, acc, first_M, first_ctx=None, gp=None, first_ghost_M=None,
              first_ghosts_done=None, lt=None):
        """Walk a camera-side path of ``vertices`` vertices from ``si`` (the hit of ``ray``), gathering the lit spots.

        At the first vertex ``first_M`` beams are gathered (0: none) and the next direction is
        sampled with ``first_ctx`` (default: every lobe); at later vertices ``deep_vpls`` beams,
        every lobe. ``beta``: the path's throughput so far. Returns ``acc`` plus the light gathered.

        With ghost spots ``gp`` (:meth:`_ghosts`) each vertex but the last also gathers them
        (``first_ghost_M`` beams at the first, ``deep_vpls`` later): the path vertex -> ghost ->
        lit spot, which the next vertex's gather also counts. The two are weighted by the balance
        heuristic on their densities for the middle point (Veach's multiple importance sampling),
        so each path counts once. ``first_ghosts_done``: the first vertex's ghosts were gathered by
        the caller, from that many beams (the weights still need it).

        With light paths ``lt`` (:meth:`_light_context`) the weights count them as a third strategy:
        the walk carries ``Z``, the light paths' density of the vertices behind it over the camera's
        (:mod:`.light_paths`), and ``gback``, the area factor of the segment into the vertex seen
        from its far end."""
        mi, dr = self.mi, self.dr
        scene = self.r.scene
        n = dr.width(active)
        f32 = lambda a: _f32(mi, a)
        rnd = lambda: f32(rng.random(n))
        ctx_r = mi.BSDFContext(mi.TransportMode.Radiance)
        beta, active = type(beta)(beta), mi.Bool(active)  # copies: the caller's are reused
        deep = min(self.deep_vpls, self.K)
        prev = None  # the MIS record of the segment into this vertex
        mis_on = gp is not None or lt is not None
        if lt is not None:
            Z, gback = self._z_first(si, ray, active), mi.Float(0.0)
        for vertex in range(vertices):
            bsdf_x = si.bsdf(ray)
            M = first_M if vertex == 0 else deep
            ctx = first_ctx if (vertex == 0 and first_ctx is not None) else ctx_r
            if M > 0:
                sub = _u32(mi, np.minimum((rng.random(n) * self.S).astype(np.uint32), self.S - 1))
                c = beta * self._nee(vp, si, bsdf_x, active, M, rnd(), sub, mis=prev)
                if self.keep_vertices is not None:  # diagnostics: each vertex's image
                    self.keep_vertices.append(np.array(c[0], np.float64).reshape(self.size[1], self.size[0], -1).mean(axis=2)
                                              if n == self.size[0] * self.size[1] * self.gather_spp else np.array(c[0], np.float64))
                acc += c
            if vertex == vertices - 1:
                break
            Mg = 0
            if gp is not None:
                Mg = (self.first_ghosts if first_ghost_M is None else first_ghost_M) if vertex == 0 else deep
                Mg = min(Mg, self.K)
            Mg_mis = Mg  # the ghosts' selection at this vertex, for the next vertex's weights
            if vertex == 0 and first_ghosts_done is not None:  # gathered by the caller, once for every continuation
                Mg, Mg_mis = 0, first_ghosts_done
            lt_rec = None if lt is None else (Z, gback, lt["nL"] / (lt["nc"] * (lt["g"] if vertex >= 1 else 1)), vertex >= 1)
            if Mg > 0:
                acc = self._ghosts_at(gp, si, ray, beta, active, Mg, ctx, rng, acc, lt_rec=lt_rec)
            bs, bw = bsdf_x.sample(ctx, si, rnd(), mi.Point2f(rnd(), rnd()), active)
            wo = si.to_world(bs.wo)
            # no light leaks through one-sided walls (geometric against shading side)
            active &= (dr.dot(si.n, wo) * mi.Frame3f.cos_theta(bs.wo) > 0) & dr.any(bw != 0)
            beta *= bw
            pdf = bsdf_x.pdf(ctx, si, bs.wo, active) if mis_on else None
            if lt is not None and vertex >= 1:  # the light path's density of the step back, x_k -> x_{k-1}
                l_back = bsdf_x.pdf(ctx_r, self._facing(si, bs.wo), si.wi, active)
            si_prev = si
            ray = si.spawn_ray(wo)
            si = scene.ray_intersect(ray, active)
            active &= si.is_valid()
            t2c = dr.maximum(dr.square(si.t), self.min_dist_m ** 2)
            if lt is not None:
                g_fwd = dr.abs(dr.dot(si.n, wo)) / t2c
                Z = Z * (l_back * gback if vertex >= 1 else 1.0) / dr.maximum(pdf * g_fwd, 1e-30)
                gback = dr.abs(dr.dot(si_prev.n, wo)) / t2c
            if mis_on:
                prev = ("camera", pdf / t2c, Mg_mis / self.K,
                        None if lt is None else (Z, gback, lt["nL"] / (lt["nc"] * lt["g"]), True))
        return acc

    def _spot_records(self, vp, j):
        """Records ``j`` of a spot set (:meth:`_vpls`, :meth:`_ghosts`) as a surface interaction facing
        its light, with its BSDF and the power that reaches it."""
        mi, dr = self.mi, self.dr
        si1 = dr.zeros(mi.SurfaceInteraction3f, dr.width(j))
        si1.p = dr.gather(mi.Point3f, vp["p"], j)
        si1.n = dr.gather(mi.Normal3f, vp["n"], j)
        si1.sh_frame = mi.Frame3f(si1.n)
        si1.uv = dr.gather(mi.Point2f, vp["uv"], j)
        si1.wi = si1.sh_frame.to_local(dr.gather(mi.Vector3f, vp["wi"], j))
        return si1, dr.gather(mi.BSDFPtr, vp["bsdf"], j), dr.gather(mi.Spectrum, vp["w"], j)

    def _facing(self, si, wi_local):
        """A copy of ``si`` whose incident direction is ``wi_local`` (for a BSDF density the other way round)."""
        mi, dr = self.mi, self.dr
        s2 = dr.zeros(mi.SurfaceInteraction3f, dr.width(si.p))
        s2.p, s2.n, s2.sh_frame, s2.uv, s2.wavelengths, s2.t = si.p, si.n, si.sh_frame, si.uv, si.wavelengths, si.t
        s2.wi = wi_local
        return s2

    def _camera_pdf(self, d_from_camera):
        """The pinhole's density of a camera ray's direction over the whole film, per sr: ``1 / (A cos^3)``
        inside the frustum (``A``: the image plane's area at unit distance), 0 outside."""
        mi, dr = self.mi, self.dr
        T = self.sensor.world_transform()
        fx = np.radians(float(np.ravel(np.array(mi.traverse(self.sensor)["x_fov"]))[0]))
        W, H = self.size
        tx, ty = float(np.tan(0.5 * fx)), float(np.tan(0.5 * fx) * H / W)  # Python floats: a numpy scalar would promote to Float64
        fwd, right, up = (T @ mi.Vector3f(*v) for v in ((0, 0, 1), (1, 0, 0), (0, 1, 0)))
        c = dr.dot(d_from_camera, fwd)
        inside = (c > 0) & (dr.abs(dr.dot(d_from_camera, right)) <= tx * c) & (dr.abs(dr.dot(d_from_camera, up)) <= ty * c)
        return dr.select(inside, 1.0 / (4.0 * tx * ty * dr.maximum(c, 1e-12) ** 3), 0.0)

    def _z_first(self, si, ray, active):
        """``Z`` at a camera path's first vertex: 1 / the camera's area density of it (:mod:`.light_paths`)."""
        dr = self.dr
        d0 = self._camera_pdf(ray.d) * dr.abs(dr.dot(si.n, ray.d)) / dr.maximum(dr.square(si.t), 1e-30)
        return dr.select(active & (d0 > 0), 1.0 / dr.maximum(d0, 1e-30), 0.0)

    def _light_context(self, n_camera: int, g: int) -> dict:
        return {"nc": float(n_camera), "nL": float(self.light_paths_total), "g": float(g)}

    def _light_image(self, vp, gp, seed, lt):
        from .light_paths import light_image

        return light_image(self, vp, gp, seed, lt)

    def _nee(self, vp, si, bsdf_x, hit, M, xi, sub, ctx_x=None, mis=None):
        """Light from ``M`` of the ``K`` lit spots (systematic sample, offset ``xi``) leaving ``si`` toward ``-ray``.

        ``vp``: the lit spots (:meth:`_vpls`, ``S`` records a beam) or the ghost spots
        (:meth:`_ghosts`, ``vp["per_beam"]`` records a beam). ``ctx_x``: the lobes of ``si``'s
        BSDF that count (default all). ``mis``: multiple importance weights against the other
        strategy for the same last segment (:meth:`_walk`): ``("camera", pdf_prev / t^2, s_prev)``
        for a lit spot reached by the camera path's sampled direction, ``("ghost", s_next)`` for
        a ghost spot, which the light's own lobe sampled."""
        r2_min = self.min_dist_m ** 2
        mi, dr = self.mi, self.dr
        scene, K = self.r.scene, self.K
        S = vp.get("per_beam", self.S)
        ctx_r, ctx_i = mi.BSDFContext(mi.TransportMode.Radiance), mi.BSDFContext(mi.TransportMode.Importance)
        ctx_x = ctx_r if ctx_x is None else ctx_x
        scale = K / M
        sel = M / K  # each beam's inclusion probability here

        def body(m, acc):
            k = mi.UInt32(dr.minimum(dr.floor((mi.Float(m) + xi) * scale), K - 1))
            j = k * S + sub
            si1, b1, pw = self._spot_records(vp, j)
            si1.wavelengths = si.wavelengths
            p1, n1 = si1.p, si1.n
            d = p1 - si.p
            r2 = dr.squared_norm(d)
            wdir = d * dr.rsqrt(r2)
            ok = hit & (r2 > 0) & (dr.dot(si.n, wdir) > 0) & (dr.dot(n1, -wdir) > 0) & dr.any(pw != 0)
            ok &= ~scene.ray_test(si.spawn_ray_to(p1), ok)
            fx = bsdf_x.eval(ctx_x, si, si.to_local(wdir), ok)
            f1 = b1.eval(ctx_i, si1, si1.to_local(-wdir), ok)
            r2c = dr.maximum(r2, r2_min)
            c = pw * f1 * fx * (scale / r2c)
            if mis is not None and mis[0] == "camera":  # this vertex was sampled from the last: balance against the ghost
                p_cam = sel * mis[1]
                l_spot = b1.pdf(ctx_i, si1, si1.to_local(-wdir), ok)
                p_ghost = mis[2] * l_spot / r2c
                p_ghost = dr.select(r2 > self.ghost_min_m ** 2, p_ghost, 0.0)  # the ghosts' domain (see _ghosts)
                p_light = 0.0
                if mis[3] is not None:  # a light path: spot -> here -> the camera path back (light_paths)
                    Z, gback, lt_scale, _ = mis[3]
                    l_here = bsdf_x.pdf(ctx_x, self._facing(si, si.to_local(wdir)), si.wi, ok)
                    p_light = p_cam * (lt_scale / M) * l_spot * (dr.dot(si.n, wdir) / r2c) * l_here * gback * Z
                c *= _mis(p_cam, p_ghost, p_light)
            elif mis is not None:  # a ghost spot: the light sampled it; the camera could have, from here
                p_cam = mis[1] * bsdf_x.pdf(ctx_x, si, si.to_local(wdir), ok) / r2c
                p_ghost = sel * dr.gather(mi.Float, vp["q"], j)
                p_light = 0.0
                if mis[2] is not None:  # the same path from a light path: ghost -> here -> the camera path back
                    Z, gback, lt_scale, deep_vertex = mis[2]
                    l_ghost = b1.pdf(ctx_i, si1, si1.to_local(-wdir), ok)
                    back = (bsdf_x.pdf(ctx_r, self._facing(si, si.to_local(wdir)), si.wi, ok) * gback) if deep_vertex else 1.0
                    p_light = p_ghost * (lt_scale / M) * l_ghost * (dr.dot(si.n, wdir) / r2c) * back * Z
                c *= _mis(p_ghost, p_cam, p_light)
            acc += dr.select(ok, c, 0.0)
            return m + 1, acc

        _, acc = dr.while_loop((mi.UInt32(0), dr.zeros(mi.Spectrum, dr.width(si.p))), lambda m, acc: m < M, body)
        return acc

    def _ghosts(self, vp, seed: int):
        """Ghost spots: where each lit spot's own lobe sends its light (``ghosts`` records a beam).

        Per beam, ``ghosts`` sub-rays (at random) each sample their spot's BSDF toward the wall:
        on polished steel this is the laser's specular reflection, a bright second spot a few mm
        wide that a camera path can only find by chance. Each record carries the power that
        reaches it (``P f cos / pdf``) and ``q = pdf / r^2``, the area density of that sampling
        (for the multiple importance weights, :meth:`_nee`)."""
        mi, dr = self.mi, self.dr
        K, S, N = self.K, self.S, self.ghosts
        rng = np.random.default_rng([int(seed) & 0xFFFFFFFF, 0x6AC])
        j = _u32(mi, (np.repeat(np.arange(K), N) * S + rng.integers(0, S, K * N)).astype(np.uint32))
        f32 = lambda a: _f32(mi, a)
        si1, b1, pw = self._spot_records(vp, j)
        ctx_i = mi.BSDFContext(mi.TransportMode.Importance)
        ok = dr.any(pw != 0)
        bs, bw = b1.sample(ctx_i, si1, f32(rng.random(K * N)), mi.Point2f(f32(rng.random(K * N)), f32(rng.random(K * N))), ok)
        wo = si1.to_world(bs.wo)
        ok &= (mi.Frame3f.cos_theta(bs.wo) > 0) & (dr.dot(si1.n, wo) > 0) & dr.any(bw != 0)
        ray = si1.spawn_ray(wo)
        si2 = self.r.scene.ray_intersect(ray, ok)
        ok &= si2.is_valid() & (dr.dot(si2.n, -wo) > 0)
        # only ghosts farther than ghost_min_m from their spot: nearer, the camera's strategy alone
        # (a ghost beside its own spot and beside the pixel's point is a 1/r^2 firefly for both)
        ok &= si2.t > self.ghost_min_m
        q = b1.pdf(ctx_i, si1, bs.wo, ok) / dr.maximum(dr.square(si2.t), self.min_dist_m ** 2)
        gp = {"p": si2.p, "n": si2.n, "wi": -wo, "w": dr.select(ok, pw * bw, 0.0), "bsdf": si2.bsdf(ray), "uv": si2.uv,
              "q": dr.select(ok, q, 0.0), "per_beam": N}
        dr.eval(gp["p"], gp["n"], gp["wi"], gp["w"], gp["uv"], gp["q"])
        return gp

    # --- all ------------------------------------------------------------------------------------
    def render(self, seed: int, spp: int) -> np.ndarray:
        """The full image, (H, W, C) float32, same layout and units as ``mi.render``."""
        import time

        mi = self.mi
        t0 = time.perf_counter()
        img = self.direct(seed)
        t1 = time.perf_counter()
        if self.split_depth >= 3:
            # the gather averages camera rays per pixel, outside the film's filter: the lens PSF
            # is applied here (the direct dots got it from the film)
            from .optics import apply_psf

            self.light_part = None
            img = img + apply_psf(self.gather(seed), self.r.camera.psf_sigma_px)
            if self.light_part is not None:  # splatted through the film's filter, like the direct dots
                img = img + self.light_part
        t2 = time.perf_counter()
        if self.residual:
            full = np.array(mi.render(self.r.scene, spp=spp, seed=int(seed)), np.float64)
            low = np.array(mi.render(self.r.scene, integrator=self._ptr_split, spp=spp, seed=int(seed)), np.float64)
            img = img + (full - low)
        t3 = time.perf_counter()
        self.stats = {"direct": t1 - t0, "gather": t2 - t1, "residual": t3 - t2}
        if self.glow_cache is not None:
            self.stats["glow_cache"] = dict(self.glow_cache.stats)
        return img.astype(np.float32)
