"""Light paths for the split estimator: the lit spots' light traced through the walls and joined to the camera.

Why
---
On polished and machined steel the split's camera-side strategies (:mod:`.direct`) leave
single-pixel fireflies at depths 5-8 (`docs/camera.md`, "Light paths"). A dissected one: the
camera path had followed a near-mirror chain of four wall points, and its last point lay in the
laser's specular reflection. The gather there evaluates *two* peaked lobes that nothing sampled:
the last wall point's (toward the spot) and the spot's (toward the wall). The ghost strategy has
the same trouble one vertex back. A light path samples the spot's lobe and every wall lobe along
the chain, and evaluates only one, at the wall point that it joins to the camera, whose other
end (the pinhole) is smooth. So each of the three strategies is good where the others are not.

The strategy
------------
``n_L`` paths a frame (``render.light_paths`` a pixel, as ptracer's ``spp``). Each picks a beam uniformly and one of its
sub-ray spots (the gather's own spot set), samples the spot's BSDF in importance mode and walks
on, sampling each wall's BSDF. At every vertex ``z_m`` from the second on (depth ``m + 2 >= 4``;
depth 3 stays the camera's exact gather) it joins the camera: ``sensor.sample_direction``, a
shadow ray, and a splat of ``P K / n_L * prod(BSDF weights) * f(z_m -> camera) * W * pixels``
(ptracer's camera connection). At the joined vertex only the lobes that the camera path samples
there count: with the glow cache the cache has the diffuse lobe.

Weights
-------
Three strategies make the same path ``camera -> x_1 .. x_k -> spot`` (k >= 2): (1) the camera path
and the spot gathered at ``x_k``, (2) the camera path to ``x_{k-1}`` and a ghost spot at ``x_k``
gathered there, (3) a light path. Their densities, per unit area at every vertex:

* ``p1 = n_c g (M_k / K) D0 prod_{i<k} c_i G(x_i -> x_{i+1})``
* ``p2 = n_c g' (M_g / K) D0 prod_{i<k-1} c_i G(x_i -> x_{i+1}) l_s G(s -> x_k)``
* ``p3 = (n_L / K) l_s G(s -> x_k) prod_{i=2..k} l_i G(x_i -> x_{i-1})``

with ``n_c`` camera paths a frame, ``g`` the glossy continuations (1 for the first vertex's
ghosts), ``M`` the beams a vertex gathers, ``D0`` the pinhole's area density of ``x_1``
(:meth:`.direct.SplitEstimator._camera_pdf`), ``c_i`` the camera path's BSDF density at ``x_i``
(radiance, toward ``x_{i+1}``), ``l_i`` the light path's (importance, toward ``x_{i-1}``), ``l_s``
the spot's, and ``G = |cos| / max(r^2, r_min^2)`` at the far end. Each strategy's weight is the
balance heuristic ``p / (p1 + p2 + p3)``. The ratios are carried along each path, never the
products: the camera walk carries ``Z = prod l G / prod c G`` (:meth:`.direct.SplitEstimator._walk`),
the light walk ``Y``, its reciprocal form, here. ``p2`` is 0 where the ghosts are off or the
ghost would lie within ``ghost_min_m`` of its spot (their domain). The weights sum to 1 for every
path, so the estimate stays unbiased (tested: the image's mean with and without light paths).

Pinhole cameras only (a thin lens's density of ``x_1`` is not the film's: refused in the config).
"""

from __future__ import annotations

import numpy as np


