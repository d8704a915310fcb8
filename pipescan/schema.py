"""A JSON Schema of the render config, for editors (``python -m pipescan.schema > config.schema.json``).

It is derived from the same dataclass annotations that :func:`pipescan.config.check_fields` checks,
so it cannot drift from the validation: types and known keys per section. Ranges, and the checks
across fields, stay with the owning modules (``python -m pipescan.render`` is the full check).
Point an editor at it, e.g. for the YAML language server: ``# yaml-language-server: $schema=config.schema.json``.
"""

from __future__ import annotations

import dataclasses
import json
import sys
import types
import typing


def _type(tp, finite=True) -> dict:
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        return {"anyOf": [_type(a, finite) for a in typing.get_args(tp)]}
    if tp is type(None):
        return {"type": "null"}
    if tp is float:
        return {"type": "number"}
    if tp is bool:
        return {"type": "boolean"}
    if tp is int:
        return {"type": "integer"}
    if tp is str:
        return {"type": "string"}
    if tp is tuple or origin is tuple:
        return {"type": "array", "items": {"type": "number"} if finite else {}}
    if tp is dict or origin is dict:
        return {"type": "object"}
    if dataclasses.is_dataclass(tp):
        return dataclass_schema(tp, finite)
    return {}


def dataclass_schema(cls, finite=True, skip=()) -> dict:
    hints = typing.get_type_hints(cls)
    props = {f.name: _type(hints.get(f.name, object), finite) for f in dataclasses.fields(cls) if f.name not in skip}
    return {"type": "object", "properties": props, "additionalProperties": False}


def config_schema() -> dict:
    from .camera.lasers import LaserConfig, LedRingConfig
    from .camera.optics import CameraConfig
    from .camera.sensor import SensorConfig
    from .render import LIMITS, SECTIONS
    from .ringhead import RingHead
    from .tof.presets import ToFPreset
    from .trajectory import TrajectoryConfig

    sensor = dataclass_schema(SensorConfig, finite=False, skip=("exposure_s",))
    sensor["properties"]["preset"] = {"type": "string", "description": "a preset name or a .yaml path"}
    tof = dataclass_schema(ToFPreset, finite=False)
    camera = dataclass_schema(CameraConfig)
    # a number of seconds or "auto" (metered on the first frame); the annotation says only float | str
    camera["properties"]["exposure_s"] = {"anyOf": [{"type": "number", "exclusiveMinimum": 0}, {"const": "auto"}],
                                          "description": "exposure time, s, or 'auto'"}
    tof["properties"]["preset"] = {"type": "string", "description": "a preset name or a .yaml path"}
    props = {
        "network": {"type": "string", "description": "a scene name (scenes/) or the path of a spec .yaml"},
        "description": {"type": "string"},
        "seed": {"type": "integer", "minimum": 0},
        "chord_tol_mm": {"type": "number", "exclusiveMinimum": 0, "maximum": 10},
        "backend": {"type": "object", "additionalProperties": False,
                    "properties": {"variant": {"type": ["string", "null"]}, "mode": {"enum": ["rgb", "spectral", "mono"]}}},
        "trajectory": dataclass_schema(TrajectoryConfig),
        "ring_head": dataclass_schema(RingHead),
        "camera": camera,
        "laser": dataclass_schema(LaserConfig),
        "led": dataclass_schema(LedRingConfig),
        "render": {"type": "object", "additionalProperties": False,
                   "properties": {"spp": {"anyOf": [{"type": "integer", "minimum": 1}, {"const": "auto"}]},
                                  "noise_target": {"type": "number", "exclusiveMinimum": 0, "maximum": 1},
                                  "max_passes": {"type": "integer", "minimum": 2}, "max_depth": {"type": "integer"},
                                  "integrator": {"type": "string"}, "estimator": {"type": "string"},
                                  "glow_cache_px": {"anyOf": [{"type": "integer", "minimum": 0}, {"const": "auto"}]},
                                  "glow_cache_paths": {"type": "integer", "minimum": 1},
                                  "ghost_spots": {"type": "integer", "minimum": 0},
                                  "glossy_paths": {"type": "integer", "minimum": 1},
                                  "light_paths": {"type": "integer", "minimum": 0}}},
        "sensor": sensor,
        "tof": tof,
        "limits": {"type": "object", "additionalProperties": False,
                   "properties": {k: {"type": "number" if isinstance(v, float) else "integer", "exclusiveMinimum": 0,
                                      "description": f"default {v}"} for k, v in LIMITS.items()}},
    }
    assert set(props) == SECTIONS, set(props) ^ SECTIONS
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", "title": "pipescan render config",
            "type": "object", "required": ["network"], "properties": props, "additionalProperties": False}


if __name__ == "__main__":
    json.dump(config_schema(), sys.stdout, indent=2)
    print()
