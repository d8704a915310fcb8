"""Camera sensor model after EMVA 1288: scene radiance to digital numbers.

The chain follows the simulator of the reference implementation ``emva1288`` (PyPI,
``emva1288.camera.camera.Camera.grab``), with the readout order made explicit:

1. **Radiance to photons** (mean, per pixel, EMVA 1288 Release 4.0, sec. 2 and the equation
   for the mean number of photons ``mu_p = A E t_exp / (h nu)``)::

       E    = tau * pi * L / (4 N^2)          # W m^-2, image side, on axis
       mu_p = E * A_pix * t_exp * lambda / (h c)

   ``L`` radiance in W m^-2 sr^-1 (monochromatic at ``lambda``), ``N`` the f-number, ``tau``
   the lens transmittance, ``A_pix = pixel_pitch_m**2`` (fill factor folded into the QE).
   ``pi L / (4 N^2)`` is the paraxial camera equation for an object far away; EMVA 1288 writes
   the exact on-axis form for a circular aperture as ``pi L / (1 + 4 N^2)``, which is
   ``4 N^2 / (1 + 4 N^2)`` times the value used here (6 % lower at f/2, 1.5 % at f/4).
   The off-axis ``cos^4`` fall-off is *not* applied here: the renderer's radiance image
   already carries the scene, and the lens vignetting belongs to the camera-optics model.
2. **Photons to charge**: ``Poisson(QE * PRNU * mu_p)``, PRNU a per-pixel gain map
   ``1 + prnu_frac * N(0, 1)`` (clipped at 0).
3. **Dark charge**: ``Poisson(I_d(T) * t_exp)`` with
   ``I_d(T) = dark_current_e_per_s * 2 ** ((T - dark_ref_temp_c) / dark_doubling_c)``.
4. **Full well**: the charge is clipped to ``[0, full_well_e]``.
5. **Readout**: Gaussian read noise ``sigma_r(g)`` plus a DSNU offset map ``dsnu_e * N(0, 1)``
   (both in e-, input referred; they are added after the well clip, so a dark frame is
   symmetric about the black level as in a real sensor). With analog gain ``g`` the
   input-referred read noise is ``sigma_r(g)^2 = floor^2 + (read_noise_e^2 - floor^2) / g^2``
   (the post-amplifier part shrinks with gain; ``read_noise_floor_e`` is the pre-amplifier part).
6. **Gain and quantisation**: ``DN = clip(round(K g e + black_level_dn), 0, 2^bits - 1)``,
   ``K = gain_dn_per_e`` at analog gain 1. Rounding adds the uniform quantisation noise of
   variance 1/12 DN^2 (EMVA 1288 sigma_q^2).

The fixed pattern (PRNU and DSNU maps) is drawn from ``fpn_seed`` (the camera's serial) and the
sensor shape only, never from the per-frame ``rng``, so it is identical in every frame of one
camera. Optional Bayer mosaic (RGGB, BGGR, GRBG, GBRG) with OpenCV demosaicing.

Auto exposure (``camera.exposure_s: auto``, :mod:`pipescan.render`) meters with the same chain:
:func:`mean_electrons` is what :func:`simulate` draws from, :func:`electron_rate` is it at 1 s
(e-/s per sensor pixel), :func:`saturation_electrons` the lesser of the full well and the ADC's
largest DN, and :func:`auto_exposure` picks ``t = target * saturation / peak`` (clamped), the peak
being a laser dot of a given rank among the brightest, or the brightest pixel, after
:func:`firefly_guard` (its docstring says why).

Units are SI unless a field name says otherwise; ``_e`` means electrons, ``_dn`` digital numbers.
See ``docs/sensor.md``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pipescan.errors import ConfigError, require
from pipescan.paths import PRESETS_DIR
from pipescan.rng import child_rng

H_PLANCK = 6.62607015e-34  # J s, exact (SI 2019)
C_LIGHT = 299792458.0  # m / s, exact

BAYER_PATTERNS = ("RGGB", "BGGR", "GRBG", "GBRG")
DEMOSAIC_METHODS = ("bilinear", "ea", "vng")
CAMERA_PRESETS_DIR = PRESETS_DIR / "camera"
_PRESET_META_KEYS = ("description", "sources")
# OpenCV names a Bayer code after the second row's 2nd and 3rd pixels: RGGB is "BayerBG".
_CV2_BAYER = {"RGGB": "BG", "BGGR": "RG", "GRBG": "GB", "GBRG": "GR"}
_CV2_SUFFIX = {"bilinear": "", "ea": "_EA", "vng": "_VNG"}
_CHANNEL = {"R": 0, "G": 1, "B": 2}


@dataclass(frozen=True)
class SensorConfig:
    """An EMVA 1288 sensor: every figure a preset file can set.

    Parameters
    ----------
    name : str
        Preset name, recorded in frame metadata.
    pixel_pitch_m : float
        Pixel pitch (m); the pixel area is its square.
    exposure_s : float
        Exposure time (s), >= 0 (0 gives a bias frame).
    full_well_e : float
        Charge capacity (e-).
    read_noise_e : float
        Temporal read noise at analog gain 1, input referred (e- rms).
    read_noise_floor_e : float or None
        Input-referred read noise as analog gain goes to infinity (e- rms); None: read noise
        does not depend on gain.
    gain_dn_per_e : float
        System gain K at analog gain 1 (DN / e-).
    analog_gain : float
        Analog gain multiplier; the total gain is ``gain_dn_per_e * analog_gain``.
    bit_depth : int
        ADC bits, 8 to 16.
    black_level_dn : int
        Offset added before clipping (DN).
    dark_current_e_per_s, dark_ref_temp_c, dark_doubling_c, temperature_c : float
        Dark current at the reference temperature (e-/s), that temperature (degC), the
        doubling interval (degC) and the sensor temperature (degC).
    prnu_frac : float
        Photo-response non-uniformity, std of the per-pixel gain map (fraction).
    dsnu_e : float
        Dark-signal non-uniformity, std of the per-pixel offset map (e-).
    qe : tuple of float
        Quantum efficiency at the wavelength, one value (all channels) or three (R, G, B).
    bayer : str or None
        Colour filter array pattern (``"RGGB"`` ...); needs three QE values.
    demosaic : str
        ``"bilinear"``, ``"ea"`` (edge aware) or ``"vng"`` (8 bit only); OpenCV methods.
    lens_transmittance : float
        Lens transmittance tau in (0, 1].
    shot_noise : bool
        Draw photon and dark charge as Poisson (False: use the means; for an ideal sensor).
    quantize : bool
        Round to integer DN (False: ``dn`` is float, clipped to the ADC range).
    fpn_seed : int
        The camera's fixed-pattern seed (its serial number).
    """

    name: str = "custom"
    pixel_pitch_m: float = 2.0e-6
    exposure_s: float = 0.033
    full_well_e: float = 8000.0
    read_noise_e: float = 3.0
    read_noise_floor_e: float | None = None
    gain_dn_per_e: float = 0.5
    analog_gain: float = 1.0
    bit_depth: int = 12
    black_level_dn: int = 0
    dark_current_e_per_s: float = 0.0
    dark_ref_temp_c: float = 25.0
    dark_doubling_c: float = 7.0
    temperature_c: float = 25.0
    prnu_frac: float = 0.0
    dsnu_e: float = 0.0
    qe: tuple = (0.5,)
    bayer: str | None = None
    demosaic: str = "bilinear"
    lens_transmittance: float = 1.0
    shot_noise: bool = True
    quantize: bool = True
    fpn_seed: int = 0

    def __post_init__(self):
        where = f"camera sensor '{self.name}'"
        floats = ("pixel_pitch_m", "exposure_s", "full_well_e", "read_noise_e", "gain_dn_per_e",
                  "analog_gain", "dark_current_e_per_s", "dark_ref_temp_c", "dark_doubling_c",
                  "temperature_c", "prnu_frac", "dsnu_e", "lens_transmittance")
        for f in floats + (("read_noise_floor_e",) if self.read_noise_floor_e is not None else ()):
            v = getattr(self, f)
            try:
                ok = not isinstance(v, bool) and np.isfinite(float(v))
            except (TypeError, ValueError):
                ok = False
            require(ok, where, f, v, "a finite number")
            object.__setattr__(self, f, float(v))
        for f in ("bit_depth", "black_level_dn", "fpn_seed"):
            v = getattr(self, f)
            require(isinstance(v, (int, np.integer)) and not isinstance(v, bool), where, f, v,
                    "an integer")
            object.__setattr__(self, f, int(v))
        for f in ("shot_noise", "quantize"):
            require(isinstance(getattr(self, f), bool), where, f, getattr(self, f), "true or false")
        s = self
        require(0 < s.pixel_pitch_m <= 1e-4, where, "pixel_pitch_m", s.pixel_pitch_m,
                "0 < pitch <= 1e-4 m (metres, not micrometres)")
        require(0 <= s.exposure_s <= 3600, where, "exposure_s", s.exposure_s, "0 <= t <= 3600 s")
        require(s.full_well_e > 0, where, "full_well_e", s.full_well_e, "> 0 e-")
        require(s.read_noise_e >= 0, where, "read_noise_e", s.read_noise_e, ">= 0 e-")
        if s.read_noise_floor_e is not None:
            require(0 <= s.read_noise_floor_e <= s.read_noise_e, where, "read_noise_floor_e",
                    s.read_noise_floor_e, f"None or 0 <= floor <= read_noise_e ({s.read_noise_e})")
        require(s.gain_dn_per_e > 0, where, "gain_dn_per_e", s.gain_dn_per_e, "> 0 DN/e-")
        require(0 < s.analog_gain <= 1000, where, "analog_gain", s.analog_gain, "0 < g <= 1000")
        require(8 <= s.bit_depth <= 16, where, "bit_depth", s.bit_depth, "8 to 16")
        require(0 <= s.black_level_dn < 2**s.bit_depth - 1, where, "black_level_dn",
                s.black_level_dn, f"0 <= black < {2**s.bit_depth - 1} (2^bit_depth - 1)")
        require(s.dark_current_e_per_s >= 0, where, "dark_current_e_per_s",
                s.dark_current_e_per_s, ">= 0 e-/s")
        require(s.dark_doubling_c > 0, where, "dark_doubling_c", s.dark_doubling_c, "> 0 degC")
        for f in ("temperature_c", "dark_ref_temp_c"):
            require(-100 <= getattr(s, f) <= 150, where, f, getattr(s, f), "-100 to 150 degC")
        require(0 <= s.prnu_frac <= 0.5, where, "prnu_frac", s.prnu_frac, "0 to 0.5")
        require(s.dsnu_e >= 0, where, "dsnu_e", s.dsnu_e, ">= 0 e-")
        require(0 < s.lens_transmittance <= 1, where, "lens_transmittance",
                s.lens_transmittance, "0 < tau <= 1")
        require(s.fpn_seed >= 0, where, "fpn_seed", s.fpn_seed, ">= 0")
        qe = s.qe
        try:
            qe = tuple(float(q) for q in (qe if np.ndim(qe) else (qe,)))
        except (TypeError, ValueError):
            raise ConfigError(where, "qe", s.qe, "one or three numbers in [0, 1]") from None
        require(len(qe) in (1, 3) and all(0 <= q <= 1 for q in qe), where, "qe", s.qe,
                "one or three numbers (R, G, B) in [0, 1]")
        object.__setattr__(self, "qe", qe)
        if s.bayer is not None:
            require(s.bayer in BAYER_PATTERNS, where, "bayer", s.bayer,
                    f"None or one of {', '.join(BAYER_PATTERNS)}")
            require(len(qe) == 3, where, "qe", s.qe, "three values (R, G, B) with a Bayer mosaic")
            require(s.quantize, where, "quantize", s.quantize, "true with a Bayer mosaic")
        require(s.demosaic in DEMOSAIC_METHODS, where, "demosaic", s.demosaic,
                ", ".join(DEMOSAIC_METHODS))
        if s.bayer is not None and s.demosaic == "vng":
            require(s.bit_depth == 8, where, "demosaic", s.demosaic, "bilinear or ea above 8 bit")

    @property
    def max_dn(self) -> int:
        """The largest digital number, ``2**bit_depth - 1``."""
        return 2**self.bit_depth - 1

    @property
    def total_gain_dn_per_e(self) -> float:
        """System gain at the set analog gain, ``gain_dn_per_e * analog_gain`` (DN / e-)."""
        return self.gain_dn_per_e * self.analog_gain

    def as_dict(self) -> dict:
        """Every field, for frame metadata."""
        return dataclasses.asdict(self)


def available_sensor_presets() -> tuple[str, ...]:
    """Names of the preset files shipped in ``pipescan/presets/camera``."""
    return tuple(sorted(p.stem for p in CAMERA_PRESETS_DIR.glob("*.yaml")))


def load_sensor_preset(name_or_path, **overrides) -> SensorConfig:
    """Load a sensor preset by name (``"imx477"``) or by path to a YAML file.

    The file holds :class:`SensorConfig` fields plus optional ``description`` and ``sources``
    (a mapping from field to citation). ``overrides`` replace fields after loading.

    Raises
    ------
    ConfigError
        Unknown preset (lists the available ones), unknown key, or an invalid value.
    """

    text = str(name_or_path)
    path = Path(text)
    if not (path.suffix in (".yaml", ".yml") or path.exists()):
        path = CAMERA_PRESETS_DIR / f"{text}.yaml"
        require(path.is_file(), "camera preset", "name", text,
                f"one of {', '.join(available_sensor_presets())} or a path to a YAML file")
    require(path.is_file(), "camera preset", "path", text, "an existing YAML file")
    from ..config import read_yaml

    data = read_yaml(path, "camera preset") or {}  # 1e-3 is a number; errors name the file only
    require(isinstance(data, dict), str(path), "<file>", type(data).__name__, "a mapping")
    fields = [f.name for f in dataclasses.fields(SensorConfig)]
    values = {k: v for k, v in data.items() if k not in _PRESET_META_KEYS}
    values.setdefault("name", path.stem)
    for src, mapping in ((str(path), values), ("overrides", overrides)):
        for key in mapping:
            require(key in fields, src, key, mapping[key], f"one of {', '.join(fields)}")
    values.update(overrides)
    return SensorConfig(**values)


def sensor_irradiance(radiance, f_number: float, transmittance: float = 1.0) -> np.ndarray:
    """Image-side on-axis irradiance ``E = tau pi L / (4 N^2)`` (W m^-2) from radiance L."""
    return transmittance * np.pi * np.asarray(radiance, dtype=np.float64) / (4.0 * f_number**2)


def mean_photons_per_pixel(radiance, pixel_pitch_m: float, exposure_s: float, f_number: float,
                           wavelength_m, transmittance: float = 1.0) -> np.ndarray:
    """Mean photons per pixel ``mu_p = E A t_exp lambda / (h c)`` (EMVA 1288 R4.0).

    Parameters
    ----------
    radiance : (H, W) or (H, W, C) float
        Radiance in W m^-2 sr^-1.
    wavelength_m : float or (C,) float
        Wavelength (m), one per channel where radiance has channels.
    """
    energy_j = sensor_irradiance(radiance, f_number, transmittance) * pixel_pitch_m**2 * exposure_s
    return energy_j * np.asarray(wavelength_m, dtype=np.float64) / (H_PLANCK * C_LIGHT)


def dark_current_at(config: SensorConfig) -> float:
    """Dark current at ``config.temperature_c`` (e-/s), doubling every ``dark_doubling_c``."""
    dt = config.temperature_c - config.dark_ref_temp_c
    return config.dark_current_e_per_s * 2.0 ** (dt / config.dark_doubling_c)


def read_noise_at_gain(config: SensorConfig) -> float:
    """Input-referred read noise at ``config.analog_gain`` (e- rms)."""
    floor = config.read_noise_e if config.read_noise_floor_e is None else config.read_noise_floor_e
    post2 = config.read_noise_e**2 - floor**2
    return float(np.sqrt(floor**2 + post2 / config.analog_gain**2))


def bayer_channel_map(shape, pattern: str) -> np.ndarray:
    """(H, W) int map of the channel (0 R, 1 G, 2 B) under each pixel of a Bayer pattern."""
    h, w = shape
    tile = np.array([_CHANNEL[c] for c in pattern]).reshape(2, 2)
    return np.tile(tile, ((h + 1) // 2, (w + 1) // 2))[:h, :w]


def fixed_pattern(config: SensorConfig, shape, fpn_seed: int | None = None) -> dict:
    """The camera's PRNU gain map and DSNU offset map (e-), both of ``shape``.

    They depend only on the seed (``fpn_seed`` or ``config.fpn_seed``) and ``shape``.
    """
    seed = config.fpn_seed if fpn_seed is None else int(fpn_seed)
    prnu = np.ones(shape)
    dsnu = np.zeros(shape)
    if config.prnu_frac > 0:
        prnu = np.clip(1.0 + config.prnu_frac * child_rng(seed, "prnu").standard_normal(shape), 0, None)
    if config.dsnu_e > 0:
        dsnu = config.dsnu_e * child_rng(seed, "dsnu").standard_normal(shape)
    return {"prnu": prnu, "dsnu_e": dsnu}


def _sensor_photons(radiance, config, f_number, wavelength_m):
    """Mean photons and QE per sensor pixel, and the pixel layout's shape."""
    where = "sensor simulate"
    lam = np.atleast_1d(np.asarray(wavelength_m, dtype=np.float64))
    require(lam.ndim == 1 and len(lam) in (1, 3) and np.all((lam >= 2e-7) & (lam <= 2e-6)), where,
            "wavelength_m", wavelength_m, "one or three wavelengths in 2e-7..2e-6 m (metres)")
    require(np.isfinite(f_number) and f_number > 0, where, "f_number", f_number, "> 0")
    rgb_in = radiance.ndim == 3
    require(radiance.ndim == 2 or (rgb_in and radiance.shape[2] == 3), where, "radiance",
            radiance.shape, "(H, W) or (H, W, 3)")
    require(bool(np.all(np.isfinite(radiance)) and np.all(radiance >= 0)), where, "radiance",
            "negative or non-finite values", "finite radiance >= 0")
    require(rgb_in or len(lam) == 1, where, "wavelength_m", wavelength_m,
            "one wavelength for a (H, W) radiance")
    photons = mean_photons_per_pixel(radiance, config.pixel_pitch_m, config.exposure_s, f_number,
                                     lam if rgb_in else lam[0], config.lens_transmittance)
    qe = np.asarray(config.qe)
    if config.bayer is not None:
        cfa = bayer_channel_map(radiance.shape[:2], config.bayer)
        if rgb_in:
            photons = np.take_along_axis(photons, cfa[..., None], axis=2)[..., 0]
        return photons, qe[cfa]
    require(len(qe) == 1 or rgb_in, where, "qe", config.qe,
            "one value for a (H, W) radiance without a Bayer mosaic")
    return photons, (qe if rgb_in else qe[0])


