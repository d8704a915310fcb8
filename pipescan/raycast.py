"""Exact ray casting against a built network, for ground truth: range, what was hit, incidence.

Two meshes are cast against, in one Mitsuba scene each, in one vectorised call:

- the wall mesh, for the first real surface along each ray;
- the bore envelope (the union of all bores), for where each ray leaves the space inside the pipe.

Comparing the two classifies a hit (see :func:`RayCaster.cast`): a wall hit lies on the envelope; a
hit nearer than the envelope is an obstacle; a ray that leaves the envelope with no surface there went
out through a hole, a crack if the exit point lies in a crack's slit, an opening otherwise. A wall
hit on a tee branch or stub (a leg the robot does not follow) is also an opening.

Mitsuba computes in float32 here, so ranges are exact to about 1e-7 of the coordinates' size; a
network is placed near the origin.
"""

from __future__ import annotations

import numpy as np

from .frames import HIT_KINDS
from .scene.mesh import ROLES, NetworkMesh

_TOL = 2e-5  # metres: a wall hit and the envelope exit closer than this are the same point


def mitsuba_mesh(name: str, vertices: np.ndarray, faces: np.ndarray, bsdf: dict | None = None):
    """A ``mi.Mesh`` from numpy arrays, with flat facet shading (the active variant must be set)."""
    import drjit as dr
    import mitsuba as mi

    props = mi.Properties()
    props["face_normals"] = True
    if bsdf is not None:
        props["bsdf"] = mi.load_dict(bsdf)
    mesh = mi.Mesh(name, vertex_count=len(vertices), face_count=len(faces), props=props, has_vertex_normals=False, has_vertex_texcoords=False)
    params = mi.traverse(mesh)
    params["vertex_positions"] = dr.ravel(mi.Point3f(np.asarray(vertices, np.float32).T))
    params["faces"] = dr.ravel(mi.Vector3u(np.asarray(faces, np.uint32).T))
    params.update()
    return mesh


