"""The robot's trajectory along a network, and per-frame ground truth.

The robot follows the path (the centreline through bends, and through the followed leg of each tee),
at a speed and frame rate or a fixed spacing, optionally offset from the axis and tilted (a
misaligned robot). For each frame it records the pose and what truth lies ahead: the segment and
local diameter, the next feature (kind, side, distance along the path to where it starts) and the
distance back to the previous one.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import require
from .labels import label_for_feature
from .scene.layout import rot
from .scene.network import Network


@dataclass(frozen=True)
class TrajectoryConfig:
    """How the robot moves.

    Parameters
    ----------
    speed_m_s : float
        Forward speed, m/s.
    frame_rate_hz : float
        Frames per second; the spacing is ``speed / rate`` unless ``spacing_m`` is given.
    spacing_m : float, optional
        Distance between frames along the path, metres.
    start_m, end_m : float
        Part of the path to cover, metres from the entrance (``end_m`` None = to the end).
    offset_m : (float, float)
        Lateral offset of the robot from the axis, (left, up), metres.
    tilt_deg : (float, float)
        Misalignment: yaw (to the left) and pitch (nose down), degrees.
    max_frames : int, optional
        Stop after this many frames.
    """

    speed_m_s: float = 0.1
    frame_rate_hz: float = 10.0
    spacing_m: float | None = None
    start_m: float = 0.0
    end_m: float | None = None
    offset_m: tuple = (0.0, 0.0)
    tilt_deg: tuple = (0.0, 0.0)
    max_frames: int | None = None

    def __post_init__(self):
        w = "trajectory"
        for name in ("speed_m_s", "frame_rate_hz", "start_m"):
            v = getattr(self, name)
            require(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v), w, name, v, "a finite number")
        for name in ("spacing_m", "end_m"):
            v = getattr(self, name)
            require(v is None or (isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)), w, name, v,
                    "None or a finite number")
        require(self.max_frames is None or (isinstance(self.max_frames, int) and not isinstance(self.max_frames, bool)),
                w, "max_frames", self.max_frames, "None or an integer >= 1")
        require(self.speed_m_s > 0, w, "speed_m_s", self.speed_m_s, "a speed > 0 m/s")
        require(self.frame_rate_hz > 0, w, "frame_rate_hz", self.frame_rate_hz, "a rate > 0 Hz")
        require(self.spacing_m is None or self.spacing_m > 0, w, "spacing_m", self.spacing_m, "None or > 0 m")
        require(self.start_m >= 0, w, "start_m", self.start_m, ">= 0 m")
        require(self.end_m is None or self.end_m > self.start_m, w, "end_m", self.end_m, f"None or > start_m ({self.start_m})")
        require(len(self.offset_m) == 2 and all(isinstance(a, (int, float)) and math.isfinite(a) for a in self.offset_m),
                w, "offset_m", self.offset_m, "[left, up] in metres")
        require(len(self.tilt_deg) == 2 and all(isinstance(a, (int, float)) and abs(a) < 45 for a in self.tilt_deg), w, "tilt_deg", self.tilt_deg, "[yaw, pitch], each |angle| < 45 deg")
        require(self.max_frames is None or self.max_frames >= 1, w, "max_frames", self.max_frames, "None or >= 1")

    @property
    def step_m(self) -> float:
        return self.spacing_m if self.spacing_m is not None else self.speed_m_s / self.frame_rate_hz

    @classmethod
    def from_dict(cls, d: dict) -> TrajectoryConfig:
        from .errors import ConfigError

        names = set(cls.__dataclass_fields__)
        for k in d:
            if k not in names:
                raise ConfigError("trajectory", k, d[k], f"one of {sorted(names)}")
        d = {k: (tuple(v) if isinstance(v, list) else v) for k, v in d.items()}
        return cls(**d)


def robot_pose(net: Network, s: float, cfg: TrajectoryConfig | None = None) -> np.ndarray:
    """``T_world_from_robot`` (4, 4) at path position ``s``."""
    f = net.frame_at(s)
    R = f.R
    o = f.o
    if cfg is not None:
        o = o + cfg.offset_m[0] * f.l + cfg.offset_m[1] * f.u
        yaw, pitch = (math.radians(a) for a in cfg.tilt_deg)
        R = rot(f.u, yaw) @ rot(f.l, pitch) @ R
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, o
    return T


def pose_in_pipe(net: Network, s: float, T_world_from_robot) -> tuple[tuple, tuple]:
    """The robot's pose against the centreline frame at ``s``, as ``trajectory`` states it and the
    pose-aware detectors report it: ``((left, up) offset in m, (yaw, pitch) tilt in deg)``; the
    inverse of :func:`robot_pose` (yaw turns the nose to the left, pitch puts it down).
    Where the path is straight this is the robot's pose against the pipe's axis."""
    f = net.frame_at(s)
    T = np.asarray(T_world_from_robot, float)
    d = T[:3, 3] - f.o
    x = T[:3, 0]
    yaw = math.atan2(float(x @ f.l), float(x @ f.t))
    pitch = math.asin(max(-1.0, min(1.0, -float(x @ f.u))))
    return (float(d @ f.l), float(d @ f.u)), (math.degrees(yaw), math.degrees(pitch))


def _feature_dict(f, s):
    return {
        "kind": f.kind,
        "label": label_for_feature(f.kind, f.side[0] if f.side else None),
        "side": list(f.side),
        "angle_deg": f.angle_deg,
        "segment": f.segment,
        "s_start_m": f.s_start,
        "s_end_m": f.s_end,
    }


def ground_truth(net: Network, s: float) -> dict:
    """What lies around path position ``s``: segment, diameter, current/next/previous features."""
    i = net.segment_at(s)
    feats = net.features
    eps = 1e-9
    # The next feature is the first that starts at or ahead of s: its distance reaches 0 at its start.
    nxt = next((f for f in feats if f.s_start >= s - eps), None)
    cur = [f for f in feats if f.s_start <= s + eps and s < f.s_end - eps]
    prev = [f for f in feats if f.s_end <= s - eps or (f.s_end <= s + eps and f is not nxt)]
    prev = max(prev, key=lambda f: f.s_end) if prev else None
    return {
        "s_m": s,
        "segment": i,
        "segment_kind": net.spec.segments[i].kind,
        "diameter_m": net.bore_at(s),
        "current_feature": _feature_dict(cur[0], s) if cur else None,
        "next_feature": _feature_dict(nxt, s) if nxt else None,
        "distance_to_next_m": (nxt.s_start - s) if nxt else None,
        "distance_from_previous_m": (s - prev.s_end) if prev else None,
        "previous_feature": _feature_dict(prev, s) if prev else None,
    }


def frame_count(net: Network, cfg: TrajectoryConfig) -> int:
    """How many frames :func:`frames` yields (0 when the start lies beyond the path's end),
    without computing their poses (a limit check on a 1e-7 m spacing counted 1e5 poses in 37 s)."""
    end = net.length if cfg.end_m is None else min(cfg.end_m, net.length)
    n = max(0, int(math.floor((end - cfg.start_m) / cfg.step_m + 1e-9)) + 1)
    return n if cfg.max_frames is None else min(n, cfg.max_frames)


def frames(net: Network, cfg: TrajectoryConfig):
    """Yield ``(index, s, T_world_from_robot, truth)`` for every frame of the trajectory."""
    for k in range(frame_count(net, cfg)):
        s = cfg.start_m + k * cfg.step_m
        yield k, s, robot_pose(net, s, cfg), ground_truth(net, s)




def check_placement(net: Network, cfg: TrajectoryConfig, ring, max_frames: int | None = None) -> None:
    """Refuse a trajectory and ring head that put the robot or its emitters outside the bore.

    Checked at every frame's pose with the exact bore (:meth:`Network.inside_bore`): the robot's
    origin (the path plus ``trajectory.offset_m``) and every emitter of the ring
    (``ring_head.radius_m`` around it) must lie inside. Raises :class:`ConfigError` naming the
    field to change, the first frame where it fails and the room there. What only shows while
    moving (a camera boom that leaves the bore on a bend) is flagged per frame instead.
    """
    from .errors import ConfigError

    end = net.length if cfg.end_m is None else min(cfg.end_m, net.length)
    n = int(math.floor((end - cfg.start_m) / cfg.step_m + 1e-9)) + 1
    if cfg.max_frames is not None:
        n = min(n, cfg.max_frames)
    if max_frames is not None:
        n = min(n, max_frames)
    if n <= 0:
        return
    s = cfg.start_m + np.arange(n) * cfg.step_m
    poses = np.stack([robot_pose(net, x, cfg) for x in s])
    origins = poses[:, :3, 3]
    em = np.einsum("fij,nj->fni", poses[:, :3, :3], ring.origins()) + origins[:, None, :]
    ok_o = net.inside_bore(origins, margin=-1e-6)  # touching a closed end is still inside
    ok_e = net.inside_bore(em.reshape(-1, 3), margin=-1e-6).reshape(n, -1)
    if ok_o.all() and ok_e.all():
        return
    off = float(np.hypot(*cfg.offset_m))
    if not ok_o.all():
        k = int(np.flatnonzero(~ok_o)[0])
        raise ConfigError("trajectory", "offset_m", list(cfg.offset_m),
                          f"an offset that keeps the robot inside the bore: at frame {k} (s = {s[k]:.3f} m) the robot's origin, "
                          f"{off * 1000:g} mm off the axis, is outside the {net.bore_at(s[k]) * 1000:g} mm bore")
    k = int(np.flatnonzero(~ok_e.all(axis=1))[0])
    bad = int((~ok_e[k]).sum())
    raise ConfigError("ring_head", "radius_m", ring.radius_m,
                      f"a ring that fits inside the bore: at frame {k} (s = {s[k]:.3f} m) {bad} of {ring.n} emitters lie outside the "
                      f"{net.bore_at(s[k]) * 1000:g} mm bore (ring radius {ring.radius_m * 1000:g} mm + trajectory offset "
                      f"{off * 1000:g} mm must stay below the bore radius {net.bore_at(s[k]) * 500:g} mm)")
