"""The detector interface: the :class:`Detection` result, the :class:`Detector` base class,
preset loading and input validation shared by every detector.

A detector is a small object built from a frozen config dataclass whose values come from a preset
YAML file (``pipescan/presets/detect/<name>.yaml``) plus keyword overrides. ``detect(frame)`` is
a pure function of the frame and the config; ``calibrate(frames)`` returns nothing and replaces the
config with one fitted to a straight-pipe run (the study's procedure), so state is explicit.

Validation is strict: a frame that is empty, has the wrong dtype or shape, NaN ranges or missing
metadata raises :class:`ValueError` (mostly its subclass :class:`~pipescan.errors.ConfigError`)
naming what is wrong. A detector never turns bad input into a label.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import ConfigError, require
from ..frames import CameraFrame, RangeFrame
from ..labels import LABELS, SIDES
from ..ringhead import RingHead

PRESET_DIR = Path(__file__).resolve().parent.parent / "presets" / "detect"

# ToF status codes a RangeFrame's ``status`` column may hold (see the ToF presets).
from ..frames import STATUS_CODES  # noqa: E402  (one shared definition)

# The finite value that stands in for a non-finite no-return value (NaN, inf) inside detectors.
NO_RETURN_STAND_IN_M = -1.0

IMAGE_DTYPES = (np.uint8, np.uint16, np.float32, np.float64)


@dataclass
class Detection:
    """What a detector says about one frame.

    Parameters
    ----------
    label : str
        One of :data:`pipescan.labels.LABELS`; ``"unknown"`` is the study's "decision making required".
    confidence : float
        In [0, 1].
    diameter_mm : float or None
        Bore diameter, mm, where the method measures one.
    distance_m : float or None
        Distance ahead of the ring plane (robot ``x``) to the feature, metres, where known.
    side : str or None
        The main side of the feature (``left``, ``right``, ``up``, ``down``).
    angle_deg : float or None
        Angle around the pipe of the feature's centre (0 = right, 90 = up), degrees.
    sides : tuple of str
        For a ``t_junction``: every open side, e.g. ``("right",)``; else ``()`` or ``(side,)``.
    dent_depth_mm : float or None
        For a dent (``diameter_change`` with a local inward run): its depth, mm.
    crack_width_mm : float or None
        For a ``crack``: its extent around the wall, mm (to the ring's beam or dot spacing).
    axis_offset_mm : (float, float) or None
        The robot's offset from the pipe axis, (left, up) in mm across the pipe, as
        ``trajectory.offset_m`` moves it (pose-aware detectors: a cylinder fitted to the wall points).
    axis_tilt_deg : (float, float) or None
        The robot's tilt against the pipe axis, (yaw to the left, pitch nose down) in degrees, as
        ``trajectory.tilt_deg``. From one ring of beams it is only weakly observable (see
        :func:`pipescan.detect.sectors.fit_pipe_pose`): None where it was not fitted (the presets'
        default) or not significant; else ``details['tilt_sigma_deg']`` is its standard error. A
        head with two cone angles (``ring_head.tilt_deg: [30, 45]``) measures it on every frame.
    details : dict
        Method-specific debugging values (never needed to use the label).
    """

    label: str
    confidence: float = 0.0
    diameter_mm: float | None = None
    distance_m: float | None = None
    side: str | None = None
    angle_deg: float | None = None
    sides: tuple = ()
    dent_depth_mm: float | None = None
    crack_width_mm: float | None = None
    axis_offset_mm: tuple | None = None
    axis_tilt_deg: tuple | None = None
    details: dict = field(default_factory=dict)

    def __post_init__(self):
        if self.label not in LABELS:
            raise ConfigError("Detection", "label", self.label, f"one of {LABELS}")
        c = float(self.confidence)
        if not (math.isfinite(c) and 0.0 <= c <= 1.0):
            raise ConfigError("Detection", "confidence", self.confidence, "a number in [0, 1]")
        self.confidence = c
        for s in (self.side, *self.sides):
            if s is not None and s not in SIDES:
                raise ConfigError("Detection", "side", s, f"one of {SIDES}")
        self.sides = tuple(self.sides)


def unknown(reason: str, **details) -> Detection:
    """An ``unknown`` detection with the reason in ``details``."""
    return Detection("unknown", 0.0, details={"reason": reason, **details})


# --------------------------------------------------------------------------- presets


def load_preset(name: str) -> dict:
    """The parameters of preset ``name`` (``presets/detect/<name>.yaml``) as a dict."""
    path = PRESET_DIR / f"{name}.yaml"
    if not path.is_file():
        avail = sorted(p.stem for p in PRESET_DIR.glob("*.yaml"))
        raise ConfigError("detector presets", "preset", name, f"one of {avail}")
    from ..config import read_yaml

    data = read_yaml(path, "detector preset") or {}
    require(isinstance(data, dict), str(path), "<top level>", type(data).__name__, "a mapping of parameters")
    return data


def build_config(cls, preset: str, overrides: dict):
    """Build frozen config ``cls`` from preset ``preset`` with ``overrides`` on top.

    Unknown keys raise :class:`ConfigError` naming the key and the allowed ones; lists become tuples.
    """
    names = {f.name for f in dataclasses.fields(cls)}
    values = load_preset(preset) if preset else {}
    where = f"detector '{preset}'"
    for source in (values, overrides):
        for k in source:
            if k not in names:
                raise ConfigError(where, k, source[k], f"one of {sorted(names)}")
    values = {**values, **overrides}
    missing = names - set(values)
    if missing:
        raise ConfigError(where, min(missing), "<missing>", "a value in the preset or as a keyword")
    values = {k: (tuple(v) if isinstance(v, list) else v) for k, v in values.items()}
    return cls(**values)


class Detector:
    """Base class. Subclasses set ``name`` and ``Config`` and implement ``detect``."""

    name = "base"
    Config = None

    def __init__(self, verbose: bool = False, printer=print, **params):
        self.config = build_config(self.Config, self.preset_name(), params)
        self.verbose = bool(verbose)
        self._print = printer

    @classmethod
    def preset_name(cls) -> str:
        return cls.name

    def say(self, *parts) -> None:
        """Print a study-style message when verbose."""
        if self.verbose:
            self._print(*parts)

    def detect(self, frame) -> Detection:  # pragma: no cover - interface
        raise NotImplementedError

    def calibrate(self, frames) -> None:
        """Fit thresholds to frames of a straight pipe (default: nothing to fit)."""

    def __call__(self, frame) -> Detection:
        return self.detect(frame)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.config})"


# --------------------------------------------------------------------------- validation


def _meta_get(meta: dict, key: str, where: str):
    if key not in meta:
        raise ConfigError(where, f"meta.{key}", "<missing>", "the key present (see pipescan.frames)")
    return meta[key]


def _matrix(meta, key, shape, where) -> np.ndarray:
    v = _meta_get(meta, key, where)
    try:
        a = np.asarray(v, dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(where, f"meta.{key}", v, f"a numeric array of shape {shape}") from None
    require(a.shape == shape and np.all(np.isfinite(a)), where, f"meta.{key}", a.shape if a.shape != shape else "non-finite", f"a finite array of shape {shape}")
    return a


_RING_CACHE: dict = {}


def ring_from_meta(meta: dict, where: str) -> RingHead:
    """The :class:`RingHead` described by ``meta['ring_head']`` (cached by value)."""
    d = _meta_get(meta, "ring_head", where)
    if isinstance(d, RingHead):
        return d
    require(isinstance(d, dict), where, "meta.ring_head", type(d).__name__, "a dict from RingHead.as_dict()")
    key = tuple(sorted((k, tuple(v) if isinstance(v, list) else v) for k, v in d.items()))
    ring = _RING_CACHE.get(key)
    if ring is None:
        ring = RingHead.from_dict(d)
        if len(_RING_CACHE) > 64:
            _RING_CACHE.clear()
        _RING_CACHE[key] = ring
    return ring


def validate_camera_frame(frame, where: str = "camera frame") -> dict:
    """Check a :class:`CameraFrame` and return its parsed geometry.

    Returns
    -------
    dict with ``image`` (as given), ``K`` (3, 3), ``dist`` (k,) float, ``T`` (4, 4)
    ``T_robot_from_camera``, ``ring`` (:class:`RingHead`), ``width``, ``height``.
    """
    if not isinstance(frame, CameraFrame):
        raise ConfigError(where, "frame", type(frame).__name__, "a pipescan.frames.CameraFrame")
    img = frame.image
    if not isinstance(img, np.ndarray):
        raise ConfigError(where, "image", type(img).__name__, "a numpy array")
    if img.size == 0:
        raise ConfigError(where, "image", f"shape {img.shape}", "a non-empty (H, W) or (H, W, 3) array")
    if not (img.ndim == 2 or (img.ndim == 3 and img.shape[2] in (3, 4))):
        raise ConfigError(where, "image", f"shape {img.shape}", "(H, W) grey or (H, W, 3) RGB")
    if img.dtype.type not in IMAGE_DTYPES:
        raise ConfigError(where, "image.dtype", str(img.dtype), "uint8, uint16, float32 or float64")
    if img.dtype.kind == "f" and not np.isfinite(img).all():
        raise ConfigError(where, "image", "non-finite pixels", "finite pixel values")
    meta = frame.meta
    if not isinstance(meta, dict):
        raise ConfigError(where, "meta", type(meta).__name__, "a dict")
    K = _matrix(meta, "K", (3, 3), where)
    require(K[0, 0] > 0 and K[1, 1] > 0, where, "meta.K", K.tolist(), "positive focal lengths fx, fy")
    dist = np.asarray(_meta_get(meta, "dist", where), dtype=float).ravel()
    require(len(dist) in (4, 5, 8, 12, 14) and np.all(np.isfinite(dist)), where, "meta.dist", dist.tolist(), "4, 5, 8, 12 or 14 finite OpenCV distortion coefficients")
    T = _matrix(meta, "T_robot_from_camera", (4, 4), where)
    w = _meta_get(meta, "width", where)
    h = _meta_get(meta, "height", where)
    require(int(w) == img.shape[1] and int(h) == img.shape[0], where, "meta.width/height", (w, h), f"the image size (W, H) = {(img.shape[1], img.shape[0])}")
    ring = ring_from_meta(meta, where)
    return {"image": img, "K": K, "dist": dist, "T": T, "ring": ring, "width": int(w), "height": int(h)}


def validate_range_frame(frame, where: str = "range frame") -> dict:
    """Check a :class:`RangeFrame` and return its parsed columns.

    Returns
    -------
    dict with ``phi`` (n,) rad, ``range_m`` (n,), ``status`` (n,) str array, ``ring``
    (:class:`RingHead`), ``no_return`` (float), ``beam_id`` (n,).
    """
    if not isinstance(frame, RangeFrame):
        raise ConfigError(where, "frame", type(frame).__name__, "a pipescan.frames.RangeFrame")
    table, meta = frame.table, frame.meta
    if not isinstance(table, dict):
        raise ConfigError(where, "table", type(table).__name__, "a dict of (n,) arrays")
    if not isinstance(meta, dict):
        raise ConfigError(where, "meta", type(meta).__name__, "a dict")
    cols = {}
    for key in ("beam_id", "phi_deg", "range_m", "status"):
        if key not in table:
            raise ConfigError(where, f"table.{key}", "<missing>", "the column present (see pipescan.frames)")
        cols[key] = np.asarray(table[key])
    n = len(cols["beam_id"])
    if n == 0:
        raise ConfigError(where, "table", "0 rows", "at least one beam")
    for key, a in cols.items():
        require(a.ndim == 1 and len(a) == n, where, f"table.{key}", f"shape {a.shape}", f"a (n,) column with n = {n} like beam_id")
    rng = cols["range_m"]
    if rng.dtype.kind not in "fiu":
        raise ConfigError(where, "table.range_m", str(rng.dtype), "a numeric column")
    rng = rng.astype(float, copy=True)
    status = cols["status"]
    if status.dtype.kind not in "US":
        raise ConfigError(where, "table.status", str(status.dtype), f"string codes from {STATUS_CODES}")
    phi = cols["phi_deg"].astype(float, copy=False)
    require(np.isfinite(phi).all(), where, "table.phi_deg", "non-finite", "finite angles in degrees")
    no_return = float(_meta_get(meta, "no_return_value", where))
    bad = ~np.isfinite(rng)
    if not np.isfinite(no_return):
        # A preset whose no-return value is NaN or inf (the VL53L4CD reports a status, not a number):
        # such rows are fine when their status says there is no valid target; they get a finite
        # stand-in so that the detectors' comparisons work.
        # (JSON stores NaN and inf alike as null, so a loaded run may have either in place of the other.)
        ok = ~np.isfinite(rng) & (status != "valid")
        rng[ok] = NO_RETURN_STAND_IN_M
        bad &= ~ok
        no_return = NO_RETURN_STAND_IN_M
    if bad.any():
        idx = np.flatnonzero(bad)
        raise ConfigError(where, "table.range_m", f"non-finite at beams {idx[:8].tolist()}",
                          "finite ranges (or the preset's non-finite no-return value on rows whose status is not 'valid')")
    ring = ring_from_meta(meta, where)
    if ring.n != n:
        raise ConfigError(where, "table", f"{n} rows", f"{ring.n} rows, one per active emitter of meta.ring_head")
    return {
        "phi": np.deg2rad(phi),
        "phi_deg": phi,
        "range_m": rng,
        "status": status,
        "ring": ring,
        "no_return": no_return,
        "beam_id": cols["beam_id"],
    }


def status_classes(status: np.ndarray, mapping: dict, where: str) -> np.ndarray:
    """Map status strings to class names via ``mapping``; unknown codes raise ConfigError."""
    out = np.empty(len(status), dtype=object)
    seen = np.zeros(len(status), bool)
    for code, cls in mapping.items():
        m = status == code
        out[m] = cls
        seen |= m
    if not seen.all():
        bad = sorted(set(np.asarray(status)[~seen].tolist()))
        raise ConfigError(where, "table.status", bad, f"codes from {sorted(mapping)}")
    return out


def as_gray_float(img: np.ndarray, channel: str, where: str) -> np.ndarray:
    """One float32 channel of an image: ``red`` (RGB order), ``gray`` (BT.601) or ``max``."""
    if img.ndim == 2:
        g = img
    elif channel == "red":
        g = img[..., 0]
    elif channel == "gray":
        g = img[..., 0] * 0.299 + img[..., 1] * 0.587 + img[..., 2] * 0.114
    elif channel == "max":
        g = img[..., :3].max(axis=2)
    else:
        raise ConfigError(where, "channel", channel, "red, gray or max")
    return np.asarray(g, dtype=np.float32)
