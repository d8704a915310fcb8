"""What each sensor could see: which feature each dot's laser ray and each ToF beam reaches.

A detector is scored against what its rays could reach, not against what lies ahead on the map:
it is not wrong for missing a tee that no ray has reached yet. This module casts the sensors' own
rays with the exact ray caster (:class:`pipescan.raycast.RayCaster`) and names the feature each
ray reaches, by the part of the feature that sets it apart from a straight pipe:

=============  ==========================================================================
kind           a ray reaches it when
=============  ==========================================================================
tee            it leaves through the branch mouth (hit kind ``opening``) within the tee
elbow          it meets the wall of the elbow segment
reducer,       it meets the wall of that segment
coupling
crack          it leaves through the crack's slit (hit kind ``crack``)
obstacle       it meets the obstacle (hit kind ``obstacle``)
dent, ovality  it meets the wall within the feature's extent along the path
closed_end     it meets the end cap
open_end       it leaves through the open end
=============  ==========================================================================

Rays: the camera system's laser rays are the ring head's beams (one ray each); a ToF beam is its
emitter's cone, sampled by :data:`REACH_SUB_RAYS` sub-rays of the simulation's own pattern
(:func:`pipescan.tof.beam.beam_geometry`), and it reaches a feature when any of them does, since
its receiver integrates the whole lit spot. ``python -m pipescan.render`` records the result per
frame (``reach`` in each sensor's frame metadata), so an evaluation needs no ray casts. Where the surface point of a ray lies
along the path is its nearest point on the centreline (sampled every millimetre).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

_PAD_M = 2e-3  # extents along the path are widened this much (tessellation, slit edges)
REACH_SUB_RAYS = 16  # sub-rays per ToF beam for what it can see


@dataclass
class RayReach:
    """Per-ray result of :func:`reach`: the feature index in ``net.features`` (-1: none), the hit
    kind, and the path coordinate of the ray's surface point (NaN: nothing met)."""

    feature: np.ndarray
    hit_kind: np.ndarray
    s_m: np.ndarray


class PathIndex:
    """Nearest-centreline-point look-up: a world point's path coordinate ``s`` (metres)."""

    def __init__(self, net, step_m: float = 1e-3):
        from scipy.spatial import cKDTree

        n = max(2, int(np.ceil(net.length / step_m)) + 1)
        self.s = np.linspace(0.0, net.length, n)
        self.tree = cKDTree(np.array([net.frame_at(x).o for x in self.s]))

    @classmethod
    def cached(cls, net) -> "PathIndex":
        """One index per network object (building it walks the whole path)."""
        idx = getattr(net, "_path_index", None)
        if idx is None:
            idx = cls(net)
            net._path_index = idx
        return idx

    def __call__(self, points: np.ndarray) -> np.ndarray:
        p = np.asarray(points, float)
        out = np.full(len(p), np.nan)
        ok = np.all(np.isfinite(p), axis=1)
        if ok.any():
            out[ok] = self.s[self.tree.query(p[ok])[1]]
        return out


def reach(net, origins: np.ndarray, dirs: np.ndarray, path: PathIndex | None = None) -> RayReach:
    """Cast world-frame rays ``(n, 3)`` and name the feature each reaches (see the module table)."""
    path = path or PathIndex.cached(net)
    r = net.raycaster.cast(origins, dirs)
    kind = np.asarray(r["hit_kind"]).astype(str)
    hit = np.isfinite(r["range_m"])
    d = np.asarray(dirs, float)
    d = d / np.linalg.norm(d, axis=1, keepdims=True)
    exit_pt = np.asarray(origins, float) + d * np.where(np.isfinite(r["exit_m"]), r["exit_m"], np.nan)[:, None]
    # the surface point: the wall (or branch wall, obstacle) hit, else where the ray left the bore
    # (through an opening, a crack's slit or an open end)
    use_hit = hit & (kind != "crack")
    pt = np.where(use_hit[:, None], r["point"], exit_pt)
    s = path(pt)
    seg = np.asarray(r["segment"])
    feat = np.full(len(kind), -1)
    end_s = net.length
    for i, f in enumerate(net.features):
        lo, hi = f.s_start - _PAD_M, f.s_end + _PAD_M
        within = (s >= lo) & (s <= hi)
        if f.kind == "tee":
            m = (kind == "opening") & within
        elif f.kind in ("elbow", "reducer", "coupling"):
            m = (kind == "wall") & (seg == f.segment)
        elif f.kind == "crack":
            m = (kind == "crack") & within
        elif f.kind == "obstacle":
            m = (kind == "obstacle") & within
        elif f.kind in ("dent", "ovality"):
            m = (kind == "wall") & within
        elif f.kind == "closed_end":
            m = hit & (seg == f.segment) & (kind == "wall")
        elif f.kind == "open_end":
            m = (kind == "opening") & (s >= end_s - _PAD_M)
        else:
            continue
        feat = np.where((feat < 0) & m, i, feat)
    return RayReach(feat, kind, s)


