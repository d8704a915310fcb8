"""Monte Carlo noise of the camera render against the sensor's temporal noise (issue 14, part 5).

``pipescan.camera.render.render_noise``: two renders with different sampler seeds, render variance
var(A - B) / 2 per pixel in DN (EMVA slope of a red site), against the EMVA 1288 temporal sigma at
that signal, in the dots and in the background. Small scene (160x120, 32 dots, 100 mm straight
pipe, camera 0.15 m back, 90 deg FoV, IMX477, ptracer) so that the whole file runs in seconds.
Figures at 640x480 per material: ``benchmarks/accuracy_render_noise.py`` and docs/camera.md.
"""

import numpy as np
import pytest

from pipescan.camera.render import dn_per_radiance, render_noise, sensor_temporal_sigma_dn
from pipescan.camera.sensor import load_sensor_preset, simulate
from pipescan.rng import child_rng
from helpers import straight_spec


def test_sensor_sigma_is_the_emva_temporal_noise():
    """The formula against the sensor model itself: the EMVA difference of two frames of one
    radiance (PRNU and DSNU cancel), at a dark, a mid and a bright level (mono IMX477, red QE)."""
    cam = load_sensor_preset("imx477", bayer=None, qe=(0.5,))
    g = dn_per_radiance(cam, 2.0, 650e-9)
    for dn in (0.0, 40.0, 1500.0):
        L = np.full((200, 200), dn / g)
        a = simulate(L, cam, 2.0, 650e-9, child_rng(1, "a"))["dn"].astype(float)
        b = simulate(L, cam, 2.0, 650e-9, child_rng(1, "b"))["dn"].astype(float)
        measured = np.sqrt(np.var(a - b) / 2)
        model = float(sensor_temporal_sigma_dn(L[0, 0], cam, 2.0, 650e-9))
        assert measured == pytest.approx(model, rel=0.04), (dn, measured, model)
        if dn > 0:  # and the slope: mean DN above black per radiance
            assert np.mean(a) - cam.black_level_dn == pytest.approx(dn, rel=0.01)


def _renderer(material, tmp_path, spp=None, estimator=None):
    from pipescan import backend
    from pipescan.render import build_sensors, prepare
    from pipescan.trajectory import frames

    spec = straight_spec(tmp_path, material)
    cfg = {"network": str(spec), "chord_tol_mm": 0.2, "seed": 5, "trajectory": {"start_m": 0.5, "max_frames": 1},
           "ring_head": {"count": 32}, "camera": {"width": 160, "height": 120, "fov_x_deg": 90},
           "render": ({} if spp is None else {"spp": spp}) | ({} if estimator is None else {"estimator": estimator}),
           "sensor": {"preset": "imx477"}}
    setup = prepare(cfg)
    backend.select_variant(*setup.backend)
    r, _ = build_sensors(setup)
    T = next(iter(frames(setup.network, setup.trajectory)))[2]
    return r, setup.sensor, T


@pytest.fixture(scope="module")
def mill(tmp_path_factory):  # light tracing at a fixed spp: the preview quality (render.spp: N)
    return _renderer("mill_scale_steel", tmp_path_factory.mktemp("mill"), spp=1, estimator="ptracer")


def test_same_seed_gives_no_render_noise(mill):
    r, cam, T = mill
    m = render_noise(r, cam, T, seeds=(3, 3))
    assert m["dots"]["ratio"] < 1e-3 and m["background"]["ratio"] < 1e-3
    assert m["dots"]["pixels"] > 0 and m["background"]["pixels"] > 1000


@pytest.fixture(scope="module")
def mill_noise(mill):
    r, cam, T = mill
    return {spp: render_noise(r, cam, T, seeds=(1, 2), spp=spp) for spp in (1, 4)}


def test_dot_noise_is_monte_carlo_variance(mill, mill_noise):
    """In the dots the render noise falls as 1/sqrt(spp): it is variance (which light paths each
    dot gets: the emitter is drawn at random for every path), not a feature of the light."""
    a, b = mill_noise[1]["dots"]["ratio"], mill_noise[4]["dots"]["ratio"]
    assert b / a == pytest.approx(0.5, rel=0.3), (a, b)
    assert mill_noise[1]["spp"] == mill[0].spp == 1


# Measured with this scene (2026-12-17, before the spot-power fix), render sigma / sensor sigma,
# dots / background: mill scale 2.4 / 6.9 at spp 1, 1.0 / 3.4 at spp 4; polished steel 7.7 / 33 and
# 2.0 / 35 (its background fireflies do not fall with spp); with true_spot_power, ptracer 1 spp: mill
# 2.8 / 8.6, polished 9.3 / 28. So a fixed 1 spp of light tracing is a preview, not the default.
def test_preview_render_is_far_noisier_than_the_sensor(mill_noise):
    m = mill_noise[1]
    assert m["dots"]["ratio"] > 1 and m["background"]["ratio"] > 3, m


