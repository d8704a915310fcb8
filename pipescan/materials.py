"""Materials as data: YAML files under ``materials/`` compiled into Mitsuba BSDF dicts.

What a material file holds
--------------------------
One file per material, ``materials/<name>.yaml``, with exactly these top-level keys:

``name``
    Equal to the file name without ``.yaml`` (lower case, digits, ``_``).
``description``
    Free text: what surface this stands for.
``model``
    Which BSDF it compiles to (see :data:`MODELS`):

    * ``conductor_blend``: Mitsuba ``blendbsdf`` of a GGX ``roughconductor`` (``bsdf_0``) and a
      ``diffuse`` layer (``bsdf_1``), mixed by ``diffuse_weight``. A real pipe wall is bare metal
      partly covered by scale, rust and dirt; the diffuse part is what makes laser dots visible.
    * ``plastic``: GGX ``roughplastic`` (a dielectric coating over a diffuse base).
    * ``diffuse``: Lambertian ``diffuse``.
``sources``
    Mapping ``id -> full citation`` (author, year, journal or book, and where the table came from).
``parameters``
    Mapping ``parameter -> entry``. Every entry has a ``source``: an id from ``sources``, or free
    text starting with ``estimate:`` or ``definition:`` that says why the number is what it is.
    A scalar entry has ``value``. A spectral entry has exactly one of

    * ``value``: a constant (flat spectrum),
    * ``file``: a Mitsuba ``.spd`` file (lines ``wavelength_nm value``, ``#`` comments), relative to
      ``materials/``,
    * ``table``: an inline list of ``[wavelength_nm, value]`` pairs,

    and a non-flat spectral entry also records ``rgb: [r, g, b]``, its derived linear-sRGB value
    (see below), so readers can see the numbers that RGB renders use.

Units: wavelengths in nm; ``eta``, ``k``, ``int_ior`` dimensionless; ``alpha`` is the GGX
roughness (dimensionless, ~ RMS slope); reflectances and weights are fractions in [0, 1].
Non-flat spectra must cover 360-830 nm, the range Mitsuba's spectral variants sample and the
range of the CIE 1931 colour-matching functions used for RGB.

How RGB values are derived
--------------------------
``rgb`` is what Mitsuba itself computes when it is given that spectrum in an RGB variant:
:func:`mitsuba.spectrum_list_to_srgb` with ``d65=True``, i.e. the spectrum, linearly interpolated,
is weighted by the CIE D65 illuminant and integrated against the CIE 1931 2-degree colour-matching
functions over 360-830 nm, then XYZ is converted to linear sRGB, normalised so that a flat spectrum
``c`` gives ``(c, c, c)`` (to 0.1 %). Reflectances (bounded quantities) are then clipped to [0, 1];
``eta`` and ``k`` are not. This is a colour-weighted average, not a value at 650 nm: for the red
laser use a spectral variant, or ``mono`` mode at the laser wavelength. :func:`derived_rgb`
recomputes the values; ``python -m pipescan.materials`` prints them for every material, and the
tests check that the files agree.

Modes of :meth:`Material.bsdf`
------------------------------
``"rgb"`` uses the recorded ``rgb`` values, ``"spectral"`` the spectra themselves (``.spd`` files
by filename, tables inline), ``"mono"`` each quantity's value at one wavelength (default 650 nm,
the laser), and ``"rgb_laser"`` is ``"rgb"`` with R replaced by the value at the wavelength: the
renders put the laser band in R, so R must be the material at the laser's wavelength. ``"mono"``
dicts hold plain floats, so they also load in RGB variants (a grey material at one wavelength),
which is how the ToF ring sees the walls at its own 940 nm. Flat spectra are plain floats in every mode.

Albedo for sensor models
------------------------
:meth:`Material.reflectance_at` gives the albedo for light arriving at normal incidence at any
tabulated wavelength (650 nm laser, 940 nm ToF): the GGX conductor lobe integrated numerically
(:func:`ggx_conductor_albedo`, within ~0.002 of Mitsuba's rendered ``roughconductor``) blended with
the diffuse layer; see the method for the approximations.
"""

