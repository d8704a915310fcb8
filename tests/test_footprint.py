"""The footprint model of ``beam-residual`` (pipescan.detect.footprint) against the ToF simulator's
own physics, and what it does to the detector's pose on rendered frames."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pipescan.detect.footprint import FootprintModel, cylinder_range
from pipescan.ringhead import RingHead
from pipescan.tof import ToFSimulator, load_preset

R_PIPE = 0.05


def _rot(yaw_deg, pitch_deg):
    y, p = math.radians(yaw_deg), math.radians(pitch_deg)
    Rz = np.array([[math.cos(y), -math.sin(y), 0], [math.sin(y), math.cos(y), 0], [0, 0, 1]])
    Ry = np.array([[math.cos(p), 0, math.sin(p)], [0, 1, 0], [-math.sin(p), 0, math.cos(p)]])
    return Rz @ Ry


def _pose(offset_m=(0.0, 0.0), tilt_deg=(0.0, 0.0), x=0.5):
    T = np.eye(4)
    T[:3, :3] = _rot(*tilt_deg)
    T[:3, 3] = [x, offset_m[0], offset_m[1]]
    return T


def _pipe_in_robot(T):
    """The pipe (world +x axis through the origin) in the robot frame: point, direction."""
    Rm, t = T[:3, :3], T[:3, 3]
    return Rm.T @ (np.zeros(3) - t), Rm.T @ np.array([1.0, 0.0, 0.0])


def test_cylinder_range_is_the_wall_distance():
    """A ray from the axis along +y meets a radius-R cylinder at R; from 3 mm off, at R - 3 mm; a
    ray at 30 deg to the axis at R / sin 30."""
    o = np.zeros((3, 3))
    o[1, 1] = 0.003
    d = np.array([[0, 1.0, 0], [0, 1.0, 0], [math.cos(math.radians(30)), math.sin(math.radians(30)), 0]])
    t = cylinder_range(o, d, np.zeros(3), np.array([1.0, 0, 0]), R_PIPE)
    np.testing.assert_allclose(t, [R_PIPE, R_PIPE - 0.003, R_PIPE / 0.5], rtol=1e-12)


def test_a_centred_ring_has_one_bias_per_cone_and_a_narrow_beam_none():
    ring = RingHead(count=16, radius_m=0.015, tilt_deg=[30.0, 45.0])
    b = FootprintModel(ring, load_preset("vl53l4cd").beam).centred_bias_m(R_PIPE)
    a = np.asarray(ring.alpha)
    for cone in np.unique(a):
        np.testing.assert_allclose(b[a == cone], b[a == cone][0], atol=2e-6)  # symmetry (sunflower pattern: not exact)
    # the 18 deg cone at 60 / 45 deg incidence reads short: the footprint's near edge returns more
    assert b[a == a.min()][0] < -5e-4 and b[a == a.max()][0] < 0
    narrow = FootprintModel(ring, load_preset("vl53l4cd", beam={"sub_rays": 1}).beam)
    assert narrow.trivial and not narrow.bias_m(np.zeros(3), np.array([1.0, 0, 0]), R_PIPE).any()


def _noise_free_reading(bsdf, cone_tilts, offset_mm, tilt_deg):
    """A 32-unit VL53L4CD two-cone ring in a cylinder pipe of ``bsdf``, noise off, one bounce, no
    quantum or unit bias, the robot at ``offset_mm`` / ``tilt_deg``: (ring, preset, each unit's
    reading minus its central ray's range (m), the pipe's axis point and direction in the robot frame)."""
    from pipescan.tof import scenes as S

    sc = S.scene(pipe=S.cylinder_pipe(R_PIPE, bsdf=bsdf))
    ring = RingHead(count=32, radius_m=0.015, tilt_deg=list(cone_tilts))
    p = load_preset("vl53l4cd", waveform={"noise": False}, max_bounces=1,
                    firmware={"bias_sigma_m": 0.0, "range_resolution_m": 0.0})
    T = _pose(tuple(v * 1e-3 for v in offset_mm), tilt_deg)
    tab = ToFSimulator(sc, ring, p)(T, 0).table
    assert (tab["status"] == "valid").all()
    c, a = _pipe_in_robot(T)
    return ring, p, tab["range_m"] - tab["true_range_m"], c, a


@pytest.mark.parametrize("offset_mm,tilt_deg", [((0.0, 0.0), (0.0, 0.0)), ((3.0, -2.0), (0.0, 0.0)),
                                                 ((0.0, 0.0), (1.5, -1.0)), ((-3.5, 3.5), (1.4, 1.4))])
def test_model_equals_the_simulators_noise_free_reading(variant, offset_mm, tilt_deg):
    """The VL53L4CD cone (64 sub-rays, 18 deg) on a Lambertian pipe, noise off, one bounce, no
    quantum or unit bias: the simulator's reading minus its central ray's range is the footprint
    bias, beam by beam, and the model (the same beam, the radar equation's weights, the weighted
    mean range) predicts it. What is left is the histogram's peak interpolation (the pulse is 18 cm
    wide, the footprint's spread a few cm: its peak is the weighted mean to first order)."""
    from pipescan.tof import scenes as S

    ring, p, measured, c, a = _noise_free_reading(S.diffuse(0.5), (30.0, 45.0), offset_mm, tilt_deg)
    model = FootprintModel(ring, p.beam).bias_m(c, a, R_PIPE)
    err = (measured - model) * 1e3
    # measured here: 0.015-0.018 mm rms, 0.037 mm at most, against a change of 0.13-0.25 mm rms
    assert np.sqrt(np.mean(err**2)) < 0.05, err.round(3)
    assert np.abs(err).max() < 0.08, err.round(3)
    # and it is the pose-dependent part that matters: the change from the centred bias
    if any(offset_mm) or any(tilt_deg):
        change = (measured - FootprintModel(ring, p.beam).centred_bias_m(R_PIPE)) * 1e3
        assert np.std(change) > 5 * np.sqrt(np.mean(err**2))  # a real effect, which the model follows