def mean_electrons(radiance, config: SensorConfig, f_number: float, wavelength_m, fpn_seed: int | None = None):
    """The means of one exposure, before any noise is drawn: what :func:`simulate` draws from.

    Returns ``(photons, signal_e, dark_e, fpn)``: mean photons per sensor pixel (EMVA mu_p),
    mean photo-electrons ``QE * PRNU * mu_p`` per sensor pixel (Bayer: each site's own channel and
    QE), the mean dark charge per pixel (a scalar, e-) and the fixed pattern
    (:func:`fixed_pattern`). Radiance and wavelengths as for :func:`simulate`.
    """
    radiance = np.asarray(radiance, dtype=np.float64)
    photons, qe = _sensor_photons(radiance, config, f_number, wavelength_m)
    fpn = fixed_pattern(config, photons.shape, fpn_seed)
    signal_e = qe * fpn["prnu"] * photons
    dark_e = dark_current_at(config) * config.exposure_s
    return photons, signal_e, dark_e, fpn


def electron_rate(radiance, config: SensorConfig, f_number: float, wavelength_m,
                  fpn_seed: int | None = None) -> np.ndarray:
    """Mean charge per second of each sensor pixel (e-/s): photo-electrons plus dark current.

    :func:`mean_electrons` at a 1 s exposure, so it is the same chain as :func:`simulate` (camera
    equation, QE per Bayer site, PRNU); the charge of an exposure ``t`` is ``t`` times this.
    """
    one = dataclasses.replace(config, exposure_s=1.0)
    _, signal_e, dark_e, _ = mean_electrons(radiance, one, f_number, wavelength_m, fpn_seed)
    return signal_e + dark_e