from __future__ import annotations

import math
import re
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType

import numpy as np

from pipescan.errors import ConfigError, require
from pipescan.paths import materials_dir

CIE_RANGE_NM = (360.0, 830.0)  # Mitsuba's MI_CIE_MIN, MI_CIE_MAX
LASER_WAVELENGTH_NM = 650.0
AIR_IOR = 1.000277  # Mitsuba's "air" preset
MODES = ("rgb", "spectral", "mono", "rgb_laser")

_TOP_KEYS = ("name", "description", "model", "sources", "parameters")
_NAME_RE = re.compile(r"^[a-z0-9_]+$")
_SOURCE_PREFIXES = ("estimate:", "definition:")


@dataclass(frozen=True)
class _Kind:
    """What one parameter of a model may hold."""

    spectral: bool
    lo: float
    hi: float
    lo_open: bool
    hi_open: bool
    bounded: bool  # a reflectance-like quantity: RGB derivation clips to [0, 1]

    def ok(self, x: float) -> bool:
        above = x > self.lo if self.lo_open else x >= self.lo
        below = x < self.hi if self.hi_open else x <= self.hi
        return bool(np.isfinite(x)) and above and below

    def allowed(self) -> str:
        lb, rb = "(" if self.lo_open else "[", ")" if self.hi_open else "]"
        return f"a number in {lb}{self.lo:g}, {self.hi:g}{rb}"


_REFL = _Kind(True, 0.0, 1.0, False, False, True)
_WEIGHT = _Kind(False, 0.0, 1.0, False, False, True)
_ALPHA = _Kind(False, 0.0, 1.0, True, False, True)
_ETA = _Kind(True, 0.0, math.inf, True, True, False)
_K = _Kind(True, 0.0, math.inf, False, True, False)
_IOR = _Kind(False, 1.0, 4.0, True, False, False)

#: Parameters of each model, and what each may hold.
MODELS: Mapping[str, Mapping[str, _Kind]] = MappingProxyType(
    {
        "conductor_blend": MappingProxyType(
            {"eta": _ETA, "k": _K, "alpha": _ALPHA, "diffuse_weight": _WEIGHT, "diffuse_reflectance": _REFL}
        ),
        "plastic": MappingProxyType({"int_ior": _IOR, "alpha": _ALPHA, "diffuse_reflectance": _REFL}),
        "diffuse": MappingProxyType({"reflectance": _REFL}),
    }
)


@dataclass(frozen=True)
class Scalar:
    """A wavelength-independent parameter.

    Attributes
    ----------
    value : float
        The value, in the parameter's unit (see the module docstring).
    source : str
        Citation id or ``estimate: ...`` / ``definition: ...`` text.
    """

    value: float
    source: str


@dataclass(frozen=True)
class Spectrum:
    """A parameter as a function of wavelength.

    Attributes
    ----------
    wavelengths_nm : (n,) tuple of float
        Increasing wavelengths in nm; empty for a flat spectrum.
    values : (n,) tuple of float
        Values at ``wavelengths_nm``; one value for a flat spectrum.
    source : str
        Citation id or ``estimate: ...`` / ``definition: ...`` text.
    file : pathlib.Path or None
        The ``.spd`` file the values came from, if any.
    rgb : (3,) tuple of float or None
        Linear-sRGB value recorded in the material file (None for a flat spectrum).
    bounded : bool
        Whether this is a reflectance-like quantity in [0, 1].
    """

    wavelengths_nm: tuple
    values: tuple
    source: str
    file: Path | None = None
    rgb: tuple | None = None
    bounded: bool = False

    @property
    def flat(self) -> bool:
        return len(self.wavelengths_nm) == 0

    def at(self, wavelength_nm):
        """Value at ``wavelength_nm`` (nm, scalar or array), linear interpolation.

        Raises ``ValueError`` outside the tabulated range (no extrapolation).
        """
        if self.flat:
            return np.full(np.shape(wavelength_nm), self.values[0])[()]
        wl = np.asarray(wavelength_nm, dtype=float)
        lo, hi = self.wavelengths_nm[0], self.wavelengths_nm[-1]
        if np.any(wl < lo) or np.any(wl > hi):
            raise ValueError(f"wavelength {wavelength_nm} nm outside the tabulated {lo:g}-{hi:g} nm ({self.source})")
        return np.interp(wl, self.wavelengths_nm, self.values)[()]


