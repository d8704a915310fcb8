"""The ring head: where the N emitters (laser dots or ToF beams) sit on the robot, and where they point.

Both sensory systems use this one object, as the study placed its LIDARs exactly where its dots were.

Robot frame (right-handed, metres): ``x`` forward along the pipe axis, ``y`` left, ``z`` up. The ring
lies in the plane ``x = 0`` centred on the axis. The angle around the axis, ``phi``, is measured
counter-clockwise *as seen from behind the robot looking forward*, from the robot's right:
``phi = 0`` right (-y), ``90°`` up (+z), ``180°`` left (+y), ``270°`` down (-z). So the study's
quadrants 1 and 4 (right) are ``phi`` in (270°, 90°), quadrants 2 and 3 (left) in (90°, 270°).

Emitter ``i`` sits at ``r0 * u(phi_i)`` with the radial unit vector
``u(phi) = (0, -cos phi, sin phi)`` and points along ``cos(alpha) x + sin(alpha) u(phi_i)``: tilted
by ``alpha`` from the axis, outward. In a straight pipe of radius ``R`` with the robot on the axis,
beam ``i`` meets the wall at range ``(R - r0) / sin(alpha)``, ``(R - r0) / tan(alpha)`` ahead.

Two cone angles. With one ``alpha`` every hit lies near one axial station, where a tilt of the
robot moves the bore just as an offset does, so the tilt cannot be measured (see
:func:`pipescan.detect.sectors.fit_pipe_pose`). ``tilt_deg: [30, 45]`` gives slot ``k`` the tilt
``tilt_deg[k % 2]``: the beams then meet the wall at two stations (61 mm and 35 mm ahead in a
100 mm bore, ``r0`` 15 mm), whose apparent offsets differ by the tilt times their distance, and a
pose-aware detector fits offset and tilt apart. ``alpha`` is then an (n,) array; with one tilt it
stays a float.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import ConfigError, require


@dataclass(frozen=True)
class RingHead:
    """Geometry of a ring of emitters.

    Parameters
    ----------
    count : int
        Number of emitter slots N around the ring (the study used 127).
    radius_m : float
        Ring radius r0 at the robot head, metres.
    tilt_deg : float or sequence of float
        Tilt alpha of each beam from the robot axis, degrees, in (0, 90]; 90 is a radial beam. A
        sequence of m tilts gives slot k the tilt ``tilt_deg[k % m]`` (a head with m cone angles).
    phase_deg : float
        Angle of slot 0, degrees.
    angles_deg : tuple of float, optional
        An irregular layout: explicit emitter angles (overrides count and phase).
    drop_every : int
        Drop every k-th slot (k >= 2), 0 to keep all (the study's "remove 30 at a time").
    keep : int, optional
        Keep only this many emitters, spread evenly over the slots (minimum-count searches).
    """

    count: int = 127
    radius_m: float = 0.015
    tilt_deg: float | tuple = 30.0
    phase_deg: float = 0.0
    angles_deg: tuple = field(default=())
    drop_every: int = 0
    keep: int | None = None

    def __post_init__(self):
        w = "ring_head"
        if isinstance(self.tilt_deg, (list, tuple, np.ndarray)):
            tilts = tuple(self.tilt_deg)
            require(len(tilts) >= 1, w, "tilt_deg", self.tilt_deg, "a number, or a non-empty list of numbers (one cone angle per slot, cycled)")
            for v in tilts:
                require(_is_number(v), w, "tilt_deg", self.tilt_deg, "a number, or a list of numbers (one cone angle per slot, cycled)")
            object.__setattr__(self, "tilt_deg", tuple(float(v) for v in tilts) if len(tilts) > 1 else float(tilts[0]))
        for name in ("radius_m", "tilt_deg", "phase_deg"):
            v = getattr(self, name)
            if name == "tilt_deg" and isinstance(v, tuple):
                continue
            require(_is_number(v), w, name, v, "a number")
        if not self.angles_deg:
            require(isinstance(self.count, (int, np.integer)) and self.count >= 1, w, "count", self.count, "an integer N >= 1")
        require(np.isfinite(self.radius_m) and self.radius_m >= 0, w, "radius_m", self.radius_m, "a ring radius >= 0 m")
        require(
            all(np.isfinite(t) and 0 < t <= 90 for t in self._tilt_list),
            w,
            "tilt_deg",
            self.tilt_deg,
            "0 < alpha <= 90 degrees (90: radial beams, which see the wall beside the ring and nothing "
            "ahead; past 90 they point backwards, and at 0 along the axis they never meet the wall)",
        )
        require(self.drop_every == 0 or self.drop_every >= 2, w, "drop_every", self.drop_every, "0 (keep all) or k >= 2")
        if self.keep is not None:
            require(1 <= self.keep <= self.slot_count, w, "keep", self.keep, f"1..{self.slot_count}")
        if len(self.phi) < 1:
            raise ConfigError(w, "drop_every", self.drop_every, "a layout that leaves at least one emitter")

    @property
    def slot_count(self) -> int:
        return len(self.angles_deg) if self.angles_deg else int(self.count)

    @property
    def ids(self) -> np.ndarray:
        """Slot index of each active emitter, (n,) int."""
        idx = np.arange(self.slot_count)
        if self.drop_every:
            idx = idx[(idx % self.drop_every) != self.drop_every - 1]
        if self.keep is not None and self.keep < len(idx):
            idx = idx[np.round(np.linspace(0, len(idx), self.keep, endpoint=False)).astype(int)]
        return idx

    @property
    def phi(self) -> np.ndarray:
        """Angle around the axis of each active emitter, (n,) radians."""
        if self.angles_deg:
            all_phi = np.deg2rad(np.asarray(self.angles_deg, float))
        else:
            all_phi = np.deg2rad(self.phase_deg) + 2 * np.pi * np.arange(self.count) / self.count
        return np.mod(all_phi[self.ids] if len(all_phi) else all_phi, 2 * np.pi)

    @property
    def n(self) -> int:
        return len(self.ids)

    @property
    def _tilt_list(self) -> tuple:
        return self.tilt_deg if isinstance(self.tilt_deg, tuple) else (self.tilt_deg,)

    @property
    def multi_cone(self) -> bool:
        """Whether the active beams have more than one tilt (more than one axial station)."""
        return len(set(self._tilt_list)) > 1 and len(set(self.tilts_deg.tolist())) > 1

    @property
    def tilts_deg(self) -> np.ndarray:
        """Tilt of each active emitter, (n,) degrees."""
        t = self._tilt_list
        return np.asarray(t, float)[self.ids % len(t)]

    @property
    def alpha(self):
        """Beam tilt, rad: a float for a one-cone head, else (n,) per active emitter."""
        if not self.multi_cone:
            return float(np.deg2rad(self.tilts_deg[0] if self.n else self._tilt_list[0]))
        return np.deg2rad(self.tilts_deg)

    def radial(self) -> np.ndarray:
        """Radial unit vectors u(phi) in the robot frame, (n, 3)."""
        phi = self.phi
        return np.stack([np.zeros_like(phi), -np.cos(phi), np.sin(phi)], axis=1)

    def origins(self) -> np.ndarray:
        """Emitter positions in the robot frame, (n, 3) metres."""
        return self.radius_m * self.radial()

    def directions(self) -> np.ndarray:
        """Unit beam directions in the robot frame, (n, 3)."""
        a = self.alpha
        if self.multi_cone:
            a = a[:, None]
        return np.cos(a) * np.array([1.0, 0.0, 0.0]) + np.sin(a) * self.radial()

    def straight_range_m(self, bore_radius_m: float) -> np.ndarray:
        """Analytic range to the wall of a straight pipe, robot on the axis, (n,) metres."""
        return np.broadcast_to((bore_radius_m - self.radius_m) / np.sin(self.alpha), (self.n,)).astype(float)

    def as_dict(self) -> dict:
        return {
            "count": int(self.count),
            "radius_m": float(self.radius_m),
            "tilt_deg": list(self.tilt_deg) if isinstance(self.tilt_deg, tuple) else float(self.tilt_deg),
            "phase_deg": float(self.phase_deg),
            "angles_deg": list(self.angles_deg),
            "drop_every": int(self.drop_every),
            "keep": self.keep,
        }

    @classmethod
    def from_dict(cls, d: dict) -> RingHead:
        allowed = {"count", "radius_m", "tilt_deg", "phase_deg", "angles_deg", "drop_every", "keep"}
        for k in d:
            if k not in allowed:
                raise ConfigError("ring_head", k, d[k], f"one of {sorted(allowed)}")
        d = dict(d)
        if "angles_deg" in d:
            d["angles_deg"] = tuple(d["angles_deg"] or ())
        return cls(**d)


def _is_number(v) -> bool:
    return isinstance(v, (int, float, np.floating, np.integer)) and not isinstance(v, bool)
