"""Per-beam residuals against a straight pipe and the sector analysis shared by ``beam-residual``
(ranges from ToF beams) and ``ring`` (ranges triangulated from laser dots).

Model
-----
Emitter ``i`` sits at radius ``r0`` and points ``alpha`` off the axis (:mod:`pipescan.ringhead`).
In a straight bore of radius ``R`` with the robot on the axis every beam has the same range
``t0 = (R - r0) / sin(alpha)`` and meets the wall ``t0 cos(alpha)`` ahead of the ring. The current
``t0`` is estimated from the ranges themselves (median of the valid ranges, then the mean of those
within ``tol_mm`` of it), which gives the diameter ``D = 2 (r0 + t0 sin(alpha))``. Each beam's
residual is expressed as a *radial* wall displacement ``(t - t0) sin(alpha)`` in mm, the quantity a
dent, an obstacle or an opening changes.

A head with several cone angles (``ring_head.tilt_deg: [30, 45]``, ``alpha`` per beam) is several
rings, each meeting the wall at its own axial station. Each ring is analysed on its own by the
rules below (a feature reaches the stations at different times, so interleaved beams of two rings
would look incoherent), and the results are combined (:func:`_combine_cones`): straight where every
ring reads straight, else the most confident feature. The robot's pose is fitted to the points of
all rings together, where the stations make its tilt observable (:func:`fit_pipe_pose`,
``tilt_observable``).

Pipe pose. Given each beam's wall point, :func:`analyse` also fits the pipe's axis and radius
(:func:`fit_pipe_pose`) and, where that puts at least ``pose_min_gain_frac`` of the beams more on
the wall than the bore centred on the robot, uses each point's radial deviation from the fitted
cylinder as its residual and ``2 R`` as the diameter (a decentred or tilted robot then reads a
straight pipe). The rules below are the same either way.

Beam classes: ``ok`` (|residual| <= tol), ``far`` (residual > far_mm, or no return), ``near``
(residual < -near_mm, or a below-minimum-range status), ``neutral`` (in between, or a status that
says nothing). ``neutral`` beams deviating the same way by more than ``tol`` next to a ``near`` /
``far`` run join it (hysteresis: the inside of a bend sits at about ``near_mm``). Contiguous runs
around the ring (circular, at the full beam resolution) of ``far`` or ``near`` beams at least
``min_run_deg`` wide, and of at least ``min_run_beams`` beams, are the evidence (on a two-cone
head each cone's 64 beams lie 5.6 deg apart, so 5 deg alone would let one stray dot be a feature).
A run of one beam whose return is valid (a range, not a missing or short return) counts only where
it deviates by ``lone_beam_factor`` times ``far_mm`` / ``near_mm``: one reading a few noise sigmas
out is what a dense ring's 127 beams show now and then (rendered VL53L4CD frames on mill scale: one
valid beam past 2 mm in 4 % of straight frames, none past 2.5 mm), while a crack one beam falls in
returns nothing or a range far beyond the wall.

Decision (first match wins)
    1. Too few valid beams -> ``unknown`` (a misaligned robot, an open end). Fewer than
       ``min_ok_frac`` beams on a common wall is accepted only when the deviating beams form at
       most ``max_runs_few_ok`` runs (a bend shifts most beams, a cross opens most); else
       ``unknown`` (garbage). The wall reference is the median-refined ``t0`` or, when a nominal
       bore is known and more beams agree with it, the nominal ``t0``.
    2. More than ``max_isolated_frac`` of the beams deviate in runs narrower than ``min_run_deg``
       -> ``unknown`` (incoherent: noise, not a feature).
    3. ``far`` runs wider than ``crack_max_width_deg``, or whose beams mostly return a longer
       range, are openings. An opening with a ``near`` run roughly opposite (within
       ``bend_opposite_deg`` of the antipode) -> ``bend_<side of the opening>`` (the whole pattern
       shifted toward the bend's inside); otherwise ``t_junction`` with every open side.
    4. Narrow ``far`` runs of mostly missing returns -> ``crack`` (a slot the light goes through).
    5. ``near`` runs -> ``obstacle`` if the deepest is at least ``obstacle_mm``, else
       ``diameter_change`` (a dent).
    6. No runs: if a nominal diameter is known and ``D`` differs by more than
       ``diameter_change_mm`` -> ``diameter_change`` (``obstacle`` when ``D`` is below
       ``cap_diameter_frac`` of nominal: a closed end reads like a very small bore); else
       ``straight``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class SectorThresholds:
    """The sector analysis's thresholds (radial mm, degrees, fractions), shared by the detectors
    that run it (``ring``, ``beam-residual``); their preset YAML files hold these keys."""

    tol_mm: float
    far_mm: float
    near_mm: float
    obstacle_mm: float
    min_run_deg: float
    min_run_beams: int
    lone_beam_factor: float
    crack_max_width_deg: float
    crack_missing_frac: float
    min_valid_frac: float
    min_valid_beams: int
    min_ok_frac: float
    max_runs_few_ok: int
    max_isolated_frac: float
    bend_opposite_deg: float
    diameter_change_mm: float
    cap_diameter_frac: float
    ovality_threshold: float
    smooth_rms_mm: float
    ovality_max_shift_mm: float
    nominal_diameter_mm: float | None
    noise_k: float
    # the pipe-pose fit (fit_pipe_pose): on/off, mm, degrees, fractions
    pose_fit: bool
    pose_gate_mm: float
    pose_init_gate_mm: float
    pose_huber_mm: float
    pose_noise_mm: float
    pose_tilt_prior_deg: float
    pose_min_inlier_frac: float
    pose_max_gap_deg: float
    pose_max_offset_mm: float
    pose_max_tilt_deg: float
    pose_iterations: int
    pose_tilt_k: float
    pose_min_gain_frac: float
    pose_fit_tilt: bool

    def check_sector_fields(self, where: str) -> None:
        """ConfigError naming the field for the sector rules' counts and switches."""
        from ..errors import ConfigError

        if not (isinstance(self.min_run_beams, int) and not isinstance(self.min_run_beams, bool) and self.min_run_beams >= 1):
            raise ConfigError(where, "min_run_beams", self.min_run_beams, "an integer >= 1 (beams)")
        v = self.lone_beam_factor
        if not (isinstance(v, (int, float)) and not isinstance(v, bool) and 1.0 <= v < 100):
            raise ConfigError(where, "lone_beam_factor", v, "a factor >= 1 on far_mm / near_mm (1: a lone beam is judged as any run)")
        for f in ("pose_fit", "pose_fit_tilt"):
            if not isinstance(getattr(self, f), bool):
                raise ConfigError(where, f, getattr(self, f), "true or false")


