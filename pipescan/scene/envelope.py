"""The analytic bore envelope: the exact inner surface that the wall mesh approximates.

The bore is the union of the layout's ``bore`` tubes (straights, reducer cones, elbow tori, tee
legs, plugs past open ends), each with its dent and ovality profile. For any points this module
gives

- ``depth``: how far inside the envelope a point lies (metres, positive inside, 0 on the surface,
  negative outside), as the radial distance to the nearest tube's wall (the quantity the chord
  tolerance bounds), or the distance to a free end plane (an open end, a closed end, the step
  into a coupling) where that is nearer;
- ``normal``: the envelope's outward normal there (into the wall), from the centreline geometry;
- ``contains``: inside or not.

Tubes that continue one another (a chain join) share their end plane, which therefore bounds
neither: a point on a join plane is deep inside. That is what makes the mesh check
(:func:`check_mesh`) see a stray wall across the bore at a join.
"""

from __future__ import annotations

import math

import numpy as np

from .layout import SIDE_VEC, Frame, Layout, Solid, turn_frame

_EXTENT_SLACK = 1e-9  # metres (or radians on a bend): points this far past a tube's end still count


def tube_end_frame(solid: Solid) -> Frame:
    """The frame where a ``tube`` solid ends (computed as the layout computes it)."""
    p = solid.params
    if "bend_radius" in p:
        return turn_frame(p["frame"], p["side"], p["bend_radius"], p["angle"])
    return p["frame"].advance(p["length"])


def _same_frame(a: Frame, b: Frame, eps: float = 1e-9) -> bool:
    return bool(np.max(np.abs(a.o - b.o)) < eps and np.max(np.abs(a.R - b.R)) < eps)


def tube_links(lay: Layout, solid_idx=None) -> dict:
    """Which tube solids continue one another: ``{index: (previous index or None, next index or None)}``.

    A tube continues another of the same role when it starts on the frame where the other ends
    (a chain join, a tee's run through its centre, a stub after its leg, a plug past an open end).
    Such tubes are swept as one surface (:func:`_sweeps`), so no end cap lies across the bore there.
    """
    idx = range(len(lay.solids)) if solid_idx is None else solid_idx
    tubes = [i for i in idx if lay.solids[i].shape == "tube"]
    links = {i: [None, None] for i in tubes}
    open_ends = {}  # (role, origin on a 1 µm grid) -> [(end frame, solid index)] of tubes not yet continued
    near = [(a, b, c) for a in (-1, 0, 1) for b in (-1, 0, 1) for c in (-1, 0, 1)]
    for i in tubes:
        s = lay.solids[i]
        f0 = s.params["frame"]
        key = tuple(np.round(f0.o * 1e6).astype(np.int64))
        done = False
        for dk in near:
            bucket = open_ends.get((s.role, key[0] + dk[0], key[1] + dk[1], key[2] + dk[2]))
            for k, (fe, j) in enumerate(bucket or ()):
                if _same_frame(fe, f0):
                    links[j][1], links[i][0] = i, j
                    del bucket[k]
                    done = True
                    break
            if done:
                break
        fe = tube_end_frame(s)
        ke = tuple(np.round(fe.o * 1e6).astype(np.int64))
        open_ends.setdefault((s.role, *ke), []).append((fe, i))
    return {i: tuple(v) for i, v in links.items()}



