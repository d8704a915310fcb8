"""Run configs: YAML files with dotted-key overrides (``--set camera.distance_m=0.2``).

A config is a plain nested mapping; each part (``trajectory``, ``camera``, ``tof``, ...) is turned
into its frozen dataclass by the module that owns it, which validates it and names bad fields.

YAML is read with :func:`read_yaml`: a safe loader that reads ``1e-3`` as a number (YAML 1.1 wants
``1.0e-3``), refuses files that are not UTF-8 text or are larger than ``PIPESCAN_MAX_YAML_BYTES``
(default 1 MB), and refuses documents whose size after alias expansion exceeds
``PIPESCAN_MAX_YAML_NODES`` (default 100,000 values), so that an alias bomb fails at once. Errors
name the file and the line, never its contents.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import os
import re
import types
import typing
from pathlib import Path

import yaml

from .errors import ConfigError

MAX_YAML_BYTES = 1_000_000
MAX_YAML_NODES = 100_000


class Loader(yaml.SafeLoader):
    """The safe loader, with YAML 1.2's floats: ``1e-3``, ``5E6`` and ``.5`` are numbers."""


Loader.yaml_implicit_resolvers = {k: list(v) for k, v in yaml.SafeLoader.yaml_implicit_resolvers.items()}
Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                    |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
                    |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
                    |[-+]?\.(?:inf|Inf|INF)
                    |\.(?:nan|NaN|NAN))$""", re.X),
    list("-+0123456789."),
)


def _limit(env: str, default: int) -> int:
    v = os.environ.get(env)
    if v is None:
        return default
    try:
        n = int(v)
    except ValueError:
        raise ConfigError("environment", env, v, "a positive integer") from None
    if n < 1:
        raise ConfigError("environment", env, v, "a positive integer")
    return n


def count_values(obj, cap: int, where: str) -> int:
    """Count the values of a loaded document as if its aliases were expanded; refuse above ``cap``."""
    n = 0
    stack = [obj]
    while stack:
        o = stack.pop()
        n += 1
        if n > cap:
            raise ConfigError(where, "document", f"more than {cap} values after alias expansion",
                              f"at most {cap} (raise PIPESCAN_MAX_YAML_NODES to allow more)")
        if isinstance(o, dict):
            stack.extend(o.keys())
            stack.extend(o.values())
        elif isinstance(o, (list, tuple)):
            stack.extend(o)
        elif isinstance(o, str) and len(o) > 10_000:
            n += len(o) // 100
    return n


def parse_yaml(text: str, where: str):
    """Parse YAML text with :class:`Loader`; errors give the line and column, not the text."""
    try:
        data = yaml.load(text, Loader=Loader)  # noqa: S506 (Loader is a SafeLoader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f"line {mark.line + 1}, column {mark.column + 1}" if mark is not None else "somewhere"
        problem = getattr(exc, "problem", None) or "a syntax error"
        raise ConfigError(where, "yaml", f"{problem} at {at}", "valid YAML") from None
    count_values(data, _limit("PIPESCAN_MAX_YAML_NODES", MAX_YAML_NODES), where)
    return data


def read_yaml(path, what: str = "config"):
    """Read a YAML file safely (see the module doc); errors name ``path``, never its contents."""
    path = Path(path)
    where = f"{what} file {path}"
    if not path.is_file():
        raise ConfigError(what, "path", str(path), "an existing YAML file")
    cap = _limit("PIPESCAN_MAX_YAML_BYTES", MAX_YAML_BYTES)
    try:
        with open(path, "rb") as fh:
            raw = fh.read(cap + 1)
    except OSError as exc:
        raise ConfigError(what, "path", str(path), f"a readable file ({exc.strerror})") from None
    if len(raw) > cap:
        raise ConfigError(what, "path", str(path), f"a YAML file of at most {cap} bytes (PIPESCAN_MAX_YAML_BYTES)")
    if b"\x00" in raw:
        raise ConfigError(what, "path", str(path), "a YAML text file (this one is binary)")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ConfigError(what, "path", str(path), "a UTF-8 YAML text file (this one is not UTF-8)") from None
    return parse_yaml(text, where)


def load_config(path) -> dict:
    """Read a run config; a relative network spec path in it is relative to the config file.

    (A name from ``scenes/`` or a path that exists nowhere beside the file is left as written, so
    that the renderer's error names it.)"""
    path = Path(path)
    data = read_yaml(path, "config")
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(str(path), "document", type(data).__name__, "a mapping at the top level")
    net = data.get("network")
    if isinstance(net, str) and ("/" in net or net.endswith((".yaml", ".yml"))) and not Path(net).is_absolute():
        beside = path.parent / net
        if beside.is_file():
            data["network"] = str(beside)
    return data


def set_dotted(cfg: dict, key: str, value) -> dict:
    """Return a copy of ``cfg`` with ``key`` (e.g. ``"camera.distance_m"``) set to ``value``."""
    out = copy.deepcopy(cfg)
    parts = key.split(".")
    if not all(parts):
        raise ConfigError("override", key, value, "a dotted key such as camera.distance_m")
    node = out
    for i, p in enumerate(parts[:-1]):
        nxt = node.get(p)
        if nxt is None:
            nxt = node[p] = {}
        if not isinstance(nxt, dict):
            raise ConfigError("override", key, value, f"a key below a mapping, but {'.'.join(parts[: i + 1])} is {nxt!r}")
        node = nxt
    node[parts[-1]] = value
    return out


def apply_overrides(cfg: dict, overrides) -> dict:
    """Apply ``["a.b=1", "c=[1, 2]"]``; values are parsed as YAML (numbers, lists, null, strings)."""
    for item in overrides or ():
        if "=" not in item:
            raise ConfigError("override", item, None, "KEY=VALUE with a dotted KEY, e.g. camera.distance_m=0.2")
        key, raw = item.split("=", 1)
        try:
            value = parse_yaml(raw, f"override {key.strip()}")
        except ConfigError as exc:
            if exc.field != "yaml":
                raise
            value = raw
        cfg = set_dotted(cfg, key.strip(), value)
    return cfg


def check_keys(where: str, d: dict, allowed) -> None:
    """Refuse unknown keys, naming them and listing the allowed ones."""
    if not isinstance(d, dict):
        raise ConfigError(where, where, d, "a mapping")
    for k in d:
        if k not in allowed:
            raise ConfigError(where, k, d[k], f"one of {sorted(allowed)}")


def _is_num(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _type_ok(tp, v, finite=True) -> tuple[bool, str]:
    """Whether ``v`` fits the annotation ``tp``; and the allowed values in words."""
    origin = typing.get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = typing.get_args(tp)
        ok = [_type_ok(a, v, finite) for a in args if a is not type(None)]
        words = " or ".join(w for _, w in ok) + (" or null" if type(None) in args else "")
        return (v is None and type(None) in args) or any(o for o, _ in ok), words
    if tp is float:
        if finite:
            return _is_num(v), "a finite number"
        return isinstance(v, (int, float)) and not isinstance(v, bool), "a number"
    if tp is bool:
        return isinstance(v, bool), "true or false"
    if tp is int:
        return isinstance(v, int) and not isinstance(v, bool), "an integer"
    if tp is str:
        return isinstance(v, str), "a string"
    if tp is tuple or origin is tuple:
        if not finite:
            return isinstance(v, (list, tuple)), "a list"
        return isinstance(v, (list, tuple)) and all(_is_num(x) for x in v), "a list of finite numbers"
    if tp is dict or origin is dict:
        return isinstance(v, dict), "a mapping"
    if dataclasses.is_dataclass(tp):
        return isinstance(v, dict), "a mapping"
    return True, ""


def check_fields(cls, d: dict, where: str, finite: bool = True) -> None:
    """Refuse unknown keys and values of the wrong type for the dataclass ``cls``'s fields.

    Checks types only (a float field wants a finite number, an int field an integer, a tuple field
    a list of numbers); ranges are the dataclass's own ``__post_init__`` checks. Fields that are
    dataclasses themselves (sections) are checked the same way, one level down. ``finite=False``
    lets float fields take inf and NaN (where the owner gives them a meaning).
    """
    if not isinstance(d, dict):
        raise ConfigError(where, where, d, "a mapping")
    hints = typing.get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls)]
    check_keys(where, d, names)
    for k, v in d.items():
        tp = hints.get(k, object)
        ok, words = _type_ok(tp, v, finite)
        if not ok:
            raise ConfigError(where, k, v, words)
        if dataclasses.is_dataclass(tp):
            check_fields(tp, v, f"{where}.{k}", finite)
