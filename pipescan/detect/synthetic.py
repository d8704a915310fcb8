"""Synthetic inputs with known truth for the detectors: analytic pipe scenes, a ray caster, range
tables and laser-dot images. No renderer is involved.

A :class:`PipeScene` is free space (the bore and whatever opens off it) in the robot frame
(``x`` forward, ring plane at ``x = 0``). Rays are marched in steps of ``step_m`` until they leave
free space, then the crossing is refined by bisection to ~1e-9 m, so straight-pipe ranges agree with
the closed form ``(R - r0) / sin(alpha)`` to far below a micron.

Features (``kind``)
    ``straight``; ``tee`` (branches of radius ``branch_radius_m`` on ``sides`` at ``x = feature_x_m``,
    the run continues unless ``run_continues=False``); ``bend`` (a 90-degree elbow toward ``side`` with
    centreline radius ``bend_radius_m`` starting at ``feature_x_m``); ``crack`` (a slot through the wall,
    ``crack_x_m`` axial span by ``crack_phi_deg`` angular span, into free space outside: no return);
    ``obstacle`` (a solid sphere of radius ``obstacle_radius_m`` centred on the wall on ``side``);
    ``cap`` (a closed end at ``feature_x_m``); ``reducer`` (the bore goes linearly to
    ``bore2_radius_m`` over ``[feature_x_m, feature_x_m + reducer_length_m]``); ``dent`` (a Gaussian
    inward bump of ``dent_depth_m`` on ``side``); ``ovality`` (an elliptical bore, semi-axes
    ``R (1 + e)`` horizontal and ``R (1 - e)`` vertical, ``e = ovality``).

Robot pose in the pipe
    The features above are described in the *pipe frame*: the robot frame of a robot centred on the
    axis. ``robot_offset_m = (left, up)`` and ``robot_tilt_deg = (yaw, pitch)`` move the robot in it
    as ``trajectory.offset_m`` / ``trajectory.tilt_deg`` do in a rendered run
    (:func:`pipescan.trajectory.robot_pose`): a robot-frame point ``p`` is the pipe-frame point
    ``Rz(yaw) Ry(pitch) p + (0, left, up)`` (yaw to the left, pitch nose down, about the ring centre).
    :func:`pose_truth` gives the pipe axis in the robot frame that a pose-aware detector should find.

Images
    Each visible wall point is projected through ``K`` (no distortion) and drawn as an isotropic
    Gaussian of ``sigma_px`` with peak ``amplitude`` (times ``(r_nom / range)^2`` when ``falloff``),
    evaluated at pixel centres (so the intensity-weighted centroid of a clean spot is its true
    position to ~1e-15 px). Gaussian read noise of ``noise_sigma`` is added; **per-dot SNR** is
    ``amplitude / noise_sigma``. A dot is hidden when the camera's line of sight to it leaves free
    space, or when listed in ``drop``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..frames import CameraFrame, RangeFrame, camera_to_robot, intrinsics_from_fov
from ..labels import SIDE_ANGLE_DEG
from ..ringhead import RingHead

FEATURES = ("straight", "tee", "bend", "crack", "obstacle", "cap", "reducer", "dent", "ovality")


def _u(phi_deg: float) -> np.ndarray:
    p = np.deg2rad(phi_deg)
    return np.array([0.0, -np.cos(p), np.sin(p)])


def _side_deg(side) -> float:
    return float(SIDE_ANGLE_DEG[side]) if isinstance(side, str) else float(side)


@dataclass(frozen=True)
class PipeScene:
    """An analytic pipe around the robot (robot on the axis). Lengths in metres, angles in degrees."""

    bore_radius_m: float = 0.05
    kind: str = "straight"
    side: str | float = "right"
    sides: tuple = ("right",)
    feature_x_m: float = 0.04
    branch_radius_m: float | None = None
    branch_length_m: float = 0.3
    run_continues: bool = True
    bend_radius_m: float | None = None
    crack_x_m: tuple = (0.0, 1.0)
    crack_phi_deg: tuple = (-8.0, 8.0)
    obstacle_radius_m: float = 0.02
    obstacle_x_m: float | None = None
    bore2_radius_m: float | None = None
    reducer_length_m: float = 0.02
    dent_depth_m: float = 0.002
    dent_width_m: float = 0.01
    dent_width_deg: float = 25.0
    ovality: float = 0.0
    wall_m: float = 0.004
    start_x_m: float = -1.0
    robot_offset_m: tuple = (0.0, 0.0)
    robot_tilt_deg: tuple = (0.0, 0.0)

    def robot_rotation(self) -> np.ndarray:
        """(3, 3) rotation taking robot-frame vectors to the pipe frame: ``Rz(yaw) Ry(pitch)``."""
        return robot_rotation(*self.robot_tilt_deg)

    def to_pipe(self, p: np.ndarray) -> np.ndarray:
        """Robot-frame points (..., 3) in the pipe frame (where the features are defined)."""
        if not any(self.robot_offset_m) and not any(self.robot_tilt_deg):
            return p
        off = np.array([0.0, float(self.robot_offset_m[0]), float(self.robot_offset_m[1])])
        return p @ self.robot_rotation().T + off

    # -- wall radius of the main bore at (x, phi) ------------------------------------------------
    def _wall_radius(self, x, phi):
        R = self.bore_radius_m
        if self.kind == "reducer":
            R2 = self.bore2_radius_m if self.bore2_radius_m is not None else 0.8 * R
            f = np.clip((x - self.feature_x_m) / self.reducer_length_m, 0.0, 1.0)
            return R + (R2 - R) * f
        if self.kind == "dent":
            c = np.deg2rad(_side_deg(self.side))
            dphi = np.angle(np.exp(1j * (phi - c)))
            xc = self.feature_x_m
            bump = np.exp(-0.5 * ((x - xc) / self.dent_width_m) ** 2 - 0.5 * (dphi / np.deg2rad(self.dent_width_deg)) ** 2)
            return R - self.dent_depth_m * bump
        if self.kind == "ovality":
            a, b = R * (1 + self.ovality), R * (1 - self.ovality)
            return 1.0 / np.sqrt((np.cos(phi) / a) ** 2 + (np.sin(phi) / b) ** 2)
        return np.full_like(x, R)

    def free(self, p: np.ndarray) -> np.ndarray:
        """Whether robot-frame points ``p`` (..., 3) are in free space."""
        p = self.to_pipe(np.asarray(p, float))
        x, y, z = p[..., 0], p[..., 1], p[..., 2]
        r = np.hypot(y, z)
        phi = np.arctan2(z, -y)
        inside = (r < self._wall_radius(x, phi)) & (x >= self.start_x_m)
        k = self.kind
        if k == "cap":
            inside &= x < self.feature_x_m
        elif k == "tee":
            Rb = self.branch_radius_m or self.bore_radius_m
            if not self.run_continues:
                inside &= x < self.feature_x_m + Rb
            for s in self.sides:
                u = _u(_side_deg(s))
                v = p - np.array([self.feature_x_m, 0.0, 0.0])
                a = v @ u
                perp = np.linalg.norm(v - a[..., None] * u, axis=-1)
                inside |= (a >= 0) & (a <= self.branch_length_m) & (perp < Rb)
        elif k == "bend":
            R = self.bore_radius_m
            Rc = self.bend_radius_m or 3 * R
            u = _u(_side_deg(self.side))
            xb = self.feature_x_m
            a = x - xb
            b = p @ u
            c = np.linalg.norm(p - (p @ np.array([1.0, 0, 0]))[..., None] * np.array([1.0, 0, 0]) - b[..., None] * u, axis=-1)
            inside &= a <= 0
            rho = np.hypot(a, b - Rc)
            th = np.arctan2(a, Rc - b)
            inside |= (th >= 0) & (th <= np.pi / 2) & ((rho - Rc) ** 2 + c**2 < R**2)
            # the straight run after the elbow, along u from (xb + Rc, Rc u)
            inside |= (b >= Rc) & (np.hypot(a - Rc, c) < R)
        elif k == "crack":
            c0, c1 = np.deg2rad(self.crack_phi_deg[0]), np.deg2rad(self.crack_phi_deg[1])
            mid, half = 0.5 * (c0 + c1), 0.5 * (c1 - c0)
            dphi = np.abs(np.angle(np.exp(1j * (phi - mid))))
            slot = (x >= self.crack_x_m[0]) & (x <= self.crack_x_m[1]) & (dphi <= half)
            inside |= slot & (r >= self.bore_radius_m)
            inside |= r > self.bore_radius_m + self.wall_m
        elif k == "obstacle":
            cs = self.bore_radius_m * _u(_side_deg(self.side))
            xo = self.obstacle_x_m if self.obstacle_x_m is not None else self.feature_x_m
            cs = cs + np.array([xo, 0.0, 0.0])
            inside &= np.linalg.norm(p - cs, axis=-1) > self.obstacle_radius_m
        return inside

    def raycast(self, origins, dirs, max_range_m: float = 0.6, step_m: float = 5e-4) -> np.ndarray:
        """Distance along each unit ray to where it leaves free space, (n,); inf if it never does."""
        origins = np.asarray(origins, float)
        dirs = np.asarray(dirs, float)
        ts = np.arange(step_m, max_range_m + step_m, step_m)
        pts = origins[:, None, :] + ts[None, :, None] * dirs[:, None, :]
        fr = self.free(pts)
        blocked = ~fr
        hit = blocked.any(axis=1)
        first = np.argmax(blocked, axis=1)
        lo = np.where(first > 0, ts[np.maximum(first - 1, 0)], 0.0)
        hi = ts[first]
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            f = self.free(origins + mid[:, None] * dirs)
            lo = np.where(f, mid, lo)
            hi = np.where(f, hi, mid)
        t = 0.5 * (lo + hi)
        return np.where(hit, t, np.inf)


def robot_rotation(yaw_deg: float, pitch_deg: float) -> np.ndarray:
    """``Rz(yaw) Ry(pitch)``: yaw to the left (about +z), pitch nose down (about +y), as in
    :func:`pipescan.trajectory.robot_pose`."""
    y, p = np.deg2rad(yaw_deg), np.deg2rad(pitch_deg)
    Rz = np.array([[np.cos(y), -np.sin(y), 0.0], [np.sin(y), np.cos(y), 0.0], [0.0, 0.0, 1.0]])
    Ry = np.array([[np.cos(p), 0.0, np.sin(p)], [0.0, 1.0, 0.0], [-np.sin(p), 0.0, np.cos(p)]])
    return Rz @ Ry


def pose_truth(scene: PipeScene) -> dict:
    """The straight bore's axis seen from the robot: ``point_m`` (3,) where it crosses the ring
    plane ``x = 0``, ``direction`` (3,) unit, both in the robot frame, and the robot's pose as a
    pose fit reports it: ``offset_mm`` (left, up) of the ring centre from the axis, measured across
    the pipe, and ``tilt_deg`` (yaw, pitch)."""
    R = scene.robot_rotation()
    off = np.array([0.0, float(scene.robot_offset_m[0]), float(scene.robot_offset_m[1])])
    a = R.T @ np.array([1.0, 0.0, 0.0])
    q = R.T @ (-off)  # a point of the axis (the pipe-frame origin) in the robot frame
    q = q - a * (q[0] / a[0])
    return {"point_m": q, "direction": a, "offset_mm": tuple(1e3 * np.asarray(scene.robot_offset_m, float)),
            "tilt_deg": tuple(float(v) for v in scene.robot_tilt_deg)}


def ring_geometry(ring: RingHead):
    return ring.origins(), ring.directions()


def wall_points(scene: PipeScene, ring: RingHead, max_range_m: float = 0.6):
    """Ranges (n,) (inf for no hit) and hit points (n, 3) (NaN for no hit) in the robot frame."""
    o, d = ring_geometry(ring)
    t = scene.raycast(o, d, max_range_m)
    p = o + np.where(np.isfinite(t), t, np.nan)[:, None] * d
    return t, p


def range_frame(
    scene: PipeScene,
    ring: RingHead,
    *,
    no_return_value: float = 5.0,
    max_range_m: float = 0.6,
    sigma_m: float = 0.0,
    rng: np.random.Generator | None = None,
    seed: int = 0,
) -> RangeFrame:
    """A range table from the analytic geometry; no return -> ``no_return_value``, ``signal_fail``."""
    t, _ = wall_points(scene, ring, max_range_m)
    hit = np.isfinite(t)
    r = t.copy()
    if sigma_m > 0:
        rng = rng or np.random.default_rng(seed)
        r[hit] += rng.normal(0.0, sigma_m, hit.sum())
    r[~hit] = no_return_value
    status = np.where(hit, "valid", "signal_fail")
    table = {
        "beam_id": ring.ids.copy(),
        "phi_deg": np.rad2deg(ring.phi),
        "range_m": r,
        "status": status,
        "signal": np.where(hit, 1.0, 0.0),
        "ambient": np.zeros(ring.n),
        "true_range_m": t,
        "hit_kind": np.where(hit, "wall", "nothing"),
        "incidence_deg": np.zeros(ring.n),
    }
    meta = {"ring_head": ring.as_dict(), "preset": "synthetic", "no_return_value": no_return_value, "T_world_from_robot": np.eye(4), "seed": seed}
    return RangeFrame(table, meta)


@dataclass(frozen=True)
class CameraSetup:
    """Image size, horizontal FoV (deg) and camera distance behind the ring on the axis (m)."""

    width: int = 640
    height: int = 480
    fov_x_deg: float = 100.0
    distance_m: float = 0.15

    def meta(self, ring: RingHead) -> dict:
        return {
            "K": intrinsics_from_fov(self.width, self.height, self.fov_x_deg),
            "dist": np.zeros(5),
            "width": self.width,
            "height": self.height,
            "T_robot_from_camera": camera_to_robot(self.distance_m),
            "T_world_from_robot": np.eye(4),
            "ring_head": ring.as_dict(),
            "exposure_s": 0.033,
            "sensor_preset": "synthetic",
            "seed": 0,
        }


def project(points_robot: np.ndarray, meta: dict) -> np.ndarray:
    """Pixel coordinates (n, 2) of robot-frame points (no distortion); NaN stays NaN."""
    T = np.asarray(meta["T_robot_from_camera"], float)
    R, c = T[:3, :3], T[:3, 3]
    Xc = (points_robot - c) @ R  # R^T (p - c)
    uvw = Xc @ np.asarray(meta["K"], float).T
    return uvw[:, :2] / uvw[:, 2:3]


def render_spots(shape, uv, amplitude, sigma_px: float, half: int | None = None) -> np.ndarray:
    """Sum of Gaussian spots at sub-pixel centres ``uv`` (n, 2), float64 image of ``shape``."""
    H, W = shape
    img = np.zeros(H * W)
    ok = np.all(np.isfinite(uv), axis=1)
    uv = uv[ok]
    amp = np.broadcast_to(np.asarray(amplitude, float), ok.shape)[ok]
    if len(uv) == 0:
        return img.reshape(H, W)
    h = half if half is not None else int(np.ceil(4 * sigma_px))
    off = np.arange(-h, h + 1)
    cx, cy = np.round(uv[:, 0]).astype(int), np.round(uv[:, 1]).astype(int)
    xs = cx[:, None, None] + off[None, None, :]
    ys = cy[:, None, None] + off[None, :, None]
    val = amp[:, None, None] * np.exp(-((xs - uv[:, 0, None, None]) ** 2 + (ys - uv[:, 1, None, None]) ** 2) / (2 * sigma_px**2))
    xs, ys = np.broadcast_to(xs, val.shape), np.broadcast_to(ys, val.shape)
    inb = (xs >= 0) & (xs < W) & (ys >= 0) & (ys < H)
    np.add.at(img, (ys[inb] * W + xs[inb]), val[inb])
    return img.reshape(H, W)


@dataclass
class SyntheticCamera:
    """Renders laser-dot images of a :class:`PipeScene` and keeps the truth."""

    ring: RingHead = field(default_factory=RingHead)
    setup: CameraSetup = field(default_factory=CameraSetup)
    sigma_px: float = 0.7
    amplitude: float = 200.0
    background: float = 8.0
    falloff: bool = True
    max_range_m: float = 0.6

    def truth(self, scene: PipeScene, drop=()):
        meta = self.setup.meta(self.ring)
        t, p = wall_points(scene, self.ring, self.max_range_m)
        visible = np.isfinite(t)
        # line of sight from the camera to each dot must stay in free space
        cam = np.asarray(meta["T_robot_from_camera"])[:3, 3]
        if visible.any():
            v = p[visible] - cam
            L = np.linalg.norm(v, axis=1)
            tt = scene.raycast(np.repeat(cam[None], visible.sum(), 0), v / L[:, None], float(L.max()) + 0.01)
            vis_idx = np.flatnonzero(visible)
            visible[vis_idx[tt < L - 1e-4]] = False
        visible[list(drop)] = False
        uv = project(np.where(visible[:, None], p, np.nan), meta)
        return {"meta": meta, "range_m": t, "points": p, "visible": visible, "uv": uv}

    def frame(
        self,
        scene: PipeScene,
        *,
        noise_sigma: float = 0.0,
        rng: np.random.Generator | None = None,
        drop=(),
        dtype=np.uint8,
        rgb: bool = True,
        amplitude: float | None = None,
    ):
        """A :class:`CameraFrame` and its truth dict (``uv``, ``points``, ``range_m``, ``visible``)."""
        tr = self.truth(scene, drop)
        amp0 = self.amplitude if amplitude is None else amplitude
        amp = np.full(self.ring.n, amp0)
        if self.falloff:
            t_nom = (scene.bore_radius_m - self.ring.radius_m) / np.sin(self.ring.alpha)
            amp = amp0 * np.minimum(1.0, (t_nom / np.where(np.isfinite(tr["range_m"]), tr["range_m"], np.inf)) ** 2)
        H, W = self.setup.height, self.setup.width
        sig = render_spots((H, W), tr["uv"], amp, self.sigma_px) + self.background
        if noise_sigma > 0:
            rng = rng if rng is not None else np.random.default_rng(0)
            sig = sig + rng.normal(0.0, noise_sigma, sig.shape)
        if np.dtype(dtype).kind == "u":
            sig = np.clip(np.round(sig), 0, np.iinfo(dtype).max)
        sig = sig.astype(dtype)
        if rgb:
            img = np.zeros((H, W, 3), dtype)
            img[..., 0] = sig
            img[..., 1] = (sig * 0.05).astype(dtype)
            img[..., 2] = (sig * 0.05).astype(dtype)
        else:
            img = sig
        tr["amplitude"] = amp
        return CameraFrame(img, tr["meta"]), tr


def true_circle(uv: np.ndarray):
    """Centre (2,) and radius of the circle through projected points (least squares, exact when
    they lie on one)."""
    ok = np.all(np.isfinite(uv), axis=1)
    x, y = uv[ok, 0], uv[ok, 1]
    A = np.stack([x, y, np.ones_like(x)], 1)
    sol, *_ = np.linalg.lstsq(A, x**2 + y**2, rcond=None)
    c = sol[:2] / 2
    return c, float(np.sqrt(sol[2] + c @ c))