def saturation_electrons(config: SensorConfig) -> float:
    """The least charge (e-) at which a pixel saturates: the full well, or the charge that reads the
    ADC's largest DN above the black level, ``(2**bits - 1 - black_level_dn) / K``, whichever is less
    (IMX477: min(8180, 3839 / 0.47 = 8168) = 8168 e-, the ADC clips first)."""
    adc_e = (config.max_dn - config.black_level_dn) / config.total_gain_dn_per_e
    return float(min(config.full_well_e, adc_e))


def firefly_guard(radiance, max_ratio: float | None) -> np.ndarray:
    """Radiance with isolated Monte Carlo outliers capped, for metering (:func:`auto_exposure`).

    Each pixel (per channel) is capped at ``max_ratio`` times the brightest of its 8 neighbours. The
    lens cannot draw a feature narrower than its PSF, so a pixel brighter than that ratio allows
    is a single rare light path of the render, not light the camera would see. ``None`` (or a
    box film, ``psf_sigma_px: 0``, where a dot may legitimately fill one pixel): no cap.
    """
    a = np.asarray(radiance, dtype=np.float64)
    if max_ratio is None or not np.isfinite(max_ratio):
        return a
    import cv2

    k = np.ones((3, 3), np.uint8)
    k[1, 1] = 0
    chans = a[..., None] if a.ndim == 2 else a
    nb = np.stack([cv2.dilate(np.ascontiguousarray(chans[..., c]), k, borderType=cv2.BORDER_CONSTANT, borderValue=0)
                   for c in range(chans.shape[-1])], axis=-1)
    out = np.minimum(chans, max_ratio * nb)
    return out[..., 0] if a.ndim == 2 else out