@dataclass(frozen=True)
class Material:
    """A parsed, validated material file.

    Attributes
    ----------
    name, description, model : str
        As in the file; ``model`` is a key of :data:`MODELS`.
    parameters : Mapping[str, Scalar | Spectrum]
        The model's parameters.
    sources : Mapping[str, str]
        Citation id -> full citation.
    path : pathlib.Path
        The YAML file.
    """

    name: str
    description: str
    model: str
    parameters: Mapping
    sources: Mapping
    path: Path

    def __getitem__(self, key: str):
        return self.parameters[key]

    # -- Mitsuba ---------------------------------------------------------------------------
    def bsdf(self, mode: str | None = None, wavelength_nm: float = LASER_WAVELENGTH_NM) -> dict:
        """Mitsuba BSDF plugin dict for ``mi.load_dict``.

        Parameters
        ----------
        mode : {"rgb", "spectral", "mono"}, optional
            Colour representation; must match the Mitsuba variant the dict is loaded in.
            Default: that of the active Mitsuba variant.
        wavelength_nm : float
            Wavelength (nm) at which ``mono`` mode evaluates spectra. Default 650 nm (the laser).

        Returns
        -------
        dict
            ``blendbsdf`` (``conductor_blend``), ``roughplastic`` (``plastic``) or ``diffuse``.
        """
        mode = _active_mode() if mode is None else mode
        require(mode in MODES, f"material {self.name}", "mode", mode, f"one of {MODES}")
        p = self.parameters

        def s(key):
            return _spectrum_plugin(p[key], mode, wavelength_nm)

        if self.model == "conductor_blend":
            return {
                "type": "blendbsdf",
                "weight": p["diffuse_weight"].value,
                "bsdf_0": {"type": "roughconductor", "distribution": "ggx", "alpha": p["alpha"].value,
                           "eta": s("eta"), "k": s("k")},
                "bsdf_1": {"type": "diffuse", "reflectance": s("diffuse_reflectance")},
            }
        if self.model == "plastic":
            return {"type": "roughplastic", "distribution": "ggx", "alpha": p["alpha"].value,
                    "int_ior": p["int_ior"].value, "ext_ior": AIR_IOR, "nonlinear": False,
                    "diffuse_reflectance": s("diffuse_reflectance")}
        return {"type": "diffuse", "reflectance": s("reflectance")}

    # -- sensor models ---------------------------------------------------------------------
    def reflectance_at(self, wavelength_nm: float) -> float:
        """Approximate albedo for light arriving at normal incidence, at one wavelength.

        ``conductor_blend``: ``(1 - w) E_c + w rho_d``, mixed linearly as ``blendbsdf`` does, with
        ``rho_d`` the diffuse reflectance and ``E_c`` the GGX conductor lobe's albedo at normal
        incidence (:func:`ggx_conductor_albedo`: the single-scattering microfacet model Mitsuba
        renders, with the full Fresnel term of ``n + ik`` and Smith masking). ``E_c`` is close to the
        normal-incidence Fresnel reflectance ``((n-1)^2 + k^2) / ((n+1)^2 + k^2)`` for smooth metal
        and lower for rough metal (alpha 0.6: ~30 % lower, light lost to masking-shadowing).
        ``plastic``: ``F0 + (1 - F0) rho_d``, with ``F0 = ((n-1)/(n+1))^2`` the normal-incidence
        dielectric Fresnel reflectance: Mitsuba's (rough)plastic with ``nonlinear=False`` (what
        :meth:`bsdf` emits) scales its internal-scattering term so that ``rho_d`` is the diffuse
        albedo seen from outside, apart from the entry loss ``1 - F0``. This ignores the energy that
        the rough interface loses to masking: Mitsuba's GGX ``roughplastic`` (alpha 0.1, n 1.54,
        rho_d 0.5) renders ~9 % below it (0.476 against 0.522).
        ``diffuse``: ``rho``. Rough-lobe direction is ignored: this is all light returned into
        the hemisphere, not what reaches a particular detector.

        Parameters
        ----------
        wavelength_nm : float
            Wavelength in nm, inside the tabulated range of every spectrum (e.g. 650, 940).

        Returns
        -------
        float
            Fraction in [0, 1].
        """
        p = self.parameters
        if self.model == "conductor_blend":
            rf = ggx_conductor_albedo(p["alpha"].value, p["eta"].at(wavelength_nm), p["k"].at(wavelength_nm))
            w = p["diffuse_weight"].value
            return float((1.0 - w) * rf + w * p["diffuse_reflectance"].at(wavelength_nm))
        if self.model == "plastic":
            n, rho = p["int_ior"].value / AIR_IOR, p["diffuse_reflectance"].at(wavelength_nm)
            f0 = ((n - 1.0) / (n + 1.0)) ** 2
            return float(f0 + (1.0 - f0) * rho)
        return float(p["reflectance"].at(wavelength_nm))


