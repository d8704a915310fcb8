"""Where pipescan finds its data folders (``scenes/``, ``materials/``).

The search path, first match wins:

1. every folder in ``PIPESCAN_DATA`` (``os.pathsep``-separated, like ``PATH``), in order;
2. the source checkout beside the package (an editable install: ``<repo>/scenes``, ``<repo>/materials``);
3. the data shipped inside the package (``pipescan/data/``, filled by ``pip install .`` and wheels).

A scene name (``network: straight``) is looked up as ``<root>/scenes/<name>.yaml`` in each root in
turn, so a user folder in ``PIPESCAN_DATA`` can add scenes or shadow the shipped ones. Materials
come from the first root that has a ``materials/`` folder.
"""

from __future__ import annotations

import os
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent
PRESETS_DIR = PACKAGE_DIR / "presets"
SHIPPED_DATA = PACKAGE_DIR / "data"


def data_roots() -> list[Path]:
    """The ordered search path (see the module doc); only folders that exist."""
    roots = [Path(p) for p in os.environ.get("PIPESCAN_DATA", "").split(os.pathsep) if p]
    checkout = PACKAGE_DIR.parent
    if (checkout / "pyproject.toml").is_file():  # a source checkout, not site-packages
        roots.append(checkout)
    roots.append(SHIPPED_DATA)
    out = []
    for r in roots:
        if r.is_dir() and ((r / "scenes").is_dir() or (r / "materials").is_dir()) and r not in out:
            out.append(r)
    return out


def data_root() -> Path:
    """The first root of the search path (``PIPESCAN_DATA``'s first folder when it is set)."""
    env = [p for p in os.environ.get("PIPESCAN_DATA", "").split(os.pathsep) if p]
    if env:
        return Path(env[0])
    roots = data_roots()
    return roots[0] if roots else SHIPPED_DATA


def _first(sub: str) -> Path:
    for r in data_roots():
        if (r / sub).is_dir():
            return r / sub
    return data_root() / sub


def scenes_dir() -> Path:
    return _first("scenes")


def materials_dir() -> Path:
    return _first("materials")


def find_scene(name: str) -> Path | None:
    """``<root>/scenes/<name>.yaml`` in the first root that has it, else None."""
    if not name or "/" in name or "\\" in name or name.startswith("."):
        return None
    for r in data_roots():
        p = r / "scenes" / f"{name}.yaml"
        if p.is_file():
            return p
    return None


def scene_names() -> list[str]:
    names = set()
    for r in data_roots():
        names |= {p.stem for p in (r / "scenes").glob("*.yaml")}
    return sorted(names)
