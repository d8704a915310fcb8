"""Refusing networks that run into themselves, before anything is built.

A spec can be valid segment by segment and still describe an impossible pipe: a square of four 90°
elbows with straights closes on itself, a long chain of turns crosses an earlier part, a tee's stub
pokes into the pipe further on. The CSG would happily fuse such walls into one solid, so the check
is made on the layout, from the tubes' axes and outer radii.

Method: the axis of every bore tube (straights, reducer cones, elbow arcs, tee legs and stubs; not
the plugs past open ends) is sampled finely, each sample carrying the tube's outer radius
``r = bore/2 + wall`` and its position in the network's tree (along the chain, or out along a tee
leg from the tee's centre). Two samples collide when their distance is less than ``r_a + r_b``
while the path between them through the network is longer than ``π max(r_a, r_b)``. The path rule
exempts every legitimate neighbour: with a bend radius above the outer radius (which the spec
enforces), two points of the pipe closer along the path than half a turn of that radius are never
closer in space than their two radii. So what is left are places where the path has come back on
itself. Neighbouring samples are found with a k-d tree, so the check grows linearly with the
network.
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ConfigError
from .envelope import tube_end_frame, tube_links
from .layout import SIDE_VEC, Layout


def _axis_points(p, h):
    """Points along a tube's axis about ``h`` apart, and the distance of each from the tube's start."""
    f0 = p["frame"]
    if "bend_radius" in p:
        rb, ang = p["bend_radius"], p["angle"]
        n = max(2, int(math.ceil(rb * ang / h)) + 1)
        a = np.linspace(0, ang, n)
        nv = f0.local(SIDE_VEC[p["side"]])
        c = f0.o + rb * nv
        pts = c + rb * (np.cos(a)[:, None] * (-nv) + np.sin(a)[:, None] * f0.t)
        return pts, rb * a
    L = p["length"]
    n = max(2, int(math.ceil(L / h)) + 1)
    s = np.linspace(0, L, n)
    return f0.o + s[:, None] * f0.t, s


def _tube_length(p):
    return p["bend_radius"] * p["angle"] if "bend_radius" in p else p["length"]


def find_collisions(lay: Layout, max_pairs: int = 5) -> list:
    """Pairs of segments whose walls overlap: ``[(segment a, segment b, point (3,), distance, needed)]``."""
    from scipy.spatial import cKDTree

    links = tube_links(lay)
    segs = lay.spec.segments
    tubes = [i for i, s in enumerate(lay.solids) if s.shape == "tube" and s.role == "bore" and not s.params.get("plug")]
    if not tubes:
        return []
    r_out = {i: max(lay.solids[i].params["r0"], lay.solids[i].params["r1"]) + segs[lay.solids[i].segment].wall_m for i in tubes}
    h = min(r_out.values()) / 4
    # Tree coordinates: chain tubes by their position along the chain's axes; branch tubes by the
    # chain position of the tee centre they leave from, a leg id and the distance out along the leg.
    coord = {}  # tube -> (s at its start, leg id or -1, x at its start)
    s_chain = 0.0
    chain_end = []  # (end origin, s there) of chain tubes, to attach legs at a tee centre
    leg_count = 0
    for i in tubes:
        sol = lay.solids[i]
        prev = links[i][0]
        if prev is not None and lay.solids[prev].params.get("plug"):
            prev = None
        if sol.leg == "chain" and (prev is None or coord.get(prev, (0, -1, 0))[1] == -1):
            if prev is not None and prev in coord:
                s0 = coord[prev][0] + _tube_length(lay.solids[prev].params)
            else:  # a followed tee leg starts at the tee centre
                s0 = _attach(chain_end, sol.params["frame"].o, s_chain)
            coord[i] = (s0, -1, 0.0)
            s_chain = s0 + _tube_length(sol.params)
            chain_end.append((tube_end_frame(sol).o, s_chain))
            chain_end.append((sol.params["frame"].o, s0))
        elif prev is not None and prev in coord and coord[prev][1] >= 0:
            s0, leg, x0 = coord[prev]
            coord[i] = (s0, leg, x0 + _tube_length(lay.solids[prev].params))
        else:
            coord[i] = (_attach(chain_end, sol.params["frame"].o, s_chain), leg_count, 0.0)
            leg_count += 1
    P, S, LEG, X, R, SEG, TUBE = [], [], [], [], [], [], []
    for i in tubes:
        pts, d = _axis_points(lay.solids[i].params, h)
        s0, leg, x0 = coord[i]
        P.append(pts)
        if leg < 0:
            S.append(s0 + d)
            X.append(np.zeros(len(d)))
        else:
            S.append(np.full(len(d), s0))
            X.append(x0 + d)
        LEG.append(np.full(len(d), leg))
        R.append(np.full(len(d), r_out[i]))
        SEG.append(np.full(len(d), lay.solids[i].segment))
        TUBE.append(np.full(len(d), i))
    P, S, LEG, X, R, SEG, TUBE = (np.concatenate(a) for a in (P, S, LEG, X, R, SEG, TUBE))
    pairs = cKDTree(P).query_pairs(2 * R.max(), output_type="ndarray")
    if not len(pairs):
        return []
    a, b = pairs[:, 0], pairs[:, 1]
    dist = np.linalg.norm(P[a] - P[b], axis=1)
    need = R[a] + R[b]
    same_leg = LEG[a] == LEG[b]
    path = np.where(same_leg & (LEG[a] < 0), np.abs(S[a] - S[b]), np.where(same_leg, np.abs(X[a] - X[b]), np.abs(S[a] - S[b]) + X[a] + X[b]))
    hit = (dist < need - 1e-6) & (path > math.pi * np.maximum(R[a], R[b]) + 2 * h) & (TUBE[a] != TUBE[b])
    if not hit.any():
        return []
    out, seen = [], set()
    for k in np.flatnonzero(hit)[np.argsort((dist - need)[hit])]:
        key = tuple(sorted((int(SEG[a[k]]), int(SEG[b[k]]))))
        if key in seen:
            continue
        seen.add(key)
        out.append((key[0], key[1], 0.5 * (P[a[k]] + P[b[k]]), float(dist[k]), float(need[k])))
        if len(out) >= max_pairs:
            break
    return out


def _attach(chain_end, origin, default):
    for o, s in reversed(chain_end):
        if np.max(np.abs(o - origin)) < 1e-9:
            return s
    return default


def _tight_elbow_beside_coupling(lay: Layout):
    """An elbow whose bend radius is within the outer radius of a coupling next to it.

    A coupling's outer tube reaches a wall thickness past its ends, and its bore is wider than the
    elbow's: an elbow that bends around an axis inside that radius swings its own mouth (or the
    next segment) back into the coupling's wall. The path rule of :func:`find_collisions` assumes
    bend radii larger than every outer radius nearby, so this case is refused on its own.
    """
    segs = lay.spec.segments
    for i, sg in enumerate(segs):
        if sg.kind != "elbow":
            continue
        for j in (i - 1, i + 1):
            if 0 <= j < len(segs) and segs[j].kind == "coupling":
                r_c = segs[j].params["bore"] / 2 + segs[j].wall_m
                if sg.params["bend_radius"] <= r_c:
                    return i, j, r_c
    return None


def _short_elbow_beside_coupling(lay: Layout):
    """An elbow wholly within a wall thickness (along the path) of a coupling's end.

    The coupling's outer sleeve reaches a wall thickness past its ends, so past the whole of such an
    elbow and onto the segment beyond it, across the turn: the CSG of those solids left faces inside
    the bore (found by the property test: a 1 deg elbow of 34 mm radius beside a coupling with a
    7 mm wall). Refused until the builder handles a sleeve that spans a turn.
    """
    segs = lay.spec.segments
    rng = lay.seg_ranges
    for j, c in enumerate(segs):
        if c.kind != "coupling":
            continue
        w = c.wall_m
        reach = (rng[j][0] - w, rng[j][1] + w)  # the sleeve's extent along the path
        for i, sg in enumerate(segs):
            if sg.kind != "elbow":
                continue
            a, b = rng[i]
            if (b <= rng[j][0] + 1e-12 and a > reach[0] - 1e-12) or (a >= rng[j][1] - 1e-12 and b < reach[1] + 1e-12):
                return i, j, sg.params["bend_radius"] * sg.params["angle"], w  # the sleeve spans the whole turn
    return None


def check_collisions(lay: Layout) -> None:
    """Raise :class:`ConfigError` if the network runs into itself, naming the segments."""
    short = _short_elbow_beside_coupling(lay)
    if short:
        i, j, arc, w = short
        raise ConfigError(
            f"segments[{i}] (elbow) and segments[{j}] (coupling)", "angle_deg",
            round(float(np.degrees(lay.spec.segments[i].params["angle"])), 6),
            f"an elbow ({arc * 1000:.2f} mm long) not wholly within the wall thickness ({w * 1000:g} mm) of the "
            "coupling's end along the path (its sleeve reaches that far past its end), so that the network does not "
            "run into itself",
        )
    tight = _tight_elbow_beside_coupling(lay)
    if tight:
        i, j, r_c = tight
        segs = lay.spec.segments
        raise ConfigError(
            f"segments[{i}] (elbow) and segments[{j}] (coupling)", "bend_radius_mm", segs[i].params["bend_radius"] * 1000,
            f"> the outer radius {r_c * 1000:g} mm of the coupling next to it (coupling bore/2 + wall), so that the "
            "network does not run into itself",
        )
    found = find_collisions(lay)
    if not found:
        return
    segs = lay.spec.segments
    a, b, pt, dist, need = found[0]
    others = "; also " + ", ".join(f"segments[{x}] and segments[{y}]" for x, y, *_ in found[1:]) if len(found) > 1 else ""
    raise ConfigError(
        f"segments[{a}] ({segs[a].kind}) and segments[{b}] ({segs[b].kind})",
        "segments",
        f"walls overlapping near ({', '.join(f'{v * 1000:.0f}' for v in pt)}) mm: axes {dist * 1000:.1f} mm apart",
        f"a network that does not run into itself: axes at least {need * 1000:.1f} mm apart (the two outer radii) "
        f"where the pipe comes back on itself{others}",
    )
