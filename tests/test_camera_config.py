"""Bad camera / laser / renderer configs raise ConfigError naming the field (no rendering)."""

from __future__ import annotations

import numpy as np
import pytest

from pipescan.camera.lasers import (
    LaserConfig,
    LedRingConfig,
    cone_solid_angle,
    frames_along,
)
from pipescan.camera.optics import CameraConfig, mitsuba_camera_to_world
from pipescan.errors import ConfigError
from pipescan.ringhead import RingHead


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"fov_x_deg": 180.0}, "fov_x_deg"),
        ({"fov_x_deg": 0.0}, "fov_x_deg"),
        ({"fov_x_deg": -10.0}, "fov_x_deg"),
        ({"fov_x_deg": float("nan")}, "fov_x_deg"),
        ({"focal_length_mm": 0.0}, "focal_length_mm"),
        ({"width": 0}, "width"),
        ({"height": 480.5}, "height"),
        ({"model": "fisheye"}, "model"),
        ({"focus_distance_m": 0.0}, "focus_distance_m"),
        ({"f_number": -2.0}, "f_number"),
        ({"exposure_s": -0.01}, "exposure_s"),
        ({"distance_behind_ring_m": -0.1}, "distance_behind_ring_m"),
        ({"dist": (0.1, 0.0)}, "dist"),
        ({"sensor_width_mm": 0.0}, "sensor_width_mm"),
    ],
)
def test_camera_config_errors(kwargs, field):
    with pytest.raises(ConfigError) as e:
        CameraConfig(**kwargs)
    assert e.value.field == field and e.value.where == "camera"
    assert field in str(e.value)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"power_mW": -1.0}, "power_mW"),
        ({"divergence_mrad": -1.0}, "divergence_mrad"),
        ({"divergence_mrad": 0.0}, "divergence_mrad"),
        ({"wavelength_nm": 200.0}, "wavelength_nm"),
        ({"bandwidth_nm": 0.0}, "bandwidth_nm"),
        ({"powers_mW": (1.0, -1.0)}, "powers_mW"),
    ],
)
def test_laser_config_errors(kwargs, field):
    with pytest.raises(ConfigError) as e:
        LaserConfig(**kwargs)
    assert e.value.field == field and e.value.where == "laser"


def test_led_and_ring_errors():
    with pytest.raises(ConfigError) as e:
        LedRingConfig(half_angle_deg=90.0)
    assert e.value.field == "half_angle_deg"
    with pytest.raises(ConfigError) as e:
        LedRingConfig(power_mW=-1.0)
    assert e.value.field == "power_mW"
    with pytest.raises(ConfigError) as e:  # N < 1 and alpha > 90 are RingHead's
        RingHead(count=0)
    assert e.value.field == "count"
    with pytest.raises(ConfigError) as e:
        RingHead(tilt_deg=90.5)
    assert e.value.field == "tilt_deg" and "radial" in e.value.allowed
    RingHead(tilt_deg=90.0)  # radial beams are allowed


def test_per_dot_powers_must_match_ring():
    with pytest.raises(ConfigError) as e:
        LaserConfig(powers_mW=(1.0, 2.0)).powers_W(3)
    assert e.value.field == "powers_mW"


def test_intensity_is_power_over_cone_solid_angle():
    las = LaserConfig(power_mW=2.0, divergence_mrad=4.0)
    omega = 2 * np.pi * (1 - np.cos(2e-3))
    assert abs(las.solid_angle_sr - omega) < 1e-9 * omega
    assert abs(las.intensities_W_sr(3)[0] - 2e-3 / omega) < 1e-9 * 2e-3 / omega
    assert abs(cone_solid_angle(np.pi) - 4 * np.pi) < 1e-12


def test_camera_derived_geometry():
    cam = CameraConfig(width=640, height=480, fov_x_deg=90.0)
    K = cam.K()
    assert abs(K[0, 0] - 320.0) < 1e-9 and K[0, 0] == K[1, 1]
    assert (K[0, 2], K[1, 2]) == (319.5, 239.5)
    cam2 = CameraConfig(focal_length_mm=1.84, sensor_width_mm=3.68)
    assert abs(np.rad2deg(cam2.fov_x) - 90.0) < 1e-9
    assert abs(cam2.aperture_radius_m - 1.84e-3 / (2 * cam2.f_number)) < 1e-12
    T = cam.T_robot_from_camera()
    assert np.allclose(T[:3, 3], (-0.15, 0, 0))


def test_frames_are_right_handed_and_point_along_direction(np_rng):
    d = np_rng.normal(size=(50, 3))
    T = frames_along(np.zeros((50, 3)), d)
    assert np.allclose(np.linalg.det(T[:, :3, :3]), 1.0)
    assert np.allclose(T[:, :3, 2], d / np.linalg.norm(d, axis=1, keepdims=True))
    M = mitsuba_camera_to_world(np.eye(4))
    assert np.isclose(np.linalg.det(M[:3, :3]), 1.0)


@pytest.mark.parametrize(
    "kwargs, field",
    [({"spp": 0}, "spp"), ({"max_depth": 1}, "max_depth"), ({"integrator": "bdpt"}, "integrator"), ({"shapes": {}}, "shapes")],
)
def test_renderer_config_errors(kwargs, field):
    from pipescan.camera.render import DotRingRenderer

    args = {"shapes": {"wall": {"type": "rectangle"}}, "ring": RingHead(count=4)}
    args.update(kwargs)
    with pytest.raises(ConfigError) as e:
        DotRingRenderer(**args)
    assert e.value.field == field
