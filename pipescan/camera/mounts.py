"""Where the camera is, per frame: the mount (rigid boom or path-following) and its mounting error.

Two poses per frame, both ``T_robot_from_camera`` (4, 4), OpenCV camera axes:

- the **nominal** pose, what a deployed robot believes (its design, or its joint encoders): the
  detectors get this one in the frame metadata (``T_robot_from_camera``);
- the **true** pose, the nominal one with the mounting error applied: the renderer draws the image
  from it (``T_robot_from_camera_true`` in the metadata).

So a user sweeps ``camera.mount_offset_m`` / ``camera.mount_tilt_deg`` and sees what a mounting
error does to each detector, as it would on a real robot.

Mounts (``camera.mount``)
-------------------------
``rigid`` (default)
    The camera is fixed on the robot axis ``distance_behind_ring_m`` behind the ring, looking along
    the robot's ``x``: the study's geometry (a V-REP vision sensor fixed to the robot body), and the
    pose every existing dataset and detector preset was made with. In a bend a long boom leaves
    the bore; such frames are flagged (``camera_outside_pipe``) and score as "no data".
``path``
    An articulated robot (PIRATE-like modules): the camera module rides the pipe
    ``distance_behind_ring_m`` behind the ring *along the path*, on the centreline (with the same
    lateral offset as the robot), looking along the path's tangent there. It stays in the pipe
    through bends; in a straight pipe it is the rigid pose. Behind the entrance it extends straight
    back from the path's start.

Mounting error (``mount_offset_m: [left, up]`` metres, ``mount_tilt_deg: [yaw left, pitch down]``
degrees) moves and turns the camera relative to its nominal pose, in the nominal camera's own
robot-aligned axes (``x`` forward, ``y`` left, ``z`` up), about its centre of projection.
"""

from __future__ import annotations

import math

import numpy as np

from ..frames import R_ROBOT_FROM_CV, camera_to_robot
from ..scene.layout import rot

MOUNTS = ("rigid", "path")


def mount_error(offset_m=(0.0, 0.0), tilt_deg=(0.0, 0.0)) -> np.ndarray:
    """``T_nominal_from_true`` (4, 4) in the camera's robot-aligned axes (x forward, y left, z up),
    conjugated into OpenCV camera axes."""
    yaw, pitch = (math.radians(a) for a in tilt_deg)
    E = np.eye(4)
    E[:3, :3] = rot((0, 0, 1), yaw) @ rot((0, 1, 0), pitch)  # as the robot's tilt_deg: yaw to the left, pitch nose down
    E[:3, 3] = (0.0, float(offset_m[0]), float(offset_m[1]))
    C = np.eye(4)
    C[:3, :3] = R_ROBOT_FROM_CV  # robot-aligned axes from OpenCV axes
    return np.linalg.inv(C) @ E @ C


def camera_extrinsics(cam, net=None, s_m: float | None = None, T_world_from_robot=None, traj=None) -> tuple:
    """(true, nominal) ``T_robot_from_camera`` for one frame (see the module docstring).

    ``net``, ``s_m``, ``T_world_from_robot`` and ``traj`` (a TrajectoryConfig, for its lateral
    offset) are needed for the ``path`` mount only.
    """
    d = float(cam.distance_behind_ring_m)
    mount = getattr(cam, "mount", "rigid")
    if mount == "path" and net is not None and s_m is not None and T_world_from_robot is not None:
        sb = float(s_m) - d
        f = net.frame_at(max(sb, 0.0))
        if sb < 0:
            f = f.advance(sb)  # straight back from the entrance
        o = f.o
        if traj is not None:
            o = o + traj.offset_m[0] * f.l + traj.offset_m[1] * f.u
        T_world_cam = np.eye(4)
        T_world_cam[:3, :3] = f.R @ R_ROBOT_FROM_CV
        T_world_cam[:3, 3] = o
        nominal = np.linalg.inv(np.asarray(T_world_from_robot, float)) @ T_world_cam
    else:
        nominal = camera_to_robot(d)
    err = mount_error(getattr(cam, "mount_offset_m", (0.0, 0.0)), getattr(cam, "mount_tilt_deg", (0.0, 0.0)))
    return nominal @ err, nominal
