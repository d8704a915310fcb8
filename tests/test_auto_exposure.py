"""``camera.exposure_s: auto``: the run meters its first frame and exposes every frame for it.

Small renders (160 x 120, one or two frames, one Dr.Jit thread so that frames are bitwise
reproducible) of a straight 100 mm pipe of mill-scale steel, where the 1 mW dots clip at the default
33 ms on the IMX477 (measured: 65 saturated pixels of 19200 at 160 x 120).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import yaml

from cli_helpers import render_main
from helpers import straight_spec



def _cfg(tmp_path, wall="mill_scale_steel", frames=1, **camera):
    spec = straight_spec(tmp_path, wall)
    return {"network": str(spec), "chord_tol_mm": 0.5, "seed": 5,
            "trajectory": {"start_m": 0.5, "spacing_m": 0.2, "max_frames": frames},
            "ring_head": {"count": 127, "radius_m": 0.015, "tilt_deg": 30.0},
            "camera": {"fov_x_deg": 90, "distance_behind_ring_m": 0.15, "width": 160, "height": 120} | camera,
            "render": {"spp": 2, "max_depth": 6}, "sensor": {"preset": "imx477"}}


def _run(cfg, out, **kw):
    from pipescan.backend import render_threads
    from pipescan.render import prepare, run

    with render_threads(1):
        return run(prepare(cfg), out, progress=False, **kw)


def _meta(out, k):
    return json.loads((out / "frames" / f"frame_{k:05d}.json").read_text())


def _dn(out, k):
    """Frame k's sensor image in DN (the 12-bit values shifted back out of the 16-bit PNG)."""
    import cv2

    return cv2.imread(str(out / "frames" / f"cam_{k:05d}.png"), cv2.IMREAD_UNCHANGED) >> 4


def test_auto_exposure_keeps_the_dots_below_saturation_at_the_target(tmp_path, variant):
    """With ``auto_exposure_clip_frac: 0`` the brightest pixel is metered: no pixel clips."""
    from pipescan.camera.sensor import load_sensor_preset, saturation_electrons

    cfg = _cfg(tmp_path, exposure_s="auto", auto_exposure_clip_frac=0.0)
    _run(cfg, tmp_path / "auto")
    out = tmp_path / "auto"
    rec = json.loads((out / "exposure.json").read_text())
    t = rec["exposure_s"]
    assert 1e-5 < t < 0.033 and rec["clamped"] is None and rec["frame"] == 0 and rec["source"] == "render"
    man = json.loads((out / "manifest.json").read_text())
    assert man["exposure"]["exposure_s"] == t and man["resolved"]["sensor"]["exposure_s"] == "auto"
    cam = _meta(out, 0)["camera"]
    assert cam["exposure_s"] == t and cam["sensor"]["exposure_s"] == t and cam["camera"]["exposure_s"] == t
    assert cam["exposure_auto"] is True

    # The brightest pixel reads target x saturation above the black level, to within its noise:
    # shot noise of ~target x 8168 = 4084 e- (64 e- rms, 30 DN at 0.47 DN/e-), the largest of the
    # 127 dot peaks (5 sigma covers the maximum of 127 draws with p < 1e-4), read noise 3 e- and
    # DSNU 1 e- (negligible), rounding 0.5 DN.
    s = load_sensor_preset("imx477")
    sat = saturation_electrons(s)
    assert sat == pytest.approx(min(s.full_well_e, (s.max_dn - s.black_level_dn) / s.gain_dn_per_e))
    want = s.black_level_dn + s.gain_dn_per_e * 0.5 * sat
    sigma = s.gain_dn_per_e * math.sqrt(0.5 * sat + s.read_noise_e**2 + s.dsnu_e**2)
    dn = _dn(out, 0)
    assert dn.max() < s.max_dn
    assert abs(int(dn.max()) - want) <= 5 * sigma + 0.5, (dn.max(), want, sigma)

    # The same config at the fixed default exposure clips the dots.
    cfg["camera"]["exposure_s"] = 0.033
    _run(cfg, tmp_path / "fixed")
    assert _meta(tmp_path / "fixed", 0)["camera"]["exposure_s"] == 0.033
    assert (_dn(tmp_path / "fixed", 0) >= s.max_dn).sum() >= 10
    assert not (tmp_path / "fixed" / "exposure.json").exists()
    assert "exposure" not in json.loads((tmp_path / "fixed" / "manifest.json").read_text())