class RayCaster:
    """Casts batches of rays against one network mesh.

    Parameters
    ----------
    mesh : NetworkMesh
    cracks : list of (centre (3,), e_along (3,), e_across (3,), e_radial (3,), half sizes (3,))
        Oriented boxes of the crack slits (from :func:`crack_boxes`), to classify exits.
    envelope : :class:`pipescan.scene.envelope.Envelope`, optional
        The analytic bore: where given, a hit on the bore wall reports the smooth surface's
        normal and incidence rather than the facet's (a facet tilts by up to ``π/n_around``, 0.8°
        at 0.01 mm on a 100 mm bore; the analytic normal is exact).
    """

    def __init__(self, mesh: NetworkMesh, cracks=(), envelope=None):
        from .backend import any_active

        any_active()
        import mitsuba as mi

        self.mesh = mesh
        self.cracks = list(cracks)
        self.envelope = envelope
        self._mi = mi
        self._wall = mi.load_dict({"type": "scene", "wall": mitsuba_mesh("wall", mesh.vertices, mesh.faces)})
        self._bore = mi.load_dict({"type": "scene", "bore": mitsuba_mesh("bore", mesh.bore_vertices, mesh.bore_faces)})
        self._normals = _face_normals(mesh.vertices, mesh.faces)

    def _intersect(self, scene, o, d):
        mi = self._mi
        ray = mi.Ray3f(mi.Point3f(o.T.astype(np.float32)), mi.Vector3f(d.T.astype(np.float32)))
        pi = scene.ray_intersect_preliminary(ray)
        t = np.array(pi.t, dtype=np.float64)
        prim = np.array(pi.prim_index, dtype=np.int64)
        hit = np.isfinite(t)
        return np.where(hit, t, np.inf), np.where(hit, prim, -1)

    def cast(self, origins, directions) -> dict:
        """Cast rays; return named (n,) arrays.

        Parameters
        ----------
        origins : (n, 3) float, metres, world frame
        directions : (n, 3) float, normalised here

        Returns
        -------
        dict with ``range_m`` (inf on no hit), ``hit_kind`` (str, one of HIT_KINDS), ``point`` (n, 3),
        ``normal`` (n, 3, facing the ray), ``incidence_deg`` (angle between the reversed ray and the
        surface normal, NaN on no hit): on the bore wall both from the analytic surface where the
        caster has the envelope (``smooth_normal`` True), else the facet's; ``normal_facet`` and
        ``incidence_facet_deg`` (always the facet's), ``segment`` (-1 on no hit), ``face`` (-1 on
        no hit), ``exit_m`` (where the ray leaves the bore envelope).
        """
        o = np.atleast_2d(np.asarray(origins, float))
        d = np.atleast_2d(np.asarray(directions, float))
        d = d / np.linalg.norm(d, axis=1, keepdims=True)
        o, d = (np.array(a) for a in np.broadcast_arrays(o, d))
        t, face, t_exit, kind, ok = self._classify(o, d)
        # Float32 ray-triangle tests can slip through a shared edge (a ray exactly in a ring plane).
        # Such a result is inconsistent; nudge those rays sideways by 0.1 µm and cast them again.
        rng = np.random.default_rng(0)
        for _ in range(4):
            bad = np.flatnonzero(~ok)
            if not len(bad):
                break
            nudge = np.cross(d[bad], rng.normal(size=(len(bad), 3)))
            nudge *= 1e-7 / np.linalg.norm(nudge, axis=1, keepdims=True)
            t2, f2, e2, k2, ok2 = self._classify(o[bad] + nudge, d[bad])
            t[bad], face[bad], t_exit[bad], kind[bad], ok[bad] = t2, f2, e2, k2, ok2
        hit = face >= 0
        n = np.full(o.shape, np.nan)
        n[hit] = self._normals[face[hit]]
        cosi = np.einsum("ij,ij->i", -d, np.nan_to_num(n))
        n[hit & (cosi < 0)] *= -1  # report the normal facing the ray
        inc = np.full(len(o), np.nan)
        inc[hit] = np.degrees(np.arccos(np.clip(np.abs(cosi[hit]), 0, 1)))
        seg = np.full(len(o), -1)
        seg[hit] = self.mesh.face_segment[face[hit]]
        point = o + d * np.where(hit, t, np.nan)[:, None]
        n_s, inc_s = n.copy(), inc.copy()
        smooth = np.zeros(len(o), bool)
        if self.envelope is not None:
            # On the bore wall (not caps, slits, obstacles), the analytic normal from the centreline.
            on_bore = np.flatnonzero(hit & (self.mesh.face_role[np.maximum(face, 0)] == ROLES.index("bore")))
            if len(on_bore):
                _, na, _ = self.envelope.evaluate(point[on_bore], seg[on_bore])
                good = np.all(np.isfinite(na), axis=1)
                k = on_bore[good]
                na = na[good]
                c = np.einsum("ij,ij->i", -d[k], na)
                na[c < 0] *= -1
                n_s[k] = na
                inc_s[k] = np.degrees(np.arccos(np.clip(np.abs(c), 0, 1)))
                smooth[k] = True
        return {
            "range_m": t,
            "hit_kind": kind.astype(str),
            "point": point,
            "normal": n_s,
            "incidence_deg": inc_s,
            "normal_facet": n,
            "incidence_facet_deg": inc,
            "smooth_normal": smooth,
            "segment": seg,
            "face": face,
            "exit_m": t_exit,
        }

    def _classify(self, o, d):
        """First wall hit and envelope exit; hit kinds; and whether the two are consistent."""
        t, face = self._intersect(self._wall, o, d)
        t_exit, exit_face = self._intersect(self._bore, o, d)
        hit = face >= 0
        role = np.full(len(o), -1)
        role[hit] = self.mesh.face_role[face[hit]]
        branch = np.zeros(len(o), bool)
        branch[hit] = self.mesh.face_branch[face[hit]]
        with np.errstate(invalid="ignore"):
            on_env = hit & (np.abs(t - t_exit) <= _TOL + 1e-6 * t)
        before_env = hit & (t < t_exit - _TOL)
        through = np.isfinite(t_exit) & ~on_env & ~before_env
        kind = np.full(len(o), "nothing", dtype=object)
        kind[on_env] = "wall"
        kind[on_env & branch] = "opening"
        kind[before_env] = "obstacle"
        kind[through] = "opening"
        in_crack = np.zeros(len(o), bool)
        if self.cracks and through.any():
            exit_pt = o[through] + d[through] * t_exit[through, None]
            in_crack[through] = _in_any_box(exit_pt, self.cracks)
        kind[in_crack] = "crack"
        via_plug = np.zeros(len(o), bool)
        via_plug[through] = self.mesh.bore_face_plug[exit_face[through]]
        obstacle_role = role == ROLES.index("obstacle")
        kind[hit & obstacle_role] = "obstacle"
        # Consistent: the ray met the envelope, and leaving it was through a real hole, and a hit
        # before the envelope was on an obstacle.
        ok = np.isfinite(t_exit) & ~(through & ~in_crack & ~via_plug) & ~(before_env & ~obstacle_role)
        unknown = set(np.unique(kind)) - set(HIT_KINDS)
        if unknown:
            raise RuntimeError(f"ray classification produced unknown hit kinds {unknown}")
        return t, face, t_exit, kind, ok


def _face_normals(V, F):
    n = np.cross(V[F[:, 1]] - V[F[:, 0]], V[F[:, 2]] - V[F[:, 0]])
    norm = np.linalg.norm(n, axis=1, keepdims=True)
    return n / np.where(norm > 0, norm, 1.0)  # CSG can leave zero-area slivers: no normal


def _in_any_box(points, boxes, pad=1e-4):
    inside = np.zeros(len(points), bool)
    for c, e1, e2, e3, half in boxes:
        rel = points - c
        inside |= (
            (np.abs(rel @ e1) <= half[0] + pad) & (np.abs(rel @ e2) <= half[1] + pad) & (np.abs(rel @ e3) <= half[2] + pad)
        )
    return inside


def crack_boxes(lay) -> list:
    """Oriented boxes of every crack slit in a layout (the mesh builder's own boxes)."""
    from .scene.mesh import crack_slit_box

    return [crack_slit_box(s.params) for s in lay.solids if s.role == "slit"]
