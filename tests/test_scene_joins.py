"""No stray walls across the bore at joins, in any orientation (issue 10).

Rays run parallel to the centreline through every join, from 20 mm before its plane to 20 mm
after it (and back), over a grid covering 0.9 of the bore. A ray may end only on the real wall:
a hit point that lies inside the analytic bore envelope by more than the chord tolerance is a
stray surface (before the fix: the end caps of neighbouring bore tubes, left across the bore by
the CSG union where the join plane is not aligned with the world axes).

The shipped scenes run as shipped and placed at several headings and pitches; random valid
networks run property-based (hypothesis, with a fixed seed so CI cannot flake), built in small CSG
chunks so that the cut-plane welds are exercised too.
"""

from __future__ import annotations

import inspect
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, note, reject, seed, settings
from hypothesis import strategies as st

from pipescan.errors import ConfigError
from pipescan.scene.envelope import Envelope, check_mesh
from pipescan.scene.mesh import build_mesh
from pipescan.scene.network import Network

from helpers import THOROUGH

SCENES = sorted(p.stem for p in (Path(__file__).resolve().parents[1] / "scenes").glob("*.yaml"))
PLACEMENTS = [(17, 0), (30, 0), (63, 0), (30, 10), (30, -10)]
SPAN = 0.02  # metres either side of the join plane


def _scene(name, heading=None, pitch=None):
    d = yaml.safe_load((Path(__file__).resolve().parents[1] / "scenes" / f"{name}.yaml").read_text())
    if heading is not None:
        d["start"] = {"heading_deg": heading, "pitch_deg": pitch}
    return d


def join_rays(lay, n_grid=21):
    """(join index, origins, directions) of rays through every join, both ways."""
    segs = lay.spec.segments
    out = []
    for i in range(len(segs) - 1):
        if segs[i + 1].kind == "closed_end":
            continue
        fr = lay.seg_end_frames[i]
        R = 0.5 * min(lay.seg_bores[i][1], lay.seg_bores[i + 1][0])
        g = np.linspace(-0.9, 0.9, n_grid) * R
        a, b = (x.ravel() for x in np.meshgrid(g, g))
        m = a**2 + b**2 <= (0.9 * R) ** 2 + 1e-15
        off = a[m, None] * fr.l + b[m, None] * fr.u
        o = np.concatenate([fr.o - SPAN * fr.t + off, fr.o + SPAN * fr.t + off])
        d = np.concatenate([np.broadcast_to(fr.t, off.shape), np.broadcast_to(-fr.t, off.shape)])
        out.append((i, o, d))
    return out


def stray_hits(lay, caster, env, tol, n_grid=21):
    """{join index: (stray rays, rays)} for joins where some ray stopped inside the bore."""
    bad = {}
    total = 0
    for i, o, d in join_rays(lay, n_grid):
        r = caster.cast(o, d)
        within = np.isfinite(r["range_m"]) & (r["range_m"] < 2 * SPAN) & (r["hit_kind"] != "obstacle")
        depth = np.full(len(o), -np.inf)
        if within.any():
            depth[within] = env.depth(r["point"][within])
        stray = within & (depth > tol + 1e-5)  # inside the bore: not the wall
        total += len(o)
        if stray.any():
            bad[i] = (int(stray.sum()), len(o))
    return bad, total


def _describe(lay, bad):
    segs = lay.spec.segments
    return "; ".join(f"join {i} ({segs[i].kind} -> {segs[i + 1].kind}): {k}/{n} rays stopped inside the bore" for i, (k, n) in bad.items())


@pytest.mark.parametrize("name", SCENES)
def test_shipped_scene_joins_have_no_stray_walls(variant, name):
    n = Network.from_dict(_scene(name))
    bad, total = stray_hits(n.layout, n.raycaster, Envelope(n.layout), n.chord_tol_m)
    assert not bad, f"{name}: {_describe(n.layout, bad)}"


