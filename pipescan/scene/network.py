"""A pipe network: spec + layout + mesh + ray caster, built once and shared by every sensor."""

from __future__ import annotations

import bisect
from functools import cached_property
from pathlib import Path

import numpy as np

from .collide import check_collisions
from .layout import Frame, Layout, layout
from .mesh import NetworkMesh, build_mesh
from .spec import NetworkSpec, load_spec, parse_spec


class Network:
    """A validated, laid-out pipe network.

    The mesh and the ray caster are built on first use. Positions along the robot's path are
    given as the arc length ``s`` in metres from the entrance.
    """

    def __init__(self, spec: NetworkSpec, chord_tol_m: float | None = None):
        self.spec = spec
        self.layout: Layout = layout(spec)
        check_collisions(self.layout)  # a network that runs into itself is refused before building
        self.chord_tol_m = chord_tol_m if chord_tol_m is not None else spec.chord_tol_m
        self._starts = [p.s0 for p in self.layout.pieces]

    @classmethod
    def from_file(cls, path, chord_tol_m: float | None = None) -> Network:
        return cls(load_spec(path), chord_tol_m)

    @classmethod
    def from_dict(cls, data: dict, chord_tol_m: float | None = None, known_materials=None) -> Network:
        return cls(parse_spec(data, known_materials=known_materials), chord_tol_m)

    @property
    def name(self) -> str:
        return self.spec.name

    @property
    def length(self) -> float:
        """Length of the robot's path, metres."""
        return self.layout.length

    @property
    def features(self):
        return self.layout.features

    @cached_property
    def mesh(self) -> NetworkMesh:
        return build_mesh(self.layout, self.chord_tol_m)

    @cached_property
    def envelope(self):
        """The analytic bore (:class:`pipescan.scene.envelope.Envelope`): depth, normal, inside."""
        from .envelope import Envelope

        return Envelope(self.layout)

    def inside_bore(self, points, margin: float = 0.0) -> np.ndarray:
        """(n,) bool: whether each point (n, 3), metres, lies inside the bore by more than ``margin``.

        Exact (the analytic envelope, not the tessellation): a point past an open end, behind the
        entrance, in the wall or out through a crack is outside.
        """
        return self.envelope.contains(np.atleast_2d(np.asarray(points, float)), margin)

    @cached_property
    def raycaster(self):
        from ..raycast import RayCaster, crack_boxes

        return RayCaster(self.mesh, crack_boxes(self.layout), envelope=self.envelope)

    def frame_at(self, s: float) -> Frame:
        """Centreline frame at path position ``s`` (clamped to the path)."""
        i = max(0, bisect.bisect_right(self._starts, s) - 1)
        return self.layout.pieces[i].frame_at(s)

    def segment_at(self, s: float) -> int:
        """Index of the segment containing ``s`` (the later one at a join)."""
        for i, (a, b) in enumerate(self.layout.seg_ranges):
            if a <= s < b:
                return i
        return len(self.layout.seg_ranges) - 1 if s >= self.length else 0

    def bore_at(self, s: float) -> float:
        """Nominal inner diameter at ``s``, metres (linear through a reducer; wider in a coupling)."""
        i = self.segment_at(s)
        seg = self.spec.segments[i]
        a, b = self.layout.seg_ranges[i]
        d0, d1 = self.layout.seg_bores[i]
        if seg.kind == "coupling":
            return seg.params["bore"]
        if seg.kind == "reducer" and b > a:
            return d0 + (d1 - d0) * (s - a) / (b - a)
        return d0

    def centreline(self, step: float = 0.005) -> np.ndarray:
        """Points along the robot's path, (n, 3) metres."""
        s = np.linspace(0, self.length, max(2, int(np.ceil(self.length / step)) + 1))
        return np.array([self.frame_at(x).o for x in s])

    def summary(self) -> dict:
        return {
            "name": self.name,
            "segments": len(self.spec.segments),
            "path_length_m": self.length,
            "features": [
                {"kind": f.kind, "segment": f.segment, "s_start_m": f.s_start, "s_end_m": f.s_end, "side": list(f.side), "angle_deg": f.angle_deg}
                for f in self.features
            ],
        }


def load_network(path_or_name, chord_tol_m: float | None = None) -> Network:
    """Load a network by file path, or by the name of a spec in ``scenes/`` (the first folder of
    the data search path that has it: :func:`pipescan.paths.find_scene`)."""
    from ..paths import find_scene, scenes_dir

    p = Path(path_or_name)
    if not p.suffix and not p.exists():
        p = find_scene(str(path_or_name)) or scenes_dir() / f"{path_or_name}.yaml"
    return Network.from_file(p, chord_tol_m)
