"""The range a wide ToF beam reads on a pipe wall, against its central ray's: the footprint bias.

Why. A VL53L4CD's cone is 18 degrees wide. In a 100 mm bore at 30 degrees to the wall its
footprint spans tens of millimetres of range, and the firmware's peak is the return-weighted mean
of that spread, not the central ray's range. That bias (about -1.6 mm on a centred 30/45 degree
head) depends on the incidence. A tilted or decentred robot changes the incidence beam by beam
(one side of the ring more grazing, the other less), so the bias takes a first harmonic around
the ring that the per-unit calibration (taken centred in a jig) cannot remove. On a two-cone head
that harmonic differs between the cones and reads as a tilt: measured over 25 frames on mill
scale, 0.2-0.45 degrees of bias at 2 degrees of tilt or 5 mm of offset.

Model. The same beam as the simulator's (:mod:`pipescan.tof.beam`: the preset's sub-ray pattern
and weights, receiver baseline and field of view, from the frame's ``preset_config``), on a
cylinder (axis point ``c``, unit direction ``a``, radius ``R``, robot frame): each sub-ray ``k`` of
beam ``i`` meets the wall at ``x_ik = o_i + t_ik d_ik`` (the positive root of the ray-cylinder
quadratic, the robot being inside), and returns with the weight of the laser radar equation of
:mod:`pipescan.tof.returns` for a Lambertian wall (the robot does not know the wall's BRDF)::

    W_ik = w_k cos(theta_o) cos(theta_rx) / |x_ik - rx_i|^2      (0 outside the receiver's FoV)

The modelled reading is the weighted mean half path ``(t_ik + |x_ik - rx_i|) / 2``, divided by
the flat-target factor the firmware divides by (:func:`pipescan.tof.beam.flat_target_path_factor`).
The pulse (1.2 ns, 18 cm) is wider than the footprint's spread, so its peak sits at the weighted
mean to first order. The bias is that reading minus the central ray's range to the same cylinder.
Checked against the renders (``tests/test_footprint.py``): the change of a unit's mean error
between a centred and a tilted or decentred robot is predicted with a slope of 0.7-0.9 and a
correlation of 0.7-0.9; what is left is the 25-frame noise.

Multipath (the second bounce) and a glossy wall's BRDF are not modelled: they move the bias by a
near-constant that the calibration takes out.
"""

from __future__ import annotations

import math

import numpy as np

from ..ringhead import RingHead


def cylinder_range(o: np.ndarray, d: np.ndarray, c: np.ndarray, a: np.ndarray, R: float) -> np.ndarray:
    """Range along unit rays ``o + t d`` (..., 3) to the cylinder (point ``c``, unit axis ``a``,
    radius ``R``) from inside: the positive root; NaN where a ray runs parallel to the axis."""
    w = o - c
    dp = d - (d @ a)[..., None] * a
    wp = w - (w @ a)[..., None] * a
    A = np.einsum("...i,...i", dp, dp)
    B = 2.0 * np.einsum("...i,...i", dp, wp)
    C = np.einsum("...i,...i", wp, wp) - R * R
    with np.errstate(invalid="ignore", divide="ignore"):
        return (-B + np.sqrt(np.maximum(B * B - 4.0 * A * C, 0.0))) / (2.0 * A)


class FootprintModel:
    """The footprint bias of each beam of a ring head on a cylinder (module docstring).

    Parameters
    ----------
    ring : RingHead
    beam : pipescan.tof.presets.BeamConfig
        The sensor's beam (sub-ray pattern, FoV, receiver baseline), as the simulator uses it.
    flat_target_calibration : bool
        Whether the firmware divides its reading by the flat-target factor (the preset's
        ``firmware.flat_target_calibration``).
    """

    def __init__(self, ring: RingHead, beam, flat_target_calibration: bool = True):
        from ..tof.beam import beam_geometry, flat_target_path_factor

        g = beam_geometry(ring, beam)
        n, S = len(g["centre_o"]), g["sub_rays"]
        self.n = n
        self.o = g["centre_o"]
        self.d = g["centre_d"]
        self.dirs = g["dirs"].reshape(n, S, 3)
        self.w = g["weights"].reshape(n, S)
        self.rx = g["rx_pos"]
        self.cos_fov = math.cos(math.radians(beam.fov_half_deg)) - 1e-12
        self.flat = flat_target_path_factor(beam) if flat_target_calibration else 1.0
        self.trivial = S == 1  # one central ray: no footprint, no bias
        self._centred: dict = {}

    def bias_m(self, point, direction, radius_m: float) -> np.ndarray:
        """(n,) modelled reading minus central-ray range, m, on the cylinder through ``point`` (3,)
        along ``direction`` (3,) with ``radius_m`` (robot frame)."""
        if self.trivial:
            return np.zeros(self.n)
        c = np.asarray(point, float)
        a = np.asarray(direction, float)
        a = a / np.linalg.norm(a)
        R = float(radius_m)
        t = cylinder_range(self.o[:, None], self.dirs, c, a, R)  # (n, S)
        x = self.o[:, None] + t[..., None] * self.dirs
        v = self.rx[:, None] - x
        L2 = np.linalg.norm(v, axis=2)
        v /= L2[..., None]
        rel = x - c
        rel -= (rel @ a)[..., None] * a
        inward = -rel / R
        cos_o = np.clip(np.einsum("ijk,ijk->ij", inward, v), 0.0, None)
        cos_rx = -np.einsum("ijk,ik->ij", v, self.d)
        W = self.w * cos_o * np.where(cos_rx >= self.cos_fov, cos_rx, 0.0) / L2**2
        W = np.where(np.isfinite(t), W, 0.0)
        with np.errstate(invalid="ignore", divide="ignore"):
            reading = np.einsum("ij,ij->i", W, np.nan_to_num(t + L2)) / (2.0 * W.sum(1)) / self.flat
        central = cylinder_range(self.o, self.d, c, a, R)
        return np.nan_to_num(reading - central)

    def centred_bias_m(self, radius_m: float) -> np.ndarray:
        """The bias with the robot on the pipe's axis (what a jig sees), cached to 1 um of radius."""
        key = round(float(radius_m), 6)
        b = self._centred.get(key)
        if b is None:
            if len(self._centred) > 256:
                self._centred.clear()
            b = self._centred[key] = self.bias_m(np.zeros(3), np.array([1.0, 0.0, 0.0]), key)
            b.setflags(write=False)
        return b


_CACHE: dict = {}


def model_for(ring: RingHead, preset_config) -> FootprintModel | None:
    """The footprint model of a frame's ring and ToF preset (``meta['preset_config']``), cached;
    None where the frame does not say its beam (a study or synthetic frame: no footprint known)."""
    if not isinstance(preset_config, dict) or not isinstance(preset_config.get("beam"), dict):
        return None
    from ..tof.presets import BeamConfig

    import json

    flat = bool((preset_config.get("firmware") or {}).get("flat_target_calibration", True))
    key = (id(ring), flat, json.dumps(preset_config["beam"], sort_keys=True, default=str))
    hit = _CACHE.get(key)
    if hit is not None and hit[0] is ring:
        return hit[1]
    try:
        beam = BeamConfig(**preset_config["beam"])
    except (TypeError, ValueError):
        return None
    if len(_CACHE) > 32:
        _CACHE.clear()
    m = FootprintModel(ring, beam, flat)
    _CACHE[key] = (ring, m)
    return m