@pytest.mark.parametrize("heading,pitch", PLACEMENTS)
@pytest.mark.parametrize("name", SCENES)
def test_placed_scene_joins_have_no_stray_walls(variant, name, heading, pitch):
    tol = 1e-4  # 0.1 mm: the fault showed at every tolerance; a coarse one keeps this quick
    n = Network.from_dict(_scene(name, heading, pitch), chord_tol_m=tol)
    bad, total = stray_hits(n.layout, n.raycaster, Envelope(n.layout), tol, n_grid=15)
    assert not bad, f"{name} at heading {heading}°, pitch {pitch}°: {_describe(n.layout, bad)}"


def test_issue_reproduction_reaches_the_elbow_wall(variant):
    """The issue's ray, 50 mm past the 45° elbow and back along the path, reaches the elbow's wall."""
    n = Network.from_dict(_scene("elbow_left_45"))
    f = n.frame_at(n.layout.seg_ranges[1][1] + 0.05)
    o = np.stack([f.o - 0.0435 * f.u - 0.0075 * f.l, f.o - 0.0435 * f.u + 0.0075 * f.l])
    r = n.raycaster.cast(o, np.stack([-f.t, -f.t]))
    assert list(r["hit_kind"]) == ["wall", "wall"]
    # Analytic: where each straight ray leaves the bent bore (a dense centreline), to 1 mm.
    C = n.centreline(0.0005)
    for k in range(2):
        ts = np.linspace(0, 0.3, 3001)
        P = o[k] - ts[:, None] * f.t
        dist = np.min(np.linalg.norm(P[:, None] - C[None], axis=2), axis=1)
        expected = ts[np.argmax(dist > 0.05)]
        assert abs(r["range_m"][k] - expected) < 1e-3, (k, r["range_m"][k], expected)
    assert r["range_m"].min() > 0.12  # was 0.05: a stray wall on the join plane


@pytest.mark.parametrize("name", SCENES)
def test_mesh_check_strict_on_shipped_scenes(name):
    n = Network.from_dict(_scene(name, 30, 10), chord_tol_m=1e-4)
    summary = check_mesh(n.mesh, Envelope(n.layout), 1e-4, strict=True)
    assert summary["inside"] == 0 and summary["off_envelope"] == 0


def test_mesh_check_sees_a_planted_stray_wall():
    """A disk planted across the bore at a join plane (what the bug left) fails the check."""
    n = Network.from_dict(_scene("elbow_left_45", 30, 10), chord_tol_m=1e-4)
    m = n.mesh
    fr = n.layout.seg_end_frames[0]
    th = np.linspace(0, 2 * np.pi, 9)[:-1]
    ring = fr.o + 0.04 * (np.cos(th)[:, None] * fr.l + np.sin(th)[:, None] * fr.u)
    V = np.concatenate([m.vertices, fr.o[None], ring])
    c = len(m.vertices)
    F = np.concatenate([m.faces, [[c, c + 1 + k, c + 1 + (k + 1) % 8] for k in range(8)]])
    import dataclasses

    planted = dataclasses.replace(
        m, vertices=V, faces=F, face_role=np.append(m.face_role, [0] * 8), face_segment=np.append(m.face_segment, [1] * 8),
        face_branch=np.append(m.face_branch, [False] * 8), face_feature=np.append(m.face_feature, [-1] * 8),
        face_material=np.append(m.face_material, [0] * 8),
    )
    with pytest.raises(RuntimeError, match="inside the bore"):
        check_mesh(planted, Envelope(n.layout), 1e-4)