# -- public functions -----------------------------------------------------------------------
def list_materials(root: Path | str | None = None) -> list[str]:
    """Names of the material files in ``root`` (default :func:`pipescan.paths.materials_dir`)."""
    root = Path(root) if root is not None else materials_dir()
    return sorted(p.stem for p in root.glob("*.yaml"))


def is_material_path(name) -> bool:
    """Whether a material reference is a file path (``my/polished.yaml``) rather than a name."""
    return isinstance(name, str) and name.endswith((".yaml", ".yml"))


def material_id(name: str) -> str:
    """A file- and Mitsuba-id-safe label for a material reference: the name itself, or for a
    path its stem and a short hash of the path (two files of one stem stay apart)."""
    if not is_material_path(name):
        return name
    import hashlib

    return f"{Path(name).stem}-{hashlib.sha256(str(Path(name)).encode()).hexdigest()[:8]}"


def load_material(name: str, root: Path | str | None = None) -> Material:
    """Read and validate ``<root>/<name>.yaml``.

    Parameters
    ----------
    name : str
        Material name, e.g. ``"rusted_steel"``, or the path of a material file (``*.yaml``).
    root : path, optional
        Folder of material files; default :func:`pipescan.paths.materials_dir`
        (``$PIPESCAN_DATA/materials`` when that variable is set).

    Raises
    ------
    pipescan.errors.ConfigError
        Unknown name, unreadable file, unknown or missing keys, or a value out of range.
    """
    if is_material_path(name):  # a material file named by path (a spec's own material)
        path = Path(name)
        if not path.is_file():
            raise ConfigError("materials", "path", str(path), "an existing material YAML file")
        root, name = path.parent, path.stem
    else:
        root = Path(root) if root is not None else materials_dir()
        names = list_materials(root)
        if not isinstance(name, str) or name not in names:
            raise ConfigError("materials", "name", name, f"one of {names} (files in {root})")
        path = root / f"{name}.yaml"
    where = f"material file {path}"
    from .config import read_yaml

    doc = read_yaml(path, "material")  # 1e-3 is a number; errors name the file, never its text
    require(isinstance(doc, dict), where, "<file>", type(doc).__name__, f"a mapping with keys {_TOP_KEYS}")
    _check_keys(doc, _TOP_KEYS, _TOP_KEYS, where, "")
    require(doc["name"] == name, where, "name", doc["name"], f"{name!r} (the file name)")
    require(isinstance(doc["description"], str) and doc["description"].strip(), where, "description",
            doc["description"], "non-empty text")
    model = doc["model"]
    require(model in MODELS, where, "model", model, f"one of {list(MODELS)}")
    sources = doc["sources"]
    require(isinstance(sources, dict) and sources, where, "sources", sources, "a mapping id -> citation")
    for sid, cit in sources.items():
        require(isinstance(cit, str) and len(cit.strip()) > 10, where, f"sources.{sid}", cit, "a full citation")
    params = doc["parameters"]
    require(isinstance(params, dict), where, "parameters", params, f"a mapping with keys {list(MODELS[model])}")
    kinds = MODELS[model]
    _check_keys(params, tuple(kinds), tuple(kinds), where, "parameters.")
    parsed = {key: _parse_param(params[key], kinds[key], f"parameters.{key}", where, root, sources)
              for key in kinds}
    return Material(name=name, description=doc["description"].strip(), model=model,
                    parameters=MappingProxyType(parsed), sources=MappingProxyType(dict(sources)), path=path)