def _angle_deg(u, v):
    u, v = np.asarray(u, float), np.asarray(v, float)
    return math.degrees(math.acos(min(1.0, abs(u @ v) / np.linalg.norm(u) / np.linalg.norm(v))))


def test_the_detector_fits_the_tilt_through_the_footprint(variant):
    """Noise-free VL53L4CD frames on a Lambertian pipe, a two-cone head calibrated centred in a jig
    of the known bore, then read tilted 2 deg and 5 mm off centre: without the footprint model the
    pose-dependent bias reads as a wrong tilt; with it, the fitted axis is the pipe's."""
    from pipescan.detect import make_detector
    from pipescan.tof import scenes as S

    sc = S.scene(pipe=S.cylinder_pipe(R_PIPE, bsdf=S.diffuse(0.5)))
    ring = RingHead(count=64, radius_m=0.015, tilt_deg=[30.0, 45.0])
    p = load_preset("vl53l4cd", waveform={"noise": False}, max_bounces=1,
                    firmware={"bias_sigma_m": 0.0, "range_resolution_m": 0.0})
    sim = ToFSimulator(sc, ring, p)
    jig = [sim(_pose(x=0.4 + 0.05 * k), k) for k in range(2)]
    T = _pose((-3.5e-3, 3.5e-3), (1.4, 1.4))
    frame = sim(T, 7)
    c, a = _pipe_in_robot(T)
    errs = {}
    for on in (True, False):
        det = make_detector("beam-residual", footprint_model=on)
        det.calibrate(jig, reference_diameter_mm=2e3 * R_PIPE)
        d = det.detect(frame)
        assert d.label == "straight"
        pose = d.details["pose"]
        errs[on] = (_angle_deg(pose["direction"], a), abs(2e3 * pose["radius_m"] - 2e3 * R_PIPE))
        if on:
            assert "footprint_bias_mm" in det.analyse(frame)
    assert errs[True][0] < 0.03 and errs[True][1] < 0.03, errs  # measured 0.010 deg, 0.004 mm (0.172 deg without)
    assert errs[False][0] > 0.15 and errs[False][0] > 4 * errs[True][0], errs
    ring1 = RingHead(count=8, radius_m=0.015, tilt_deg=30.0)
    f1 = ToFSimulator(sc, ring1, load_preset("vl53l4cd", beam={"sub_rays": 1}, waveform={"noise": False}))(_pose(), 0)
    assert "footprint_bias_mm" not in make_detector("beam-residual").analyse(f1)  # one central ray: nothing to model


def test_footprint_model_is_a_bool():
    from pipescan.detect import make_detector
    from pipescan.errors import ConfigError

    with pytest.raises(ConfigError, match="footprint_model"):
        make_detector("beam-residual", footprint_model="yes")


