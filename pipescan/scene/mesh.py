"""Building a laid-out network into one closed, watertight wall mesh (manifold3d CSG).

Design
------
The pipe wall is a solid: ``wall = union(outer tubes, caps) - union(bores) - crack slits``, then
obstacles are added. Working with solids rather than stitched surfaces is what makes joins exact:

- the result is always a closed 2-manifold, so there are no gaps at joins to leak light or rays;
- the surface normals of a solid point out of the material, so on the inner wall they point into
  the bore, which is what Mitsuba's one-sided conductors need;
- a crack is a slit cut through the wall, and an open end is a bore that runs past its outer tube:
  behind both there is nothing, so they stay dark and return nothing.

Tubes are swept here (rings of ``n_around`` vertices on frames along the centreline), one ring
count for the whole network so that rings of neighbouring pieces coincide. ``n_around`` and the
number of rings on a bend follow from the chord tolerance: the sagitta of a chord of angle ``2π/n``
on radius ``r`` is ``r (1 - cos(π/n))``. On a bend the chords around and along add, so each gets
half of ``chord_tol_m``, and the radial error anywhere is at most ``chord_tol_m``.

Every triangle remembers the solid it came from (manifold's original IDs, one run per solid in a
sweep), which gives per-face role (bore, outer, cap, slit, obstacle), segment index, leg (chain or
branch) and material.

No surface across the bore at a join (issue 10)
------------------------------------------------
Tubes that continue one another (chain joins, a tee's run through its centre, stubs, the plugs
past open ends, a closed end's cap) are swept as *one* closed surface (:func:`_sweeps`), sharing
bit-identical rings at the joins. They used to be separate closed tubes united by the CSG, which
left two end caps touching face to face across the bore at every join. On a join plane not aligned
with the world axes those caps are coplanar only to round-off, and the union could keep pieces of
them: manifold3d 3.5 kept up to half of a coupling's cross-section and ~10 % at elbow and reducer
joins (4.0 happened to remove them). The pieces were real triangles of role ``bore`` lying on the
envelope too, so renders, the ray caster and the watertightness check all took them for wall.
With sweeps nothing coplanar is left for the union to decide, on any version. At a chunk cut the
wall's bore runs on ``CUT_OVERRUN`` past the cut, so the shell's cap there is crossed by the bore
instead of being coplanar with the bore's cap; no cut is placed where a coupling's outer tube
reaches over the join. Every build ends with :func:`pipescan.scene.envelope.check_mesh`: no face
but obstacles inside the analytic bore, every bore face on it within the chord tolerance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import manifold3d as m3
import numpy as np

from .envelope import _same_frame, tube_end_frame, tube_links
from .layout import Frame, Layout, Solid, turn_frame

ROLES = ("bore", "outer", "cap", "slit", "obstacle")


def segments_for_tolerance(radius: float, angle: float, tol: float, minimum: int = 8) -> int:
    """Number of chords on an arc of ``angle`` radians and ``radius`` with sagitta <= ``tol``."""
    if tol >= radius:
        return minimum
    step = 2 * math.acos(1 - tol / radius)
    return max(minimum, int(math.ceil(angle / step - 1e-9)))


@dataclass
class NetworkMesh:
    """The wall mesh and its per-face provenance; also the bore envelope for ray classification.

    Attributes
    ----------
    vertices : (n, 3) float64, metres
    faces : (m, 3) int64, counter-clockwise seen from the side the normal points to
    face_role : (m,) int8, index into :data:`ROLES`
    face_segment : (m,) int32, segment index
    face_branch : (m,) bool, True on tee branches and stubs (legs the robot does not follow)
    face_feature : (m,) int32, feature index within the segment (-1 if none)
    face_material : (m,) int16, index into ``materials``
    materials : list of str
    bore_vertices, bore_faces : the union of all bores (the space the robot moves in)
    bore_face_plug : (k,) bool, True on envelope faces of the plugs that open the ends
    n_around : int
    """

    vertices: np.ndarray
    faces: np.ndarray
    face_role: np.ndarray
    face_segment: np.ndarray
    face_branch: np.ndarray
    face_feature: np.ndarray
    face_material: np.ndarray
    materials: list
    bore_vertices: np.ndarray
    bore_faces: np.ndarray
    bore_face_plug: np.ndarray
    n_around: int

    def trimesh(self):
        import trimesh

        return trimesh.Trimesh(self.vertices, self.faces, process=False)

    def submesh(self, mask: np.ndarray):
        """(vertices, faces) of the faces selected by ``mask``, re-indexed."""
        faces = self.faces[mask]
        used, inv = np.unique(faces, return_inverse=True)
        return self.vertices[used], inv.reshape(-1, 3)


def _ring(frame_o, frame_R, radii, theta):
    # Ring vertices at angles theta (0 = right = -l, 90° = up = u).
    e = np.cos(theta)[:, None] * (-frame_R[:, 1]) + np.sin(theta)[:, None] * frame_R[:, 2]
    return frame_o + radii[:, None] * e


def _radius_profile(solid_params, s_local, theta):
    """Radius of a straight tube at axial positions ``s_local`` (K,) and angles ``theta`` (n,)."""
    p = solid_params
    L = p["length"]
    base = p["r0"] + (p["r1"] - p["r0"]) * (s_local / L if L > 0 else 0)
    r = np.repeat(base[:, None], len(theta), axis=1)
    for ft in p.get("deform") or ():
        q = ft.params
        lo, hi = q["extent"]
        g = np.where((s_local >= lo) & (s_local <= hi), np.sin(np.pi * np.clip((s_local - lo) / (hi - lo), 0, 1)) ** 2, 0.0)
        if ft.kind == "ovality":
            # Semi-axes R(1 ± e/2) along angle_deg and across it, blended in and out along the axis.
            e = q["ovality"]
            d = theta[None, :] - q["angle"]
            R0 = p["r0"]
            a, b = R0 * (1 + e / 2), R0 * (1 - e / 2)
            r_ell = a * b / np.sqrt((b * np.cos(d)) ** 2 + (a * np.sin(d)) ** 2)
            r = r + g[:, None] * (r_ell - R0)
        else:  # dent: a smooth inward bump of depth_mm, width_deg wide around angle_deg
            d = np.angle(np.exp(1j * (theta - q["angle"])))
            hw = q["width"] / 2
            h = np.where(np.abs(d) < hw, np.cos(np.pi / 2 * d / hw) ** 2, 0.0)
            r = r - q["depth"] * g[:, None] * h[None, :]
    return r + p.get("wall", 0.0)


def _ring_positions_straight(p, tol):
    L = p["length"]
    s = [0.0, L]
    for ft in p.get("deform") or ():
        lo, hi = ft.params["extent"]
        n = max(32, int(math.ceil((hi - lo) / 1e-3)))
        s += list(np.linspace(lo, hi, n + 1))
    return np.unique(np.clip(np.asarray(s), 0, L))


def tube_rings(solid: Solid, n_around: int, tol: float):
    """Frames (K,) and radii (K, n_around) of the rings swept by a ``tube`` solid.

    The first and last rings sit exactly on the solid's end frames, with exactly its end radii, so
    that a neighbour starting there gets bit-identical vertices (see :func:`_sweeps`).
    """
    p = solid.params
    theta = 2 * np.pi * np.arange(n_around) / n_around
    f0: Frame = p["frame"]
    if "bend_radius" in p:
        r_max = p["r0"] + p.get("wall", 0.0)
        k = segments_for_tolerance(p["bend_radius"] + r_max, p["angle"], tol / 2, minimum=4)
        # The last frame is computed exactly as the layout computes the next segment's start.
        frames = [turn_frame(f0, p["side"], p["bend_radius"], p["angle"] if i == k else p["angle"] * i / k) for i in range(k + 1)]
        radii = np.full((k + 1, n_around), p["r0"] + p.get("wall", 0.0))
    else:
        s = _ring_positions_straight(p, tol)
        frames = [f0.advance(si) for si in s]
        radii = _radius_profile(p, s, theta)
        radii[0] = p["r0"] + p.get("wall", 0.0)
        radii[-1] = p["r1"] + p.get("wall", 0.0)
    return frames, radii


def _band(k0: int, k1: int, n: int) -> np.ndarray:
    """Triangles between ring ``k0`` and ring ``k1`` (vertex rows of ``n``), outward-facing."""
    i = np.arange(n)
    j = (i + 1) % n
    a, b, c, d = k0 * n + i, k0 * n + j, k1 * n + i, k1 * n + j
    return np.concatenate([np.stack([a, c, b], 1), np.stack([b, c, d], 1)])


def tube_mesh(solid: Solid, n_around: int, tol: float):
    """Closed swept tube (vertices, faces) for a single ``tube`` solid, outward-facing."""
    frames, radii = tube_rings(solid, n_around, tol)
    V, F, _ = _close_sweep(frames, radii, [0] * (len(frames) - 1), 0, 0, n_around)
    return V, F


def _close_sweep(frames, radii, band_owner, start_owner, end_owner, n_around):
    """Vertices, faces and per-face owner of a closed sweep through ``frames`` with ring ``radii``.

    ``band_owner[k]`` owns the faces between rings k and k+1; the end caps are fans to the end
    frames' origins. Consecutive rings on one frame with different radii make a flat step.
    """
    theta = 2 * np.pi * np.arange(n_around) / n_around
    rings = np.stack([_ring(f.o, f.R, radii[k], theta) for k, f in enumerate(frames)])
    K = len(frames)
    V = np.concatenate([rings.reshape(-1, 3), frames[0].o[None], frames[-1].o[None]])
    c0, c1 = K * n_around, K * n_around + 1
    i = np.arange(n_around)
    j = (i + 1) % n_around
    tris = [_band(k, k + 1, n_around) for k in range(K - 1)]
    owner = [np.full(2 * n_around, band_owner[k]) for k in range(K - 1)]
    tris.append(np.stack([np.full(n_around, c0), i, j], 1))
    last = (K - 1) * n_around
    tris.append(np.stack([np.full(n_around, c1), last + j, last + i], 1))
    owner += [np.full(n_around, start_owner), np.full(n_around, end_owner)]
    return V, np.concatenate(tris), np.concatenate(owner)


def crack_slit_box(p: dict):
    """The oriented box cut through the wall by a crack: (centre, e_along, e_across, e_radial, half sizes).

    It spans radially from half the bore radius to half a radius past the outer wall: only the
    wall between is removed, and the ray caster uses the same box to tell a crack exit.
    """
    f: Frame = p["frame"]
    phi, o = p["angle"], p["orientation"]
    radial = math.cos(phi) * (-f.l) + math.sin(phi) * f.u
    tang = -math.sin(phi) * (-f.l) + math.cos(phi) * f.u
    e1 = math.cos(o) * f.t + math.sin(o) * tang  # along the crack
    e2 = -math.sin(o) * f.t + math.cos(o) * tang  # across it
    r_in, r_out = 0.5 * p["R"], p["R"] + p["w"] + 0.5 * p["R"]
    centre = f.o + p["at"] * f.t + 0.5 * (r_in + r_out) * radial
    return centre, e1, e2, radial, np.array([p["length"] / 2, p["width"] / 2, (r_out - r_in) / 2])


def _frame_matrix(o, e1, e2, e3):
    return np.column_stack([e1, e2, e3, o])  # 3x4 for manifold's transform


def _to_manifold(V, F) -> m3.Manifold:
    mesh = m3.Mesh64(vert_properties=np.ascontiguousarray(V, np.float64), tri_verts=np.ascontiguousarray(F, np.uint32))
    man = m3.Manifold(mesh)
    if man.status() != m3.Error.NoError:
        raise RuntimeError(f"mesh builder produced an invalid solid: {man.status()}")
    return man


def solid_manifold(solid: Solid, n_around: int, tol: float) -> m3.Manifold:
    p = solid.params
    if solid.shape == "tube":
        return _to_manifold(*tube_mesh(solid, n_around, tol))
    f: Frame = p["frame"]
    if solid.shape == "cylinder" and solid.role == "cap":
        m = m3.Manifold.cylinder(p["length"], p["radius"], -1, n_around)
        return m.transform(_frame_matrix(f.o, -f.l, f.u, f.t))
    # Wall features on a straight: position along the axis and angle around it.
    phi = p["angle"]
    radial = math.cos(phi) * (-f.l) + math.sin(phi) * f.u
    tang = -math.sin(phi) * (-f.l) + math.cos(phi) * f.u
    if solid.shape == "box" and solid.role == "slit":
        centre, e1, e2, e3, half = crack_slit_box(p)
        box = m3.Manifold.cube(tuple(2 * half), True)
        return box.transform(_frame_matrix(centre, e1, e2, e3))
    centre = f.o + p["at"] * f.t + p["radial"] * radial
    size = p["size"]
    if solid.shape == "sphere":
        n = segments_for_tolerance(size[0] / 2, 2 * math.pi, tol)
        return m3.Manifold.sphere(size[0] / 2, n).translate(tuple(centre))
    if solid.shape == "box":
        box = m3.Manifold.cube(tuple(size), True)
        return box.transform(_frame_matrix(centre, f.t, -tang, radial))
    if solid.shape == "cylinder":
        n = segments_for_tolerance(size[0] / 2, 2 * math.pi, tol)
        cyl = m3.Manifold.cylinder(size[1], size[0] / 2, -1, n, True)
        return cyl.transform(_frame_matrix(centre, -tang, radial, f.t))
    raise ValueError(f"unknown solid shape {solid.shape!r}")


def _unpack(man: m3.Manifold, id_map: dict):
    mesh = man.to_mesh64()
    V = np.array(np.asarray(mesh.vert_properties)[:, :3], np.float64)  # own the memory
    F = np.array(mesh.tri_verts, np.int64)
    ids = np.asarray(mesh.run_original_id)
    runs = np.asarray(mesh.run_index) // 3
    source = np.full(len(F), -1, np.int64)
    for k, oid in enumerate(ids):
        source[runs[k] : runs[k + 1]] = id_map.get(int(oid), -1)
    return V, F, source


CUT_OVERRUN = 1e-3  # metres: how far the wall's bore runs past a chunk cut (see _sweeps)
CHUNK_SEGMENTS = 12  # segments per CSG chunk: keeps each boolean small, so building grows linearly
_CUTTABLE = ("straight", "elbow", "reducer")


def chunk_boundaries(lay: Layout, every: int = CHUNK_SEGMENTS) -> list:
    """Segment indices ``i`` after which the network is cut into independent CSG chunks.

    A cut lies on a plain tube join (straight, elbow or reducer on both sides), where the wall and
    the bore both end exactly on the join plane, so that the chunks meet face to face there.
    """
    segs = lay.spec.segments
    cuts, last = [], -1

    def clear_of_couplings(i):
        # A coupling's outer tube reaches a wall thickness w into its neighbours, straight along
        # the join's tangent: keep it off the cut. Along the path that needs the neighbour longer
        # than the reach; on the inside of an elbow (radius rb - r_out from the bend's centre line)
        # the straight sleeve sweeps atan(w / (rb - r_out)) of the bend, so the elbow's angle must
        # exceed that too (a fresh-clone CI run found a 21 deg elbow of rb 162 mm beside a 309 mm
        # coupling: the sleeve crossed the elbow's end plane and the cut left the weld open).
        for c, nb in ((i - 1, i), (i + 2, i + 1)):
            if 0 <= c < len(segs) and segs[c].kind == "coupling":
                a, b = lay.seg_ranges[nb]
                w = segs[c].wall_m
                if b - a <= 2 * w + 1e-6:
                    return False
                if segs[nb].kind == "elbow":
                    inner = segs[nb].params["bend_radius"] - (segs[c].params["bore"] / 2 + w)
                    if inner <= 0 or math.atan2(2 * w, inner) >= segs[nb].params["angle"]:
                        return False
        return True

    for i in range(len(segs) - 1):
        if i - last >= every and segs[i].kind in _CUTTABLE and segs[i + 1].kind in _CUTTABLE and clear_of_couplings(i):
            cuts.append(i)
            last = i
    return cuts


def _on_plane_disk(V, F, frame: Frame, radius: float, eps: float = 1e-9):
    """Faces lying in the plane of ``frame`` (normal t) within ``radius`` of its origin."""
    rel = V - frame.o
    h = np.abs(rel @ frame.t)
    r = np.linalg.norm(rel - np.outer(rel @ frame.t, frame.t), axis=1)
    on = (h < eps) & (r <= radius + eps)
    return on[F].all(axis=1)


def _merge_at_cuts(parts, cut_frames, eps: float = 1e-9):
    """Concatenate (V, F, extra) parts, welding only vertices on the cut planes that coincide to 1 nm.

    Vertices elsewhere are left alone: manifold keeps coincident vertices apart where two
    surfaces merely touch, and welding those would make the mesh non-manifold.
    """
    V = np.concatenate([p[0] for p in parts])
    offs = np.cumsum([0] + [len(p[0]) for p in parts[:-1]])
    F = np.concatenate([p[1] + o for p, o in zip(parts, offs)])
    on_cut = np.zeros(len(V), bool)
    for fr in cut_frames:
        on_cut |= np.abs((V - fr.o) @ fr.t) < eps
    ids = np.arange(len(V))
    cut_idx = np.flatnonzero(on_cut)
    key = np.round(V[cut_idx] / 1e-9).astype(np.int64)
    _, first, inv = np.unique(key, axis=0, return_index=True, return_inverse=True)
    ids[cut_idx] = cut_idx[first][inv.reshape(-1)]
    used, remap = np.unique(ids, return_inverse=True)
    F = remap[F]
    return V[used], F, [np.concatenate([p[2][k] for p in parts]) for k in range(len(parts[0][2]))]


def build_mesh(lay: Layout, chord_tol_m: float | None = None, chunk_segments: int = CHUNK_SEGMENTS, check: str = "fast") -> NetworkMesh:
    """Build the wall mesh of a laid-out network.

    Parameters
    ----------
    lay : Layout
    chord_tol_m : float, optional
        Largest radial chord error, metres (default: the spec's ``chord_tol_mm``, 0.01 mm).
    chunk_segments : int
        The CSG runs on chunks of about this many segments, cut at plain tube joins; the chunks'
        meshes are then joined by welding the coincident rings and dropping the faces on the
        cut planes. Booleans on one huge mesh grow faster than linearly; chunks keep it linear.
    check : ``"fast"`` (default), ``"strict"`` or ``"off"``
        Check the result against the analytic bore (:func:`pipescan.scene.envelope.check_mesh`):
        no face inside the bore but obstacles, every bore face on it within the chord tolerance.
    """
    tol = chord_tol_m if chord_tol_m is not None else lay.spec.chord_tol_m
    # The widest radius anywhere (a widening reducer's far end too) sets the ring count.
    r_max = max(max(s.params.get("r0", s.params.get("radius", 0)), s.params.get("r1", 0)) + s.params.get("wall", 0)
                for s in lay.solids if s.role in ("outer", "cap"))
    for s in lay.solids:
        for ft in s.params.get("deform") or ():
            if ft.kind == "ovality":
                r_max = max(r_max, s.params["r0"] * (1 + ft.params["ovality"] / 2) + s.params.get("wall", 0))
    # Half the tolerance each for chords around and along a bend, whose errors add on a bend.
    n_around = segments_for_tolerance(r_max, 2 * math.pi, tol / 2, minimum=16)

    cuts = chunk_boundaries(lay, chunk_segments)
    chunk_of_segment = np.searchsorted(np.asarray(cuts, int), np.arange(len(lay.spec.segments)), side="left")
    n_chunks = len(cuts) + 1
    links = tube_links(lay)
    wall_parts, bore_parts = [], []
    for c in range(n_chunks):
        idx = [i for i, s in enumerate(lay.solids) if chunk_of_segment[s.segment] == c]
        V, F, src, BV, BF, bsrc = _build_chunk(lay, idx, n_around, tol, links)
        drop = np.zeros(len(F), bool)
        bdrop = np.zeros(len(BF), bool)
        for k in (c - 1, c):  # the cut planes at this chunk's two ends
            if 0 <= k < len(cuts):
                seg = cuts[k]
                fr = lay.seg_end_frames[seg]
                R = lay.seg_bores[seg][1] / 2
                drop |= _on_plane_disk(V, F, fr, R + lay.spec.segments[seg].wall_m)
                bdrop |= _on_plane_disk(BV, BF, fr, R)
        wall_parts.append((V, F[~drop], [src[~drop]]))
        bore_parts.append((BV, BF[~bdrop], [bsrc[~bdrop]]))
    cut_frames = [lay.seg_end_frames[i] for i in cuts]
    V, F, (source,) = _merge_at_cuts(wall_parts, cut_frames)
    BV, BF, (bsrc,) = _merge_at_cuts(bore_parts, cut_frames)

    materials = sorted({s.material for s in lay.solids})
    mat_index = {m: i for i, m in enumerate(materials)}
    src = lay.solids
    role = np.array([ROLES.index(s.role) for s in src], np.int8)[source]
    seg = np.array([s.segment for s in src], np.int32)[source]
    branch = np.array([s.leg == "branch" for s in src], bool)[source]
    feat = np.array([-1 if s.feature is None else s.feature for s in src], np.int32)[source]
    mat = np.array([mat_index[s.material] for s in src], np.int16)[source]
    plug = np.array([bool(s.params.get("plug")) for s in src], bool)[bsrc]
    mesh = NetworkMesh(V, F, role, seg, branch, feat, mat, materials, BV, BF, plug, n_around)
    if check != "off":
        from .envelope import Envelope, check_mesh

        check_mesh(mesh, Envelope(lay), tol, strict=check == "strict")
    return mesh


def _to_manifold_runs(V, F, owner, id_of) -> m3.Manifold:
    """A manifold whose triangles keep the solid that owns each (one run per owner)."""
    order = np.argsort(owner, kind="stable")
    F, owner = F[order], owner[order]
    keys, starts = np.unique(owner, return_index=True)
    run_index = np.append(starts, len(F)).astype(np.uint64) * 3
    mesh = m3.Mesh64(
        vert_properties=np.ascontiguousarray(V, np.float64),
        tri_verts=np.ascontiguousarray(F, np.uint64),
        run_index=np.ascontiguousarray(run_index),
        run_original_id=np.ascontiguousarray([id_of[int(k)] for k in keys], np.uint32),
    )
    man = m3.Manifold(mesh)
    if man.status() != m3.Error.NoError:
        raise RuntimeError(f"mesh builder produced an invalid solid: {man.status()}")
    return man


def _chains(lay: Layout, solid_idx: list, links: dict, role: str) -> list:
    """Runs of linked tube solids of ``role`` within ``solid_idx``, each in sweep order."""
    inside = set(solid_idx)
    out = []
    for i in solid_idx:
        s = lay.solids[i]
        if s.shape != "tube" or s.role != role:
            continue
        prev = links[i][0]
        if prev is not None and prev in inside:
            continue  # not the head of a chain
        chain = [i]
        while links[chain[-1]][1] is not None and links[chain[-1]][1] in inside:
            chain.append(links[chain[-1]][1])
        out.append(chain)
    return out


def _sweeps(lay: Layout, solid_idx: list, links: dict, role: str, n_around: int, tol: float, extend: float = 0.0, caps=()):
    """(V, F, owner) of each closed sweep of linked tubes of ``role`` in a chunk.

    Why sweeps: building each tube as its own closed solid and uniting them leaves two end caps
    touching face to face across the bore at every join. On a join plane that is not aligned with
    the world axes those caps are only coplanar to round-off, and the union may keep pieces of
    them (manifold3d 3.5 kept up to half a bore's cross-section; 4.0 happened to remove them):
    phantom walls inside the bore that the renders, the ray caster and the watertightness check
    all take as real. A sweep through all linked tubes has no cap at a join, so there is nothing
    for the union to get wrong. ``extend`` > 0 prolongs a sweep a little past a chunk cut, so that
    the shell's cap there is crossed by the bore instead of being coplanar with its cap.
    ``caps``: cap solids (closed ends) that close an outer sweep; they become its last band.
    """
    inside = set(solid_idx)
    out = []
    cap_left = list(caps)
    for chain in _chains(lay, solid_idx, links, role):
        frames, radii, owner = [], [], []
        for i in chain:
            fr, rr = tube_rings(lay.solids[i], n_around, tol)
            if frames:
                if np.max(np.abs(rr[0] - radii[-1])) < 1e-12:
                    fr, rr = fr[1:], rr[1:]  # share the ring: the very same vertices
                else:  # a flat step (coupling ends): owned by the wider side
                    owner.append(i if rr[0].mean() > radii[-1].mean() else owner[-1] if owner else chain[0])
                    fr, rr = [frames[-1]] + fr[1:], np.concatenate([rr[:1], rr[1:]])
                    frames.append(fr[0])
                    radii.append(rr[0])
                    fr, rr = fr[1:], rr[1:]
            owner += [i] * (len(fr) - (0 if frames else 1))
            frames += list(fr)
            radii += list(rr)
        start_owner, end_owner = chain[0], chain[-1]
        for c in list(cap_left):
            cp = lay.solids[c].params
            if _same_frame(cp["frame"], frames[-1]):
                cap_left.remove(c)
                rc = np.full(n_around, cp["radius"])
                if np.max(np.abs(rc - radii[-1])) >= 1e-12:
                    frames.append(frames[-1])
                    radii.append(rc)
                    owner.append(c)
                frames.append(cp["frame"].advance(cp["length"]))
                radii.append(rc)
                owner.append(c)
                end_owner = c
                break
        if extend > 0:
            first_prev, last_next = links[chain[0]][0], links[chain[-1]][1]
            if last_next is not None and last_next not in inside:  # cut after this chain
                frames.append(frames[-1].advance(extend))
                radii.append(radii[-1])
                owner.append(chain[-1])
            if first_prev is not None and first_prev not in inside:  # cut before it
                frames.insert(0, frames[0].advance(-extend))
                radii.insert(0, radii[0])
                owner.insert(0, chain[0])
        out.append(_close_sweep(frames, np.asarray(radii), owner, start_owner, end_owner, n_around))
    return out, cap_left


def _build_chunk(lay: Layout, solid_idx: list, n_around: int, tol: float, links: dict | None = None):
    """CSG of one chunk: wall (V, F, source solid per face) and bore envelope (same)."""
    links = tube_links(lay) if links is None else links
    solid_idx = list(solid_idx)
    base = m3.Manifold.reserve_ids(len(solid_idx))
    id_of = {i: base + k for k, i in enumerate(solid_idx)}
    id_map = {v: k for k, v in id_of.items()}
    cap_solids = [i for i in solid_idx if lay.solids[i].role == "cap" and lay.solids[i].shape == "cylinder"]
    outer_sw, caps_left = _sweeps(lay, solid_idx, links, "outer", n_around, tol, caps=cap_solids)
    bore_sw, _ = _sweeps(lay, solid_idx, links, "bore", n_around, tol)
    groups = {role: [] for role in ROLES}
    for i in solid_idx:
        solid = lay.solids[i]
        if solid.shape == "tube" or i in cap_solids and i not in caps_left:
            continue
        man = solid_manifold(solid, n_around, tol)
        groups[solid.role].append(man.as_original())
        id_map[groups[solid.role][-1].original_id()] = i
    groups["outer"] = [_to_manifold_runs(*sw, id_of) for sw in outer_sw]
    add = m3.OpType.Add
    bore = m3.Manifold.batch_boolean([_to_manifold_runs(*sw, id_of) for sw in bore_sw], add)
    inside = set(solid_idx)
    cut_here = any(links[i][k] is not None and links[i][k] not in inside for i in solid_idx if lay.solids[i].shape == "tube" for k in (0, 1))
    if cut_here:
        # Past a chunk cut the wall's bore runs on a little, so the cut is not a coplanar boolean.
        ext_sw, _ = _sweeps(lay, solid_idx, links, "bore", n_around, tol, extend=CUT_OVERRUN)
        bore_cut = m3.Manifold.batch_boolean([_to_manifold_runs(*sw, id_of) for sw in ext_sw], add)
    else:
        bore_cut = bore
    shell = m3.Manifold.batch_boolean(groups["outer"] + groups["cap"], add)
    cut = m3.Manifold.batch_boolean([bore_cut] + groups["slit"], add) if groups["slit"] else bore_cut
    wall = shell - cut
    if groups["obstacle"]:
        wall = m3.Manifold.batch_boolean([wall] + groups["obstacle"], add)
    if wall.status() != m3.Error.NoError:
        raise RuntimeError(f"CSG failed: {wall.status()}")
    V, F, source = _unpack(wall, id_map)
    BV, BF, bsrc = _unpack(bore, id_map)
    if np.any(source < 0) or np.any(bsrc < 0):
        raise RuntimeError("some faces lost their provenance")
    return V, F, source, BV, BF, bsrc