# Local maxima below this fraction of the brightest are background, not laser dots (rendered 640 x
# 480 frames: the dimmest dot of a polished wall at 1.6 % of the brightest, the background's
# maxima of dull walls at 1.5 % of theirs; a dull wall's dots are within 1.5x of each other).
SPOT_FLOOR = 0.01


def auto_exposure(radiance, config: SensorConfig, f_number: float, wavelength_m, target: float = 0.5,
                  min_s: float = 1e-5, max_s: float = 0.033, max_ratio: float | None = None,
                  fpn_seed: int | None = None, spots: int | None = None, clip_frac: float = 0.0) -> dict:
    """The exposure at which the metered signal reaches ``target`` of saturation.

    ``t = target * saturation_electrons(config) / peak``, clamped to ``[min_s, max_s]``, with
    ``peak`` taken from the mean charge rate (e-/s, :func:`electron_rate`: QE per Bayer site, PRNU,
    dark current) over the sensor's pixels after :func:`firefly_guard` (``max_ratio``, which keeps
    one Monte Carlo firefly from setting the exposure). A black frame (peak 0) gives ``max_s``.

    Metering. With ``clip_frac`` 0 (or no ``spots``) ``peak`` is the brightest pixel, so that no
    pixel clips. The pixels that would are the centres of the laser dots; a percentile would not do
    (a 99.99th percentile of a 640 x 480 frame is its 31st brightest pixel, below the peaks of the
    brightest dots, and its meaning changes with the resolution), nor would smoothing (it lowers the
    peaks by a factor that depends on the dots' size). With ``spots`` (the number of laser dots) and
    ``clip_frac`` > 0 the meter reads the dots instead: ``peak`` is the local maximum (5 x 5) of rank
    ``floor(clip_frac * n)`` among the ``n`` brightest (``n`` at most ``spots``, counting only maxima
    within :data:`SPOT_FLOOR` of the brightest), so at most that fraction of the dots exceeds the
    target. On polished steel a few dots near the wall's mirror direction are 5-40x
    brighter than the median dot (rendered, 640 x 480, two cones of 64 dots); exposing for the
    brightest left the median dot at ~1 % of saturation, a few hundred electrons, and the ``ring``
    detector's tilt error went from 0.07 to 0.23 deg. On dull walls the dots are within 1.5x of
    each other, and either rule gives nearly the same exposure.

    Returns ``exposure_s``, ``peak_e_per_s``, ``saturation_e``, ``target``, ``unclamped_s``
    (inf for a black frame), ``clamped`` (``"min"``, ``"max"`` or None), ``metered`` (``"max"`` or
    ``"dots"``) and, for ``"dots"``, ``rank`` (0-based) and ``n_spots`` (the local maxima ranked).
    """
    require(np.isfinite(target) and 0 < target <= 1, "auto exposure", "target", target, "0 < target <= 1")
    require(0 < min_s <= max_s, "auto exposure", "min_s", min_s, f"0 < min_s <= max_s ({max_s})")
    require(np.isfinite(clip_frac) and 0 <= clip_frac < 1, "auto exposure", "clip_frac", clip_frac, "0 <= clip_frac < 1")
    rate = electron_rate(firefly_guard(radiance, max_ratio), config, f_number, wavelength_m, fpn_seed)
    extra = {"metered": "max"}
    if not rate.size:
        peak = 0.0
    elif spots and clip_frac > 0:
        import cv2

        r = np.asarray(rate, dtype=np.float32)
        r = r.max(axis=-1) if r.ndim == 3 else r
        local = r[(r == cv2.dilate(r, np.ones((5, 5), np.uint8))) & (r > 0)]
        # the dots' maxima, not the background's: within SPOT_FLOOR of the brightest (where the
        # dots merge, at a low resolution, fewer maxima than dots are left)
        local = local[local >= SPOT_FLOOR * local.max()] if local.size else local
        top = np.sort(local)[::-1][: int(spots)]
        rank = int(np.floor(clip_frac * len(top)))
        peak = float(top[rank]) if len(top) else 0.0
        extra = {"metered": "dots", "rank": rank, "n_spots": int(len(top))}
    else:
        peak = float(np.max(rate))
    sat = saturation_electrons(config)
    t = target * sat / peak if peak > 0 else float("inf")
    clamped = "max" if t > max_s else "min" if t < min_s else None
    return {"exposure_s": float(min(max(t, min_s), max_s)), "peak_e_per_s": peak, "saturation_e": sat,
            "target": float(target), "unclamped_s": float(t), "clamped": clamped} | extra


