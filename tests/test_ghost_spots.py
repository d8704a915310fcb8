"""Ghost spots of the split estimator (``render.ghost_spots``, pipescan/camera/direct.py).

A lit spot on a glossy wall sends most of its light along its own lobe, to a bright second spot
across the pipe; a camera path finds it only by chance. The ghost spots are that second spot sampled
from the light, gathered at the camera path's vertices, and weighted against the camera's own
strategy by multiple importance sampling. Checked here (160x120, 32 dots, straight 100 mm pipe):
* the records themselves: on the wall, carrying the wall's albedo of the beam's power;
* the image's mean is unchanged (the weights of the two strategies sum to one for every path);
* the glossy background's render noise falls;
* the config.
"""

from __future__ import annotations

import numpy as np
import pytest

from pipescan.camera.render import render_noise
from pipescan.errors import ConfigError

from helpers import straight_spec
from test_glow_cache import _means, _renderer


def test_ghost_records_lie_on_the_wall_and_carry_the_albedo(tmp_path):
    """Lambertian grey (albedo 0.5): a diffuse lobe's sample weight is its albedo, so the ghosts'
    mean power is 0.5 P, less the ghosts within ``ghost_min_m`` of their spot, which are dropped
    (the camera paths keep those); every record is a hit on the 50 mm wall."""
    r, _, T = _renderer("lambertian_grey", tmp_path, glow_cache_px=0, ghost_spots=64)
    sp = r._split
    r.set_pose(T)
    gp = sp._ghosts(sp._vpls(3), 3)
    w = np.array(gp["w"][0], np.float64)
    p = np.stack([np.array(gp["p"][c], np.float64) for c in range(3)], -1)
    ok = w > 0
    P = r.laser.powers_W(r.ring.n)[0]
    assert ok.mean() > 0.8  # few dropped: a cosine lobe seldom lands within 10 mm of its spot
    assert w[ok].mean() == pytest.approx(0.5 * P, rel=1e-4)  # the weight of a Lambertian sample: exactly the albedo
    axis = np.asarray(T)[:3, :3].T @ (p[ok] - np.asarray(T)[:3, 3]).T  # robot frame: x along the pipe
    radius = np.hypot(axis[1], axis[2])
    assert np.all(np.abs(radius - 0.05) < 1e-3), (radius.min(), radius.max())
    q = np.array(gp["q"], np.float64)
    assert np.all(q[ok] > 0) and np.all(q[~ok] == 0)


@pytest.mark.parametrize("material", ["machined_steel", "mill_scale_steel"])
def test_ghosts_keep_the_mean(material, tmp_path):
    """Ghosts and the glow cache together against neither (4 seeds each; measured 2026-12-24 with
    8 seeds, ghosts alone: machined 0.998 of the plain image's total, mill scale 0.9998)."""
    plain, _, T = _renderer(material, tmp_path, glow_cache_px=0, ghost_spots=0)
    both, _, _ = _renderer(material, tmp_path, glow_cache_px=8, glow_cache_paths=256, ghost_spots=16)
    a, bg = _means(plain, T, (1, 2, 3, 4))
    b, _ = _means(both, T, (1, 2, 3, 4))
    assert b.sum() == pytest.approx(a.sum(), rel=0.01)
    assert b[bg].mean() == pytest.approx(a[bg].mean(), rel=0.03)


def test_ghosts_cut_the_glossy_background_noise(tmp_path):
    """Machined steel (GGX alpha 0.1), background render noise against the sensor's at the
    metered exposure, without and with 16 ghosts a beam, no light paths (measured 2026-12-24: 4.98 and 1.67; at
    320x240 with 127 dots 5.9 and 2.5). The rest is the middle vertex of a glossy chain, whose lobe
    neither strategy samples (docs/camera.md)."""
    plain, cam, T = _renderer("machined_steel", tmp_path, glow_cache_px=0, ghost_spots=0, light_paths=0)
    ghost, _, _ = _renderer("machined_steel", tmp_path, glow_cache_px=0, ghost_spots=16, light_paths=0)
    a = render_noise(plain, cam, T, seeds=(1, 2), exposure_s="auto")["background"]
    b = render_noise(ghost, cam, T, seeds=(1, 2), exposure_s="auto")["background"]
    print("machined background ratio without / with ghosts:", a["ratio"], b["ratio"])
    assert b["ratio"] < 0.6 * a["ratio"], (a, b)


def test_glossy_paths_keep_the_mean_and_split_the_variance(tmp_path):
    """``render.glossy_paths``: each pixel's path past its first vertex's glossy lobes continued g
    times at 1/g of the weight (the first vertex's ghosts gathered once). Machined steel,
    background: the mean unchanged (4 seeds), the render noise down by about sqrt(g) (measured
    2026-12-24 at 320x240 with 127 dots: 2.18 at g = 1, 1.18 at g = 4)."""
    one, cam, T = _renderer("machined_steel", tmp_path, glow_cache_px=8, glow_cache_paths=64, light_paths=0)
    four, _, _ = _renderer("machined_steel", tmp_path, glow_cache_px=8, glow_cache_paths=64, glossy_paths=4, light_paths=0)
    assert four._split.glossy_paths == 4
    a, bg = _means(one, T, (1, 2, 3, 4))
    b, _ = _means(four, T, (1, 2, 3, 4))
    assert b.sum() == pytest.approx(a.sum(), rel=0.01)
    assert b[bg].mean() == pytest.approx(a[bg].mean(), rel=0.03)
    n1 = render_noise(one, cam, T, seeds=(1, 2), exposure_s="auto")["background"]["ratio"]
    n4 = render_noise(four, cam, T, seeds=(1, 2), exposure_s="auto")["background"]["ratio"]
    print("machined background ratio, glossy_paths 1 / 4:", n1, n4)
    assert n4 < 0.75 * n1, (n1, n4)


@pytest.mark.parametrize("render", [{"ghost_spots": 8}, {"glossy_paths": 2}, {"estimator": "split", "glossy_paths": 0}, {"estimator": "split", "ghost_spots": -1},
                                    {"estimator": "split", "ghost_spots": 2.5}, {"estimator": "split", "ghost_spots": True}])
def test_bad_ghost_settings_are_named(render, tmp_path):
    from pipescan.render import prepare

    with pytest.raises(ConfigError) as e:
        prepare({"network": str(straight_spec(tmp_path, "lambertian_grey")), "render": render})
    assert next(iter(k for k in render if k != "estimator")) in str(e.value)
