"""Camera mounts (rigid boom, path-following) and mounting errors: nominal vs true poses."""

import numpy as np
import pytest

from pipescan.camera.mounts import camera_extrinsics, mount_error
from pipescan.camera.optics import CameraConfig
from pipescan.frames import camera_to_robot


def test_mount_error_moves_and_turns_the_camera_as_documented():
    T = camera_to_robot(0.15) @ mount_error((0.002, 0.001), (1.0, 0.0))
    assert np.allclose(T[:3, 3], (-0.15, 0.002, 0.001))  # 2 mm left, 1 mm up
    axis = T[:3, 2]  # the optical axis in robot coordinates
    assert np.allclose(axis, (np.cos(np.radians(1)), np.sin(np.radians(1)), 0.0))  # yawed 1 deg to the left
    T = camera_to_robot(0.15) @ mount_error((0, 0), (0.0, 2.0))
    assert np.allclose(T[:3, 2], (np.cos(np.radians(2)), 0.0, -np.sin(np.radians(2))))  # pitched 2 deg nose down
    assert np.allclose(mount_error(), np.eye(4))


def test_path_mount_follows_the_pipe_and_equals_rigid_on_a_straight():
    from pipescan.scene.network import load_network
    from pipescan.trajectory import robot_pose

    net = load_network("elbow_right_90", 5e-4)
    cam_r, cam_p = CameraConfig(distance_behind_ring_m=0.15), CameraConfig(distance_behind_ring_m=0.15, mount="path")
    elbow = next(f for f in net.features if f.kind == "elbow")
    s_straight = elbow.s_start - 0.2
    T = robot_pose(net, s_straight)
    for cam in (cam_r, cam_p):
        true, nominal = camera_extrinsics(cam, net, s_straight, T)
        assert np.allclose(true, camera_to_robot(0.15), atol=1e-9) and np.allclose(nominal, true)
    s = elbow.s_end  # the ring at the elbow's exit: a rigid 0.15 m boom sticks out of the bend
    T = robot_pose(net, s)
    rigid = (T @ camera_extrinsics(cam_r, net, s, T)[0])[:3, 3]
    path = (T @ camera_extrinsics(cam_p, net, s, T)[0])[:3, 3]
    assert np.allclose(path, net.frame_at(s - 0.15).o, atol=1e-9)  # on the centreline, 0.15 m back along the path
    inside = net.inside_bore(np.stack([rigid, path]))
    assert not inside[0] and inside[1]


def test_bad_mount_configs_name_the_field():
    from pipescan.errors import ConfigError

    for kw, field in (({"mount": "boom"}, "mount"), ({"mount_offset_m": (0.1, 0)}, "mount_offset_m"),
                      ({"mount_tilt_deg": (1.0,)}, "mount_tilt_deg"), ({"mount_tilt_deg": ("a", 0)}, "mount_tilt_deg")):
        with pytest.raises(ConfigError, match=field):
            CameraConfig(**kw)


@pytest.mark.slow
def test_rendered_frames_carry_the_nominal_pose_and_draw_from_the_true_one(tmp_path, variant):
    from pipescan.dataset import load_run
    from pipescan.render import prepare, run

    base = {"network": "elbow_right_90", "chord_tol_mm": 0.5, "seed": 1,
            "ring_head": {"count": 32}, "render": {"spp": 1, "max_depth": 3}, "sensor": {"preset": "ideal"}}
    from pipescan.scene.network import load_network

    elbow = next(f for f in load_network("elbow_right_90", 5e-4).features if f.kind == "elbow")
    traj = {"start_m": elbow.s_end - 0.02, "spacing_m": 0.01, "max_frames": 2}
    straight = {"start_m": 0.3, "spacing_m": 0.01, "max_frames": 2}
    out = {}
    error = {"mount_offset_m": [0.002, 0.0], "mount_tilt_deg": [1.0, 0.0]}
    for name, cam, tr in (("rigid", {}, traj), ("path", {"mount": "path"}, traj), ("straight", {}, straight),
                          ("error", error, straight)):
        cfg = dict(base, trajectory=tr, camera={"width": 64, "height": 48, "fov_x_deg": 90, "distance_behind_ring_m": 0.15, **cam})
        run(prepare(cfg), tmp_path / name, progress=False)
        out[name] = load_run(tmp_path / name)
    nominal = camera_to_robot(0.15)
    for f in out["error"]:
        assert np.allclose(f.camera.meta["T_robot_from_camera"], nominal)  # what the detectors use
        assert np.allclose(f.camera.meta["T_robot_from_camera_true"], nominal @ mount_error((0.002, 0), (1.0, 0)))
    assert all(f.camera.meta["camera_outside_pipe"] for f in out["rigid"])
    assert not any(f.camera.meta["camera_outside_pipe"] for f in out["path"])
    # the mounting error moves the image: the same scene, pose and seed, other pixels
    assert out["straight"][0].camera.image.max() > 0
    assert not np.array_equal(out["error"][0].camera.image, out["straight"][0].camera.image)