def test_coupling_sleeve_across_a_tight_elbow_is_not_cut():
    """The network the property test found (seen only in some runs): a 309 mm coupling's sleeve,
    4 mm long, beside a 21 deg elbow of bend radius 161.7 mm. On the elbow's inside, 3.2 mm from
    its centre line, the straight sleeve sweeps atan(4 / 3.2) = 51 deg of the bend, past the
    elbow's end plane, so a CSG chunk cut there left the weld open (7 open edges)."""
    spec = {"name": "random", "bore_mm": 300, "wall_mm": 4, "material": "mill_scale_steel",
            "start": {"heading_deg": 0.0, "pitch_deg": 0.0, "position_mm": [0, 0, 343]},
            "segments": [{"kind": "coupling", "bore_mm": 309, "length_mm": 12},
                         {"kind": "elbow", "angle_deg": 21, "turn": "left", "bend_radius_mm": 161.7},
                         {"kind": "straight", "length_mm": 5}, {"kind": "closed_end"}]}
    from pipescan.scene.mesh import chunk_boundaries

    n = Network.from_dict(spec, chord_tol_m=5e-4)
    assert chunk_boundaries(n.layout, 1) == []
    for chunks in (1, 2):
        mesh = _build(n.layout, 5e-4, chunks)
        F = mesh.faces
        e = np.sort(np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]]), axis=1)
        _, counts = np.unique(e, axis=0, return_counts=True)
        assert np.all(counts == 2), f"{int(np.sum(counts != 2))} open or shared edges"
    # a wide elbow beside the same coupling may still be cut after it
    spec["segments"][1] = {"kind": "elbow", "angle_deg": 60, "turn": "left", "bend_radius_mm": 400}
    assert chunk_boundaries(Network.from_dict(spec, chord_tol_m=5e-4).layout, 1) == [1]


@pytest.mark.parametrize("heading,pitch", [(75.09763896484982, 20.0), (3.2398163747756223, 20.0), (0.0, 0.0), (200.0, -30.0)])
def test_half_turn_elbow_end_is_inside_its_envelope(heading, pitch):
    """A 180 deg elbow's end plane is where arctan2 wraps (+-pi): found by the property test (seed 2)
    as bore faces 'off the envelope' in some placements. Points across the end plane must have
    the analytic depth, and the mesh must pass the strict check."""
    spec = {"name": "random", "bore_mm": 180, "wall_mm": 8, "material": "mill_scale_steel",
            "start": {"heading_deg": heading, "pitch_deg": pitch, "position_mm": [416, -92, -277]},
            "segments": [{"kind": "reducer", "to_bore_mm": 114, "length_mm": 133.0},
                         {"kind": "elbow", "angle_deg": 180, "turn": "right", "bend_radius_mm": 210.6},
                         {"kind": "closed_end"}]}
    n = Network.from_dict(spec, chord_tol_m=5e-4)
    env = Envelope(n.layout)
    for chunks in (1, 2):
        check_mesh(_build(n.layout, 5e-4, chunks), env, 5e-4, strict=True)
    # open past the elbow: just before its end plane only the elbow's own envelope holds a point
    spec["segments"][2] = {"kind": "straight", "length_mm": 50}
    n = Network.from_dict(spec, chord_tol_m=5e-4)
    fr = n.layout.seg_end_frames[1]
    r = np.linspace(-0.05, 0.05, 11)
    P = fr.o + r[:, None] * fr.l - 1e-7 * fr.t
    assert np.allclose(Envelope(n.layout).depth(P), 0.057 - np.abs(r), atol=1e-6)


# --- property-based: random valid networks -------------------------------------------------