from ..labels import side_of_angle  # noqa: E402

OK, FAR, NEAR, NEUTRAL = 0, 1, 2, 3
# input codes per beam
VALID, MISSING, SHORT, IGNORE = 0, 1, 2, 3


def _median(x: np.ndarray) -> float:
    """``float(np.median(x))``, exactly, by a full sort (no ``np.median`` overhead; on band samples,
    most of them equal, numpy's introselect is several times slower). Shared with ``ring``."""
    s = np.sort(x)
    m = len(s)
    if m == 0:
        return float("nan")
    if m % 2:
        return float(s[m // 2])
    return float(s[m // 2 - 1] + s[m // 2]) / 2  # the sum in x's dtype, as np.median's mean


def _nanmax_abs(x: np.ndarray) -> float:
    """``float(np.nanmax(np.abs(x)))`` (NaN where all are NaN) without np.nanmax's overhead."""
    a = np.abs(x)
    a = a[~np.isnan(a)]
    return float(a.max()) if len(a) else float("nan")


def circular_runs(codes: np.ndarray):
    """Runs of equal codes around a circular sequence: (start, length, code) arrays."""
    n = len(codes)
    prev = np.empty_like(codes)
    prev[0] = codes[-1]
    prev[1:] = codes[:-1]
    change = np.flatnonzero(codes != prev)
    if len(change) == 0:
        return np.array([0]), np.array([n]), codes[:1].copy()
    lengths = (np.append(change[1:], change[0]) - change) % n
    lengths[lengths == 0] = n
    return change, lengths, codes[change]


def _hysteresis(cls: np.ndarray, res_mm: np.ndarray, tol_mm: float, order: np.ndarray) -> None:
    """Grow ``near`` / ``far`` runs (in place) over the neighbouring ``neutral`` beams that deviate the
    same way by more than ``tol_mm``: ``near_mm`` / ``far_mm`` seed a run, ``tol_mm`` extends it
    (hysteresis), so that a wall displaced by about the threshold (the inside of a bend) gives one run,
    not several broken by beams just short of it."""
    neutral = cls == NEUTRAL
    if not neutral.any():
        return
    # (comparisons with NaN are False and silent: no errstate needed)
    todo = [(kind, w) for kind, w in ((NEAR, neutral & (res_mm < -tol_mm)), (FAR, neutral & (res_mm > tol_mm)))
            if w.any() and (cls == kind).any()]
    if not todo:
        return
    cs = cls[order]
    for kind, weak in todo:
        strong = cs == kind
        cand = strong | weak[order]
        # label the circular runs of strong-or-weak beams; grow those that hold a strong beam
        start = cand.copy()
        start[1:] &= ~cand[:-1]
        start[0] &= not cand[-1]
        rid = np.cumsum(start)
        if cand[0] and cand[-1]:
            rid[rid == rid[-1]] = rid[0] if start.any() else 0
        grow = np.bincount(rid[cand], strong[cand]) > 0
        cs[cand & grow[rid]] = kind
    cls[order] = cs


def _circ_mean_deg(phi_rad: np.ndarray) -> float:
    return float(np.rad2deg(np.arctan2(np.sin(phi_rad).sum(), np.cos(phi_rad).sum())) % 360.0)


class Basis:
    """What depends only on the beam angles: sort order and the Fourier design matrix."""

    def __init__(self, phi: np.ndarray):
        self.phi = np.asarray(phi, float)
        self.order = np.argsort(self.phi)
        p = self.phi
        self.A = np.stack([np.ones_like(p), np.cos(p), np.sin(p), np.cos(2 * p), np.sin(2 * p)], 1)
        self.pinv = np.linalg.pinv(self.A)


def analyse(phi, t, code, r0: float, alpha: float, cfg, nominal_diameter_mm=None, order=None, basis: Basis | None = None,
            points: np.ndarray | None = None, axis=None) -> dict:
    """Classify one ring of ranges.

    Parameters
    ----------
    phi : (n,) float
        Beam angles around the axis, rad.
    t : (n,) float
        Range along each beam, m (anything where ``code != VALID``).
    code : (n,) int or None
        ``VALID``, ``MISSING`` (no return / no dot), ``SHORT`` (closer than measurable) or
        ``IGNORE``; None means all valid.
    r0 : float
        Ring radius, m.
    alpha : float or (n,) float
        Beam tilt, rad; per beam for a head with several cone angles (module docstring).
    cfg : object
        Thresholds as attributes (see the module docstring and the presets).
    nominal_diameter_mm : float or None
        The calibrated or configured bore, for ``diameter_change``.
    order : (n,) int, optional
        ``argsort(phi)``, if the caller has it cached.
    basis : Basis, optional
        Cached :class:`Basis` of ``phi`` (speed).
    points : (n, 3) float, optional
        Each beam's wall point in the robot frame, m (``origin + t dir``, or a triangulated dot).
        With them and ``cfg.pose_fit``, the wall reference is a cylinder fitted to the points
        (:func:`fit_pipe_pose`) instead of a bore centred on the robot axis: the residuals are each
        point's radial deviation from it and the diameter is its diameter. When the fit fails its
        guards, the analysis falls back to the robot axis (``pose_reason`` says why).
    axis : (point, direction), optional
        A held pipe axis (see :func:`fit_pipe_pose`): judge the wall against it instead of fitting.
        Without one, where the fitted pose reads an opening with no inward run opposite
        (``t_junction``) but the robot axis reads a bend to that side, the label is the bend
        (``details['pose_ambiguous']``): a single frame cannot tell a bend's inside from an offset,
        and a centred robot is the prior.

    Returns
    -------
    dict with ``label``, ``confidence``, ``diameter_mm``, ``distance_m``, ``side``, ``angle_deg``,
    ``sides``, ``runs`` (list of dicts), ``residual_mm`` (n,), ``beam_class`` (n,), ``t_ref_m``,
    and with ``points``: ``pose`` (the :func:`fit_pipe_pose` result, or None).
    """
    if np.ndim(alpha) > 0:
        a = np.asarray(alpha, float)
        if np.ptp(a) > 0:
            return _analyse_cones(phi, t, code, r0, a, cfg, nominal_diameter_mm, points, axis)
        alpha = float(a[0])
    res = _analyse(phi, t, code, r0, alpha, cfg, nominal_diameter_mm, order, basis, points, axis)
    if axis is None and res["label"] == "t_junction" and str(res.get("reference", "")).startswith("pose"):
        flat = _analyse(phi, t, code, r0, alpha, cfg, nominal_diameter_mm, order, basis)
        if flat["label"].startswith("bend_") and flat["side"] in res["sides"]:
            flat["pose"] = res["pose"]
            flat["pose_ambiguous"] = f"bend_{flat['side']} on the robot axis, t_junction against the fitted pipe"
            return flat
    return res


def _analyse_cones(phi, t, code, r0, alpha, cfg, nominal_diameter_mm, points, axis) -> dict:
    """:func:`analyse` for a head with several cone angles (module docstring): each cone's ring
    on its own, combined, and the pose fitted to every ring's points."""
    n = len(t)
    parts = []
    for a in np.unique(alpha):
        idx = np.flatnonzero(alpha == a)
        sub = analyse(phi[idx], t[idx], None if code is None else code[idx], r0, float(a), cfg, nominal_diameter_mm,
                      points=None if points is None else points[idx], axis=axis)
        parts.append((idx, float(a), sub))
    out = _combine_cones(parts, n)
    if points is not None and getattr(cfg, "pose_fit", False) and "beam_class" in out:
        valid = np.ones(n, bool) if code is None else code == VALID
        valid &= np.isfinite(points).all(1)
        pose = fit_pipe_pose(points, valid, phi, cfg, axis=axis, tilt_observable=axis is None)
        out["pose"] = pose
        if pose["ok"] and out["label"] == "straight":
            out["diameter_mm"] = 2e3 * pose["radius_m"]  # the cylinder through every ring's points
            out["reference"] = "pose"
        elif not pose["ok"]:
            out["pose_reason"] = pose["reason"]
    return out


def _combine_cones(parts, n) -> dict:
    """One result from the rings of a multi-cone head, ``parts`` = [(beam indices, alpha, result)]:
    ``straight`` where every ring that could judge reads straight; else the most confident feature
    (ties: the farther station, the smaller alpha, which meets a feature first); ``unknown`` where
    no ring could judge. Per-beam arrays are put back in the head's beam order, and each ring's
    verdict is kept in ``cones``."""
    judged = [p for p in parts if p[2]["label"] != "unknown"]
    features = [p for p in judged if p[2]["label"] != "straight"]
    if features:
        _, _, best = max(features, key=lambda p: (p[2]["confidence"], -p[1]))
        out = dict(best)
        same = [p[2] for p in features if p[2]["label"] == best["label"]]
        if best["label"] == "t_junction":  # every open side any ring saw
            order = ["left", "right", "up", "down"]
            out["sides"] = tuple(sorted({s for r in same for s in r["sides"]}, key=order.index))
    elif judged:
        out = dict(max(judged, key=lambda p: p[2]["n_valid"])[2])
        nv = sum(p[2]["n_valid"] for p in judged)
        out["diameter_mm"] = sum(p[2]["diameter_mm"] * p[2]["n_valid"] for p in judged) / nv
        out["confidence"] = min(p[2]["confidence"] for p in judged) * sum(len(p[0]) for p in judged) / n
    else:
        out = dict(parts[0][2])
        out["reason"] = "; ".join(f"{np.degrees(a):g} deg cone: {r.get('reason')}" for _, a, r in parts)
    out.pop("pose", None)
    out["n_valid"] = sum(p[2]["n_valid"] for p in parts)
    if all("beam_class" in p[2] for p in parts):
        res = np.full(n, np.nan)
        cls = np.full(n, NEUTRAL, dtype=np.int8)
        for idx, _, r in parts:
            res[idx], cls[idx] = r["residual_mm"], r["beam_class"]
        out.update(residual_mm=res, beam_class=cls, n_ok=int(np.count_nonzero(cls == OK)))
    else:
        for k in ("residual_mm", "beam_class", "n_ok"):
            out.pop(k, None)
    out["cones"] = [{"tilt_deg": round(float(np.degrees(a)), 9), "n_beams": len(idx), "label": r["label"], "side": r["side"],
                     "confidence": float(r["confidence"]), "diameter_mm": r["diameter_mm"], "distance_m": r["distance_m"],
                     "reason": r.get("reason")} for idx, a, r in parts]
    return out


def _analyse(phi, t, code, r0, alpha, cfg, nominal_diameter_mm=None, order=None, basis=None, points=None, axis=None) -> dict:
    """:func:`analyse` without the bend-or-offset check."""
    n = len(t)
    sa, ca = float(np.sin(alpha)), float(np.cos(alpha))
    if code is None:
        all_valid = True
        valid = None
        nv = n
    else:
        valid = code == VALID
        nv = int(np.count_nonzero(valid))
        all_valid = nv == n
    out = {"label": "unknown", "confidence": 0.0, "diameter_mm": None, "distance_m": None, "side": None, "angle_deg": None, "sides": (), "runs": [], "n_valid": nv}
    if nv < max(cfg.min_valid_beams, cfg.min_valid_frac * n):
        out["reason"] = f"only {nv} of {n} beams valid"
        return out
    tv = t if all_valid else t[valid]
    # hypothesis 1: the bore centred on the robot axis (its range from the median of the ranges, or
    # the calibrated bore's)
    k = nv // 2
    part = np.partition(tv, k)
    t_ref = float(part[k]) if nv % 2 else 0.5 * float(part[k] + part[:k].max())
    tol_t = cfg.tol_mm * 1e-3 / sa
    close = np.abs(tv - t_ref) <= tol_t
    n_close = int(np.count_nonzero(close))
    if n_close:
        t_ref = float(tv[close].sum()) / n_close
    out["reference"] = "median"
    if nominal_diameter_mm is not None:
        # second hypothesis: the wall is where the calibrated bore puts it (wins when more beams
        # agree with it, e.g. in a cross where most beams see openings)
        t_nom = (nominal_diameter_mm / 2e3 - r0) / sa
        n_nom = int(np.count_nonzero(np.abs(tv - t_nom) <= tol_t))
        if n_nom > n_close:
            t_ref, n_close = t_nom, n_nom
            out["reference"] = "nominal"
    res_mm = (t - t_ref) * (sa * 1e3)
    # hypothesis 2: a cylinder fitted to the wall points (a decentred or tilted robot). It has five
    # more parameters, so it must earn them: it wins when it puts at least pose_min_gain_frac of
    # the beams more on the wall (a feature's tails pull the fit; a held axis always wins)
    fit = points is not None and getattr(cfg, "pose_fit", False)
    if fit and axis is None and n_close == nv:
        # every beam within tol_mm of a bore centred on the robot: nothing for a fit to explain (the
        # robot is within about tol_mm of the axis); the offset is the first Fourier harmonic of the
        # radial distances, rho = R - cy cos(phi) + cz sin(phi), and the tilt is not fitted
        ph = phi if all_valid else phi[valid]
        rho_v = r0 + tv * sa
        cph, sph = np.cos(ph), np.sin(ph)
        A = np.stack([np.ones_like(ph), -cph, sph], 1)
        sol = np.linalg.solve(A.T @ A, A.T @ rho_v)
        out["linear_offset_mm"] = (-1e3 * float(sol[1]), -1e3 * float(sol[2]))
        fit = False
    if fit:
        pose = fit_pipe_pose(points, np.ones(n, bool) if all_valid else valid, phi, cfg, axis=axis)
        out["pose"] = pose
        if not pose["ok"]:
            out["pose_reason"] = pose["reason"]
        else:
            res_p = pose["residual_mm"]
            R = pose["radius_m"]
            ref = "pose"
            n_pose = int(np.count_nonzero(np.abs(res_p) <= cfg.tol_mm))
            if nominal_diameter_mm is not None:
                dn = (R - nominal_diameter_mm / 2e3) * 1e3
                n_pn = int(np.count_nonzero(np.abs(res_p + dn) <= cfg.tol_mm))
                if n_pn > n_pose:
                    res_p, R, n_pose, ref = res_p + dn, nominal_diameter_mm / 2e3, n_pn, "pose+nominal"
            if axis is not None or n_pose >= n_close + cfg.pose_min_gain_frac * n:
                res_mm = res_p.copy()
                t_ref = (R - r0) / sa
                out["reference"] = ref
            else:
                out["pose_reason"] = f"the robot axis puts {n_close} beams on the wall, the fitted pipe {n_pose}"
    cls = np.full(n, NEUTRAL, dtype=np.int8)
    cls[np.abs(res_mm) <= cfg.tol_mm] = OK
    cls[res_mm > cfg.far_mm] = FAR
    cls[res_mm < -cfg.near_mm] = NEAR
    if not all_valid:
        res_mm[~valid] = np.nan
        cls[~valid] = NEUTRAL
        cls[code == MISSING] = FAR
        cls[code == SHORT] = NEAR
    if order is None:
        order = basis.order if basis is not None else np.argsort(phi)
    _hysteresis(cls, res_mm, cfg.tol_mm, order)
    n_ok = int(np.count_nonzero(cls == OK))
    diameter_mm = 2e3 * (r0 + t_ref * sa)
    out.update(diameter_mm=diameter_mm, t_ref_m=t_ref, residual_mm=res_mm, beam_class=cls, n_ok=n_ok)
    if n_ok == n:
        # fast path: every beam on the wall (an oval bore deviates by more than tol_mm somewhere)
        return _no_runs(out, diameter_mm, nominal_diameter_mm, cfg, 1.0, t_ref * ca)
    # a smooth whole-ring profile (Fourier terms up to 2 theta of the radial wall position) is an
    # oval bore, not a set of features
    # radial wall positions about the reference axis (the robot's, or the fitted pipe's)
    rho = diameter_mm / 2 + (res_mm if all_valid else res_mm[valid])
    if all_valid and basis is not None:
        A = basis.A
        coef = basis.pinv @ rho
    else:
        ph = phi if all_valid else phi[valid]
        A = np.stack([np.ones(nv), np.cos(ph), np.sin(ph), np.cos(2 * ph), np.sin(2 * ph)], 1)
        # least squares by the 5 x 5 normal equations (well conditioned for beams spread around
        # the ring; an SVD-based lstsq costs several times more)
        coef = None
        if nv >= 0.5 * n:
            try:
                coef = np.linalg.solve(A.T @ A, A.T @ rho)
            except np.linalg.LinAlgError:
                pass
        if coef is None:
            coef = np.linalg.lstsq(A, rho, rcond=None)[0]
    e = rho - A @ coef
    rms = float(np.sqrt(e @ e / nv))
    d_ref = nominal_diameter_mm or 2 * float(coef[0])
    ovality = 4 * float(np.hypot(coef[3], coef[4])) / d_ref
    shift = float(np.hypot(coef[1], coef[2]))
    out["fourier"] = {"rms_mm": rms, "ovality": ovality, "shift_mm": shift, "mean_diameter_mm": float(2 * coef[0])}
    if nv >= 0.9 * n and rms <= cfg.smooth_rms_mm and ovality >= cfg.ovality_threshold and shift <= cfg.ovality_max_shift_mm:
        major = float(np.rad2deg(0.5 * np.arctan2(coef[4], coef[3])) % 180.0)
        out.update(label="diameter_change", diameter_mm=float(2 * coef[0]), confidence=min(1.0, ovality / (2 * cfg.ovality_threshold)),
                   angle_deg=major, reason_kind="ovality")
        return out
    if order is None:
        order = basis.order if basis is not None else np.argsort(phi)
    spacing = 2 * np.pi / n
    min_run = max(cfg.min_run_beams, round(np.deg2rad(cfg.min_run_deg) / spacing))
    cs = cls[order]
    starts, lengths, rcodes = circular_runs(cs)
    dev = (rcodes == FAR) | (rcodes == NEAR)
    isolated = int(lengths[dev & (lengths < min_run)].sum())
    if isolated > cfg.max_isolated_frac * n:
        out["reason"] = f"{isolated} beams deviate incoherently"
        return out
    keep = np.flatnonzero(dev & (lengths >= min_run))
    if n_ok < cfg.min_ok_frac * n and len(keep) > cfg.max_runs_few_ok:
        # few beams on a common wall is fine for a coherent pattern (a bend shifts them all, a
        # cross opens most), not for scattered deviations
        out["reason"] = f"only {n_ok} of {n} beams agree on a wall and {len(keep)} deviating runs"
        return out
    runs = []
    if len(keep):
        miss = np.zeros(n, bool) if all_valid else code == MISSING
        vmask = np.ones(n, bool) if all_valid else valid
        miss_sorted, valid_sorted = miss[order], vmask[order]
        t_sorted, res_sorted, phi_sorted = t[order], res_mm[order], phi[order]
    for k in keep:
        idx = (starts[k] + np.arange(lengths[k])) % n
        v = valid_sorted[idx]
        r = {
            "kind": "far" if rcodes[k] == FAR else "near",
            "n_beams": int(lengths[k]),
            "angle_deg": _circ_mean_deg(phi_sorted[idx]),
            "width_deg": float(np.rad2deg(lengths[k] * spacing)),
            "missing_frac": float(miss_sorted[idx].mean()),
            "max_dev_mm": _nanmax_abs(res_sorted[idx]) if v.any() else float("inf"),
            "min_range_m": float(t_sorted[idx][v].min()) if v.any() else None,
        }
        r["side"] = side_of_angle(r["angle_deg"])
        if (r["n_beams"] == 1 and v.all() and not miss_sorted[idx].any()
                and r["max_dev_mm"] < cfg.lone_beam_factor * (cfg.far_mm if r["kind"] == "far" else cfg.near_mm)):
            continue  # a lone valid beam just past the threshold: noise (module docstring)
        runs.append(r)
    out["runs"] = runs
    frac_ok = n_ok / n
    look_ahead = t_ref * ca

    far = [r for r in runs if r["kind"] == "far"]
    near = [r for r in runs if r["kind"] == "near"]
    cracks = [r for r in far if r["width_deg"] <= cfg.crack_max_width_deg and r["missing_frac"] >= cfg.crack_missing_frac]
    openings = [r for r in far if r not in cracks]

    def near_distance(rs):
        m = [r["min_range_m"] for r in rs if r["min_range_m"] is not None]
        return min(m) * ca if m else None

    def strength(r, thr):
        return min(1.0, r["n_beams"] / (2.0 * min_run)) * min(1.0, r["max_dev_mm"] / (2.0 * thr))

    if openings:
        main = max(openings, key=lambda r: r["n_beams"])
        anti = (main["angle_deg"] + 180.0) % 360.0
        opp = [r for r in near if abs((r["angle_deg"] - anti + 180.0) % 360.0 - 180.0) <= cfg.bend_opposite_deg]
        conf = frac_ok ** 0.25 * (0.5 + 0.5 * strength(main, cfg.far_mm))
        out.update(angle_deg=main["angle_deg"], side=main["side"], distance_m=look_ahead)
        if opp:
            out.update(label=f"bend_{main['side']}", sides=(main["side"],), confidence=conf * (0.5 + 0.5 * strength(opp[0], cfg.near_mm)))
        else:
            sides = tuple(sorted({r["side"] for r in openings}, key=["left", "right", "up", "down"].index))
            out.update(label="t_junction", sides=sides, confidence=conf)
        return out
    if cracks:
        main = max(cracks, key=lambda r: r["n_beams"])
        out.update(label="crack", side=main["side"], angle_deg=main["angle_deg"], sides=(main["side"],), distance_m=look_ahead,
                   confidence=frac_ok ** 0.25 * (0.5 + 0.5 * min(1.0, main["n_beams"] / (2.0 * min_run))),
                   crack_width_mm=float(np.deg2rad(main["width_deg"]) * diameter_mm / 2))
        return out
    if near:
        main = max(near, key=lambda r: r["max_dev_mm"])
        deep = main["max_dev_mm"] >= cfg.obstacle_mm
        out.update(label="obstacle" if deep else "diameter_change", side=main["side"], angle_deg=main["angle_deg"], sides=(main["side"],),
                   distance_m=near_distance(near), confidence=frac_ok ** 0.25 * (0.5 + 0.5 * strength(main, cfg.obstacle_mm if deep else cfg.near_mm)))
        out["dent_depth_mm"] = None if deep else main["max_dev_mm"]
        return out
    return _no_runs(out, diameter_mm, nominal_diameter_mm, cfg, frac_ok, look_ahead)


def _no_runs(out, diameter_mm, nominal_diameter_mm, cfg, frac_ok, look_ahead):
    """Rule 6: no local runs -> straight, or a whole-ring diameter change / closed end."""
    if nominal_diameter_mm is not None:
        dD = diameter_mm - nominal_diameter_mm
        if abs(dD) > cfg.diameter_change_mm:
            conf = frac_ok * min(1.0, abs(dD) / (2 * cfg.diameter_change_mm))
            label = "obstacle" if diameter_mm < cfg.cap_diameter_frac * nominal_diameter_mm else "diameter_change"
            out.update(label=label, distance_m=look_ahead, confidence=conf)
            return out
    out.update(label="straight", confidence=frac_ok)
    return out


def to_detection(res: dict, **details):
    """A :class:`~pipescan.detect.base.Detection` from an :func:`analyse` result."""
    from .base import Detection

    d = {k: res[k] for k in ("runs", "n_valid") if k in res}
    for k in ("reason", "reason_kind", "reference", "t_ref_m", "n_ok", "dent_depth_mm", "fourier", "pose_ambiguous", "pose_reason", "cones"):
        if k in res and res[k] is not None:
            d[k] = res[k]
    if "beam_class" in res:
        d["beam_class"] = res["beam_class"]
        d["residual_mm"] = res["residual_mm"]
    pose = res.get("pose")
    offset = tilt = None
    if pose is not None:
        d["pose"] = {k: pose[k] for k in ("ok", "reason", "model", "cylinder_reason", "radius_m", "offset_mm", "tilt_deg", "tilt_sigma_deg",
                                          "rms_mm", "n_inliers", "point_m", "direction") if k in pose}
        if pose["ok"]:
            offset = tuple(pose["offset_mm"])
            tilt = None if pose.get("model") == "circle" else tuple(pose["tilt_deg"])  # circle: tilt not measured
            d["tilt_sigma_deg"] = pose["tilt_sigma_deg"]
    if offset is None and res.get("linear_offset_mm") is not None:
        offset = tuple(res["linear_offset_mm"])
    d.update(details)
    prof = details.get("profile") or {}
    dent = res.get("dent_depth_mm")
    if dent is not None and prof.get("dent_depth_mm") is not None:
        dent = prof["dent_depth_mm"]  # the ring's profile fit is finer than the run's deepest beam
    return Detection(
        res["label"],
        min(max(float(res["confidence"]), 0.0), 1.0),
        diameter_mm=res["diameter_mm"],
        distance_m=res["distance_m"],
        side=res["side"],
        angle_deg=res["angle_deg"],
        sides=res["sides"],
        dent_depth_mm=None if dent is None else float(dent),
        crack_width_mm=res.get("crack_width_mm"),
        axis_offset_mm=offset,
        axis_tilt_deg=tilt,
        details=d,
    )


def calibrated(floor: SectorThresholds, diameters_mm, residuals_mm, n_frames: int, diameter_change: bool = True,
               min_sigma_mm: float = 0.0, sigma_scale: float = 1.0):
    """Thresholds fitted to a straight-pipe run: the nominal diameter is the median of the frames'
    diameters, and every threshold grows to ``noise_k`` robust sigmas (MAD) of the per-beam residuals
    where the noise is larger than its preset floor. ``sigma_scale`` multiplies that sigma (e.g. for
    offsets fitted to the same frames) and ``min_sigma_mm`` floors it (e.g. a range quantum's, which
    frames of one pose do not show). Returns ``(config, sigma_mm)``."""
    import dataclasses

    res = np.concatenate([np.asarray(r)[np.isfinite(r)] for r in residuals_mm]) if len(residuals_mm) else np.zeros(0)
    sigma = 1.4826 * float(np.median(np.abs(res - np.median(res)))) if len(res) else 0.0
    sigma = max(sigma * float(sigma_scale), float(min_sigma_mm))
    k = floor.noise_k
    change = dict(diameter_change_mm=max(floor.diameter_change_mm, 4 * sigma / np.sqrt(max(1, len(res) / n_frames)))) if diameter_change else {}
    cfg = dataclasses.replace(
        floor,
        nominal_diameter_mm=float(np.median(diameters_mm)),
        tol_mm=max(floor.tol_mm, k * sigma),
        far_mm=max(floor.far_mm, 1.5 * k * sigma),
        near_mm=max(floor.near_mm, 1.5 * k * sigma),
        obstacle_mm=max(floor.obstacle_mm, 3 * k * sigma),
        pose_noise_mm=max(floor.pose_noise_mm, sigma),
        **change,
    )
    return cfg, sigma


# --------------------------------------------------------------------------- pipe pose


def held_axis(detection):
    """The fitted axis and bore ``(point, direction, radius_m)`` of a
    :class:`~pipescan.detect.base.Detection` (from its ``details['pose']``), to hold through the
    next frames (:func:`fit_pipe_pose` with ``axis``); None where it has none."""
    p = (detection.details or {}).get("pose") or {}
    if not p.get("ok") or p.get("point_m") is None:
        return None
    r = p.get("radius_m")
    return np.asarray(p["point_m"], float), np.asarray(p["direction"], float), (None if r is None else float(r))


def robot_pose_from_axis(q: np.ndarray, a: np.ndarray):
    """The robot's pose in the pipe from the pipe axis seen in the robot frame.

    ``q`` (3,) a point of the axis, ``a`` (3,) its unit direction (``a[0] > 0``). The robot frame is
    the pipe frame turned by ``Rz(yaw) Ry(pitch)`` (yaw to the left, pitch nose down) and moved by
    ``(0, left, up)`` (:func:`pipescan.trajectory.robot_pose`), so ``a = Ry(pitch)^T Rz(yaw)^T x``
    ``= (cos p cos y, -sin y, sin p cos y)``. Returns ``offset_m`` (left, up): the ring centre's
    offset from the axis across the pipe, and ``tilt_rad`` (yaw, pitch)."""
    yaw = float(np.arcsin(np.clip(-a[1], -1.0, 1.0)))
    pitch = float(np.arctan2(a[2], a[0]))
    w = -(q - (q @ a) * a)  # from the axis to the ring centre, robot frame, perpendicular to a
    cy, sy, cp, sp = np.cos(yaw), np.sin(yaw), np.cos(pitch), np.sin(pitch)
    R = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]]) @ np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    wp = R @ w
    return (float(wp[1]), float(wp[2])), (yaw, pitch)


def _axis_distance(P, cy, cz, ay, az):
    """Distance of points P (m, 3) from the line through (0, cy, cz) along (1, ay, az), the
    perpendicular vectors' parts, and what the Jacobian needs."""
    wy, wz = P[:, 1] - cy, P[:, 2] - cz
    wx = P[:, 0]
    n2 = 1.0 + ay * ay + az * az
    s = (wx + ay * wy + az * wz) / n2  # (w . a) / |a|^2
    vx, vy, vz = wx - s, wy - s * ay, wz - s * az
    d = np.sqrt(vx * vx + vy * vy + vz * vz)
    return d, s, vy, vz


def fit_pipe_pose(P: np.ndarray, valid: np.ndarray, phi: np.ndarray, cfg, r_guess_m: float | None = None, axis=None,
                  tilt_observable: bool = False) -> dict:
    """Robust cylinder fit to wall points: the pipe's axis and radius as the robot sees them.

    Model
    -----
    The wall is a cylinder of radius ``R`` whose axis crosses the ring plane ``x = 0`` at
    ``(0, cy, cz)`` with direction ``(1, ay, az)`` (robot frame, metres). Each wall point ``P_i``
    (the hit of beam ``i``: ``origin_i + t_i dir_i``, or a triangulated dot) has the residual
    ``r_i = dist(P_i, axis) - R``: its radial deviation from the fitted bore, which a feature changes
    and a decentred robot does not.

    Observability. All the points of one ring lie near one axial station ``x0 = t0 cos(alpha)``
    ahead of the ring. To first order a tilt ``a`` moves the bore there by ``a x0``, exactly as an
    offset does: only ``c + a x0`` (the apparent offset at the station) and ``R`` are determined.
    The tilt shows only in second order, through the spread of the points' axial positions
    (``x_i = x0 + (c + a x0).u_i / tan(alpha)``: a decentred robot's beams meet the wall at
    different stations) and the ellipticity of a tilted section (``R a^2 / 2``). So the fit puts a
    Gaussian prior of ``pose_tilt_prior_deg`` on the tilt (a Tikhonov row of weight
    ``pose_noise_mm / prior``): where the data cannot tell, the tilt stays near 0 and the offset is
    the apparent one; its standard error ``tilt_sigma_deg`` (from the Gauss-Newton covariance, at a
    wall-point noise of ``pose_noise_mm``) says how far to trust it.

    Fit. Start from a circle through the points (the first Fourier harmonic of the radial
    distances from the robot axis, on points within ``pose_init_gate_mm`` of their median). Stage 1:
    Gauss-Newton for the circle at the station (cy, cz, R; axis along the robot's) with Huber
    weights (scale ``pose_huber_mm``) on the points within a gate that shrinks from
    ``pose_init_gate_mm / 2`` to ``pose_gate_mm`` in three steps (features, openings, dents, a branch's far wall
    drop out). Stage 2: the full cylinder (with the tilt prior) on the stage-1 inliers only, up to
    ``pose_iterations`` steps, so that points far along a branch cannot tilt the axis.

    Two stations. A head with two cone angles puts its points at two stations ``x1``, ``x2``; their
    apparent offsets ``c + a x1`` and ``c + a x2`` give the tilt to first order. With
    ``tilt_observable`` the cylinder is always fitted and kept (the prior still applies, but the
    data outweigh it: about 1 % bias at ``pose_noise_mm`` 0.5 and a 3 deg prior), with no
    significance or station test: a tilt of 0.1 +- 0.15 deg is a measurement, not noise fitted.

    Model choice. With ``pose_fit_tilt`` false (and one station) only the stage-1 circle is fitted. The tilted cylinder is kept only when its tilt is at least ``pose_tilt_k`` times
    its standard error and it does not move the bore at the station (``c + a x0``) by more than the
    inlier gate from the circle's; else the result is the stage-1 circle (``model: circle``: tilt
    taken as 0, the offset is the apparent one at the station, ``tilt_deg`` (0, 0)).

    Guards (``ok`` False, with ``reason``, when any fails; the caller then analyses against the
    robot axis as before): at least ``pose_min_inlier_frac`` of the beams are inliers, and at
    least 5; no gap between inliers around the ring wider than ``pose_max_gap_deg`` (a fit on one
    side of the ring can swallow a bend); the offset at most ``pose_max_offset_mm`` and the tilt at
    most ``pose_max_tilt_deg``; a well-conditioned normal matrix.

    Parameters
    ----------
    P : (n, 3) float
        Wall points in the robot frame, m (rows where ``valid`` is False are ignored).
    valid : (n,) bool
    phi : (n,) float
        Beam angles around the robot axis, rad (for the gap guard and the initial circle).
    cfg : object with the ``pose_*`` attributes of :class:`SectorThresholds` (and ``tol_mm``).
    r_guess_m : float, optional
        Radius to start from (else the median radial distance).
    axis : (point (3,), direction (3,)), optional
        A held axis (robot frame), e.g. :func:`held_axis` of the last straight frame's detection:
        then only ``R`` is fitted (``model: held``). One frame cannot tell the start of a bend from
        a decentred robot (both shift the wall at the station to first order; the fit would take
        the inside of the bend for an offset), while the robot's pose in the pipe changes slowly:
        a tracker holds the pose fitted on straight frames through a feature. A third element, the
        held radius (:func:`held_axis` gives it), replaces the refitted ``R`` where that moved by
        more than ``tol_mm`` while fewer than 90 % of the valid points lie on it (a feature's
        displaced wall, not a new bore; ``radius_held`` in the result).
    tilt_observable : bool
        The points lie at two or more axial stations (a multi-cone head): fit the tilt and keep it
        (see "Two stations").

    Returns
    -------
    dict with ``ok``, ``reason``, ``radius_m``, ``point_m`` (3,), ``direction`` (3,),
    ``offset_mm`` (left, up), ``tilt_deg`` (yaw, pitch), ``tilt_sigma_deg``, ``residual_mm`` (n,)
    (NaN where not valid), ``inliers`` (n,) bool, ``rms_mm``, ``n_inliers``.
    """
    n = len(P)
    out = {"ok": False, "reason": None}
    iv = np.flatnonzero(valid)
    if len(iv) < max(5, cfg.pose_min_inlier_frac * n):
        out["reason"] = f"{len(iv)} valid beams"
        return out
    Q = P[iv]
    ph = phi[iv]
    gate = max(cfg.pose_gate_mm, 2 * cfg.tol_mm) * 1e-3  # calibration may widen tol_mm beyond the gate
    noise = cfg.pose_noise_mm * 1e-3
    if axis is not None:
        # a held axis (from earlier frames): only the radius is fitted, on the points near it
        q, a = np.asarray(axis[0], float), np.asarray(axis[1], float)
        a = a / np.linalg.norm(a)
        q = q - a * (q[0] / a[0])
        d = _axis_distance(Q, q[1], q[2], a[1] / a[0], a[2] / a[0])[0]
        med = _median(d)
        near = np.abs(d - med) <= gate
        R = float(d[near].mean()) if near.any() else med
        R_held = float(axis[2]) if len(axis) > 2 and axis[2] is not None else None
        # the held bore's radius too, where fewer than 90 % of the valid beams agree with the
        # refitted one: a new bore (a reducer) moves the whole wall, a feature only part of it (a
        # bend's outer wall, displaced toward the robot, would otherwise become the bore and hide
        # the bend's inward run: a left bend reached 3 mm off to the right read as a tee). No
        # "moved by more than tol_mm" condition: calibrated on a noisy, millimetre-quantised ToF
        # ring (VL53L4CD) tol_mm is ~3 mm, and a bend's outer wall moved the refit 2.8 mm
        held_r = R_held is not None and np.count_nonzero(np.abs(d - R) <= gate) < 0.9 * len(d)
        if held_r:
            R = R_held
        out = _pose_result(np.array([q[1], q[2], a[1] / a[0], a[2] / a[0], R]), None, "held", Q, iv, n, phi, gate, cfg)
        out["radius_held"] = held_r
        return out
    # initial circle: rho(phi) = R + c.u(phi), u = (0, -cos, sin): rho = R - cy cos + cz sin
    rho = np.hypot(Q[:, 1], Q[:, 2])
    med = _median(rho) if r_guess_m is None else float(r_guess_m)
    sel = np.abs(rho - med) <= cfg.pose_init_gate_mm * 1e-3
    if sel.sum() < 5:
        out["reason"] = "no common wall to start from"
        return out
    cph, sph = np.cos(ph), np.sin(ph)
    A = np.stack([np.ones(int(sel.sum())), -cph[sel], sph[sel]], 1)
    R, cy, cz = np.linalg.solve(A.T @ A, A.T @ rho[sel])
    lam2 = (noise / np.deg2rad(cfg.pose_tilt_prior_deg)) ** 2  # Tikhonov weight (tilt prior)
    hub = max(cfg.pose_huber_mm, 0.5 * cfg.tol_mm) * 1e-3
    # stage 1: a circle at the ring's station (axis along the robot's), graduated gate: it finds
    # the inliers (features, openings and a branch's far wall drop out). Stage 2: the full pose on
    # those inliers only, so that points far along a branch or round a bend cannot tilt the axis.
    # (Written out on stacked arrays: with ~127 points the cost is numpy's per-call overhead.)
    init = cfg.pose_init_gate_mm * 1e-3
    Y, Z, X = Q[:, 1].copy(), Q[:, 2].copy(), Q[:, 0].copy()
    M = np.ones((3, len(Q)))
    for g in (max(gate, init / 2), max(gate, init / 8), gate):
        dy, dz = Y - cy, Z - cz
        d = np.sqrt(dy * dy + dz * dz)
        r = d - R
        ar = np.abs(r)
        use = ar <= g
        w = use * np.minimum(1.0, hub / np.maximum(ar, 1e-15))
        if np.count_nonzero(use) < 5:
            out["reason"] = "too few inliers during the fit"
            return out
        M[0], M[1] = dy / d, dz / d  # J = -M: d r / d(cy, cz, R)
        Mw = M * w
        (a11, a12, a13), (_, a22, a23), (_, _, a33) = (Mw @ M.T).tolist()
        b1, b2, b3 = (Mw @ r).tolist()
        # the symmetric 3 x 3 normal equations by Cramer's rule (np.linalg.solve costs more than the fit)
        c11, c12, c13 = a22 * a33 - a23 * a23, a13 * a23 - a12 * a33, a12 * a23 - a13 * a22
        det = a11 * c11 + a12 * c12 + a13 * c13
        if not abs(det) > 1e-300:
            out["reason"] = "singular normal matrix"
            return out
        c22, c23, c33 = a11 * a33 - a13 * a13, a12 * a13 - a11 * a23, a11 * a22 - a12 * a12
        cy += (c11 * b1 + c12 * b2 + c13 * b3) / det
        cz += (c12 * b1 + c22 * b2 + c23 * b3) / det
        R += (c13 * b1 + c23 * b2 + c33 * b3) / det
    x1 = np.array([cy, cz, 0.0, 0.0, R])
    if not (cfg.pose_fit_tilt or tilt_observable):
        return _pose_result(x1, None, "circle", Q, iv, n, phi, gate, cfg)
    ay = az = 0.0
    M5 = np.ones((5, len(Q)))
    prior = np.diag([0.0, 0.0, lam2, lam2, 0.0])
    H = None
    for _ in range(max(1, cfg.pose_iterations)):
        wy, wz = Y - cy, Z - cz
        sdot = (X + ay * wy + az * wz) / (1.0 + ay * ay + az * az)  # (w . a) / |a|^2
        vx, vy, vz = X - sdot, wy - sdot * ay, wz - sdot * az
        d = np.sqrt(vx * vx + vy * vy + vz * vz)
        r = d - R
        ar = np.abs(r)
        w = use * np.minimum(1.0, hub / np.maximum(ar, 1e-15))
        # J = -M5: d r / d(cy, cz) = -v_perp / d ; d r / d(ay, az) = -(w.a) v_perp / (|a|^2 d) from
        # d^2 = |w|^2 - (w.a)^2 / |a|^2 (a = (1, ay, az) unnormalised)
        M5[0], M5[1] = vy / d, vz / d
        M5[2], M5[3] = sdot * M5[0], sdot * M5[1]
        Mw = M5 * w
        H = Mw @ M5.T + prior
        try:
            step = np.linalg.solve(H, Mw @ r - lam2 * np.array([0.0, 0.0, ay, az, 0.0]))
        except np.linalg.LinAlgError:
            out["reason"] = "singular normal matrix"
            return out
        cy, cz, ay, az, R = cy + step[0], cz + step[1], ay + step[2], az + step[3], R + step[4]
        if np.abs(step).max() < 1e-7:
            break
    x = np.array([cy, cz, ay, az, R])
    try:
        Hi = np.linalg.inv(H)
        tilt_sigma = float(np.rad2deg(noise * np.sqrt(max(Hi[2, 2], Hi[3, 3]))))
    except np.linalg.LinAlgError:
        tilt_sigma = float("inf")
    # the tilt is weakly observable: it must be significant, and it must not move the bore at the
    # ring's own station (what the first-order data fix) by more than the inlier gate from the circle's
    x0 = float(np.median(X[use]))
    moved = np.hypot(cy + ay * x0 - x1[0], cz + az * x0 - x1[1])
    tilt = float(np.rad2deg(np.arctan(np.hypot(ay, az))))
    if not np.isfinite(tilt_sigma):
        why = "ill-conditioned"
    elif tilt_observable:
        cyl = _pose_result(x, tilt_sigma, "cylinder", Q, iv, n, phi, gate, cfg)
        if cyl["ok"]:
            return cyl
        why = cyl["reason"]
    elif moved > gate:
        why = f"the tilted fit moves the bore at the station by {moved * 1e3:.2f} mm"
    elif tilt < cfg.pose_tilt_k * tilt_sigma:
        # an insignificant tilt is noise fitted (and it biases R through the section's ellipticity)
        why = f"tilt {tilt:.2f} deg below {cfg.pose_tilt_k:g} x its sigma {tilt_sigma:.2f} deg"
    else:
        cyl = _pose_result(x, tilt_sigma, "cylinder", Q, iv, n, phi, gate, cfg)
        if cyl["ok"]:
            return cyl
        why = cyl["reason"]
    circ = _pose_result(x1, None, "circle", Q, iv, n, phi, gate, cfg)
    circ["cylinder_reason"] = why
    circ["cylinder_tilt_deg"], circ["cylinder_tilt_sigma_deg"] = tilt, tilt_sigma
    return circ


def _pose_result(x, tilt_sigma, model, Q, iv, n, phi, gate, cfg) -> dict:
    """The :func:`fit_pipe_pose` result for parameters ``x`` (cy, cz, ay, az, R), with its guards."""
    out = {"ok": False, "reason": None, "model": model}
    cy, cz, ay, az, R = (float(v) for v in x)
    d, s, vy, vz = _axis_distance(Q, cy, cz, ay, az)
    r = d - R
    inl = np.abs(r) <= gate
    res = np.full(n, np.nan)
    res[iv] = r * 1e3
    inliers = np.zeros(n, bool)
    inliers[iv[inl]] = True
    a = np.array([1.0, ay, az]) / np.sqrt(1.0 + ay * ay + az * az)
    q = np.array([0.0, cy, cz])
    off, tilt = robot_pose_from_axis(q, a)
    ni = int(inl.sum())
    out.update(radius_m=float(R), point_m=q, direction=a, offset_mm=(1e3 * off[0], 1e3 * off[1]),
               tilt_deg=(float(np.rad2deg(tilt[0])), float(np.rad2deg(tilt[1]))), tilt_sigma_deg=tilt_sigma,
               residual_mm=res, inliers=inliers, n_inliers=ni,
               rms_mm=float(np.sqrt((r[inl] ** 2).sum() / ni) * 1e3) if ni else float("nan"))
    if model == "held":  # a held axis is not a fit: a feature may take most beams off it
        out["ok"] = True
        return out
    # guards
    if ni < max(5, cfg.pose_min_inlier_frac * n):
        out["reason"] = f"{ni} of {n} beams on the fitted bore"
        return out
    pin = np.sort(np.mod(phi[inliers], 2 * np.pi))
    gaps = np.diff(np.append(pin, pin[0] + 2 * np.pi))
    if np.rad2deg(gaps.max()) > cfg.pose_max_gap_deg:
        out["reason"] = f"the inliers leave a {np.rad2deg(gaps.max()):.0f} deg gap around the ring"
        return out
    if np.hypot(*out["offset_mm"]) > cfg.pose_max_offset_mm or np.rad2deg(np.hypot(*tilt)) > cfg.pose_max_tilt_deg:
        out["reason"] = "offset or tilt beyond the plausible"
        return out
    out["ok"] = True
    return out