def test_resume_reads_the_exposure_back(tmp_path, variant):
    cfg = _cfg(tmp_path, frames=2, exposure_s="auto")
    out = tmp_path / "out"
    _run(cfg, out)
    rec = json.loads((out / "exposure.json").read_text())
    png1 = (out / "frames" / "cam_00001.png").read_bytes()
    fdir = out / "frames"

    # the last frame lost: resumed with the stored exposure, the same image
    for name in ("frame_00001.json", "cam_00001.png", "cam_00001.exr"):
        (fdir / name).unlink()
    stats = _run(cfg, out, resume=True)
    assert stats["skipped"] == 1 and stats["rendered"] == 1
    assert json.loads((out / "exposure.json").read_text()) == rec
    assert _meta(out, 1)["camera"]["exposure_s"] == rec["exposure_s"]
    assert (fdir / "cam_00001.png").read_bytes() == png1

    # exposure.json lost too: metered again from frame 0's EXR, bitwise the same number
    (out / "exposure.json").unlink()
    (fdir / "frame_00001.json").unlink()
    _run(cfg, out, resume=True)
    again = json.loads((out / "exposure.json").read_text())
    assert again["source"] == "exr" and again["exposure_s"] == rec["exposure_s"]
    assert again["peak_e_per_s"] == rec["peak_e_per_s"]
    assert (fdir / "cam_00001.png").read_bytes() == png1
    man = json.loads((out / "manifest.json").read_text())
    assert man["status"] == "complete" and man["exposure"]["exposure_s"] == rec["exposure_s"]

    # frame 0 lost but not the exposure: frame 0 is rendered with it, not metered again
    for name in ("frame_00000.json", "cam_00000.png", "cam_00000.exr"):
        (fdir / name).unlink()
    _run(cfg, out, resume=True)
    assert json.loads((out / "exposure.json").read_text()) == again
    assert _meta(out, 0)["camera"]["exposure_s"] == rec["exposure_s"]


@pytest.mark.parametrize("sets, field", [
    (["camera.exposure_s=fast"], "exposure_s"),
    (["camera.exposure_s=-1"], "exposure_s"),
    (["camera.exposure_s=true"], "exposure_s"),
    (["camera.exposure_s=auto", "camera.auto_exposure_target=2"], "auto_exposure_target"),
    (["camera.exposure_s=auto", "camera.auto_exposure_target=0"], "auto_exposure_target"),
    (["camera.exposure_s=auto", "camera.auto_exposure_min_s=0.1", "camera.auto_exposure_max_s=0.01"],
     "auto_exposure_min_s"),
    (["camera.auto_exposure_max_s=-0.01"], "auto_exposure_max_s"),
])
def test_bad_exposure_settings_are_refused_by_name_before_anything_is_written(tmp_path, capsys, sets, field):
    from pipescan.config import apply_overrides
    from pipescan.errors import ConfigError
    from pipescan.render import prepare

    cfg = _cfg(tmp_path)
    with pytest.raises(ConfigError) as exc:
        prepare(apply_overrides(cfg, sets))
    assert exc.value.field == field and exc.value.where == "camera"
    p = tmp_path / "cfg.yaml"
    p.write_text(yaml.safe_dump(cfg))
    argv = [p, "--out", tmp_path / "out", "--quiet"]
    for s in sets:
        argv += ["--set", s]
    rc, _, err = render_main(argv, capsys)
    assert rc == 2 and f"field '{field}'" in err and "allowed" in err, err
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())


def test_a_black_or_dim_first_frame_gets_the_longest_exposure(tmp_path, variant):
    cfg = _cfg(tmp_path, exposure_s="auto", auto_exposure_max_s=0.02)
    cfg["laser"] = {"power_mW": 0.0}  # a black frame
    _run(cfg, tmp_path / "black")
    rec = json.loads((tmp_path / "black" / "exposure.json").read_text())
    assert rec["exposure_s"] == 0.02 and rec["clamped"] == "max" and rec["peak_e_per_s"] > 0  # dark current only
    assert _meta(tmp_path / "black", 0)["camera"]["sensor"]["exposure_s"] == 0.02

    cfg["laser"] = {"power_mW": 1e-6}  # a nanowatt: far too dim for 20 ms
    _run(cfg, tmp_path / "dim")
    rec = json.loads((tmp_path / "dim" / "exposure.json").read_text())
    assert rec["exposure_s"] == 0.02 and rec["clamped"] == "max" and rec["unclamped_s"] > 0.02


def test_auto_exposure_function_clamps_and_ignores_a_firefly():
    from pipescan.camera.sensor import SensorConfig, auto_exposure, electron_rate, saturation_electrons

    s = SensorConfig(qe=(0.5,), dark_current_e_per_s=0.0, prnu_frac=0.0)
    lam = 650e-9
    black = auto_exposure(np.zeros((20, 30)), s, 2.0, lam, 0.5, 1e-5, 0.05)
    assert black["exposure_s"] == 0.05 and black["clamped"] == "max" and black["unclamped_s"] == math.inf
    r1 = float(electron_rate(np.ones((1, 1)), s, 2.0, lam)[0, 0])  # e-/s per W m^-2 sr^-1
    sat = saturation_electrons(s)  # 12 bit at 0.5 DN/e-: the ADC clips at 8190 e-, above the 8000 e- well
    assert sat == 8000.0
    bright = auto_exposure(np.full((4, 4), 1e9), s, 2.0, lam, 0.5, 1e-5, 0.05)
    assert bright["exposure_s"] == 1e-5 and bright["clamped"] == "min"

    # a dot drawn by the default film (Gaussian of stddev 0.76 px) sets the exposure ...
    yy, xx = np.mgrid[:21, :21]
    dot = 1000.0 * np.exp(-((xx - 10) ** 2 + (yy - 10) ** 2) / (2 * 0.757**2))
    from pipescan.camera.optics import CameraConfig, peak_neighbour_ratio

    ratio = peak_neighbour_ratio(CameraConfig())
    assert 4 < ratio < 6 and peak_neighbour_ratio(CameraConfig(psf_sigma_px=0)) is None
    got = auto_exposure(dot, s, 2.0, lam, 0.5, 1e-9, 10.0, max_ratio=ratio)
    assert got["exposure_s"] == pytest.approx(0.5 * sat / (1000.0 * r1), rel=1e-12)
    # ... and one isolated pixel 100x brighter than the dot (a Monte Carlo firefly) does not, but
    # it would without the guard
    fly = dot.copy()
    fly[2, 3] = 1e5
    fly += 1.0  # a dim wall around it
    guarded = auto_exposure(fly, s, 2.0, lam, 0.5, 1e-9, 10.0, max_ratio=ratio)
    assert guarded["exposure_s"] == pytest.approx(0.5 * sat / (1001.0 * r1), rel=1e-9)
    assert auto_exposure(fly, s, 2.0, lam, 0.5, 1e-9, 10.0)["exposure_s"] < guarded["exposure_s"] / 50