def light_image(split, vp, gp, seed: int, lt: dict) -> np.ndarray:
    """The light paths' weighted splats, film layout (H, W, C), through the film's filter (the PSF)."""
    from .direct import _f32, _u32

    mi, dr = split.mi, split.dr
    scene, sensor, film = split.r.scene, split.sensor, split.film
    K, S, nL = split.K, split.S, split.light_paths_total
    r2_min = split.min_dist_m ** 2
    deep = float(min(split.deep_vpls, K))
    g, nc = lt["g"], lt["nc"]
    ctx_i = mi.BSDFContext(mi.TransportMode.Importance)
    ctx_r = mi.BSDFContext(mi.TransportMode.Radiance)
    cache = split.glow_cache
    if cache is not None:  # the joined vertex: only the lobes the camera path samples there (the cache has the rest)
        ctx_cam_r = cache.ctx_other
        ctx_cam_i = mi.BSDFContext(mi.TransportMode.Importance, ctx_cam_r.type_mask, ctx_cam_r.component)
    else:
        ctx_cam_r, ctx_cam_i = ctx_r, ctx_i
    rng = np.random.default_rng([int(seed) & 0xFFFFFFFF, 0x11A])
    rnd = lambda: _f32(mi, rng.random(nL))
    j = _u32(mi, (rng.integers(0, K, nL) * S + rng.integers(0, S, nL)).astype(np.uint32))
    s0, b0, pw = split._spot_records(vp, j)
    ok = dr.any(pw != 0)
    bs, bw = b0.sample(ctx_i, s0, rnd(), mi.Point2f(rnd(), rnd()), ok)
    wo = s0.to_world(bs.wo)
    ok &= (mi.Frame3f.cos_theta(bs.wo) > 0) & (dr.dot(s0.n, wo) > 0) & dr.any(bw != 0)
    ray = s0.spawn_ray(wo)
    si = scene.ray_intersect(ray, ok)
    ok &= si.is_valid() & (dr.dot(si.n, -wo) > 0)
    t2c = dr.maximum(dr.square(si.t), r2_min)
    l_s_G = bs.pdf * dr.abs(dr.dot(si.n, wo)) / t2c
    Y = 1.0 / dr.maximum(l_s_G, 1e-30)
    ghost_domain = mi.Bool(gp is not None) & (si.t > split.ghost_min_m)
    gback = dr.abs(dr.dot(s0.n, wo)) / t2c
    beta = pw * (K / nL) * bw
    inv_l1G = ghost_fac = None
    W, H = split.size
    npix = float(W * H)
    film.prepare([])
    block = film.create_block(mi.ScalarVector2u(0), True, False)
    block.set_offset(film.crop_offset())
    block.set_coalesce(False)
    last = split.split_depth - 2  # the wall vertices of the longest path
    for m in range(1, last + 1):
        bsdf = si.bsdf(ray)
        if m >= 2:  # join z_m to the camera: a path of depth m + 2
            ds, w_sensor = sensor.sample_direction(si, mi.Point2f(rnd(), rnd()), ok)
            okc = ok & (ds.pdf > 0)
            okc &= ~scene.ray_test(si.spawn_ray_to(ds.p), okc)
            wc = si.to_local(ds.d)
            okc &= dr.dot(si.n, ds.d) * mi.Frame3f.cos_theta(wc) > 0
            f = bsdf.eval(ctx_cam_i, si, wc, okc)
            d0 = split._camera_pdf(-ds.d) * dr.abs(dr.dot(si.n, ds.d)) / dr.maximum(dr.square(ds.dist), 1e-30)
            c_cam = bsdf.pdf(ctx_cam_r, split._facing(si, wc), si.wi, okc)
            common = nc * d0 * c_cam * gback * Y / nL  # p1 / p3 without g M
            p1 = g * deep * common
            p2 = nc * split.first_ghosts * d0 * inv_l1G / nL if m == 2 else g * deep * common * ghost_fac  # the first vertex's ghosts: gathered once
            p2 = dr.select(ghost_domain, p2, 0.0)
            w3 = 1.0 / (1.0 + p1 + p2)
            w3 = dr.select(dr.isnan(w3), 0.0, w3)  # 0 * inf where a density ratio overflowed
            value = beta * f * w_sensor * (npix * w3)
            block.put(ds.uv + mi.Vector2f(block.offset()), si.wavelengths, value, mi.Float(1.0), mi.Float(0.0), okc)
        if m == last:
            break
        bs, bw = bsdf.sample(ctx_i, si, rnd(), mi.Point2f(rnd(), rnd()), ok)
        wo = si.to_world(bs.wo)
        ok &= (dr.dot(si.n, wo) * mi.Frame3f.cos_theta(bs.wo) > 0) & dr.any(bw != 0)
        c_m = bsdf.pdf(ctx_r, split._facing(si, bs.wo), si.wi, ok) if m >= 2 else None
        si_prev = si
        ray = si.spawn_ray(wo)
        si = scene.ray_intersect(ray, ok)
        ok &= si.is_valid()
        t2c = dr.maximum(dr.square(si.t), r2_min)
        lg = dr.maximum(bs.pdf * dr.abs(dr.dot(si.n, wo)) / t2c, 1e-30)
        Y = Y * (c_m * gback if m >= 2 else 1.0) / lg
        if m == 1:
            inv_l1G = 1.0 / lg
        if m == 2:  # the ghost strategy's share for longer paths: l_s G(s -> z_1) / (c_2 G(z_2 -> z_1))
            ghost_fac = l_s_G / dr.maximum(c_m * gback, 1e-30)
        gback = dr.abs(dr.dot(si_prev.n, wo)) / t2c
        beta *= bw
        dr.eval(si, Y, gback, beta, ok)  # one kernel a bounce
    film.put_block(block)
    return np.array(film.develop(), dtype=np.float64)
