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
:mod:`pipescan.tof.returns`::

    W_ik = w_k f_r(w_i, w_o) cos(theta_o) cos(theta_rx) / |x_ik - rx_i|^2      (0 outside the receiver's FoV)

with ``w_i`` back along the sub-ray (to the emitter), ``w_o`` to the receiver, ``theta_o`` between
the wall's inward normal and ``w_o``: the simulator's own weight (Mitsuba's ``bsdf.eval`` returns
``f_r cos(theta_o)``). The wall's BRDF is the detector's ``footprint_wall`` (a robot knows its
pipe's finish; it is not read from the frame): ``lambertian`` (the default: ``f_r`` constant) or
the name of a shipped material (:func:`pipescan.materials.load_material`), evaluated in numpy at
the preset's laser wavelength as the ToF scene compiles it (``mono`` mode, :class:`WallBRDF`): a
``diffuse`` material is Lambertian; a ``conductor_blend`` is ``(1 - w) f_GGX + w rho_d / pi``, the
rough conductor's ``F(w_i.h) D(h) G1(w_i) G1(w_o) / (4 cos theta_i cos theta_o)`` with the GGX
``D`` and separable Smith ``G1`` of Mitsuba's ``roughconductor`` and the full Fresnel term of
``n + ik`` (:func:`pipescan.materials.fresnel_conductor`), as Mitsuba's ``blendbsdf`` mixes them.
On polished steel (GGX alpha 0.05, 1 % diffuse) the lobe's tail outweighs the diffuse part at the
61-79 degree incidences of beams 20 degrees off the axis (``tilt_deg`` 20, 100 mm bore) and
weights the footprint toward its least oblique edge: noise-free, a Lambertian model is off there
by 2.5 mm and by 0.5-0.6 mm sd around the ring at 2 degrees of tilt (the 60 degree cone: 0.5 mm,
0.03-0.08 mm sd), against 0.003-0.013 mm rms with ``footprint_wall: polished_steel``.

With ``footprint_wall: lambertian`` the modelled reading is the weighted mean half path
``(t_ik + |x_ik - rx_i|) / 2``, divided by the flat-target factor the firmware divides by
(:func:`pipescan.tof.beam.flat_target_path_factor`): the pulse (1.2 ns, 18 cm) is wider than the
footprint's spread, so its peak sits at the weighted mean to first order. With a material the
reading is the firmware's own, to second order too (:class:`HistogramPeak`): the noise-free
histogram of the weighted half paths (the Gaussian pulse integrated over each bin), its matched
filter and the peak's log-parabola interpolation, as :mod:`pipescan.tof.firmware` reads it. That
matters on a glossy wall, whose weights fall steeply across the footprint: on polished steel the
grazing (70 degree) cone's weighted mean sits 0.4-0.5 mm from the peak, 0.1-0.25 mm of it
pose-dependent. The bias is that reading minus the central ray's range to the same cylinder.
Checked against the renders (``tests/test_footprint.py``): the change of a unit's mean error
between a centred and a tilted or decentred robot is predicted with a slope of 0.7-0.9 and a
correlation of 0.7-0.9; what is left is the 25-frame noise.

Multipath (the second bounce) is not modelled: it moves the bias by a near-constant that the
calibration takes out. Nor is a ``plastic`` material's BRDF (refused as ``footprint_wall``).
"""

from __future__ import annotations

import math

import numpy as np

from ..ringhead import RingHead

WALL_MODELS = ("diffuse", "conductor_blend")  # material models footprint_wall can evaluate


class WallBRDF:
    """A material's BRDF at one wavelength, as the ToF scene compiles it (``mono`` mode), in numpy:
    :meth:`fcos` is Mitsuba's ``bsdf.eval``, ``f_r(w_i, w_o) cos(theta_o)`` (module docstring).

    Parameters
    ----------
    material : pipescan.materials.Material
        ``diffuse`` or ``conductor_blend`` (:data:`WALL_MODELS`).
    wavelength_nm : float
        The ToF laser's wavelength (the preset's ``optics.wavelength_m``).
    """

    def __init__(self, material, wavelength_nm: float):
        p = material.parameters
        self.name = material.name
        self.model = material.model
        if material.model == "diffuse":
            self.rho_d, self.w_d = float(p["reflectance"].at(wavelength_nm)), 1.0
            self.alpha = self.eta = None
        elif material.model == "conductor_blend":
            self.w_d = float(p["diffuse_weight"].value)
            self.rho_d = float(p["diffuse_reflectance"].at(wavelength_nm))
            self.alpha = float(p["alpha"].value)
            self.eta = complex(float(p["eta"].at(wavelength_nm)), float(p["k"].at(wavelength_nm)))
        else:
            raise ValueError(f"material {material.name}: model {material.model!r}, not one of {WALL_MODELS}")

    def fcos(self, n: np.ndarray, wi: np.ndarray, wo: np.ndarray) -> np.ndarray:
        """``f_r cos(theta_o)`` for unit normals ``n``, incident ``wi`` (toward the light) and
        outgoing ``wo`` (toward the receiver), (..., 3) each; 0 below the surface."""
        ci = np.einsum("...k,...k", n, wi)
        co = np.einsum("...k,...k", n, wo)
        up = (ci > 0) & (co > 0)
        co_ = np.where(up, co, 0.0)
        out = self.w_d * self.rho_d / math.pi * co_
        if self.alpha is not None:
            a2 = self.alpha**2
            h = wi + wo
            h = h / np.linalg.norm(h, axis=-1)[..., None]
            ch = np.clip(np.einsum("...k,...k", n, h), 1e-9, 1.0)
            t2 = (1.0 - ch * ch) / (ch * ch)
            D = a2 / (math.pi * ch**4 * (a2 + t2) ** 2)

            def g1(v, c):  # Smith G1 of GGX, 0 where the microfacet faces away from v
                c = np.clip(c, 1e-9, 1.0)
                tan2 = (1.0 - c * c) / (c * c)
                ok = np.einsum("...k,...k", v, h) * c > 0
                return np.where(ok, 2.0 / (1.0 + np.sqrt(1.0 + a2 * tan2)), 0.0)

            hi = np.clip(np.einsum("...k,...k", wi, h), 0.0, 1.0)
            # unpolarised Fresnel reflectance of n + ik (pipescan.materials.fresnel_conductor)
            ct = np.sqrt(1.0 - (1.0 - hi**2) / self.eta**2 + 0j)
            rs = (hi - self.eta * ct) / (hi + self.eta * ct)
            rp = (self.eta * hi - ct) / (self.eta * hi + ct)
            F = 0.5 * (np.abs(rs) ** 2 + np.abs(rp) ** 2)
            spec = F * D * g1(wi, ci) * g1(wo, co) / (4.0 * np.where(up, ci, 1.0))
            out = out + (1.0 - self.w_d) * np.where(up, spec, 0.0)
        return out


class HistogramPeak:
    """The firmware's noise-free peak of a beam's histogram (:mod:`pipescan.tof.firmware`): returns
    at half paths ``r`` with weights ``W`` deposited as the Gaussian pulse integrated over each bin,
    the matched filter (a Gaussian of the pulse's sigma), the highest bin and its ``gaussian``
    (log-parabola) or ``parabolic`` sub-bin offset. Only the ``2 HALF + 1`` bins around each beam's
    weighted mean are built (the pulse's tails beyond them are below 1e-9)."""

    HALF = 7

    def __init__(self, start_m: float, bin_m: float, pulse_sigma_m: float, interpolation: str = "gaussian"):
        from ..tof.firmware import _matched_kernel

        self.start_m, self.bin_m = float(start_m), float(bin_m)
        self.sigma_bins = float(pulse_sigma_m) / self.bin_m
        self.kernel = _matched_kernel(max(self.sigma_bins, 0.3))
        self.interpolation = interpolation

    def __call__(self, W: np.ndarray, r: np.ndarray) -> np.ndarray:
        """(n,) peak range (m, before the flat-target factor) of weights ``W`` at half paths ``r`` (n, S)."""
        from scipy.ndimage import correlate1d
        from scipy.special import erf

        H_ = self.HALF
        u = (r - self.start_m) / self.bin_m
        with np.errstate(invalid="ignore", divide="ignore"):
            mean = np.einsum("ij,ij->i", W, u) / W.sum(1)
        m = np.floor(np.nan_to_num(mean)).astype(int)  # the bin of the weighted mean
        edges = m[:, None] + np.arange(-H_, H_ + 2)[None, :]  # (n, 2H+2) bin edges, bin units
        E = 0.5 * erf((edges[:, None, :] - u[..., None]) / (math.sqrt(2.0) * self.sigma_bins))
        hist = np.einsum("ij,ijk->ik", W, np.diff(E, axis=2))  # bins m-H .. m+H
        y = correlate1d(hist, self.kernel, axis=1, mode="constant")
        lo = len(self.kernel) // 2 + 1  # search where the filter saw whole bins
        k = lo + np.argmax(y[:, lo:-lo], axis=1)
        rows = np.arange(len(k))
        ym, y0, yp = y[rows, k - 1], y[rows, k], y[rows, k + 1]
        if self.interpolation == "gaussian":
            tiny = np.maximum(y0, 1e-300) * 1e-6
            ym, y0, yp = (np.log(np.maximum(v, tiny)) for v in (ym, y0, yp))
        if self.interpolation in ("gaussian", "parabolic"):
            den = ym - 2 * y0 + yp
            delta = np.where(den < 0, 0.5 * (ym - yp) / np.where(den < 0, den, -1.0), 0.0)
        else:
            delta = np.zeros(len(k))
        i = m - H_ + k
        return self.start_m + (i + np.clip(delta, -1.0, 1.0) + 0.5) * self.bin_m


def wall_brdf(name: str, wavelength_nm: float) -> WallBRDF | None:
    """The :class:`WallBRDF` of a ``footprint_wall`` value: None for ``lambertian``."""
    if name == "lambertian":
        return None
    from ..materials import load_material

    return WallBRDF(load_material(name), wavelength_nm)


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
    wall : WallBRDF or None
        The wall's BRDF (:func:`wall_brdf`); None: Lambertian.
    peak : HistogramPeak or None
        Read the footprint as the firmware's histogram peak; None: its weighted mean.
    """

    def __init__(self, ring: RingHead, beam, flat_target_calibration: bool = True, wall: WallBRDF | None = None,
                 peak: HistogramPeak | None = None):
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
        self.wall = wall
        self.peak = peak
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
        if self.wall is None:  # Lambertian: f_r constant
            cos_o = np.clip(np.einsum("ijk,ijk->ij", inward, v), 0.0, None)
        else:
            cos_o = self.wall.fcos(inward, -self.dirs, v)
        cos_rx = -np.einsum("ijk,ik->ij", v, self.d)
        W = self.w * cos_o * np.where(cos_rx >= self.cos_fov, cos_rx, 0.0) / L2**2
        W = np.where(np.isfinite(t), W, 0.0)
        if self.peak is not None:
            reading = self.peak(W, 0.5 * np.nan_to_num(t + L2)) / self.flat
        else:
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


def _histogram_peak(preset_config: dict) -> HistogramPeak | None:
    """The firmware's peak read-out of a histogram preset (None for the ``exact`` model, which has
    no histogram: there the weighted mean stands)."""
    from ..tof.presets import SPEED_OF_LIGHT, FirmwareConfig, OpticsConfig, WaveformConfig

    if preset_config.get("model", "waveform") == "exact":
        return None
    try:
        wf = WaveformConfig(**(preset_config.get("waveform") or {}))
        op = OpticsConfig(**(preset_config.get("optics") or {}))
        fw = FirmwareConfig(**(preset_config.get("firmware") or {}))
    except (TypeError, ValueError):
        return None
    sigma_m = SPEED_OF_LIGHT * op.pulse_fwhm_s / (2.0 * math.sqrt(2.0 * math.log(2.0))) / 2.0
    return HistogramPeak(wf.start_m, wf.bin_m, sigma_m, fw.interpolation)


def model_for(ring: RingHead, preset_config, wall: str = "lambertian") -> FootprintModel | None:
    """The footprint model of a frame's ring and ToF preset (``meta['preset_config']``) on a wall
    of BRDF ``wall`` (``lambertian`` or a material name: :func:`wall_brdf`, at the preset's
    ``optics.wavelength_m``), cached; None where the frame does not say its beam (a study or
    synthetic frame: no footprint known)."""
    if not isinstance(preset_config, dict) or not isinstance(preset_config.get("beam"), dict):
        return None
    from ..tof.presets import BeamConfig

    import json

    flat = bool((preset_config.get("firmware") or {}).get("flat_target_calibration", True))
    wl_nm = 1e9 * float((preset_config.get("optics") or {}).get("wavelength_m", 940e-9))
    key = (id(ring), flat, json.dumps(preset_config["beam"], sort_keys=True, default=str), wall, wl_nm if wall != "lambertian" else None)
    hit = _CACHE.get(key)
    if hit is not None and hit[0] is ring:
        return hit[1]
    try:
        beam = BeamConfig(**preset_config["beam"])
    except (TypeError, ValueError):
        return None
    if len(_CACHE) > 32:
        _CACHE.clear()
    try:
        brdf = wall_brdf(wall, wl_nm)
    except ValueError as e:  # a spectrum not tabulated at the sensor's wavelength
        from ..errors import ConfigError

        raise ConfigError("detector 'beam-residual'", "footprint_wall", f"{wall} at {wl_nm:g} nm ({e})",
                          "a material tabulated at the ToF preset's wavelength, or 'lambertian'") from None
    m = FootprintModel(ring, beam, flat, brdf, None if wall == "lambertian" else _histogram_peak(preset_config))
    _CACHE[key] = (ring, m)
    return m