def fresnel_conductor_normal(n, k):
    """Normal-incidence reflectance of a conductor in air, ``((n-1)^2 + k^2) / ((n+1)^2 + k^2)``."""
    n, k = np.asarray(n, float), np.asarray(k, float)
    return (((n - 1.0) ** 2 + k**2) / ((n + 1.0) ** 2 + k**2))[()]


def fresnel_conductor(cos_theta, n, k):
    """Unpolarised Fresnel reflectance of a conductor ``n + ik`` in air at incidence cosine ``cos_theta``."""
    eta = complex(n, k)
    ci = np.asarray(cos_theta, float)
    ct = np.sqrt(1.0 - (1.0 - ci**2) / eta**2 + 0j)
    rs = (ci - eta * ct) / (ci + eta * ct)
    rp = (eta * ci - ct) / (eta * ci + ct)
    return (0.5 * (np.abs(rs) ** 2 + np.abs(rp) ** 2))[()]


def ggx_conductor_albedo(alpha: float, n: float, k: float, steps: int = 2048) -> float:
    """Albedo at normal incidence of a GGX rough conductor (single scattering, separable Smith G).

    ``E = 2 pi int_0^{pi/2} D(theta_o / 2) G1(theta_o) F(theta_o / 2) / 4 sin(theta_o) d theta_o``: at
    normal incidence the half vector sits at ``theta_o / 2`` and ``G1(incident) = 1``. Tends to
    :func:`fresnel_conductor_normal` as ``alpha -> 0``.

    Parameters
    ----------
    alpha : float
        GGX roughness in (0, 1].
    n, k : float
        Complex refractive index of the conductor (air outside).
    """
    # Substitute tan(theta_h) = alpha tan(psi), psi uniform, so the quadrature follows the lobe
    # for any alpha; theta_h runs over [0, pi/4] (theta_o over [0, pi/2]).
    a2 = alpha * alpha
    psi_max = np.arctan(1.0 / alpha)
    h = psi_max / steps
    psi = (np.arange(steps) + 0.5) * h
    th = np.arctan(alpha * np.tan(psi))
    dth_dpsi = alpha / np.cos(psi) ** 2 / (1.0 + a2 * np.tan(psi) ** 2)
    to = 2.0 * th
    d = a2 / (np.pi * np.cos(th) ** 4 * (a2 + np.tan(th) ** 2) ** 2)
    g1 = 2.0 / (1.0 + np.sqrt(1.0 + a2 * np.tan(to) ** 2))
    f = fresnel_conductor(np.cos(th), n, k)
    return float(np.sum(d * g1 * f * np.sin(to) * 2.0 * dth_dpsi) * h * 2.0 * np.pi / 4.0)


