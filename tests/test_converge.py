"""Converged renders (``render.spp: auto``, pipescan.camera.converge): passes until the render noise
is ``noise_target`` of the sensor's temporal noise, checked against an independent measurement.

Scene: 160x120, 32 dots, 100 mm straight pipe, the split estimator (its defaults), IMX477.
"""

import logging

import numpy as np
import pytest

from pipescan.camera.converge import dot_regions, noise_ratios, pass_seed, render_converged
from pipescan.camera.render import dn_per_radiance, render_noise
from pipescan.errors import ConfigError
from test_render_noise import _renderer

pytestmark = pytest.mark.xdist_group("converge")


@pytest.fixture(scope="module")
def mill(tmp_path_factory):
    return _renderer("mill_scale_steel", tmp_path_factory.mktemp("mill"), estimator="split")


def _independent_ratio(r, cam, a, b):
    """render sigma / sensor sigma of two independent estimates ``a``, ``b`` of one frame (their
    difference: var(a - b) / 2 per pixel), as ``render_noise`` measures it."""
    a, b = (np.asarray(x["radiance"][..., 0], np.float64) for x in (a, b))
    g = dn_per_radiance(cam, r.camera.f_number, r.laser.wavelength_nm * 1e-9)
    return noise_ratios(0.5 * (a + b), 0.5 * ((a - b) * g) ** 2, r, cam, dot_regions(r, a.shape))


def test_pass_seeds_are_the_frame_seed_then_distinct():
    seeds = [pass_seed(123, i) for i in range(50)]
    assert seeds[0] == 123 and len(set(seeds)) == 50
    assert seeds == [pass_seed(123, i) for i in range(50)]
    assert all(0 <= s < 2**32 for s in seeds)


def test_the_mean_of_the_passes_and_its_noise_estimate(mill):
    """With max_passes 2 the frame is exactly the mean of the frame-seed render and pass 1's, and its
    recorded render variance is var(A - B) / 4, half of render_noise's single-render figure."""
    r, cam, T = mill
    out = render_converged(r, cam, 5, target=1e-6, max_passes=2, pose=T)  # a target it cannot meet: two passes
    c = out["meta"]["convergence"]
    assert c["passes"] == 2 and not c["converged"] and c["pass_seeds"] == [5, pass_seed(5, 1)]
    a = r.render(T, seed=5)["radiance"]
    b = r.render(T, seed=pass_seed(5, 1))["radiance"]
    # to the film's float32 atomic splats, whose order varies with the threads (measured up to 5e-5
    # of a pixel with two threads; another seed differs by ~10 %)
    assert np.allclose(out["radiance"], (a.astype(np.float64) + b) / 2, rtol=1e-3, atol=1e-5 * float(a.max()))
    single = render_noise(r, cam, T, seeds=(5, pass_seed(5, 1)))
    for region in ("dots", "background"):
        assert c[region]["ratio"] == pytest.approx(single[region]["ratio"] / np.sqrt(2), rel=1e-3)
    assert out["meta"]["spp"] == 2


def test_converged_noise_holds_against_fresh_seeds(mill):
    """The claim checked from outside: two converged frames from different seeds differ as their
    recorded noise says. Mill scale needs 2 passes (one split render is 0.05 / 0.17 of the sensor)."""
    r, cam, T = mill
    a, b = (render_converged(r, cam, s, pose=T) for s in (31, 32))
    for x in (a, b):
        c = x["meta"]["convergence"]
        assert c["converged"] and 2 <= c["passes"] <= 4, c
        assert c["dots"]["ratio"] <= 1 / 3 and c["background"]["ratio"] <= 1 / 3
    ind = _independent_ratio(r, cam, a, b)
    assert ind["dots"]["ratio"] <= 1.25 / 3 and ind["background"]["ratio"] <= 1.25 / 3, ind
    # and the two agree about the noise they have: the estimate is not an artefact of the stop
    claimed = np.sqrt(np.mean([x["meta"]["convergence"]["background"]["ratio"] ** 2 for x in (a, b)]))
    assert ind["background"]["ratio"] == pytest.approx(claimed, rel=0.3), (ind["background"], claimed)


def test_same_seed_same_frame(mill):
    r, cam, T = mill
    a, b = (render_converged(r, cam, 9, pose=T) for _ in range(2))
    assert a["meta"]["convergence"]["passes"] == b["meta"]["convergence"]["passes"]
    assert np.allclose(a["radiance"], b["radiance"], rtol=1e-3, atol=1e-5 * float(a["radiance"].max()))  # atomic splats


def test_not_converged_is_recorded_and_warned(tmp_path, caplog):
    """ptracer at one sample a pass is 3-9x the sensor on mill scale: 3 passes do not reach 1/3."""
    r, cam, T = _renderer("mill_scale_steel", tmp_path, spp=1, estimator="ptracer")
    with caplog.at_level(logging.WARNING, logger="pipescan.camera.converge"):
        out = render_converged(r, cam, 4, max_passes=3, pose=T)
    c = out["meta"]["convergence"]
    assert c["passes"] == 3 and not c["converged"] and c["background"]["ratio"] > 1 / 3
    assert any("not converged after 3 passes" in m for m in caplog.messages)


@pytest.mark.parametrize("target, passes, field", [(0, 8, "noise_target"), (1.5, 8, "noise_target"), ("x", 8, "noise_target"),
                                                    (True, 8, "noise_target"), (0.3, 1, "max_passes"), (0.3, 2.5, "max_passes"),
                                                    (0.3, True, "max_passes")])
def test_bad_options_are_named(mill, target, passes, field):
    r, cam, T = mill
    with pytest.raises(ConfigError) as e:
        render_converged(r, cam, 1, target=target, max_passes=passes, pose=T)
    assert e.value.field == field