def _spots(values, size=(480, 640), sigma_px=1.2, background=1e-4, seed=3):
    """A radiance image (mono, W m^-2 sr^-1) of Gaussian spots on a ring, peak radiance ``values``."""
    h, w = size
    yy, xx = np.mgrid[0:h, 0:w]
    img = np.full(size, background, float)
    n = len(values)
    rng = np.random.default_rng(seed)
    order = rng.permutation(n)  # bright ones anywhere around the ring
    for k, v in zip(order, values):
        a = 2 * np.pi * k / n
        cx, cy = round(w / 2 + 200 * np.cos(a)), round(h / 2 + 200 * np.sin(a))  # on pixel centres, 10 px apart
        img += v * np.exp(-((xx - cx) ** 2 + (yy - cy) ** 2) / (2 * sigma_px**2))
    return img


def test_dot_metering_lets_a_few_glints_clip_and_exposes_the_rest():
    """127 dots, 7 of them glints 40x brighter (as on polished steel): metering the brightest pixel
    leaves the common dots at 1/80 of saturation; metering the dot of rank 25 % exposes them at the
    target and lets only the glints clip. With alike dots both rules agree to within the spread."""
    from pipescan.camera.sensor import auto_exposure, electron_rate, load_sensor_preset, saturation_electrons

    s = load_sensor_preset("webcam_lowlight", bayer=None, qe=[0.45])  # mono: every site alike (PRNU aside)
    N, wl = 127, 650e-9
    values = np.r_[np.full(N - 7, 1.0), np.full(7, 40.0)]
    rad = _spots(values)
    brightest = auto_exposure(rad, s, 2.0, wl, 0.5, 1e-7, 10.0, None)
    dots = auto_exposure(rad, s, 2.0, wl, 0.5, 1e-7, 10.0, None, spots=N, clip_frac=0.25)
    assert brightest["metered"] == "max" and dots["metered"] == "dots" and dots["rank"] == 31 and dots["n_spots"] == N
    assert dots["exposure_s"] / brightest["exposure_s"] == pytest.approx(40.0, rel=0.05)  # (PRNU)
    rate = electron_rate(rad, s, 2.0, wl)
    charge = (rate * dots["exposure_s"]).astype(np.float32)
    sat = saturation_electrons(s)
    import cv2

    peaks = charge[(charge == cv2.dilate(charge, np.ones((5, 5), np.uint8))) & (charge > 0.01 * charge.max())]
    assert len(peaks) == N
    assert np.sum(peaks > sat) == 7  # the glints clip, nothing else
    assert np.median(peaks) == pytest.approx(0.5 * sat, rel=0.05)
    # alike dots (within 1.4x, a dull wall): the two rules within that spread
    alike = _spots(np.linspace(1.0, 1.4, N))
    a0 = auto_exposure(alike, s, 2.0, wl, 0.5, 1e-7, 10.0, None)["exposure_s"]
    a1 = auto_exposure(alike, s, 2.0, wl, 0.5, 1e-7, 10.0, None, spots=N, clip_frac=0.25)["exposure_s"]
    assert 1.0 < a1 / a0 < 1.4
    # a frame whose dots merge into fewer maxima than dots: the rank comes from the maxima there are
    few = _spots(np.ones(20))
    r = auto_exposure(few, s, 2.0, wl, 0.5, 1e-7, 10.0, None, spots=N, clip_frac=0.25)
    assert r["n_spots"] == 20 and r["rank"] == 5


@pytest.mark.parametrize("bad", [-0.1, 1.0, "many", float("nan")])
def test_clip_frac_is_refused_by_name(bad):
    from pipescan.camera.optics import CameraConfig
    from pipescan.errors import ConfigError

    with pytest.raises(ConfigError, match="auto_exposure_clip_frac"):
        CameraConfig(width=64, height=48, exposure_s="auto", auto_exposure_clip_frac=bad)
