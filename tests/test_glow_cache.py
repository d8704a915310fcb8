"""The glow cache of the split estimator (``render.glow_cache_px``, pipescan/camera/glow_cache.py).

* the interpolation by itself: nodes that cover the image's edges, an exponential glow read back
  exactly (log interpolation), a cache point on another surface refused, a pixel with none flagged;
* rendered (160x120, 32 dots, straight 100 mm pipe): the cache keeps the uncached estimator's mean
  (it moves light between estimators, it adds none) on a Lambertian, a conductor blend and a rough
  plastic wall, and cuts the background's render noise on the diffuse walls;
* the config: only with the split estimator, ``auto`` by default there, bad values named.
"""

from __future__ import annotations

import numpy as np
import pytest

from pipescan.camera.glow_cache import CacheField, _cell, _nodes
from pipescan.camera.render import render_noise
from pipescan.errors import ConfigError

from helpers import straight_spec


# --- the interpolation ------------------------------------------------------------------------
@pytest.mark.parametrize("size,spacing", [(160, 8), (161, 16), (640, 32), (7, 16), (1, 4)])
def test_nodes_cover_every_pixel(size, spacing):
    xs = _nodes(size, spacing)
    assert xs[0] == 0.5 and xs[-1] == size - 0.5
    assert np.all(np.diff(xs) <= spacing) and np.all(np.diff(xs) > 0)
    x = np.arange(size) + np.linspace(0.0, 0.999, size)  # any film position
    i0, i1, f = _cell(xs, x)
    assert np.all((f >= 0) & (f <= 1))
    inside = (x >= xs[0]) & (x <= xs[-1])
    assert np.allclose((xs[i0] + f * (xs[i1] - xs[i0]))[inside], x[inside])


def _plane_field(a=0.03, b=-0.05, mm_per_px=0.5):
    xs, ys = _nodes(64, 8), _nodes(48, 8)
    X, Y = np.meshgrid(xs, ys)
    p = np.stack([X.ravel(), Y.ravel(), np.zeros(X.size)], -1) * mm_per_px * 1e-3
    n = np.tile([0.0, 0.0, 1.0], (X.size, 1))
    g = np.exp(a * X.ravel() + b * Y.ravel())
    C = np.stack([g, 0.05 * X.ravel() + 1.0, np.zeros(X.size)], -1)  # exponential, linear, zero
    return CacheField(xs, ys, p, n, np.ones(X.size, bool), C), (a, b, mm_per_px)


def test_lookup_reads_an_exponential_glow_exactly():
    f, (a, b, s) = _plane_field()
    rng = np.random.default_rng(3)
    X, Y = rng.uniform(0, 64, 500), rng.uniform(0, 48, 500)
    p = np.stack([X, Y, np.zeros_like(X)], -1) * s * 1e-3
    n = np.tile([0.0, 0.0, 1.0], (500, 1))
    glow, need = f.lookup(p, n, X, Y, np.ones(500, bool))
    assert not need.any()
    Xc, Yc = np.clip(X, 0.5, 63.5), np.clip(Y, 0.5, 47.5)  # beyond the outer nodes it is held
    assert np.allclose(glow[:, 0], np.exp(a * Xc + b * Yc), rtol=1e-9)
    line = 0.05 * Xc + 1.0  # the log interpolation of a line: a geometric mean, a little below it
    assert np.all(glow[:, 1] <= line * (1 + 1e-12)) and np.allclose(glow[:, 1], line, rtol=0.02)
    assert np.all(glow[:, 2] == 0.0)  # a zero corner: linear, no log(0)


def test_lookup_refuses_a_cache_point_on_another_surface():
    f, (_a, _b, s) = _plane_field()
    X, Y = np.array([12.0]), np.array([12.0])  # between nodes (8.5, 16.5) x (8.5, 16.5)
    p = np.array([[12.0, 12.0, 0.0]]) * s * 1e-3
    n = np.array([[0.0, 0.0, 1.0]])
    ref, _ = f.lookup(p, n, X, Y, np.ones(1, bool))
    nx = len(f.xs)
    k = 1 * nx + 1  # the node at (8.5, 8.5)
    for name, change in (("behind", lambda g: g.p.__setitem__(k, g.p[k] + [0, 0, 5e-3])),
                         ("turned", lambda g: g.n.__setitem__(k, [1.0, 0.0, 0.0])),
                         ("no hit", lambda g: g.valid.__setitem__(k, False))):
        g, _ = _plane_field()
        g.C[k] *= 100.0  # a foreign glow: must not leak in
        change(g)
        glow, need = g.lookup(p, n, X, Y, np.ones(1, bool))
        assert not need[0], name
        assert glow[0, 0] == pytest.approx(ref[0, 0], rel=0.2), name  # the other three corners
        assert glow[0, 0] < 2 * ref[0, 0], name
    g, _ = _plane_field()
    g.valid[:] = False
    glow, need = g.lookup(p, n, X, Y, np.ones(1, bool))
    assert need[0] and np.all(glow == 0)
    _, need = g.lookup(p, n, X, Y, np.zeros(1, bool))  # no hit at the pixel: nothing to fill
    assert not need[0]


