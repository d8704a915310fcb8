"""ToF sensor presets: frozen config dataclasses loaded from YAML data files.

A preset is a data file (``pipescan/presets/tof/<name>.yaml`` or any path a user gives) with five
sections plus a header::

    name, model ("exact" | "waveform"), description, sources (figure -> citation)
    beam:      emitter divergence, receiver field of view, sub-ray count, profile, parallax baseline
    optics:    the laser radar equation's terms (power, aperture, efficiencies, wavelength, pulse)
    waveform:  histogram clock (bin width), bin count, wrap-around, ambient and dark count rates
    firmware:  peak detection, interpolation, status thresholds, per-unit bias, no-return value
    firing:    how the ring's sensors share time slots, hence whether they see each other's light
    multipath: max_bounces

Units are in the key names (``_m``, ``_deg``, ``_s``, ``_W``, ``_m2``, ``_cps``, ``_hz``). Every
figure in the shipped presets cites its datasheet in ``sources``; guesses say ``estimate``.

Validation raises :class:`pipescan.errors.ConfigError` ``(where, field, value, allowed)`` for an
unknown preset, an unknown key, or a value out of range (zero sub-rays, negative divergence, a bin
width <= 0, min range >= max range, ...).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path


from ..errors import ConfigError, require
from ..paths import PRESETS_DIR

TOF_PRESETS_DIR = PRESETS_DIR / "tof"
MODELS = ("exact", "waveform")
PROFILES = ("gaussian", "tophat")
PEAK_MODES = ("first", "strongest")
INTERPOLATIONS = ("gaussian", "parabolic", "none")
BASELINE_DIRS = ("tangential", "axial", "radial")
SPEED_OF_LIGHT = 299_792_458.0


@dataclass(frozen=True)
class BeamConfig:
    """Emitter cone and receiver cone of one sensor.

    ``divergence_half_deg`` is the emitter's half-angle: the 1/e^2 intensity half-angle for a
    ``gaussian`` profile (sampled out to ``truncate`` times it), the edge for a ``tophat``.
    ``fov_half_deg`` is the receiver's acceptance half-angle (top-hat). The receiver sits
    ``baseline_m`` from the emitter along ``baseline_dir`` (ring tangent, -x axial, or inward
    radial), its axis parallel to the emitter's.
    """

    sub_rays: int = 64
    profile: str = "gaussian"
    divergence_half_deg: float = 1.0
    truncate: float = 1.5
    fov_half_deg: float = 9.0
    baseline_m: float = 0.0
    baseline_dir: str = "tangential"


@dataclass(frozen=True)
class OpticsConfig:
    """Terms of the laser radar equation (see :mod:`pipescan.tof.returns`).

    ``mean_power_W`` is the mean optical power emitted while ranging, ``integration_time_s`` the
    time the histogram integrates, so ``mean_power_W * integration_time_s / (h c / wavelength)``
    photons leave the emitter per frame. ``pde`` is the detector's photon-detection efficiency,
    ``optics_efficiency`` the receiver lens and filter transmission, ``rx_aperture_m2`` the
    receiver's entrance-pupil area. ``pulse_fwhm_s`` is the pulse's temporal FWHM (Gaussian).
    ``rgb_channel`` picks which colour channel of an RGB Mitsuba BSDF stands for the NIR laser.
    """

    mean_power_W: float = 1e-3
    wavelength_m: float = 940e-9
    pulse_fwhm_s: float = 1e-9
    integration_time_s: float = 0.01
    rep_rate_hz: float = 20e6
    rx_aperture_m2: float = 1e-6
    optics_efficiency: float = 0.5
    pde: float = 0.1
    rgb_channel: int = 0


@dataclass(frozen=True)
class WaveformConfig:
    """The time histogram: ``bin_width_s`` is the clock period T, so one bin spans c*T/2 of range.

    Bin ``i`` covers ranges ``start_m + [i, i + 1) * c T / 2``; a negative ``start_m`` keeps a few
    bins before time zero so that very near returns still have a rising edge to fit.

    ``wrap: true`` folds returns beyond ``n_bins`` back modulo the histogram (a periodic pulse
    train, the cause of ``wrap_around``); otherwise they are dropped. ``ambient_rate_cps`` and
    ``dark_count_rate_cps`` are counts per second at the detector (the pipe is dark: mostly dark
    counts). ``noise: false`` uses the mean counts (no Poisson draw).
    """

    bin_width_s: float = 0.25e-9
    n_bins: int = 64
    start_m: float = 0.0
    wrap: bool = False
    noise: bool = True
    ambient_rate_cps: float = 0.0
    dark_count_rate_cps: float = 0.0

    @property
    def bin_m(self) -> float:
        """Range per bin, c*T/2, metres."""
        return SPEED_OF_LIGHT * self.bin_width_s / 2

    @property
    def end_m(self) -> float:
        """Range at the end of the last bin, metres."""
        return self.start_m + self.n_bins * self.bin_m


@dataclass(frozen=True)
class FirmwareConfig:
    """Peak detection and status logic (see :mod:`pipescan.tof.firmware`)."""

    peak: str = "first"
    interpolation: str = "gaussian"
    threshold_sigma: float = 5.0
    min_signal_counts: float = 10.0
    min_signal: float = 0.0
    signal_scale: float = 1.0
    min_range_m: float = 0.0
    max_range_m: float = 1.0
    sigma_limit_m: float = math.inf
    merge_width_factor: float = 1.25
    merge_min_counts: float = 200.0
    bias_sigma_m: float = 0.0
    scale_sigma: float = 0.0
    range_resolution_m: float = 0.0
    no_return_value_m: float = math.inf
    flat_target_calibration: bool = True
    accuracy_m: float = 0.0
    accuracy_rel: float = 0.0


@dataclass(frozen=True)
class FiringConfig:
    """How the ring's sensors are fired, and so which of them see each other's light (crosstalk).

    The ring fires in ``slots`` time slots: the sensor at ring position ``i`` (active sensors in
    ring order) fires in slot ``i mod slots``, and every receiver of a slot integrates the light
    of every emitter of that slot. ``slots: 0`` fires each sensor alone (no crosstalk, the
    default); ``slots: 1`` fires them all at once. Co-firing sensors more than
    ``crosstalk_reach_deg`` apart around the ring are not connected: a cost knob, since a
    receiver's field of view rarely reaches the spots of far sensors (the FoV and shadow tests
    still apply to those connected). A frame is assumed short against the robot's motion.
    """

    slots: int = 0
    crosstalk_reach_deg: float = 60.0


@dataclass(frozen=True)
class ToFPreset:
    """A whole sensor: header plus the beam, optics, waveform, firmware and multipath sections."""

    name: str
    model: str = "waveform"
    description: str = ""
    beam: BeamConfig = field(default_factory=BeamConfig)
    optics: OpticsConfig = field(default_factory=OpticsConfig)
    waveform: WaveformConfig = field(default_factory=WaveformConfig)
    firmware: FirmwareConfig = field(default_factory=FirmwareConfig)
    firing: FiringConfig = field(default_factory=FiringConfig)
    max_bounces: int = 2
    sources: dict = field(default_factory=dict)

    def __post_init__(self):
        validate(self)

    @property
    def exact(self) -> bool:
        return self.model == "exact"

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)

    def replace(self, **sections) -> ToFPreset:
        """A copy with whole fields or section fields changed: ``replace(beam={"sub_rays": 16})``."""
        d = self.as_dict()
        for k, v in sections.items():
            if isinstance(v, dict) and isinstance(d.get(k), dict) and k != "sources":
                d[k] = {**d[k], **v}
            else:
                d[k] = v
        return from_dict(d, where=f"tof preset '{self.name}'")


_SECTIONS = {
    "beam": BeamConfig,
    "optics": OpticsConfig,
    "waveform": WaveformConfig,
    "firmware": FirmwareConfig,
    "firing": FiringConfig,
}
_TOP = {"name", "model", "description", "max_bounces", "sources", *_SECTIONS}


def _finite_pos(x) -> bool:
    return isinstance(x, (int, float)) and math.isfinite(x) and x > 0


def validate(p: ToFPreset) -> None:
    """Check every field; raise ConfigError naming the first bad one."""
    w = f"tof preset '{p.name}'"
    require(p.model in MODELS, w, "model", p.model, f"one of {MODELS}")
    require(
        isinstance(p.max_bounces, int) and 1 <= p.max_bounces <= 8,
        w,
        "max_bounces",
        p.max_bounces,
        "an integer 1..8 (1 = direct returns only)",
    )
    b, o, wf, fw = p.beam, p.optics, p.waveform, p.firmware
    fi = p.firing
    require(
        isinstance(fi.slots, int) and not isinstance(fi.slots, bool) and fi.slots >= 0,
        w,
        "firing.slots",
        fi.slots,
        "an integer >= 0 (0: each sensor fires alone; 1: all at once)",
    )
    require(
        isinstance(fi.crosstalk_reach_deg, (int, float))
        and 0 <= fi.crosstalk_reach_deg <= 180,
        w,
        "firing.crosstalk_reach_deg",
        fi.crosstalk_reach_deg,
        "0..180 degrees around the ring",
    )
    require(
        not (p.model == "exact" and fi.slots > 0),
        w,
        "firing.slots",
        fi.slots,
        "0 for the exact model (one ideal ray per sensor has no crosstalk); use a waveform preset",
    )
    require(
        isinstance(b.sub_rays, int) and b.sub_rays >= 1,
        w,
        "beam.sub_rays",
        b.sub_rays,
        "an integer >= 1",
    )
    require(b.profile in PROFILES, w, "beam.profile", b.profile, f"one of {PROFILES}")
    require(
        math.isfinite(b.divergence_half_deg) and 0 <= b.divergence_half_deg < 45,
        w,
        "beam.divergence_half_deg",
        b.divergence_half_deg,
        "0 <= half-angle < 45 degrees",
    )
    require(
        math.isfinite(b.truncate) and b.truncate > 0,
        w,
        "beam.truncate",
        b.truncate,
        "a factor > 0",
    )
    require(
        math.isfinite(b.fov_half_deg) and 0 < b.fov_half_deg < 90,
        w,
        "beam.fov_half_deg",
        b.fov_half_deg,
        "0 < half-angle < 90 degrees",
    )
    require(
        math.isfinite(b.baseline_m) and b.baseline_m >= 0,
        w,
        "beam.baseline_m",
        b.baseline_m,
        "a distance >= 0 m",
    )
    require(
        b.baseline_dir in BASELINE_DIRS,
        w,
        "beam.baseline_dir",
        b.baseline_dir,
        f"one of {BASELINE_DIRS}",
    )
    for k in (
        "mean_power_W",
        "wavelength_m",
        "pulse_fwhm_s",
        "integration_time_s",
        "rep_rate_hz",
        "rx_aperture_m2",
    ):
        require(
            _finite_pos(getattr(o, k)),
            w,
            f"optics.{k}",
            getattr(o, k),
            "a finite value > 0",
        )
    for k in ("optics_efficiency", "pde"):
        require(
            _finite_pos(getattr(o, k)) and getattr(o, k) <= 1,
            w,
            f"optics.{k}",
            getattr(o, k),
            "0 < value <= 1",
        )
    require(
        o.rgb_channel in (0, 1, 2),
        w,
        "optics.rgb_channel",
        o.rgb_channel,
        "0, 1 or 2 (R, G, B)",
    )
    require(
        _finite_pos(wf.bin_width_s),
        w,
        "waveform.bin_width_s",
        wf.bin_width_s,
        "a clock period > 0 s",
    )
    require(
        isinstance(wf.n_bins, int) and wf.n_bins >= 3,
        w,
        "waveform.n_bins",
        wf.n_bins,
        "an integer >= 3",
    )
    require(
        math.isfinite(wf.start_m) and wf.start_m <= 0,
        w,
        "waveform.start_m",
        wf.start_m,
        "a range offset <= 0 m",
    )
    require(isinstance(wf.wrap, bool), w, "waveform.wrap", wf.wrap, "true or false")
    require(
        isinstance(wf.noise, bool),
        w,
        "waveform.noise",
        wf.noise,
        "true (Poisson counts) or false (mean counts)",
    )
    for k in ("ambient_rate_cps", "dark_count_rate_cps"):
        require(
            math.isfinite(getattr(wf, k)) and getattr(wf, k) >= 0,
            w,
            f"waveform.{k}",
            getattr(wf, k),
            "a rate >= 0",
        )
    require(fw.peak in PEAK_MODES, w, "firmware.peak", fw.peak, f"one of {PEAK_MODES}")
    require(
        fw.interpolation in INTERPOLATIONS,
        w,
        "firmware.interpolation",
        fw.interpolation,
        f"one of {INTERPOLATIONS}",
    )
    require(
        math.isfinite(fw.min_range_m) and fw.min_range_m >= 0,
        w,
        "firmware.min_range_m",
        fw.min_range_m,
        "a range >= 0 m",
    )
    require(
        fw.max_range_m > fw.min_range_m,
        w,
        "firmware.max_range_m",
        fw.max_range_m,
        f"a range > firmware.min_range_m ({fw.min_range_m} m)",
    )
    require(
        fw.sigma_limit_m > 0,
        w,
        "firmware.sigma_limit_m",
        fw.sigma_limit_m,
        "a limit > 0 m (.inf for none)",
    )
    for k in (
        "threshold_sigma",
        "min_signal_counts",
        "min_signal",
        "bias_sigma_m",
        "scale_sigma",
        "range_resolution_m",
        "merge_min_counts",
        "accuracy_m",
        "accuracy_rel",
    ):
        v = getattr(fw, k)
        require(
            isinstance(v, (int, float)) and math.isfinite(v) and v >= 0,
            w,
            f"firmware.{k}",
            v,
            "a finite value >= 0",
        )
    require(
        isinstance(fw.flat_target_calibration, bool),
        w,
        "firmware.flat_target_calibration",
        fw.flat_target_calibration,
        "true or false",
    )
    require(
        _finite_pos(fw.signal_scale),
        w,
        "firmware.signal_scale",
        fw.signal_scale,
        "a scale > 0",
    )
    require(
        fw.merge_width_factor > 1,
        w,
        "firmware.merge_width_factor",
        fw.merge_width_factor,
        "a factor > 1",
    )
    if p.model == "waveform":
        require(
            fw.max_range_m <= wf.end_m * 1.0001,
            w,
            "firmware.max_range_m",
            fw.max_range_m,
            f"<= the histogram's end start_m + n_bins * c*T/2 = {wf.end_m:.4g} m",
        )


def _build(cls, d, where: str):
    if d is None:
        d = {}
    if not isinstance(d, dict):
        raise ConfigError(where, cls.__name__, d, "a mapping of keys to values")
    names = {f.name: f for f in dataclasses.fields(cls)}
    kw = {}
    for k, v in d.items():
        if k not in names:
            raise ConfigError(where, k, v, f"one of {sorted(names)}")
        default = names[k].default
        if (
            isinstance(default, float)
            and isinstance(v, int)
            and not isinstance(v, bool)
        ):
            v = float(v)
        if isinstance(default, float) and isinstance(v, str):
            try:
                v = float(v)  # YAML 1.1 reads "1e-3" as a string
            except ValueError as exc:
                raise ConfigError(where, k, v, "a number") from exc
        kw[k] = v
    return cls(**kw)


def from_dict(d: dict, where: str = "tof preset") -> ToFPreset:
    """Build and validate a preset from a plain mapping (as read from YAML)."""
    if not isinstance(d, dict):
        raise ConfigError(
            where, "<root>", d, "a mapping with keys " + ", ".join(sorted(_TOP))
        )
    for k, v in d.items():
        if k not in _TOP:
            raise ConfigError(where, k, v, f"one of {sorted(_TOP)}")
    require(
        isinstance(d.get("name"), str) and d.get("name"),
        where,
        "name",
        d.get("name"),
        "a non-empty string",
    )
    where = f"tof preset '{d['name']}'"
    kw = {k: d[k] for k in ("name", "model", "description", "max_bounces") if k in d}
    kw["sources"] = dict(d.get("sources") or {})
    for sec, cls in _SECTIONS.items():
        kw[sec] = _build(cls, d.get(sec), f"{where}.{sec}")
    return ToFPreset(**kw)


def available() -> list[str]:
    """Names of the shipped presets."""
    return sorted(p.stem for p in TOF_PRESETS_DIR.glob("*.yaml"))


def load_preset(name_or_path, **overrides) -> ToFPreset:
    """Load a shipped preset by name, or a user's preset file by path.

    Parameters
    ----------
    name_or_path : str or Path or ToFPreset
        ``"vl53l4cd"``, or a path to a YAML file with the same layout.
    **overrides
        Whole fields or section updates, as for :meth:`ToFPreset.replace`.
    """
    if isinstance(name_or_path, ToFPreset):
        preset = name_or_path
    else:
        s = str(name_or_path)
        path = Path(s)
        if not (s.endswith((".yaml", ".yml")) or path.is_file()):
            path = TOF_PRESETS_DIR / f"{s}.yaml"
            if not path.is_file():
                raise ConfigError(
                    "tof",
                    "preset",
                    s,
                    f"one of {available()} or a path to a preset YAML file",
                )
        if not path.is_file():
            raise ConfigError("tof", "preset", s, "an existing preset YAML file")
        from ..config import read_yaml

        d = read_yaml(path, "tof preset")  # 1e-3 is a number; errors name the file, never its text
        preset = from_dict(d, where=f"tof preset file {path}")
    return preset.replace(**overrides) if overrides else preset
