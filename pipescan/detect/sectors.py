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

Beam classes: ``ok`` (|residual| <= tol), ``far`` (residual > far_mm, or no return), ``near``
(residual < -near_mm, or a below-minimum-range status), ``neutral`` (in between, or a status that
says nothing). ``neutral`` beams deviating the same way by more than ``tol`` next to a ``near`` /
``far`` run join it (hysteresis: the inside of a bend sits at about ``near_mm``). Contiguous runs
around the ring (circular, at the full beam resolution) of ``far`` or ``near`` beams at least
``min_run_deg`` wide are the evidence.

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

from ..labels import side_of_angle

OK, FAR, NEAR, NEUTRAL = 0, 1, 2, 3
# input codes per beam
VALID, MISSING, SHORT, IGNORE = 0, 1, 2, 3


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
    with np.errstate(invalid="ignore"):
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


def analyse(phi, t, code, r0: float, alpha: float, cfg, nominal_diameter_mm=None, order=None, basis: Basis | None = None) -> dict:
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
    r0, alpha : float
        Ring radius (m) and beam tilt (rad).
    cfg : object
        Thresholds as attributes (see the module docstring and the presets).
    nominal_diameter_mm : float or None
        The calibrated or configured bore, for ``diameter_change``.
    order : (n,) int, optional
        ``argsort(phi)``, if the caller has it cached.
    basis : Basis, optional
        Cached :class:`Basis` of ``phi`` (speed).

    Returns
    -------
    dict with ``label``, ``confidence``, ``diameter_mm``, ``distance_m``, ``side``, ``angle_deg``,
    ``sides``, ``runs`` (list of dicts), ``residual_mm`` (n,), ``beam_class`` (n,), ``t_ref_m``.
    """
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
        if int(np.count_nonzero(np.abs(tv - t_nom) <= tol_t)) > n_close:
            t_ref = t_nom
            out["reference"] = "nominal"
    res_mm = (t - t_ref) * (sa * 1e3)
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
    rho = (r0 + tv * sa) * 1e3
    if all_valid and basis is not None:
        A = basis.A
        coef = basis.pinv @ rho
    else:
        ph = phi if all_valid else phi[valid]
        A = np.stack([np.ones(nv), np.cos(ph), np.sin(ph), np.cos(2 * ph), np.sin(2 * ph)], 1)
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
    min_run = max(1, round(np.deg2rad(cfg.min_run_deg) / spacing))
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
            "max_dev_mm": float(np.nanmax(np.abs(res_sorted[idx]))) if v.any() else float("inf"),
            "min_range_m": float(t_sorted[idx][v].min()) if v.any() else None,
        }
        r["side"] = side_of_angle(r["angle_deg"])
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
    for k in ("reason", "reason_kind", "reference", "t_ref_m", "n_ok", "dent_depth_mm", "fourier"):
        if k in res and res[k] is not None:
            d[k] = res[k]
    if "beam_class" in res:
        d["beam_class"] = res["beam_class"]
        d["residual_mm"] = res["residual_mm"]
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
        details=d,
    )


def calibrated(floor: SectorThresholds, diameters_mm, residuals_mm, n_frames: int, diameter_change: bool = True):
    """Thresholds fitted to a straight-pipe run: the nominal diameter is the median of the frames'
    diameters, and every threshold grows to ``noise_k`` robust sigmas (MAD) of the per-beam residuals
    where the noise is larger than its preset floor. Returns ``(config, sigma_mm)``."""
    import dataclasses

    res = np.concatenate([np.asarray(r)[np.isfinite(r)] for r in residuals_mm]) if len(residuals_mm) else np.zeros(0)
    sigma = 1.4826 * float(np.median(np.abs(res - np.median(res)))) if len(res) else 0.0
    k = floor.noise_k
    change = dict(diameter_change_mm=max(floor.diameter_change_mm, 4 * sigma / np.sqrt(max(1, len(res) / n_frames)))) if diameter_change else {}
    cfg = dataclasses.replace(
        floor,
        nominal_diameter_mm=float(np.median(diameters_mm)),
        tol_mm=max(floor.tol_mm, k * sigma),
        far_mm=max(floor.far_mm, 1.5 * k * sigma),
        near_mm=max(floor.near_mm, 1.5 * k * sigma),
        obstacle_mm=max(floor.obstacle_mm, 3 * k * sigma),
        **change,
    )
    return cfg, sigma