# --- rendered -------------------------------------------------------------------------------------
def _renderer(material, tmp_path, **render):
    from pipescan import backend
    from pipescan.render import build_sensors, prepare
    from pipescan.trajectory import frames

    cfg = {"network": str(straight_spec(tmp_path, material)), "chord_tol_mm": 0.2, "seed": 5,
           "trajectory": {"start_m": 0.5, "max_frames": 1}, "ring_head": {"count": 32},
           "camera": {"width": 160, "height": 120, "fov_x_deg": 90}, "sensor": {"preset": "imx477"},
           "render": {"estimator": "split", "light_paths": 0} | render}  # light paths off unless a test asks (tests/test_light_paths.py)
    setup = prepare(cfg)
    backend.select_variant(*setup.backend)
    r, _ = build_sensors(setup)
    return r, setup.sensor, next(iter(frames(setup.network, setup.trajectory)))[2]


def _means(r, T, seeds):
    """Mean image over seeds, and the background mask (farther than 4 px from every dot)."""
    img = np.mean([r.render(T, seed=s)["radiance"][..., 0].astype(np.float64) for s in seeds], axis=0)
    hits = r.beam_hits()
    uv = r.project(hits["points"][hits["valid"]])
    ys, xs = np.mgrid[0:img.shape[0], 0:img.shape[1]]
    d = np.min([np.hypot(xs - u, ys - v) for u, v in uv if np.isfinite(u)], axis=0)
    return img, d > 4


@pytest.mark.parametrize("material", ["lambertian_white", "mill_scale_steel", "pvc"])
def test_cache_keeps_the_mean(material, tmp_path):
    """The same light as without the cache: the image's total within 1 %, the background's
    mean within 3 % (each averaged over 3 seeds; the uncached background is the noisy one).
    Three wall models: Lambertian, a conductor blend (its glossy child still walks, its diffuse
    child is read from the cache) and a rough plastic (separable Fresnel transmission)."""
    plain, _, T = _renderer(material, tmp_path, glow_cache_px=0)
    cached, _, _ = _renderer(material, tmp_path, glow_cache_px=8, glow_cache_paths=256)
    assert plain._split.glow_cache is None and cached._split.glow_cache.spacing_px == 8
    a, bg = _means(plain, T, (1, 2, 3))
    b, _ = _means(cached, T, (1, 2, 3))
    assert b.sum() == pytest.approx(a.sum(), rel=0.01)
    assert b[bg].mean() == pytest.approx(a[bg].mean(), rel=0.03)
    assert cached._split.stats["glow_cache"]["points"] > 0


@pytest.mark.parametrize("material", ["lambertian_white", "pvc"])
def test_cache_cuts_the_background_noise(material, tmp_path):
    """Background render noise against the sensor's (metered exposure), measured 2026-12-24 with
    this scene (160x120, 32 dots, spacing 8 px, 1024 paths, ghost spots on in both, no light paths): Lambertian white
    3.38 without the cache, 0.27 with it; PVC 1.15 and 0.26. The far wall at the image's centre,
    which sees the lit band at a small solid angle, is the cache's noisiest part. At 640x480 the
    split's defaults give 0.11 and 0.16 (benchmarks/accuracy_render_noise.py)."""
    plain, cam, T = _renderer(material, tmp_path, glow_cache_px=0, light_paths=0)
    cached, _, _ = _renderer(material, tmp_path, glow_cache_px=8, glow_cache_paths=1024, light_paths=0)
    a = render_noise(plain, cam, T, seeds=(1, 2), exposure_s="auto")["background"]
    b = render_noise(cached, cam, T, seeds=(1, 2), exposure_s="auto")["background"]
    print(material, "background ratio without / with the cache:", a["ratio"], b["ratio"])
    assert b["ratio"] < a["ratio"] / 4, (a, b)
    assert b["ratio"] <= 1 / 3, b