class _Tube:
    def __init__(self, solid, index, start_free, end_free):
        p = solid.params
        self.index, self.segment, self.solid = index, solid.segment, solid
        self.p = p
        self.start_free, self.end_free = start_free, end_free
        f0 = p["frame"]
        self.o, self.t, self.l, self.u = f0.o, f0.t, f0.l, f0.u
        self.bend = "bend_radius" in p
        r_max = max(p["r0"], p["r1"])
        for ft in p.get("deform") or ():
            if ft.kind == "ovality":
                r_max = max(r_max, p["r0"] * (1 + ft.params["ovality"] / 2))
        if self.bend:
            rb = p["bend_radius"]
            n = f0.local(SIDE_VEC[p["side"]])
            self.n, self.rb, self.angle = n, rb, p["angle"]
            self.c = f0.o + rb * n
            self.b = np.cross(f0.t, n)
            fe = tube_end_frame(solid)
            self.oe, self.te = fe.o, fe.t
            a = np.linspace(0, self.angle, 33)
            pts = self.c + rb * (np.cos(a)[:, None] * (-n) + np.sin(a)[:, None] * f0.t)
            r_max += 2 * rb * (1 - math.cos(self.angle / 64))  # the arc bulges between the samples
        else:
            self.L = p["length"]
            pts = np.stack([f0.o, f0.o + self.L * f0.t])
        pad = r_max + 1e-6
        self.lo, self.hi = pts.min(0) - pad, pts.max(0) + pad

    def radius(self, s, theta):
        """Radius of a straight tube at axial positions ``s`` and angles ``theta`` (both (m,))."""
        p = self.p
        L = p["length"]
        r = p["r0"] + (p["r1"] - p["r0"]) * (s / L if L > 0 else 0.0)
        for ft in p.get("deform") or ():
            q = ft.params
            lo, hi = q["extent"]
            g = np.where((s >= lo) & (s <= hi), np.sin(np.pi * np.clip((s - lo) / (hi - lo), 0, 1)) ** 2, 0.0)
            if ft.kind == "ovality":
                e = q["ovality"]
                d = theta - q["angle"]
                R0 = p["r0"]
                a, b = R0 * (1 + e / 2), R0 * (1 - e / 2)
                r = r + g * (a * b / np.sqrt((b * np.cos(d)) ** 2 + (a * np.sin(d)) ** 2) - R0)
            else:
                d = np.angle(np.exp(1j * (theta - q["angle"])))
                hw = q["width"] / 2
                h = np.where(np.abs(d) < hw, np.cos(np.pi / 2 * d / hw) ** 2, 0.0)
                r = r - q["depth"] * g * h
        return r

    def eval(self, P, want_normal=False):
        """(depth (m,), outward normal (m, 3) or None); depth is -inf outside the tube's extent."""
        if self.bend:
            rel = P - self.c
            x, y, z = rel @ (-self.n), rel @ self.t, rel @ self.b
            # the angle around the bend, measured from the arc's middle: arctan2 wraps at +-pi,
            # which for a 180-degree elbow is its end plane (rounding put end points at -pi,
            # outside the extent, in some placements); from the middle the wrap lies opposite it
            mid = 0.5 * self.angle
            cm, sm = math.cos(mid), math.sin(mid)
            a = mid + np.arctan2(y * cm - x * sm, x * cm + y * sm)
            ok = (a >= -_EXTENT_SLACK) & (a <= self.angle + _EXTENT_SLACK)
            ac = np.clip(a, 0, self.angle)
            q = self.c + self.rb * (np.cos(ac)[:, None] * (-self.n) + np.sin(ac)[:, None] * self.t)
            v = P - q
            rho = np.linalg.norm(v, axis=1)
            depth = self.p["r0"] - rho
            ends = []
            if self.start_free:
                ends.append(((P - self.o) @ self.t, -self.t))
            if self.end_free:
                ends.append(((self.oe - P) @ self.te, self.te))
            nrm = v / np.where(rho > 0, rho, 1.0)[:, None] if want_normal else None
        else:
            rel = P - self.o
            s = rel @ self.t
            ok = (s >= -_EXTENT_SLACK) & (s <= self.L + _EXTENT_SLACK)
            v = rel - s[:, None] * self.t
            rho = np.linalg.norm(v, axis=1)
            th = np.arctan2(v @ self.u, v @ (-self.l))
            r = self.radius(s, th)
            depth = r - rho
            ends = []
            if self.start_free:
                ends.append((s, -self.t))
            if self.end_free:
                ends.append((self.L - s, self.t))
            nrm = None
            if want_normal:
                e_rho = v / np.where(rho > 0, rho, 1.0)[:, None]
                e_th = np.cross(-self.t, e_rho)  # direction of increasing theta (0 = right, 90° = up)
                h = 1e-6
                drds = (self.radius(s + h, th) - self.radius(s - h, th)) / (2 * h)
                drdt = (self.radius(s, th + h) - self.radius(s, th - h)) / (2 * h)
                g = e_rho - drds[:, None] * self.t - (drdt / np.where(rho > 0, rho, 1.0))[:, None] * e_th
                gn = np.linalg.norm(g, axis=1, keepdims=True)
                nrm = g / np.where(gn > 0, gn, 1.0)  # zero on the axis, where only an end plane is near
        for d_end, n_end in ends:
            nearer = d_end < depth
            depth = np.where(nearer, d_end, depth)
            if want_normal:
                nrm = np.where(nearer[:, None], n_end, nrm)
        depth = np.where(ok, depth, -np.inf)
        return depth, nrm