def test_wall_brdf_is_mitsubas_eval(variant):
    """:class:`WallBRDF` (numpy) against Mitsuba's ``bsdf.eval`` (``f_r cos theta_o``) of the very
    BSDF the ToF scene compiles (``mono`` at 940 nm), near the monostatic directions a ToF beam
    sees and off them: polished steel (GGX alpha 0.05, 1 % diffuse), mill scale and grey paint."""
    import mitsuba as mi

    from pipescan.detect.footprint import WallBRDF
    from pipescan.materials import load_material

    rng = np.random.default_rng(3)
    th = np.radians(rng.uniform(0, 85, 200))
    ph = rng.uniform(0, 2 * np.pi, 200)
    wi = np.c_[np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)]
    wo = wi + rng.normal(0, 0.05, wi.shape) * (np.arange(200) < 150)[:, None]  # 3 in 4 near the back-direction
    wo[150:] = rng.normal(0, 1, (50, 3))
    wo[:, 2] = np.abs(wo[:, 2])
    wo /= np.linalg.norm(wo, axis=1)[:, None]
    for name in ("polished_steel", "mill_scale_steel", "lambertian_grey"):
        mat = load_material(name)
        b = mi.load_dict(mat.bsdf("mono", 940.0))
        si = mi.SurfaceInteraction3f()  # the local frame: normal +z
        si.wi = mi.Vector3f(*(np.ascontiguousarray(wi[:, k], dtype=np.float32) for k in range(3)))
        ref = np.asarray(b.eval(mi.BSDFContext(), si, mi.Vector3f(*(np.ascontiguousarray(wo[:, k], dtype=np.float32) for k in range(3)))))
        ref = ref[0] if ref.ndim > 1 else ref  # RGB variants: the channels are equal (mono dict)
        got = WallBRDF(mat, 940.0).fcos(np.array([0.0, 0.0, 1.0]), wi, wo)
        np.testing.assert_allclose(got, ref, rtol=2e-3, atol=1e-6 * float(np.max(ref)), err_msg=name)


@pytest.mark.parametrize("offset_mm,tilt_deg", [((0.0, 0.0), (0.0, 0.0)), ((3.54, 3.54), (1.41, 1.41)), ((-3.0, 2.0), (1.5, -1.0))])
def test_a_glossy_wall_model_equals_the_simulators_noise_free_reading(variant, offset_mm, tilt_deg):
    """Polished steel, a 20/60 deg two-cone VL53L4CD head, noise off, one bounce, no unit bias or
    rounding: with ``footprint_wall: polished_steel`` (the wall's GGX lobe, and the firmware's
    histogram peak) the model is the simulator's reading beam by beam on both cones; the Lambertian
    model is off by 0.5-2.6 mm, and by up to 0.6 mm sd around the ring on the grazing (20 deg) cone."""
    from pipescan.detect.footprint import model_for
    from pipescan.materials import load_material

    ring, p, measured, c, a = _noise_free_reading(load_material("polished_steel").bsdf("mono", 940.0), (20.0, 60.0), offset_mm, tilt_deg)
    glossy = model_for(ring, p.as_dict(), "polished_steel")
    lam = model_for(ring, p.as_dict())
    assert glossy.wall is not None and glossy.peak is not None and lam.wall is None and lam.peak is None
    err = (measured - glossy.bias_m(c, a, R_PIPE)) * 1e3
    err_l = (measured - lam.bias_m(c, a, R_PIPE)) * 1e3
    cone = np.degrees(np.asarray(ring.alpha)).round()
    for k in (20.0, 60.0):
        m = cone == k
        # measured: 0.003-0.013 mm rms, 0.09 mm at most (Lambertian: 0.5 mm on the 60 deg cone, 2.5 on the 20)
        assert np.sqrt(np.mean(err[m] ** 2)) < 0.03, (k, err[m].round(3))
        assert np.abs(err[m]).max() < 0.15, (k, err[m].round(3))
        assert np.sqrt(np.mean(err_l[m] ** 2)) > 0.4
    if any(offset_mm) or any(tilt_deg):
        assert np.std(err_l[cone == 20.0]) > 0.3 > 10 * np.std(err[cone == 20.0])  # the pose-dependent part the lobe makes


def test_footprint_wall_is_lambertian_or_a_material():
    from pipescan.detect import make_detector
    from pipescan.errors import ConfigError

    assert make_detector("beam-residual").config.footprint_wall == "lambertian"
    assert make_detector("beam-residual", footprint_wall="polished_steel").config.footprint_wall == "polished_steel"
    for bad in ("no_such_wall", 3, "", None, "pvc"):
        with pytest.raises(ConfigError, match="footprint_wall") as e:
            make_detector("beam-residual", footprint_wall=bad)
        assert "lambertian" in str(e.value) and "polished_steel" in str(e.value)
    with pytest.raises(ConfigError, match="plastic"):
        make_detector("beam-residual", footprint_wall="pvc")
