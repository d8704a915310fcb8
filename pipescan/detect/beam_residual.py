"""``beam-residual``: ToF ring detector that uses the beam geometry.

For each beam the expected range in a straight pipe of the *current* diameter is
``t0 = (R - r0) / sin(alpha)``, with ``t0`` estimated robustly from the ranges themselves (see
:mod:`pipescan.detect.sectors`); the residual of each beam, as a radial wall displacement in mm,
is classified and grouped into angular runs at the full resolution of the beam count (not just
quadrants). The result gives:

- the diameter, ``2 (r0 + t0 sin(alpha))``, mm (which the study's System 2 could not give);
- the distance to the feature ahead of the ring, ``t cos(alpha)`` (for an opening, the look-ahead
  ``t0 cos(alpha)`` where the missing wall is; for an obstacle, its nearest hit);
- the side and angle of the feature around the pipe.

Status codes (range table column ``status``) map to beam classes through the preset's
``status_classes``: ``valid`` ranges are used; ``signal_fail``, ``out_of_range`` and ``wrap_around``
mean nothing came back from where the wall should be (an opening or a crack); ``below_min_range``
means something is closer than the sensor can measure (``short``: an obstacle); ``sigma_fail`` and
``merged_target`` carry no usable range (``ignore``). A ``valid`` row whose range equals the
no-return value in ``meta['no_return_value']`` (5.0 for the study's V-REP sensor) counts as a
missing return.

With ``pose_fit`` the beam hit points ``origin + t dir`` go to
:func:`pipescan.detect.sectors.fit_pipe_pose`: the residuals are measured against the fitted pipe
(a robot off the axis or tilted still reads straight) where that puts more beams on the wall, and
the robot's offset and tilt are reported (``Detection.axis_offset_mm`` / ``axis_tilt_deg``).
``detect(frame, axis=...)`` judges against an axis held from earlier frames. The fast straight path
(every beam within ``tol_mm`` of one range) reports the first-harmonic offset and no tilt.

``calibrate(frames)`` on a straight-pipe run sets the nominal diameter and widens the thresholds to
``noise_k`` times the measured residual scatter (never below the preset floors).

**Footprint model** (``footprint_model``, preset true; the wall's BRDF ``footprint_wall``, preset
``lambertian``, or the pipe's material name, e.g. ``polished_steel``): a wide beam reads the return-weighted mean
range of its footprint, not its central ray's (:mod:`pipescan.detect.footprint`: a VL53L4CD on a
centred 30/45 degree head reads about 1.6 mm short in a 100 mm bore), and that bias changes beam by
beam with the robot's offset and tilt. Each frame's ranges first lose the bias of a centred robot
(at the nominal bore, else the frame's median radius); once the pose is fitted, the bias at that
pose replaces it, pose and bias are iterated to a fixed point (at most ``FOOTPRINT_PASSES`` pose
refits), and the analysis runs once more on the corrected ranges.
The model needs the sensor's beam, which a frame gives in ``meta['preset_config']`` (a deployed
robot knows its sensor's datasheet); frames without it (the study's V-REP frames, synthetic
tables) and one-ray beams are read as before. Noise-free, on a Lambertian pipe, it leaves 0.01 deg
of the 0.17 deg tilt error that a 2 deg tilt and 5 mm offset gave without it; on rendered mill
scale and rust over 25 frames a case, the mean tilt error fell from up to 0.45 deg to within
0.1 deg (what is left is each frame's noise: ``tests/test_footprint.py``, ``docs/detectors.md``).
A glossy wall needs its own BRDF (``footprint_wall``: the user names the pipe's material; it is not
read from the frame): on polished steel, 20/60 degree cones, 25 frames averaged over 0.2 m at a
50 ms integration, the worst tilt error fell from 0.37 deg (Lambertian) to 0.15 deg, the worst
offset error from 0.21 to 0.12 mm (``benchmarks/accuracy_robustness.py --footprint-wall``).

**Range offset** (``range_offset_mm``, preset 0): every valid range is read as ``range - offset``.
A real ToF unit's range is biased by its optics and firmware, and in a pipe by its beam: a wide
cone on an oblique wall returns first from the footprint's near edge (a VL53L4CD, 18 degrees
full, in a 100 mm bore at 30 degrees tilt reads about 1.9 mm short, and whole millimetres). ST's
offset calibration measures it against a target at a known distance; here
``calibrate(frames, reference_diameter_mm=D)`` does the same in a reference pipe of known bore
(a jig): the offset is the median over the frames of the ring's mean range (10 % trimmed, every
valid beam: the 1 mm range quantum dithers away in the mean, not in the median beam) minus the
range a bore of ``D`` gives, ``(D / 2 - r0) / sin(tilt)``. One offset for the ring (the units are alike;
the median over the ring is insensitive to the robot's offset in the jig, to first order).

Per unit (``calibrate(..., per_unit=True)``). Each unit also has its own fixed bias (the presets'
part-to-part ``bias_sigma_m``, fixed per serial), which one ring offset leaves in: in the 100 mm jig
the VL53L4CD ring's per-beam mean errors scatter by 1.6-1.9 mm around the ring mean, against
0.4-0.7 mm of frame-to-frame noise. With ``per_unit`` the jig measures each unit's own offset (the
mean over the jig frames of its range minus the bore's), and ``range_offset_mm`` becomes a list, one
per active beam. That is what ST's per-device offset calibration does. It is the default on a head
with several cone angles (``per_unit=None``), where it is needed: a fixed pattern that differs
between the rings reads as a tilt (about 1 degree here), and the bias itself differs by cone (the
footprint on an oblique wall: 30 degree units read about 1.8 mm shorter than 45 degree ones).
Without a jig (``calibrate(frames)`` on a run's straight frames, as ``pipescan.evaluate`` does) a
multi-cone head is calibrated *relative*: each unit's offset is its mean range residual against the
cylinder fitted to each frame's hit points (so the robot's pose in those frames is fitted out, not
taken into the offsets), and the bore stays the ring's mean, biased as one offset leaves it.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError
from .base import Detector, validate_range_frame
from .sectors import (
    IGNORE,
    MISSING,
    SHORT,
    VALID,
    Basis,
    SectorThresholds,
    analyse,
    calibrated,
    fit_pipe_pose,
    to_detection,
)

_CLASS_CODE = {"valid": VALID, "missing": MISSING, "short": SHORT, "ignore": IGNORE}


# The footprint correction's fixed point: at most this many pose refits, stopping once the bias
# moves less than the tolerance (10 um: a fiftieth of the noise of one reading). Each pass leaves a
# quarter (noise-free 30/45 deg head) to nearly half (rendered 20/60 deg head) of the last one's
# error: on rust with 20/60 cones at 2 deg of tilt, the worst averaged tilt error was 0.20 deg after
# two passes, 0.16 after three and 0.15 after four.
FOOTPRINT_PASSES = 4
FOOTPRINT_TOL_M = 1e-5


@dataclass(frozen=True)
class BeamResidualConfig(SectorThresholds):
    status_classes: dict
    no_return_atol_m: float
    range_offset_mm: float | tuple = 0.0
    footprint_model: bool = True
    footprint_wall: str = "lambertian"

    def __post_init__(self):
        w = "detector 'beam-residual'"
        self.check_sector_fields(w)
        if not isinstance(self.footprint_model, (bool, np.bool_)):
            raise ConfigError(w, "footprint_model", self.footprint_model, "true or false")
        _check_footprint_wall(w, self.footprint_wall)
        for k, v in self.status_classes.items():
            if v not in _CLASS_CODE:
                raise ConfigError(w, f"status_classes.{k}", v, f"one of {sorted(_CLASS_CODE)}")
        for f in ("tol_mm", "far_mm", "near_mm", "obstacle_mm"):
            if not getattr(self, f) > 0:
                raise ConfigError(w, f, getattr(self, f), "a positive number of mm")
        offs = self.range_offset_mm if isinstance(self.range_offset_mm, (list, tuple)) else (self.range_offset_mm,)
        if not (offs and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) and abs(v) < 50 for v in offs)):
            raise ConfigError(w, "range_offset_mm", self.range_offset_mm,
                              "a finite range offset in mm, |offset| < 50, or a list of them (one per active beam)")
        if isinstance(self.range_offset_mm, list):
            object.__setattr__(self, "range_offset_mm", tuple(float(v) for v in self.range_offset_mm))


def _check_footprint_wall(w: str, wall) -> None:
    """``footprint_wall``: ``lambertian``, or a material (shipped name or ``*.yaml`` path) of a model
    the footprint can evaluate (:data:`pipescan.detect.footprint.WALL_MODELS`)."""
    from ..materials import list_materials, load_material
    from .footprint import WALL_MODELS

    if wall == "lambertian":
        return

    def allowed():
        names = [n for n in list_materials() if load_material(n).model in WALL_MODELS]
        return f"'lambertian' or a {'/'.join(WALL_MODELS)} material ({', '.join(names)}, or such a material's .yaml file)"

    if not isinstance(wall, str) or not wall:
        raise ConfigError(w, "footprint_wall", wall, allowed())
    try:
        m = load_material(wall)
    except (ConfigError, OSError, ValueError):
        raise ConfigError(w, "footprint_wall", wall, allowed()) from None
    if m.model not in WALL_MODELS:
        raise ConfigError(w, "footprint_wall", f"{wall} (model {m.model})", allowed())


class BeamResidualDetector(Detector):
    name = "beam-residual"
    Config = BeamResidualConfig

    def __init__(self, **params):
        super().__init__(**params)
        self._floor = self.config
        self._bases = {}

    def _frame(self, frame) -> dict:
        """The validated frame with the range offset taken out (and the no-return value moved with
        it, so that the no-return test is unchanged), and with ``footprint_model`` the footprint
        bias of a centred robot (:mod:`pipescan.detect.footprint`); the pose's own comes in
        :meth:`_analyse`, once the pose is fitted."""
        f = validate_range_frame(frame)
        off = self.config.range_offset_mm
        if isinstance(off, tuple):  # one per unit (per active beam)
            if len(off) != len(f["range_m"]):
                raise ConfigError("detector 'beam-residual'", "range_offset_mm", f"{len(off)} per-unit offsets",
                                  f"one per beam of the frame ({len(f['range_m'])}), as calibrated on this ring, or one number")
            off = np.asarray(off, float) * 1e-3
        else:
            off = off * 1e-3
        fp = self._footprint(frame, f)
        if fp is not None:
            R = self._radius_guess(f)
            if R is not None:
                b = fp.centred_bias_m(R)
                off = off + b
                f = dict(f, footprint=fp, footprint_bias_m=b)
        if np.any(off):
            f = dict(f, range_m=f["range_m"] - off, no_return=f["no_return"] - off)
        return f

    def _footprint(self, frame, f):
        """The frame's footprint model, or None (switched off, or the frame does not say its beam)."""
        if not self.config.footprint_model:
            return None
        from .footprint import model_for

        m = model_for(f["ring"], (getattr(frame, "meta", None) or {}).get("preset_config"), self.config.footprint_wall)
        return None if m is None or m.trivial else m

    def _radius_guess(self, f):
        """The bore's radius for the centred footprint: the nominal one, else the median radial
        distance of the valid beams (m); None without a valid beam."""
        if self.config.nominal_diameter_mm is not None:
            return self.config.nominal_diameter_mm / 2e3
        r = f["range_m"]
        ok = (f["status"] == "valid") & np.isfinite(r) & (r > 0) & ~(np.abs(r - f["no_return"]) <= self.config.no_return_atol_m)
        if not ok.any():
            return None
        ring = f["ring"]
        return float(np.median(ring.radius_m + r[ok] * np.broadcast_to(np.sin(ring.alpha), r.shape)[ok]))

    @staticmethod
    def _pose_corrected(f: dict, pose: dict) -> dict:
        """``f`` with the footprint bias of the fitted pose in place of the centred one."""
        fp = f.get("footprint")
        if fp is None or not pose.get("ok"):
            return f
        db = fp.bias_m(pose["point_m"], pose["direction"], pose["radius_m"]) - f["footprint_bias_m"]
        return dict(f, range_m=f["range_m"] - db, no_return=f["no_return"] - db, footprint_bias_m=f["footprint_bias_m"] + db)

    def codes(self, f: dict):
        """Per-beam input code (VALID, MISSING, SHORT, IGNORE) from status and the no-return value;
        None when every beam is valid (the fast path)."""
        status, r = f["status"], f["range_m"]
        nr = np.abs(r - f["no_return"]) <= self.config.no_return_atol_m
        is_valid = status == "valid"
        if is_valid.all() and self.config.status_classes.get("valid") == "valid":
            if not nr.any():
                if r.min() <= 0:
                    raise ConfigError("range frame", "table.range_m", f"{r[r <= 0][:4].tolist()} with status 'valid'", "positive ranges for valid beams")
                return None
            code = np.zeros(len(r), np.int8)
        else:
            code = np.full(len(r), -1, np.int8)
            for st, cls in self.config.status_classes.items():
                code[status == st] = _CLASS_CODE[cls]
            if (code < 0).any():
                bad = sorted(set(status[code < 0].tolist()))
                raise ConfigError("range frame", "table.status", bad, f"codes from {sorted(self.config.status_classes)}")
        code[(code == VALID) & nr] = MISSING
        bad = (code == VALID) & (r <= 0)
        if bad.any():
            raise ConfigError("range frame", "table.range_m", f"{r[bad][:4].tolist()} with status 'valid'", "positive ranges for valid beams")
        return code

    def _basis(self, phi):
        key = phi.tobytes()
        b = self._bases.get(key)
        if b is None:
            if len(self._bases) > 16:
                self._bases.clear()
            b = self._bases[key] = Basis(phi)
        return b

    @staticmethod
    def hit_points(f: dict, code) -> np.ndarray:
        """Each beam's wall point ``origin + t dir`` in the robot frame, (n, 3) m (NaN where the
        beam has no valid range)."""
        ring = f["ring"]
        t = f["range_m"] if code is None else np.where(code == VALID, f["range_m"], np.nan)
        return ring.origins() + t[:, None] * ring.directions()

    def _analyse(self, f: dict, code, axis=None) -> dict:
        ring = f["ring"]
        pts = self.hit_points(f, code) if self.config.pose_fit else None
        res = analyse(f["phi"], f["range_m"], code, ring.radius_m, ring.alpha, self.config, self.config.nominal_diameter_mm,
                      basis=self._basis(f["phi"]), points=pts, axis=axis)
        if pts is None or f.get("footprint") is None:
            return res
        # the footprint's bias at the fitted pose (it differs from the centred one beam by beam).
        # The bias read as a pose moves the first fit (a quarter of the way, at a 2 deg tilt), so
        # pose and correction are iterated to a fixed point, refitting only the pose (as analyse
        # fits it), and the analysis runs once more on the corrected ranges.
        pose = res.get("pose")
        if pose and pose.get("ok"):
            valid = np.ones(len(f["range_m"]), bool) if code is None else code == VALID
            multi = bool(ring.multi_cone)
            for _ in range(FOOTPRINT_PASSES):
                f2 = self._pose_corrected(f, pose)
                step = float(np.max(np.abs(f2["footprint_bias_m"] - f["footprint_bias_m"])))
                f = f2
                if step < FOOTPRINT_TOL_M:
                    break
                P = self.hit_points(f, code)
                nxt = fit_pipe_pose(P, valid & np.isfinite(P).all(1) if multi else valid, f["phi"], self.config, axis=axis,
                                    tilt_observable=multi and axis is None)
                if not nxt["ok"]:
                    break
                pose = nxt
            res = analyse(f["phi"], f["range_m"], code, ring.radius_m, ring.alpha, self.config, self.config.nominal_diameter_mm,
                          basis=self._basis(f["phi"]), points=self.hit_points(f, code), axis=axis)
        res["footprint_bias_mm"] = 1e3 * f["footprint_bias_m"]
        return res

    def analyse(self, frame) -> dict:
        f = self._frame(frame)
        return self._analyse(f, self.codes(f))

    def detect(self, frame, axis=None):
        """The :class:`Detection` of one range frame. ``axis``: a pipe axis held from earlier frames
        (:func:`pipescan.detect.sectors.held_axis`), judged against instead of a fit."""
        f = self._frame(frame)
        # the common straight frame: a quick test first (one cone: a two-station head always fits its tilt)
        if axis is None and not f["ring"].multi_cone and (f["status"] == "valid").all():
            straight = self._straight_one(f["range_m"], f["no_return"], f["ring"])
            if straight is not None:
                det = self._straight_detection(*straight, len(f["range_m"]), f["ring"], self._linear_offset(f["range_m"][None], f["phi"], f["ring"])[0])
                if self.verbose:
                    self.say(f"{det.label} sides={det.sides} D={det.diameter_mm} mm d={det.distance_m} m conf={det.confidence:.2f}")
                return det
        res = self._analyse(f, self.codes(f), axis)
        det = to_detection(res, method=self.name)
        self.say(f"{det.label} sides={det.sides} D={det.diameter_mm} mm d={det.distance_m} m conf={det.confidence:.2f}")
        return det

    def _straight_one(self, r, no_return, ring):
        """:meth:`_straight_test` for one frame, with as few numpy calls as it takes (each costs
        microseconds on 127 beams): (D_mm, t_ref) or None."""
        cfg = self.config
        lo, hi = float(r.min()), float(r.max())
        atol = cfg.no_return_atol_m
        if np.ndim(no_return):  # per-unit offsets moved each beam's no-return value
            if lo <= 0 or (np.abs(r - no_return) <= atol).any():
                return None
        elif lo <= 0 or (lo - atol <= no_return <= hi + atol and np.abs(r - no_return).min() <= atol):
            return None
        sa = math.sin(ring.alpha)
        tol_t = cfg.tol_mm * 1e-3 / sa
        med = float(np.median(r)) if len(r) % 2 == 0 else float(np.partition(r, len(r) // 2)[len(r) // 2])
        close = np.abs(r - med) <= tol_t
        n_close = int(np.count_nonzero(close))
        t_ref = float(np.dot(r, close)) / n_close if n_close else med
        if max(hi - t_ref, t_ref - lo) * sa * 1e3 > cfg.tol_mm:  # every beam within tol of t_ref
            return None
        if cfg.nominal_diameter_mm is not None:
            t_nom = (cfg.nominal_diameter_mm / 2e3 - ring.radius_m) / sa
            if int(np.count_nonzero(np.abs(r - t_nom) <= tol_t)) > n_close:
                return None
        return 2e3 * (ring.radius_m + t_ref * sa), t_ref

    def _straight_test(self, T, NR, allv, ring):
        """Which frames (rows of T, (K, n) ranges) are plainly straight: every beam valid, on the wall
        and within ``tol_mm`` of a common wall distance (sectors' rule 6). Returns (mask, D_mm, t_ref)."""
        cfg = self.config
        NR = NR if NR.ndim == 2 else NR[:, None]  # (K, n) with per-unit offsets, else one per frame
        allv = allv & ~(np.abs(T - NR) <= cfg.no_return_atol_m).any(1) & (T.min(1) > 0)
        sa = np.sin(ring.alpha)
        med = np.median(T, axis=1)
        tol_t = cfg.tol_mm * 1e-3 / sa
        close = np.abs(T - med[:, None]) <= tol_t
        t_ref = (T * close).sum(1) / np.maximum(close.sum(1), 1)
        res = (T - t_ref[:, None]) * (sa * 1e3)
        fast = allv & (np.abs(res) <= cfg.tol_mm).all(1)
        if cfg.nominal_diameter_mm is not None:
            t_nom = (cfg.nominal_diameter_mm / 2e3 - ring.radius_m) / sa
            fast &= ~((np.abs(T - t_nom) <= tol_t).sum(1) > close.sum(1))
        return fast, 2e3 * (ring.radius_m + t_ref * sa), t_ref

    def _linear_offset(self, T, phi, ring) -> np.ndarray:
        """(K, 2) robot offsets (left, up), mm, of K frames of ranges (K, n) from the first Fourier
        harmonic of the radial wall distances, ``rho = R - cy cos(phi) + cz sin(phi)`` (the bore's
        centre at ``(cy, cz)``): the pose of a plainly straight frame (every beam within ``tol_mm``
        of one range, so the robot is within about ``tol_mm`` of the axis; its tilt is not fitted)."""
        rho = (ring.radius_m + T * math.sin(ring.alpha)) * 1e3
        coef = rho @ self._basis(phi).pinv[1:3].T
        return np.stack([coef[:, 0], -coef[:, 1]], 1)

    def _straight_detection(self, D, t_ref, n, ring, offset=None):
        from .sectors import _no_runs

        r = {"label": "unknown", "confidence": 0.0, "diameter_mm": D, "distance_m": None, "side": None, "angle_deg": None,
             "sides": (), "runs": [], "n_valid": n, "t_ref_m": t_ref, "n_ok": n, "reference": "median",
             "linear_offset_mm": None if offset is None else (float(offset[0]), float(offset[1]))}
        cfg = self.config
        return to_detection(_no_runs(r, D, cfg.nominal_diameter_mm, cfg, 1.0, t_ref * np.cos(ring.alpha)), method=self.name)

    def detect_batch(self, frames) -> list:
        """Detections for many frames of one ring geometry, the straight test vectorized across
        frames; frames that are not plainly straight go through :meth:`detect`.

        Same results as ``[detect(f) for f in frames]``.
        """
        parsed = [self._frame(fr) for fr in frames]
        if not parsed:
            return []
        ring = parsed[0]["ring"]
        n = len(parsed[0]["range_m"])
        if ring.multi_cone or not all(p["ring"] is ring and len(p["range_m"]) == n for p in parsed):
            return [self.detect(fr) for fr in frames]
        T = np.stack([p["range_m"] for p in parsed])
        allv = np.array([bool((p["status"] == "valid").all()) for p in parsed])
        fast, D, t_ref = self._straight_test(T, np.array([p["no_return"] for p in parsed]), allv, ring)
        off = self._linear_offset(T, parsed[0]["phi"], ring) if fast.any() else None
        return [self._straight_detection(float(D[i]), float(t_ref[i]), n, ring, off[i]) if fast[i] else self.detect(fr)
                for i, fr in enumerate(frames)]

    def _relative_unit_offsets(self, frames, passes: int = 2) -> tuple:
        """Per-unit offsets (mm) from straight frames without a known bore: each unit's mean range
        residual against the cylinder fitted to each frame's hit points (module docstring)."""
        base = self._floor.range_offset_mm
        parsed = [validate_range_frame(fr) for fr in frames]
        n = len(parsed[0]["range_m"])
        if any(len(f["range_m"]) != n for f in parsed):
            raise ConfigError("beam-residual calibrate", "frames", sorted({len(f["range_m"]) for f in parsed}), "frames of one ring (one beam count)")
        off = np.full(n, float(base)) if not isinstance(base, tuple) else np.asarray(base, float)
        for _ in range(passes):
            self.config = dataclasses.replace(self._floor, range_offset_mm=tuple(float(v) for v in off))
            # the frames are straight pipe by contract: wide gates, so that a unit far off (what is
            # being calibrated) stays in the fit's data instead of failing its inlier guard
            fit_cfg = dataclasses.replace(self.config, pose_gate_mm=max(self.config.pose_gate_mm, 6.0),
                                          pose_init_gate_mm=max(self.config.pose_init_gate_mm, 12.0))
            E = []
            for fr in frames:
                f = self._frame(fr)
                code = self.codes(f)
                valid = np.ones(n, bool) if code is None else code == VALID
                pose = fit_pipe_pose(self.hit_points(f, code), valid, f["phi"], fit_cfg, tilt_observable=f["ring"].multi_cone)
                if pose["ok"] and f.get("footprint") is not None:
                    f = self._pose_corrected(f, pose)
                    pose = fit_pipe_pose(self.hit_points(f, code), valid, f["phi"], fit_cfg, tilt_observable=f["ring"].multi_cone)
                if pose["ok"]:
                    # a radial residual r along a beam tilted alpha is a range error r / sin(alpha)
                    # (every valid unit, inlier or not: a unit far off is what this corrects)
                    E.append(pose["residual_mm"] / np.sin(f["ring"].alpha))
            if not E:
                raise ConfigError("beam-residual calibrate", "frames", "no frame with a fitted pipe", "straight-pipe frames")
            with np.errstate(all="ignore"):  # (a unit valid in no frame: a column of NaN, no step)
                step = np.nanmean(np.asarray(E), axis=0)
            off = off + np.nan_to_num(step)
        self.config = self._floor
        return tuple(float(v) for v in off)

    def calibrate(self, frames, reference_diameter_mm: float | None = None, per_unit: bool | None = None) -> None:
        """Set the nominal diameter and the thresholds from frames of a straight pipe; with
        ``reference_diameter_mm`` (a pipe of known bore) first the range offset (module docstring):
        one for the ring, or with ``per_unit`` one per beam (None: per unit on a multi-cone head);
        per unit without a known bore, relative offsets (the units made to agree on one cylinder)."""
        frames = list(frames)
        if not frames:
            raise ConfigError("beam-residual calibrate", "frames", [], "at least one straight-pipe RangeFrame")
        offset = self._floor.range_offset_mm
        if per_unit not in (None, True, False):
            raise ConfigError("beam-residual calibrate", "per_unit", per_unit, "True, False or None (per unit on a multi-cone head)")
        unit = per_unit if per_unit is not None else validate_range_frame(frames[0])["ring"].multi_cone
        if reference_diameter_mm is None and unit:
            offset = self._relative_unit_offsets(frames)
        if reference_diameter_mm is not None:
            if not (isinstance(reference_diameter_mm, (int, float)) and 0 < reference_diameter_mm < 2000):
                raise ConfigError("beam-residual calibrate", "reference_diameter_mm", reference_diameter_mm, "a bore in mm, 0 < D < 2000")
            dt = []
            for fr in frames:
                f = validate_range_frame(fr)
                ring = f["ring"]
                ok = (f["status"] == "valid") & (np.abs(f["range_m"] - f["no_return"]) > self._floor.no_return_atol_m)
                fp = self._footprint(fr, f)
                if fp is not None:  # the jig's ranges less the centred footprint's bias, as detect takes it out
                    f = dict(f, range_m=f["range_m"] - fp.centred_bias_m(reference_diameter_mm / 2e3))
                if ok.sum() < max(4, len(ok) // 2):
                    raise ConfigError("beam-residual calibrate", "frames", f"{int(ok.sum())} valid beams", "straight-pipe frames with valid returns")
                if unit or ring.multi_cone:  # each beam's own expected range
                    exp = (reference_diameter_mm / 2e3 - ring.radius_m) / np.sin(ring.alpha)
                if unit:
                    # each unit's error: its range minus the bore's (NaN where not valid)
                    dt.append(np.where(ok, 1e3 * (f["range_m"] - exp), np.nan))
                    continue
                # a trimmed mean of every valid beam, not the median beam: the ranges come in whole
                # millimetres, and the noise across the ring dithers their mean below the quantum
                if ring.multi_cone:
                    r, t_exp = np.sort(f["range_m"][ok] - exp[ok]), 0.0
                else:
                    r = np.sort(f["range_m"][ok])
                    t_exp = (reference_diameter_mm / 2e3 - ring.radius_m) / math.sin(ring.alpha)
                k = len(r) // 10
                dt.append(1e3 * (float(r[k:len(r) - k].mean()) - t_exp))
            if np.ndim(dt[0]) == 1:
                if len({len(d) for d in dt}) != 1:
                    raise ConfigError("beam-residual calibrate", "frames", sorted({len(d) for d in dt}), "frames of one ring (one beam count)")
                E = np.asarray(dt)
                seen = np.isfinite(E).any(0)
                # the mean over the frames (the noise dithers the 1 mm quantum); a unit never valid
                # in the jig takes the ring's median offset
                with np.errstate(all="ignore"):
                    per = np.nanmean(np.where(seen, E, 0.0), axis=0)
                per[~seen] = float(np.median(per[seen]))
                offset = tuple(float(v) for v in per)
            else:
                offset = float(np.median(dt))
        self.config = dataclasses.replace(self._floor, range_offset_mm=offset)
        D, res = [], []
        for k, fr in enumerate(frames):
            r = self.analyse(fr)
            if r["diameter_mm"] is None or "residual_mm" not in r:
                # (a multi-cone frame where a cone saw no wall has a diameter but no residuals)
                raise ConfigError("beam-residual calibrate", "frames", f"frame {k} of {len(frames)}: {r.get('label')}, {r.get('reason')}",
                                  "straight-pipe frames with valid returns")
            D.append(r["diameter_mm"])
            res.append(r["residual_mm"])
        floor = dataclasses.replace(self._floor, range_offset_mm=offset)
        min_sigma, scale = 0.0, 1.0
        if isinstance(offset, tuple):
            # per-unit offsets fitted to these very frames take their residuals with them: the
            # scatter left is too small by sqrt((F - 1) / F), and where the noise is below the range
            # quantum (a diffuse wall, whole millimetres) frames of one pose repeat the same rounding,
            # which another pose does not: the floor is the quantum's uniform error, q sin(alpha) / sqrt(12)
            F = len(frames)
            scale = np.sqrt(F / (F - 1)) if F > 1 else 1.0
            q = ((frames[0].meta.get("preset_config") or {}).get("firmware") or {}).get("range_resolution_m") or 0.0
            alpha = validate_range_frame(frames[0])["ring"].alpha
            min_sigma = 1e3 * float(q) * float(np.max(np.sin(alpha))) / np.sqrt(12.0)
        self.config, sigma = calibrated(floor, D, res, len(frames), min_sigma_mm=min_sigma, sigma_scale=scale)
        if reference_diameter_mm is not None:
            # the jig's bore is known: it is the nominal, not the frames' median diameter, which
            # the floor thresholds measure from the beams at the median range alone, in whole
            # millimetres where the noise is below the range quantum (125 mm bore: 124.46 mm)
            self.config = dataclasses.replace(self.config, nominal_diameter_mm=float(reference_diameter_mm))
        self.calibration = {"sigma_mm": sigma, "diameter_mm": float(np.median(D)), "n_frames": len(frames),
                            "range_offset_mm": offset, "reference_diameter_mm": reference_diameter_mm}


from . import register

register("beam-residual")(BeamResidualDetector)