class Envelope:
    """The analytic bore of a layout (see the module docstring)."""

    def __init__(self, lay: Layout):
        links = tube_links(lay)
        self.tubes = []
        for i, s in enumerate(lay.solids):
            if s.shape == "tube" and s.role == "bore":
                prev, nxt = links[i]
                # An end is free (bounds the bore) unless a tube continues it at least as wide.
                start_free = prev is None or lay.solids[prev].params["r1"] < s.params["r0"] - 1e-12
                end_free = nxt is None or lay.solids[nxt].params["r0"] < s.params["r1"] - 1e-12
                self.tubes.append(_Tube(s, i, start_free, end_free))

    def _select(self, P, tubes):
        for tb in tubes:
            m = np.all((P >= tb.lo) & (P <= tb.hi), axis=1)
            if m.any():
                yield tb, np.flatnonzero(m)

    def evaluate(self, points, segments=None, want_normal=True):
        """(depth (m,), normal (m, 3), tube index (m,)) of the envelope at ``points``.

        ``segments``: optional (m,) segment index of each point; only the tubes of that segment
        and its neighbours are considered (a mesh face can only lie on those). Points inside no
        tube's extent get depth -inf and a NaN normal.
        """
        P = np.atleast_2d(np.asarray(points, float))
        depth = np.full(len(P), -np.inf)
        normal = np.full(P.shape, np.nan)
        which = np.full(len(P), -1)
        if segments is None:
            groups = [(np.arange(len(P)), self.tubes)]
        else:
            segments = np.asarray(segments)
            order = np.argsort(segments, kind="stable")
            keys, starts = np.unique(segments[order], return_index=True)
            by_seg = {}
            for tb in self.tubes:
                by_seg.setdefault(tb.segment, []).append(tb)
            groups = []
            for sg, idx in zip(keys, np.split(order, starts[1:])):
                groups.append((idx, [tb for k in (sg - 1, sg, sg + 1) for tb in by_seg.get(int(k), ())]))
        for idx, tubes in groups:
            Q = P[idx]
            for tb, m in self._select(Q, tubes):
                d, n = tb.eval(Q[m], want_normal)
                better = d > depth[idx[m]]
                sel = idx[m][better]
                depth[sel] = d[better]
                which[sel] = tb.index
                if want_normal:
                    normal[sel] = n[better]
        return depth, normal, which

    def depth(self, points, segments=None) -> np.ndarray:
        return self.evaluate(points, segments, want_normal=False)[0]

    def normal(self, points, segments=None) -> np.ndarray:
        return self.evaluate(points, segments)[1]

    def contains(self, points, margin: float = 0.0) -> np.ndarray:
        """True where a point lies inside the bore by more than ``margin`` metres."""
        return self.depth(points) > margin


