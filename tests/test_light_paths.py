"""Light paths of the split estimator (``render.light_paths``, pipescan/camera/light_paths.py).

Light traced from the lit spots through the walls and joined to the camera: a third strategy
for the paths of depth >= 4, weighted against the camera path's gather and its ghost spots by
the balance heuristic. Checked here (160x120, 32 dots, straight 100 mm pipe):
* the pinhole's direction density, on which the weights rest, against Mitsuba's own camera rays;
* the image's mean is unchanged: the three weights sum to one for every path;
* the glossy background's render noise falls on polished steel;
* the config.
"""

from __future__ import annotations

import numpy as np
import pytest

from pipescan.camera.render import render_noise
from pipescan.errors import ConfigError

from helpers import straight_spec
from test_glow_cache import _means, _renderer


def test_camera_density_is_the_films(tmp_path):
    """``_camera_pdf`` is the density of the camera's own rays: over film positions drawn
    uniformly (``sensor.sample_ray``), the mean of 1 / pdf is the frustum's solid angle,
    4 asin(sin a sin b) for half-angles a, b; over uniform directions on the sphere the density
    integrates to 1; outside the frustum it is 0."""
    import drjit as dr
    import mitsuba as mi

    r, _, T = _renderer("lambertian_grey", tmp_path, light_paths=1)
    sp = r._split
    r.set_pose(T)
    rng = np.random.default_rng(7)
    n = 200_000
    f32 = lambda a: mi.Float(np.ascontiguousarray(a, np.float32))
    ray, _ = sp.sensor.sample_ray(mi.Float(0.0), mi.Float(0.5), mi.Point2f(f32(rng.random(n)), f32(rng.random(n))), mi.Point2f(0.5, 0.5))
    pdf = np.array(sp._camera_pdf(ray.d), np.float64)
    assert np.all(pdf > 0)
    a = np.arctan(1.0)  # 90 deg across
    b = np.arctan(np.tan(a) * 120 / 160)
    assert np.mean(1.0 / pdf) == pytest.approx(4 * np.arcsin(np.sin(a) * np.sin(b)), rel=2e-3)
    u = rng.normal(size=(n, 3))
    u /= np.linalg.norm(u, axis=1)[:, None]
    d = mi.Vector3f(f32(u[:, 0]), f32(u[:, 1]), f32(u[:, 2]))
    q = np.array(sp._camera_pdf(d), np.float64)
    assert np.mean(q) * 4 * np.pi == pytest.approx(1.0, abs=0.02)
    fwd = np.array((sp.sensor.world_transform() @ mi.Vector3f(0, 0, 1)).numpy()).ravel()
    assert np.all(q[u @ fwd < 0] == 0)
    dr.eval()


@pytest.mark.parametrize("material", ["polished_steel", "machined_steel"])
def test_light_paths_keep_the_mean(material, tmp_path):
    """With light paths, the camera's two strategies give up the share that the light paths take:
    the image's total within 1 % and the background's mean within 3 % of the image without them
    (4 seeds each). The camera side gathers 2 beams a vertex here, so that the light paths take
    a share large enough for a wrong weight to show: 3.8 % of polished steel's image at 16 light
    paths a pixel, the total 0.998 of the plain one (measured 2026-12-24; 2 % at the defaults)."""
    kw = dict(glow_cache_px=8, glow_cache_paths=64, ghost_spots=16)
    plain, _, T = _renderer(material, tmp_path, light_paths=0, **kw)
    light, _, _ = _renderer(material, tmp_path, light_paths=16, **kw)
    plain._split.deep_vpls = light._split.deep_vpls = 2
    a, bg = _means(plain, T, (1, 2, 3, 4))
    b, _ = _means(light, T, (1, 2, 3, 4))
    share = light._split.light_part[..., 0].sum() / b.sum()  # the last seed's light paths against the mean image
    print(material, "total", b.sum() / a.sum(), "background", b[bg].mean() / a[bg].mean(), "light share", share)
    assert share > 0.02
    assert b.sum() == pytest.approx(a.sum(), rel=0.01)
    assert b[bg].mean() == pytest.approx(a[bg].mean(), rel=0.03)


def test_light_paths_cut_the_polished_dot_noise(tmp_path):
    """Polished steel (GGX alpha 0.05): the render's variance in the dots' region, over 4 seeds,
    without and with 4 light paths a pixel. The camera path's fireflies there are near-mirror
    chains whose last two lobes it evaluates; a light path samples them (measured 2026-12-24, 8
    seeds, against the sensor at the metered exposure: dots 2.9 -> 1.1, background 0.96 -> 0.87;
    machined steel 0.66 -> 0.44 and 1.47 -> 1.16)."""
    plain, _, T = _renderer("polished_steel", tmp_path, light_paths=0)
    light, _, _ = _renderer("polished_steel", tmp_path, light_paths=4)
    seeds = range(100, 104)
    a = np.array([plain.render(T, seed=s)["radiance"][..., 0] for s in seeds], np.float64)
    b = np.array([light.render(T, seed=s)["radiance"][..., 0] for s in seeds], np.float64)
    hits = plain.beam_hits()
    uv = plain.project(hits["points"][hits["valid"]])
    ys, xs = np.mgrid[0:a.shape[1], 0:a.shape[2]]
    dots = np.min([np.hypot(xs - u, ys - v) for u, v in uv if np.isfinite(u)], axis=0) <= 3
    va, vb = a.var(0, ddof=1)[dots].sum(), b.var(0, ddof=1)[dots].sum()
    print("polished dots' render variance, light paths / none:", vb / va)
    assert vb < 0.75 * va, (va, vb)  # 0.49 here; heavy-tailed (8 other seeds: 0.15)
    assert b.mean() == pytest.approx(a.mean(), rel=0.01)


@pytest.mark.parametrize("render", [{"light_paths": 1}, {"estimator": "split", "light_paths": -1},
                                    {"estimator": "split", "light_paths": 2.5}, {"estimator": "split", "light_paths": True}])
def test_bad_light_path_settings_are_named(render, tmp_path):
    from pipescan.render import prepare

    with pytest.raises(ConfigError) as e:
        prepare({"network": str(straight_spec(tmp_path, "lambertian_grey")), "render": render})
    assert "light_paths" in str(e.value)


def test_light_paths_refuse_a_thin_lens(tmp_path):
    """The weights need the pinhole's density of the first vertex: with a thin lens the split's
    default turns them off, and asking for them is refused by name before anything is written."""
    from pipescan import backend
    from pipescan.render import build_sensors, prepare

    cfg = {"network": str(straight_spec(tmp_path, "lambertian_grey")), "ring_head": {"count": 8},
           "camera": {"width": 32, "height": 24, "model": "thinlens"}, "render": {"estimator": "split"}}
    setup = prepare(cfg)
    assert setup.render["light_paths"] == 0
    backend.select_variant(*setup.backend)
    r, _ = build_sensors(setup)
    assert r._split.light_paths == 0
    with pytest.raises(ConfigError) as e:
        prepare(cfg | {"render": {"estimator": "split", "light_paths": 1}})
    assert "light_paths" in str(e.value) and "thinlens" in str(e.value)