def spectrum_to_rgb(wavelengths_nm, values, bounded: bool) -> tuple:
    """Linear-sRGB value of a spectrum, as Mitsuba derives it in RGB variants.

    Uses :func:`mitsuba.spectrum_list_to_srgb` (D65-weighted CIE 1931 integration over 360-830 nm,
    see the module docstring), then clips to [0, 1] if ``bounded``. Needs a Mitsuba variant; one is
    chosen with :func:`pipescan.backend.active` if none is set.

    Returns
    -------
    (3,) tuple of float
    """
    mi = _mitsuba()
    c = mi.spectrum_list_to_srgb([float(x) for x in wavelengths_nm], [float(x) for x in values],
                                 bounded=False, d65=True)
    rgb = np.array([float(c[i]) for i in range(3)])
    if bounded:
        rgb = np.clip(rgb, 0.0, 1.0)
    return tuple(float(x) for x in rgb)


def derived_rgb(material: Material) -> dict:
    """Re-derive the ``rgb`` value of each non-flat spectral parameter: ``{param: (r, g, b)}``."""
    return {key: spectrum_to_rgb(p.wavelengths_nm, p.values, p.bounded)
            for key, p in material.parameters.items() if isinstance(p, Spectrum) and not p.flat}


# -- parsing helpers ------------------------------------------------------------------------
def _check_keys(d: dict, allowed: tuple, required: tuple, where: str, prefix: str) -> None:
    for key, value in d.items():
        require(key in allowed, where, f"{prefix}{key}", value, f"known keys {list(allowed)}")
    for key in required:
        require(key in d, where, f"{prefix}{key}", "<missing>", f"required key {key!r}")


def _number(x, where: str, field: str) -> float:
    require(isinstance(x, (int, float)) and not isinstance(x, bool), where, field, x, "a number")
    return float(x)


def _parse_param(entry, kind: _Kind, field: str, where: str, root: Path, sources: dict):
    forms = ("value", "file", "table") if kind.spectral else ("value",)
    allowed = forms + ("source", "rgb") if kind.spectral else ("value", "source")
    require(isinstance(entry, dict), where, field, entry, f"a mapping with keys among {list(allowed)}")
    _check_keys(entry, allowed, ("source",), where, field + ".")
    given = [f for f in forms if f in entry]
    require(len(given) == 1, where, field, sorted(entry), f"exactly one of {list(forms)}")
    src = entry["source"]
    require(isinstance(src, str) and (src in sources or src.startswith(_SOURCE_PREFIXES)), where,
            f"{field}.source", src, f"an id from sources {list(sources)}, or text starting with {_SOURCE_PREFIXES}")
    form = given[0]
    if form == "value":
        v = _number(entry["value"], where, f"{field}.value")
        require(kind.ok(v), where, f"{field}.value", v, kind.allowed())
        if not kind.spectral:
            return Scalar(value=v, source=src)
        require("rgb" not in entry, where, f"{field}.rgb", entry.get("rgb"), "absent for a flat value")
        return Spectrum(wavelengths_nm=(), values=(v,), source=src, bounded=kind.bounded)
    if form == "file":
        fname = entry["file"]
        require(isinstance(fname, str), where, f"{field}.file", fname, "a path relative to the materials folder")
        fpath = (root / fname).resolve()
        require(fpath.is_file(), where, f"{field}.file", fname, f"an existing .spd file under {root}")
        pairs = _read_spd(fpath, where, f"{field}.file")
    else:
        table = entry["table"]
        require(isinstance(table, list) and all(isinstance(r, list) and len(r) == 2 for r in table), where,
                f"{field}.table", table, "a list of [wavelength_nm, value] pairs")
        pairs = [(_number(a, where, f"{field}.table"), _number(b, where, f"{field}.table")) for a, b in table]
        fpath = None
    wl, vals = np.array([p[0] for p in pairs]), np.array([p[1] for p in pairs])
    require(len(wl) >= 2 and bool(np.all(np.diff(wl) > 0)), where, f"{field}.{form}", f"{len(wl)} points",
            "at least 2 points with strictly increasing wavelengths")
    require(wl[0] <= CIE_RANGE_NM[0] and wl[-1] >= CIE_RANGE_NM[1], where, f"{field}.{form}",
            f"{wl[0]:g}-{wl[-1]:g} nm", f"a range covering {CIE_RANGE_NM[0]:g}-{CIE_RANGE_NM[1]:g} nm")
    for x in vals:
        require(kind.ok(float(x)), where, f"{field}.{form}", float(x), "values " + kind.allowed())
    rgb = entry.get("rgb")
    require(isinstance(rgb, list) and len(rgb) == 3, where, f"{field}.rgb", rgb,
            "[r, g, b] derived from the spectrum (print with `python -m pipescan.materials`)")
    rgb = tuple(_number(c, where, f"{field}.rgb") for c in rgb)
    for c in rgb:
        require(kind.ok(c), where, f"{field}.rgb", c, kind.allowed())
    return Spectrum(wavelengths_nm=tuple(map(float, wl)), values=tuple(map(float, vals)), source=src,
                    file=fpath, rgb=rgb, bounded=kind.bounded)