def check_mesh(mesh, env: Envelope, tol: float, strict: bool = False, slack: float = None) -> dict:
    """Check that the wall mesh's bore faces lie on the envelope, and that no face lies inside it.

    Every face of role ``bore`` must lie on the envelope within the chord tolerance: its centroid
    has a depth within ``tol + slack`` of the surface (a chord lies inside a convex surface and, on
    the inner side of a bend, outside it, by at most ``tol``). No other face except obstacles may
    lie inside the bore. The cheap form (every build) checks the centroids of the inner faces;
    ``strict`` (the tests) also checks every edge midpoint and vertex, and the outer faces. Returns a summary; raises ``RuntimeError`` on a
    violation, naming the segments.
    """
    from .mesh import ROLES

    slack = max(2e-7, 1e-3 * tol) if slack is None else slack
    roles = mesh.face_role
    keep = roles != ROLES.index("obstacle")
    if not strict:
        keep &= roles != ROLES.index("outer")  # outer faces are a wall thickness away
    F = mesh.faces[keep]
    V = mesh.vertices
    tri = V[F]
    samples = [tri.mean(axis=1)]
    if strict:
        samples += [0.5 * (tri[:, 0] + tri[:, 1]), 0.5 * (tri[:, 1] + tri[:, 2]), 0.5 * (tri[:, 2] + tri[:, 0])]
        samples += [tri[:, 0], tri[:, 1], tri[:, 2]]
    S = np.concatenate(samples)
    seg = np.tile(mesh.face_segment[keep], len(samples))
    d = env.depth(S, seg).reshape(len(samples), -1)
    # Deformed profiles (dents, ovality) curve more than a circle: allow their extra sagitta.
    limit = tol + slack + _deform_allowance(mesh, env, keep)
    too_deep = np.any(d > limit[None, :], axis=0)
    is_bore = roles[keep] == ROLES.index("bore")
    off = is_bore & np.any(d < -limit[None, :], axis=0)
    bad = too_deep | off
    summary = {
        "faces_checked": int(keep.sum()),
        "max_depth_m": float(np.max(d[np.isfinite(d)])) if np.isfinite(d).any() else 0.0,
        "inside": int(too_deep.sum()),
        "off_envelope": int(off.sum()),
    }
    if bad.any():
        segs = sorted({int(x) for x in mesh.face_segment[keep][bad]})
        raise RuntimeError(
            f"mesh check failed: {int(too_deep.sum())} faces lie inside the bore and {int(off.sum())} bore faces lie off the "
            f"envelope (chord tolerance {tol * 1e3:g} mm; deepest {summary['max_depth_m'] * 1e3:.4g} mm), in segments {segs}"
        )
    return summary


def _deform_allowance(mesh, env, keep):
    """Extra depth allowed on faces of straights with dents or ovality (their profile's sagitta)."""
    out = np.zeros(int(keep.sum()))
    seg = mesh.face_segment[keep]
    for tb in env.tubes:
        for ft in tb.p.get("deform") or ():
            q = ft.params
            if ft.kind == "dent":
                # cos² across and sin² along: curvature up to 2 depth (π/w)² and 2 depth (π/L)².
                lo, hi = q["extent"]
                k_ax = 2 * q["depth"] * (math.pi / (hi - lo)) ** 2
                k_th = 2 * q["depth"] * (math.pi / q["width"]) ** 2 / tb.p["r0"] ** 2
                dth = 2 * math.pi / mesh.n_around * tb.p["r0"]
                ds = 1e-3
                allow = (k_ax * ds**2 + k_th * dth**2) / 8 * 4
            else:
                allow = q["ovality"] * tb.p["r0"] * (2 * math.pi / mesh.n_around) ** 2
            out[seg == tb.segment] = np.maximum(out[seg == tb.segment], allow)
    return out