def test_auto_spacing_and_no_diffuse_lobe(tmp_path):
    r, _, _ = _renderer("lambertian_grey", tmp_path)  # the split's default: auto
    c = r._split.glow_cache
    assert c.spacing_px == 8 and c.paths == 1024 and not c.other_lobes  # 160 / 20; a pure diffuse wall
    r, _, _ = _renderer("mill_scale_steel", tmp_path, glow_cache_paths=16)
    assert r._split.glow_cache.other_lobes and r._split.glow_cache.paths == 16


# --- the config ------------------------------------------------------------------------------------
@pytest.mark.parametrize("render,field", [
    ({"estimator": "ptracer", "glow_cache_px": 8}, "glow_cache_px"),
    ({"spp": 2, "glow_cache_paths": 64}, "glow_cache_paths"),  # ptracer (the default estimator with a fixed spp)
    ({"estimator": "split", "glow_cache_px": -1}, "glow_cache_px"),
    ({"estimator": "split", "glow_cache_px": True}, "glow_cache_px"),
    ({"estimator": "split", "glow_cache_px": "fine"}, "glow_cache_px"),
    ({"estimator": "split", "glow_cache_paths": 1000}, "glow_cache_paths"),
    ({"estimator": "split", "glow_cache_paths": 0}, "glow_cache_paths"),
])
def test_bad_glow_cache_settings_are_named(render, field, tmp_path):
    from pipescan.render import prepare

    cfg = {"network": str(straight_spec(tmp_path, "lambertian_grey")), "render": render,
           "camera": {"width": 64, "height": 48}}
    with pytest.raises(ConfigError) as e:
        prepare(cfg)
    assert field in str(e.value)


def test_cache_keeps_the_mean_at_a_tee(tmp_path):
    """A right tee 80 mm ahead: the branch's opening and its far wall are edges where no cache
    point agrees (the fallback's own cache points) and where the plane test must refuse a point
    behind the opening. Lambertian white (the deepest glow), 3 seeds each. Measured 2026-12-24:
    264 pixels fall back, total 0.995, background 1.000 of the uncached estimator's."""
    from pipescan import backend
    from pipescan.render import build_sensors, prepare
    from pipescan.trajectory import frames

    spec = tmp_path / "tee.yaml"
    spec.write_text("name: tee\nbore_mm: 100\nwall_mm: 4\nmaterial: lambertian_white\nsegments:\n"
                    "  - {kind: straight, length_mm: 400}\n"
                    "  - {kind: tee, branch: right, run: open, follow: run, length_mm: 200, stub_length_mm: 250}\n"
                    "  - {kind: straight, length_mm: 400}\n")
    out = []
    for px in (0, 8):
        cfg = {"network": str(spec), "chord_tol_mm": 0.2, "seed": 5, "trajectory": {"start_m": 0.25, "max_frames": 1},
               "ring_head": {"count": 32}, "camera": {"width": 160, "height": 120, "fov_x_deg": 90},
               "render": {"estimator": "split", "glow_cache_px": px, "glow_cache_paths": 256}, "sensor": {"preset": "imx477"}}
        setup = prepare(cfg)
        backend.select_variant(*setup.backend)
        r, _ = build_sensors(setup)
        T = next(iter(frames(setup.network, setup.trajectory)))[2]
        out.append((r, _means(r, T, (1, 2, 3))))
    (_, (a, bg)), (cached, (b, _)) = out
    print("tee: fallback", cached._split.glow_cache.stats, "total", b.sum() / a.sum(), "background", b[bg].mean() / a[bg].mean())
    assert cached._split.glow_cache.stats["fallback_pixels"] > 0  # the edges are there
    assert b.sum() == pytest.approx(a.sum(), rel=0.015)
    assert b[bg].mean() == pytest.approx(a[bg].mean(), rel=0.03)


def test_cache_keeps_the_far_wall(tmp_path):
    """The image's centre looks down the pipe: the far wall's cache points lie 0.1-1 m apart on
    one line of the wall, so the normal and plane tests pass them, and only the validity radius
    (Ward's harmonic mean distance) keeps them apart. Measured 2026-12-24, Lambertian white, the
    central 12 px, 3 seeds: 1.08 of the uncached mean with it, 1.52 without (a bow-tie of glow)."""
    plain, _, T = _renderer("lambertian_white", tmp_path, glow_cache_px=0)
    cached, _, _ = _renderer("lambertian_white", tmp_path, glow_cache_px=8, glow_cache_paths=256)
    a, _ = _means(plain, T, (1, 2, 3))
    b, _ = _means(cached, T, (1, 2, 3))
    H, W = a.shape
    ys, xs = np.mgrid[0:H, 0:W]
    centre = np.hypot(xs - W / 2, ys - H / 2) < 12
    assert b[centre].mean() == pytest.approx(a[centre].mean(), rel=0.2)