def simulate(radiance, config: SensorConfig, f_number: float, wavelength_m, rng,
             fpn_seed: int | None = None) -> dict:
    """One exposure of the sensor.

    Parameters
    ----------
    radiance : (H, W) float or (H, W, 3) float
        Scene radiance at each pixel (W m^-2 sr^-1); for RGB each channel is the radiance in
        that band (the laser renders put the 650 nm radiance in R).
    config : SensorConfig
    f_number : float
        Lens f-number N.
    wavelength_m : float or (3,) float
        Wavelength (m), or one per band for RGB radiance.
    rng : numpy.random.Generator or None
        The frame's generator (shot, dark and read noise). None only when the config draws
        nothing (no shot noise, read noise or dark current, e.g. the ``ideal`` preset).
    fpn_seed : int, optional
        Fixed-pattern seed; default ``config.fpn_seed``.

    Returns
    -------
    dict
        ``photons`` : mean photons per pixel before QE (EMVA mu_p), float64, sensor shape.
        ``electrons`` : input-referred signal after shot, dark, full-well clip, read noise and
        DSNU, before gain and quantisation (e-), float64, sensor shape.
        ``dn`` : digital numbers, uint8 (8 bit) or uint16, or float64 when ``quantize`` is
        false, sensor shape.
        ``rgb`` : (H, W, 3) demosaiced ``dn`` (same dtype), only with a Bayer mosaic.

        The sensor shape is (H, W) for a (H, W) radiance or a Bayer mosaic (the raw frame),
        else (H, W, 3).
    """
    photons, signal_e, dark_e, fpn = mean_electrons(radiance, config, f_number, wavelength_m, fpn_seed)
    shape = photons.shape
    sigma_read = read_noise_at_gain(config)
    needs_rng = (config.shot_noise and (np.any(signal_e > 0) or dark_e > 0)) or sigma_read > 0
    require(rng is not None or not needs_rng, "sensor simulate", "rng", rng,
            "a numpy Generator (this config draws noise)")
    if config.shot_noise and needs_rng:
        charge = rng.poisson(signal_e).astype(np.float64)
        if dark_e > 0:
            charge += rng.poisson(dark_e, size=shape)
    else:  # no shot noise, or nothing to draw it from (no light, no dark current): exact
        charge = signal_e + dark_e
    electrons = np.clip(charge, 0.0, config.full_well_e) + fpn["dsnu_e"]
    if sigma_read > 0:
        electrons = electrons + sigma_read * rng.standard_normal(shape)
    level = config.total_gain_dn_per_e * electrons + config.black_level_dn
    if config.quantize:
        dtype = np.uint8 if config.bit_depth == 8 else np.uint16
        dn = np.clip(np.floor(level + 0.5), 0, config.max_dn).astype(dtype)
    else:
        dn = np.clip(level, 0.0, float(config.max_dn))
    out = {"photons": photons, "electrons": electrons, "dn": dn}
    if config.bayer is not None:
        out["rgb"] = demosaic(dn, config)
    return out


