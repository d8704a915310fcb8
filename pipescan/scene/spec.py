"""The pipe-network spec: a YAML file describing a chain of pipe segments, validated completely.

Units are explicit in every key: lengths in millimetres (``_mm``), angles in degrees (``_deg``).
Inside pipescan everything is converted to metres and radians. See ``docs/scene-spec.md`` for the
format with examples; the short form::

    name: study_course
    bore_mm: 100            # inner diameter, 20..1000 mm
    wall_mm: 4              # wall thickness
    material: machined_steel
    segments:
      - {kind: straight, length_mm: 1000}
      - {kind: tee, branch: right, run: open, follow: run}
      - {kind: elbow, angle_deg: 90, bend_radius_mm: 150, turn: right}
      - {kind: straight, length_mm: 500,
         features: [{kind: crack, at_mm: 250, angle_deg: 90, length_mm: 30, width_mm: 1}]}
      - {kind: closed_end}

Segments form a chain: each starts where the previous one ended, along its axis. A tee has legs
(``run`` straight on, and one or more ``branch`` sides); the chain, and the robot, continue along the
``follow`` leg, and every other leg is a stub of ``stub_length_mm`` ending ``open`` or ``capped``.
Crack, obstacle, dent and ovality are *features* on a straight segment, placed ``at_mm`` from its
start, so that their overlap and their fit within the segment can be checked.

Every error names the segment, the field, the value and what is allowed (:class:`ConfigError`).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path


from ..errors import ConfigError, require

NAME_RE = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]{0,99}")
SIDES = ("left", "right", "up", "down")
BORE_RANGE_MM = (20.0, 1000.0)

# Each kind: its allowed keys (beyond "kind") and defaults.
REQUIRED = "<required>"  # marks keys that have no default

SEGMENT_KEYS = {
    "straight": {"length_mm": REQUIRED, "bore_mm": None, "wall_mm": None, "material": None, "features": ()},
    "elbow": {"angle_deg": REQUIRED, "bend_radius_mm": REQUIRED, "turn": REQUIRED, "wall_mm": None, "material": None},
    "tee": {
        "branch": REQUIRED,
        "run": "open",
        "follow": "run",
        "length_mm": None,
        "stub_length_mm": None,
        "stub_end": "open",
        "wall_mm": None,
        "material": None,
    },
    "reducer": {"length_mm": REQUIRED, "to_bore_mm": REQUIRED, "wall_mm": None, "material": None},
    "coupling": {"length_mm": REQUIRED, "bore_mm": REQUIRED, "wall_mm": None, "material": None},
    "closed_end": {"wall_mm": None, "material": None},
}
FEATURE_KEYS = {
    "crack": {"at_mm": REQUIRED, "angle_deg": REQUIRED, "length_mm": REQUIRED, "width_mm": REQUIRED, "orientation": "axial"},
    "obstacle": {
        "at_mm": REQUIRED,
        "shape": REQUIRED,
        "size_mm": REQUIRED,
        "angle_deg": 270.0,
        "radial_mm": None,
        "material": None,
    },
    "dent": {"at_mm": REQUIRED, "angle_deg": REQUIRED, "depth_mm": REQUIRED, "length_mm": REQUIRED, "width_deg": 60.0},
    "ovality": {"at_mm": REQUIRED, "length_mm": REQUIRED, "ovality": REQUIRED, "angle_deg": 0.0},
}
TOP_KEYS = {
    "name": REQUIRED,
    "description": "",
    "bore_mm": 100.0,
    "wall_mm": 4.0,
    "material": "machined_steel",
    "chord_tol_mm": 0.01,
    "start": None,
    "segments": REQUIRED,
}
START_KEYS = {"position_mm": (0.0, 0.0, 0.0), "heading_deg": 0.0, "pitch_deg": 0.0}


@dataclass(frozen=True)
class Feature:
    kind: str
    params: dict  # validated, SI units (metres, radians); see FEATURE_KEYS for the names


@dataclass(frozen=True)
class Segment:
    index: int
    kind: str
    bore_m: float  # inner diameter at the segment start
    wall_m: float
    material: str
    params: dict  # validated, SI units
    features: tuple = ()

    @property
    def where(self) -> str:
        return f"segments[{self.index}] ({self.kind})"


@dataclass(frozen=True)
class NetworkSpec:
    name: str
    description: str
    bore_m: float
    wall_m: float
    material: str
    chord_tol_m: float
    start_position_m: tuple
    start_heading_rad: float
    start_pitch_rad: float
    segments: tuple = field(default_factory=tuple)
    source: str | None = None


def _num(where, key, value, lo=None, hi=None, lo_open=False, allowed=None):
    ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    if ok and lo is not None:
        ok = value > lo if lo_open else value >= lo
    if ok and hi is not None:
        ok = value <= hi
    if not ok:
        if allowed is None:
            lo_s = "" if lo is None else (f"> {lo}" if lo_open else f">= {lo}")
            hi_s = "" if hi is None else f"<= {hi}"
            allowed = "a finite number " + " and ".join(s for s in (lo_s, hi_s) if s)
        raise ConfigError(where, key, value, allowed)
    return float(value)


def _choice(where, key, value, choices):
    require(value in choices, where, key, value, f"one of {list(choices)}")
    return value


def _check_keys(where, given: dict, allowed: dict, what: str):
    if not isinstance(given, dict):
        raise ConfigError(where, what, given, "a mapping of keys to values")
    for k in given:
        if k not in allowed:
            raise ConfigError(where, k, given[k], f"a known key for {what}: {sorted(allowed)}")
    out = dict(allowed)
    out.update(given)
    for k, v in out.items():
        if v is REQUIRED:
            raise ConfigError(where, k, "<missing>", f"a value for the required key '{k}'")
    return out


def _material(where, value, known, base_dir=None):
    """A material name from materials/, or the path of a material file relative to the spec."""
    require(isinstance(value, str) and value, where, "material", value, "a material name or a material file path")
    from ..materials import is_material_path

    if is_material_path(value):
        p = Path(value).expanduser()
        if not p.is_absolute():
            p = (Path(base_dir) if base_dir is not None else Path.cwd()) / p
        p = p.resolve()
        require(p.is_file(), where, "material", value, f"an existing material file (looked for {p})")
        from ..materials import load_material

        load_material(str(p))  # validates the file; its errors name it
        return str(p)
    if known is not None:
        require(value in known, where, "material", value,
                f"a material in materials/: {sorted(known)}, or a material file path (*.yaml) relative to the spec")
    return value


def _known_materials():
    from ..paths import materials_dir

    d = materials_dir()
    return {p.stem for p in d.glob("*.yaml")} if d.is_dir() else None


def parse_spec(data: dict, source: str | None = None, known_materials=None) -> NetworkSpec:
    """Validate a spec mapping completely and return a :class:`NetworkSpec` (SI units)."""
    if known_materials is None:
        known_materials = _known_materials()
    top = _check_keys("network", data, TOP_KEYS, "the network")
    require(isinstance(top["name"], str) and top["name"], "network", "name", top["name"], "a non-empty string")
    # The name becomes file names (<name>.xml, <name>.png, ...): it must stay inside the output folder.
    require(bool(NAME_RE.fullmatch(top["name"])) and ".." not in top["name"], "network", "name", top["name"],
            "a file-name-safe name: letters, digits, '_', '-' and '.', starting with a letter or digit, at most 100 "
            "characters, no '..' and no '/'")
    bore = _num("network", "bore_mm", top["bore_mm"], *BORE_RANGE_MM)
    wall = _num("network", "wall_mm", top["wall_mm"], 0.0, 100.0, lo_open=True)
    tol = _num("network", "chord_tol_mm", top["chord_tol_mm"], 0.0, 10.0, lo_open=True)
    base_dir = Path(source).parent if source else None
    material = _material("network", top["material"], known_materials, base_dir)
    start = _check_keys("network.start", top["start"] or {}, START_KEYS, "start")
    pos = start["position_mm"]
    require(
        isinstance(pos, (list, tuple)) and len(pos) == 3 and all(isinstance(v, (int, float)) for v in pos),
        "network.start", "position_mm", pos, "three numbers [x, y, z] in mm",
    )
    heading = _num("network.start", "heading_deg", start["heading_deg"], -360, 360)
    pitch = _num("network.start", "pitch_deg", start["pitch_deg"], -90, 90)
    segs_in = top["segments"]
    require(isinstance(segs_in, list) and len(segs_in) >= 1, "network", "segments", segs_in, "a list of at least one segment")

    segments = []
    cur_bore = bore / 1000
    for i, raw in enumerate(segs_in):
        kind = raw.get("kind") if isinstance(raw, dict) else None
        where = f"segments[{i}] ({kind})"
        require(kind in SEGMENT_KEYS, f"segments[{i}]", "kind", kind, f"one of {list(SEGMENT_KEYS)}")
        if kind == "closed_end":
            require(i == len(segs_in) - 1, where, "kind", kind, "closed_end only as the last segment")
        s = _check_keys(where, {k: v for k, v in raw.items() if k != "kind"}, SEGMENT_KEYS[kind], kind)
        wall_m = (_num(where, "wall_mm", s["wall_mm"], 0.0, 100.0, lo_open=True) if s["wall_mm"] is not None else wall) / 1000
        mat = _material(where, s["material"], known_materials, base_dir) if s["material"] is not None else material
        R = cur_bore / 2
        p = {}
        seg_bore = cur_bore
        if kind == "straight":
            p["length"] = _num(where, "length_mm", s["length_mm"], 0.0, lo_open=True) / 1000
            if s["bore_mm"] is not None:
                b = _num(where, "bore_mm", s["bore_mm"], *BORE_RANGE_MM) / 1000
                require(
                    abs(b - cur_bore) < 1e-9, where, "bore_mm", s["bore_mm"],
                    f"the incoming bore {cur_bore * 1000:g} mm (use a reducer to change the diameter)",
                )
        elif kind == "elbow":
            p["angle"] = math.radians(_num(where, "angle_deg", s["angle_deg"], 1.0, 180.0))
            rb = _num(where, "bend_radius_mm", s["bend_radius_mm"], 0.0, lo_open=True) / 1000
            require(
                rb > R + wall_m, where, "bend_radius_mm", s["bend_radius_mm"],
                f"> the pipe's outer radius {(R + wall_m) * 1000:g} mm (bore/2 + wall), so the inner side does not fold",
            )
            p["bend_radius"] = rb
            p["turn"] = _choice(where, "turn", s["turn"], SIDES)
        elif kind == "tee":
            br = s["branch"]
            br = [br] if isinstance(br, str) else br
            require(
                isinstance(br, list) and len(br) >= 1 and all(b in SIDES for b in br) and len(set(br)) == len(br),
                where, "branch", s["branch"], f"a side or a list of distinct sides from {list(SIDES)}",
            )
            p["branches"] = tuple(br)
            p["run"] = _choice(where, "run", s["run"], ("open", "capped"))
            legs = (("run",) if p["run"] == "open" else ()) + p["branches"]
            p["follow"] = _choice(where, "follow", s["follow"], legs)
            min_len = 2 * (R + wall_m)
            length = s["length_mm"] if s["length_mm"] is not None else max(2 * cur_bore, min_len) * 1000
            p["length"] = _num(where, "length_mm", length, 0.0, lo_open=True) / 1000
            require(
                p["length"] >= min_len - 1e-12, where, "length_mm", length,
                f">= {min_len * 1000:g} mm (2 x outer radius) so the branch fits in the tee body",
            )
            stub = s["stub_length_mm"] if s["stub_length_mm"] is not None else 2 * cur_bore * 1000
            p["stub_length"] = _num(where, "stub_length_mm", stub, 0.0) / 1000
            p["stub_end"] = _choice(where, "stub_end", s["stub_end"], ("open", "capped"))
        elif kind == "reducer":
            p["length"] = _num(where, "length_mm", s["length_mm"], 0.0, lo_open=True) / 1000
            to = _num(where, "to_bore_mm", s["to_bore_mm"], *BORE_RANGE_MM) / 1000
            require(abs(to - cur_bore) > 1e-9, where, "to_bore_mm", s["to_bore_mm"], f"a bore different from the incoming {cur_bore * 1000:g} mm")
            half_angle = math.degrees(math.atan(abs(to - cur_bore) / 2 / p["length"]))
            require(half_angle <= 60, where, "length_mm", s["length_mm"], f"long enough that the cone half-angle ({half_angle:.0f} deg) is <= 60 deg")
            p["to_bore"] = to
        elif kind == "coupling":
            p["length"] = _num(where, "length_mm", s["length_mm"], 0.0, lo_open=True) / 1000
            b = _num(where, "bore_mm", s["bore_mm"], *BORE_RANGE_MM) / 1000
            require(b > cur_bore, where, "bore_mm", s["bore_mm"], f"> the incoming bore {cur_bore * 1000:g} mm (a coupling is a short wider section)")
            p["bore"] = b
        feats = []
        if kind == "straight":
            feats = _parse_features(where, s["features"], p["length"], cur_bore, wall_m, mat, known_materials, base_dir)
        segments.append(Segment(i, kind, seg_bore, wall_m, mat, p, tuple(feats)))
        if kind == "reducer":
            cur_bore = p["to_bore"]
    return NetworkSpec(
        name=top["name"],
        description=str(top["description"] or ""),
        bore_m=bore / 1000,
        wall_m=wall / 1000,
        material=material,
        chord_tol_m=tol / 1000,
        start_position_m=tuple(float(v) / 1000 for v in pos),
        start_heading_rad=math.radians(heading),
        start_pitch_rad=math.radians(pitch),
        segments=tuple(segments),
        source=source,
    )


def _parse_features(seg_where, feats, seg_len, bore, wall, seg_mat, known_materials, base_dir=None):
    require(isinstance(feats, (list, tuple)), seg_where, "features", feats, "a list of features")
    R = bore / 2
    out = []
    for j, raw in enumerate(feats):
        kind = raw.get("kind") if isinstance(raw, dict) else None
        where = f"{seg_where}.features[{j}] ({kind})"
        require(kind in FEATURE_KEYS, f"{seg_where}.features[{j}]", "kind", kind, f"one of {list(FEATURE_KEYS)}")
        f = _check_keys(where, {k: v for k, v in raw.items() if k != "kind"}, FEATURE_KEYS[kind], kind)
        p = {"at": _num(where, "at_mm", f["at_mm"], 0.0, seg_len * 1000) / 1000}
        if kind == "crack":
            p["angle"] = math.radians(_num(where, "angle_deg", f["angle_deg"], -360, 360))
            p["length"] = _num(where, "length_mm", f["length_mm"], 0.0, lo_open=True) / 1000
            p["width"] = _num(where, "width_mm", f["width_mm"], 0.0, lo_open=True) / 1000
            o = f["orientation"]
            if o in ("axial", "circumferential"):
                o = 0.0 if o == "axial" else 90.0
            o = _num(where, "orientation", o, -180, 180, allowed="'axial', 'circumferential' or an angle in degrees from the axis, -180..180")
            p["orientation"] = math.radians(o)
            require(p["width"] < p["length"], where, "width_mm", f["width_mm"], f"< the crack length {p['length'] * 1000:g} mm")
            ax = abs(math.cos(p["orientation"])) * p["length"] + abs(math.sin(p["orientation"])) * p["width"]
            circ = abs(math.sin(p["orientation"])) * p["length"]
            require(circ <= R, where, "length_mm", f["length_mm"], f"a circumferential extent <= the bore radius {R * 1000:g} mm")
            p["extent"] = (p["at"] - ax / 2, p["at"] + ax / 2)
        elif kind == "obstacle":
            p["shape"] = _choice(where, "shape", f["shape"], ("sphere", "box", "cylinder"))
            size = f["size_mm"]
            size = [size] if isinstance(size, (int, float)) else size
            need = {"sphere": 1, "box": 3, "cylinder": 2}[p["shape"]]
            names = {"sphere": "[diameter]", "box": "[length, width, height]", "cylinder": "[diameter, length]"}[p["shape"]]
            require(
                isinstance(size, (list, tuple)) and len(size) == need and all(isinstance(v, (int, float)) and v > 0 for v in size),
                where, "size_mm", f["size_mm"], f"{need} positive number(s) {names} in mm",
            )
            p["size"] = tuple(v / 1000 for v in size)
            p["angle"] = math.radians(_num(where, "angle_deg", f["angle_deg"], -360, 360))
            sz = p["size"]
            # Half extents along the axis, across it (tangential) and radially.
            half_l, half_w, half_h = {
                "sphere": (sz[0] / 2,) * 3,
                "box": (sz[0] / 2, sz[1] / 2, sz[2] / 2) if len(sz) == 3 else (0, 0, 0),
                "cylinder": (sz[-1] / 2, sz[0] / 2, sz[0] / 2),
            }[p["shape"]]
            require(
                2 * half_h < 2 * R and 2 * half_w < 2 * R, where, "size_mm", f["size_mm"],
                f"an obstacle that fits inside the {2 * R * 1000:g} mm bore without cutting through the wall",
            )
            # By default the obstacle rests on the wall at angle_deg: its centre is R - half height off axis.
            radial = f["radial_mm"] / 1000 if f["radial_mm"] is not None else R - half_h
            p["radial"] = _num(where, "radial_mm", radial * 1000, 0.0, R * 1000) / 1000
            require(
                math.hypot(p["radial"] + half_h, half_w) <= R + wall * 0.999 and 2 * half_h < 2 * R,
                where, "size_mm", f["size_mm"], f"an obstacle that fits inside the {2 * R * 1000:g} mm bore without cutting through the wall",
            )
            p["material"] = _material(where, f["material"], known_materials, base_dir) if f["material"] is not None else seg_mat
            p["extent"] = (p["at"] - half_l, p["at"] + half_l)
        elif kind == "dent":
            p["angle"] = math.radians(_num(where, "angle_deg", f["angle_deg"], -360, 360))
            p["depth"] = _num(where, "depth_mm", f["depth_mm"], 0.0, R * 1000 / 2, lo_open=True) / 1000
            p["length"] = _num(where, "length_mm", f["length_mm"], 0.0, lo_open=True) / 1000
            p["width"] = math.radians(_num(where, "width_deg", f["width_deg"], 1.0, 180.0))
            p["extent"] = (p["at"] - p["length"] / 2, p["at"] + p["length"] / 2)
        elif kind == "ovality":
            p["length"] = _num(where, "length_mm", f["length_mm"], 0.0, lo_open=True) / 1000
            p["ovality"] = _num(where, "ovality", f["ovality"], 0.0, 0.5, lo_open=True, allowed="(Dmax - Dmin) / D in (0, 0.5]")
            p["angle"] = math.radians(_num(where, "angle_deg", f["angle_deg"], -360, 360))
            p["extent"] = (p["at"] - p["length"] / 2, p["at"] + p["length"] / 2)
        lo, hi = p["extent"]
        require(
            lo >= -1e-12 and hi <= seg_len + 1e-12, where, "at_mm", f["at_mm"],
            f"a position where the whole {kind} ({(hi - lo) * 1000:g} mm long) lies within the segment's {seg_len * 1000:g} mm",
        )
        for other in out:
            olo, ohi = other.params["extent"]
            if lo < ohi and olo < hi:
                raise ConfigError(
                    where, "at_mm", f["at_mm"],
                    f"a position that does not overlap the {other.kind} at {other.params['at'] * 1000:g} mm "
                    f"(spanning {olo * 1000:g}..{ohi * 1000:g} mm)",
                )
        out.append(Feature(kind, p))
    return out


def load_spec(path) -> NetworkSpec:
    """Read and validate a spec file; errors name the file too."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError("spec", "path", str(path), "an existing YAML file")
    from ..config import read_yaml

    data = read_yaml(path, "spec")  # 1e-3 is a number; errors name the file, never its text
    require(isinstance(data, dict), str(path), "document", type(data).__name__, "a mapping at the top level")
    return parse_spec(data, source=str(path))