def _read_spd(path: Path, where: str, field: str) -> list:
    pairs = []
    for i, line in enumerate(path.read_text().splitlines(), 1):
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        parts = line.split()
        try:
            require(len(parts) == 2, where, field, f"{path.name}:{i}: {line!r}", "lines 'wavelength_nm value'")
            pairs.append((float(parts[0]), float(parts[1])))
        except ValueError as exc:
            if isinstance(exc, ConfigError):
                raise
            raise ConfigError(where, field, f"{path.name}:{i}: {line!r}", "lines 'wavelength_nm value'") from exc
    return pairs


# -- Mitsuba helpers ------------------------------------------------------------------------
def _spectrum_plugin(p, mode: str, wavelength_nm: float):
    if isinstance(p, Scalar) or p.flat:
        return float(p.value if isinstance(p, Scalar) else p.values[0])
    if mode == "mono":
        return float(p.at(wavelength_nm))
    if mode == "rgb_laser":  # R carries the laser band: the value at its wavelength
        return {"type": "rgb", "value": [float(p.at(wavelength_nm)), *list(p.rgb)[1:]]}
    if mode == "rgb":
        return {"type": "rgb", "value": list(p.rgb)}
    if p.file is not None:
        return {"type": "spectrum", "filename": str(p.file)}
    return {"type": "irregular", "wavelengths": ", ".join(f"{x:g}" for x in p.wavelengths_nm),
            "values": ", ".join(f"{x:g}" for x in p.values)}


def _mitsuba():
    if "mitsuba" not in sys.modules or sys.modules["mitsuba"].variant() is None:
        from pipescan.backend import active

        active()
    return sys.modules["mitsuba"]


def _active_mode() -> str:
    variant = _mitsuba().variant()
    return "spectral" if "spectral" in variant else "mono" if "mono" in variant else "rgb"


def _main() -> None:
    """Print each material's recorded and re-derived RGB values, and its albedo at 650/940 nm."""
    for name in list_materials():
        m = load_material(name)
        print(f"{name} ({m.model})")
        for key, rgb in derived_rgb(m).items():
            rec = m.parameters[key].rgb
            ok = "ok" if np.allclose(rec, rgb, atol=1e-3) else "DIFFERS"
            print(f"  {key}: rgb: [{', '.join(f'{c:.4f}' for c in rgb)}]   (file: {list(rec)}, {ok})")
        for wl in (LASER_WAVELENGTH_NM, 940.0):
            try:
                print(f"  reflectance_at({wl:g} nm) = {m.reflectance_at(wl):.4f}")
            except ValueError as exc:
                print(f"  reflectance_at({wl:g} nm): {exc}")


if __name__ == "__main__":
    _main()