def demosaic(raw, config: SensorConfig) -> np.ndarray:
    """(H, W, 3) RGB from a (H, W) uint8/uint16 Bayer frame with OpenCV (``config.demosaic``)."""
    import cv2

    code = getattr(cv2, f"COLOR_Bayer{_CV2_BAYER[config.bayer]}2RGB{_CV2_SUFFIX[config.demosaic]}")
    return cv2.cvtColor(np.ascontiguousarray(raw), code)


def to_png_array(dn, config: SensorConfig, mode: str = "msb") -> np.ndarray:
    """Digital numbers as uint8 or uint16 for a PNG (:func:`pipescan.io.write_png`).

    Modes: ``"msb"`` (default) shifts data of more than 8 bits left into uint16
    (``dn << (16 - bit_depth)``: 4095 becomes 65520, full PNG range, exactly invertible by a right
    shift); ``"raw"`` keeps values as they are (uint16, e.g. 0..4095); ``"8bit"`` keeps the top
    8 bits (``dn >> (bit_depth - 8)``, uint8). 8-bit data are always returned as uint8. Float
    ``dn`` (``quantize: false``) is rounded and clipped first. No gamma is applied: values stay
    linear in the signal.
    """
    require(mode in ("msb", "raw", "8bit"), "to_png_array", "mode", mode, "msb, raw or 8bit")
    a = np.asarray(dn)
    if not np.issubdtype(a.dtype, np.integer):
        a = np.floor(a + 0.5)
    a = np.clip(a, 0, config.max_dn).astype(np.uint32)
    shift = config.bit_depth - 8
    if config.bit_depth == 8 or mode == "8bit":
        return (a >> shift).astype(np.uint8)
    if mode == "raw":
        return a.astype(np.uint16)
    return (a << (16 - config.bit_depth)).astype(np.uint16)