def sensor_rays(ring, T_world_from_robot: np.ndarray, system: str, beam_cfg=None):
    """World-frame rays of one sensory system at a pose: ``(origins, dirs, beam index per ray)``.

    ``system`` is ``camera`` (the laser rays) or ``tof`` (each beam's sub-ray cone, from
    ``beam_cfg``, a :class:`pipescan.tof.presets.BeamConfig`; one central ray if None).
    """
    T = np.asarray(T_world_from_robot, float)
    R, t = T[:3, :3], T[:3, 3]
    if system == "tof" and beam_cfg is not None:
        import dataclasses

        from .tof.beam import beam_geometry

        # the emitter cone, sampled by REACH_SUB_RAYS of the same sunflower pattern (the full
        # 64 of a simulation cost 4x more to cast and place, and reach the same features)
        cfg = dataclasses.replace(beam_cfg, sub_rays=min(beam_cfg.sub_rays, REACH_SUB_RAYS))
        g = beam_geometry(ring, cfg)
        o, d, beam = g["origins"], g["dirs"], g["beam"]
    else:
        o, d, beam = ring.origins(), ring.directions(), np.arange(ring.n)
    return o @ R.T + t, d @ R.T, beam


def frame_reach(net, ring, T_world_from_robot, system: str, beam_cfg=None, path: PathIndex | None = None) -> dict:
    """Which feature each beam of ``system`` reaches at one pose: :func:`trajectory_reach` of one pose."""
    return trajectory_reach(net, ring, [T_world_from_robot], system, beam_cfg, path)[0]


def trajectory_reach(net, ring, poses, system: str, beam_cfg=None, path: PathIndex | None = None) -> list:
    """Which feature each beam of ``system`` reaches at each pose (all rays cast in one batch).

    Returns one dict per pose: ``beam_feature`` (n_beams,) int (-1: none; for a ToF beam, the first
    feature along the path that any of its sub-rays reaches), ``features`` (sorted indices of the
    features reached) and ``wall_s_m`` (median path position of the wall hits, None if none).
    """
    if not len(poses):
        return []
    rays = [sensor_rays(ring, T, system, beam_cfg) for T in poses]
    n = len(rays[0][0])
    beam = rays[0][2]
    rr = reach(net, np.concatenate([r[0] for r in rays]), np.concatenate([r[1] for r in rays]), path)
    nb = ring.n
    out = []
    for k in range(len(poses)):
        f = rr.feature[k * n:(k + 1) * n]
        kind = rr.hit_kind[k * n:(k + 1) * n]
        s = rr.s_m[k * n:(k + 1) * n]
        # first feature along the path per beam (features are sorted by their start)
        fb = np.where(f >= 0, f, np.iinfo(np.int64).max)
        per_beam = np.full(nb, np.iinfo(np.int64).max)
        np.minimum.at(per_beam, beam, fb)
        per_beam = np.where(per_beam == np.iinfo(np.int64).max, -1, per_beam)
        wall = kind == "wall"
        out.append({"beam_feature": [int(x) for x in per_beam], "features": sorted(set(int(x) for x in per_beam if x >= 0)),
                    "wall_s_m": float(np.median(s[wall])) if wall.any() else None})
    return out