@pytest.mark.xdist_group("default_converged")
@pytest.mark.parametrize("material", ["polished_steel"])
def test_default_run_is_3x_below_the_sensor(material, tmp_path):
    """The default quality (no render section: render.spp auto, the split estimator) through
    ``pipescan.render.run``, as a user runs it: the frame records converged noise <= 1/3 of the
    sensor's in the dots and the background, and two runs from different seeds differ by no
    more than that (the independent measurement, 25 % slack for the estimate). Polished steel
    is the hardest wall (one split render: 0.21 / 1.2 of the sensor here, 8-24 passes)."""
    import json

    from pipescan.camera.converge import dot_regions, noise_ratios
    from pipescan.render import build_sensors, prepare, read_radiance, run

    spec = straight_spec(tmp_path, material)
    rad, conv = [], []
    for seed in (1, 2):
        cfg = {"network": str(spec), "chord_tol_mm": 0.2, "seed": seed, "trajectory": {"start_m": 0.5, "max_frames": 1},
               "ring_head": {"count": 32}, "camera": {"width": 160, "height": 120, "fov_x_deg": 90},
               "sensor": {"preset": "imx477"}}
        out = tmp_path / f"run{seed}"
        run(prepare(cfg), out, progress=False)
        meta = json.loads((out / "frames" / "frame_00000.json").read_text())["camera"]
        assert meta["estimator"] == "split" and meta["spp"] == meta["convergence"]["passes"] >= 2
        conv.append(meta["convergence"])
        from pipescan.tables import read_table

        tab = read_table(out, "frames")  # and the dataset's table says the same
        assert tab["render_passes"][0] == meta["convergence"]["passes"] and bool(tab["render_converged"][0])
        assert tab["render_noise_background"][0] == pytest.approx(meta["convergence"]["background"]["ratio"])
        from pipescan.evaluate import DatasetView, render_quality

        q = render_quality([DatasetView(out)])  # and so does an evaluation report
        assert q["mode"] == "converged" and q["frames"] == q["converged"] == 1 and q["passes_max"] == meta["spp"]
        rad.append(read_radiance(out / "frames" / "cam_00000.exr")[..., 0].astype(np.float64))
    for c in conv:
        assert c["converged"] and c["dots"]["ratio"] <= 1 / 3 and c["background"]["ratio"] <= 1 / 3, c
    setup = prepare(cfg)
    assert setup.render["spp"] == "auto" and setup.render["noise_target"] == pytest.approx(1 / 3)
    from pipescan import backend

    backend.select_variant(*setup.backend)
    r, _ = build_sensors(setup)
    r.set_pose(next(iter(frames_of(setup)))[2])
    g = dn_per_radiance(setup.sensor, r.camera.f_number, r.laser.wavelength_nm * 1e-9)
    a, b = rad
    ind = noise_ratios(0.5 * (a + b), 0.5 * ((a - b) * g) ** 2, r, setup.sensor, dot_regions(r, a.shape))
    assert ind["dots"]["ratio"] <= 1.25 / 3 and ind["background"]["ratio"] <= 1.25 / 3, ind


def frames_of(setup):
    from pipescan.trajectory import frames

    return frames(setup.network, setup.trajectory)


# --- the split estimator (render.estimator: split; pipescan/camera/direct.py) -------------------------
@pytest.fixture(scope="module")
def split_noise(tmp_path_factory):
    out = {}
    for mat in ("mill_scale_steel", "polished_steel"):
        r, cam, T = _renderer(mat, tmp_path_factory.mktemp(mat), estimator="split")
        out[mat] = render_noise(r, cam, T, seeds=(1, 2))
    return out


def test_split_estimator_cuts_the_render_noise(mill_noise, split_noise):
    """Exact dots plus camera-side interreflections, with its glow cache and ghost spots (its
    defaults), against ptracer at 1 spp, at the fixed 33 ms (seeds 1, 2). Measured 2026-12-24:
    mill scale dots 0.067, background 0.19 (ptracer 2.8 / 8.6; the split without cache and ghosts
    0.125 / 0.65); polished steel dots 0.29, background 0.81, its 99.9th percentile 5.1 (ptracer
    9.3 / 28 / 35.5; the split without them 0.36 / 5.1 / 12.6). At 640x480, metered, polished
    steel does not meet the goal (docs/camera.md)."""
    m, p = split_noise["mill_scale_steel"], split_noise["polished_steel"]
    assert m["dots"]["ratio"] <= 1 / 3 and m["background"]["ratio"] <= 1 / 3, m
    assert m["background"]["ratio"] < mill_noise[1]["background"]["ratio"] / 20, (m["background"], mill_noise[1]["background"])
    assert p["dots"]["ratio"] < 0.6 and p["background"]["ratio"] < 2.0, p
    assert p["background"]["ratio_p999"] < 10, p["background"]


def test_render_noise_at_the_metered_exposure(mill):
    """The ratio depends on the exposure: the render's noise in DN grows as the exposure, the
    sensor's shot noise as its square root (its read noise not at all). ``exposure_s="auto"``
    meters render A as a run meters its first frame; a number is taken as given."""
    r, cam, T = mill
    fixed = render_noise(r, cam, T, seeds=(1, 2))
    auto = render_noise(r, cam, T, seeds=(1, 2), exposure_s="auto")
    assert fixed["exposure_s"] == cam.exposure_s == 0.033
    assert 1e-5 <= auto["exposure_s"] < 0.033
    half = render_noise(r, cam, T, seeds=(1, 2), exposure_s=cam.exposure_s / 2)
    assert half["exposure_s"] == cam.exposure_s / 2
    # the same two renders: a shorter exposure is nearer the sensor, everywhere
    for region in ("dots", "background"):
        assert auto[region]["ratio"] < fixed[region]["ratio"]
        assert half[region]["ratio"] < fixed[region]["ratio"]
        # render sigma in DN scales exactly with the exposure (the same radiance, a linear slope)
        assert half[region]["render_sigma_dn"] == pytest.approx(fixed[region]["render_sigma_dn"] / 2, rel=0.02)