@st.composite
def networks(draw):
    bore = draw(st.integers(20, 300))
    wall = draw(st.integers(1, 10))
    segs = []
    cur = bore
    n = draw(st.integers(1, 5))
    for _ in range(n):
        kind = draw(st.sampled_from(["straight", "straight", "elbow", "elbow", "reducer", "coupling", "tee"]))
        r_out = cur / 2 + wall
        if kind == "straight":
            segs.append({"kind": "straight", "length_mm": draw(st.integers(5, 400))})
        elif kind == "elbow":
            segs.append({"kind": "elbow", "angle_deg": draw(st.integers(1, 180)), "turn": draw(st.sampled_from(["left", "right", "up", "down"])),
                         "bend_radius_mm": round(r_out * draw(st.floats(1.05, 4.0)), 1)})
        elif kind == "reducer":
            to = draw(st.integers(20, 300).filter(lambda b: b != cur))
            L = max(abs(to - cur) / 2 / math.tan(math.radians(60)) * 1.05, 1.0)
            segs.append({"kind": "reducer", "to_bore_mm": to, "length_mm": round(L + draw(st.integers(0, 200)), 1)})
            cur = to
        elif kind == "coupling":
            segs.append({"kind": "coupling", "bore_mm": cur + draw(st.integers(2, 30)), "length_mm": draw(st.integers(5, 60))})
        else:
            branches = draw(st.lists(st.sampled_from(["left", "right", "up", "down"]), min_size=1, max_size=2, unique=True))
            run = draw(st.sampled_from(["open", "capped"]))
            legs = (["run"] if run == "open" else []) + branches
            segs.append({"kind": "tee", "branch": branches, "run": run, "follow": draw(st.sampled_from(legs)),
                         "stub_length_mm": draw(st.integers(0, 200))})
    if draw(st.booleans()):
        segs.append({"kind": "straight", "length_mm": draw(st.integers(30, 200))})
    if draw(st.booleans()):
        segs.append({"kind": "closed_end"})
    start = {"heading_deg": draw(st.floats(0, 360)), "pitch_deg": draw(st.floats(-45, 45)),
             "position_mm": [draw(st.integers(-2000, 2000)) for _ in range(3)]}
    return {"name": "random", "bore_mm": bore, "wall_mm": wall, "material": "mill_scale_steel", "start": start, "segments": segs}


def _build(lay, tol, chunks):
    kw = {"chunk_segments": chunks}
    if "check" in inspect.signature(build_mesh).parameters:
        kw["check"] = "off"  # checked below, strictly
    return build_mesh(lay, tol, **kw)


# a fixed seed, not derandomize: derandomize's seed depends on where the checkout lies, so a CI
# clone in another folder drew other networks than a local run. 60 networks in CI, 300 with
# PIPESCAN_THOROUGH=1 (make test-thorough). It failed in some runs (hypothesis's example sequence
# differed between contexts) on a coupling's sleeve crossing a tight elbow's end plane at a CSG
# chunk cut: fixed in mesh.chunk_boundaries, pinned by the test above.
@seed(20261217)
@settings(max_examples=300 if THOROUGH else 60, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much, HealthCheck.data_too_large])
@given(spec=networks(), chunks=st.integers(1, 3))
def test_random_networks_have_no_stray_walls(variant, spec, chunks):
    from hypothesis.errors import UnsatisfiedAssumption

    try:
        _check_random_network(spec, chunks)
    except UnsatisfiedAssumption:
        raise
    except Exception as e:
        _record(spec, chunks, e)
        raise


def _check_random_network(spec, chunks):
    from pipescan.raycast import RayCaster, crack_boxes

    tol = 5e-4  # 0.5 mm: coarse, for speed (a stray wall at 0.9 of a 20 mm bore is 1 mm deep)
    try:
        n = Network.from_dict(spec, chord_tol_m=tol)
    except ConfigError as e:
        if "runs into itself" in str(e) or "does not run into itself" in str(e):
            reject()  # a self-intersecting network: refused, rightly
        raise
    note(f"spec: {spec}, chunk_segments={chunks}")
    mesh = _build(n.layout, tol, chunks)
    env = Envelope(n.layout)
    bad, _ = stray_hits(n.layout, RayCaster(mesh, crack_boxes(n.layout)), env, tol, n_grid=9)
    assert not bad, _describe(n.layout, bad)
    check_mesh(mesh, env, tol, strict=True)
    assert mesh.trimesh().is_watertight


def _record(spec, chunks, exc):
    """Keep the failing network (the last one written is hypothesis's shrunk example): an xfail'ed
    failure shows no output, and the failure seen only in full-suite runs must be reproducible."""
    import json
    import os

    d = Path(__file__).resolve().parents[1] / "out" / "property-failures"
    d.mkdir(parents=True, exist_ok=True)
    rec = {"spec": spec, "chunk_segments": chunks, "error": f"{type(exc).__name__}: {exc}"[:2000], "pid": os.getpid()}
    (d / "test_random_networks_have_no_stray_walls.json").write_text(json.dumps(rec, indent=2))
