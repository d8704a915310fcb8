"""The dataset manifest: ``DIR/manifest.json``, written first and updated last.

It makes a rendered folder self-describing::

    format: "pipescan-dataset", schema_version: 1
    status: running | complete | failed       (failed: with "error")
    config: the config as given (after --set), resolved: the parts it resolved to (presets, defaults)
    config_sha256: sha256 of the canonical JSON of {config, resolved}
    seed, expected_frames, frames_done, frames ([index, s_m] of every planned frame)
    pipescan, pipescan_source, versions, backend (Mitsuba variant, LLVM), machine, network, command
    created, updated (UTC, ISO 8601)

Every frame JSON carries the same ``config_sha256``, so frames of another run are detected
(:func:`pipescan.dataset.load_run` refuses a mixed dataset). ``--overwrite`` only deletes a folder
that holds a manifest (:func:`is_dataset`).
"""

from __future__ import annotations

import datetime
import hashlib
import json
from pathlib import Path

FORMAT = "pipescan-dataset"
SCHEMA_VERSION = 1
MANIFEST = "manifest.json"
LOCK = ".pipescan.lock"
STATUSES = ("running", "complete", "failed")


def canonical_json(obj) -> str:
    """Sorted keys, no spaces, NaN/inf as null: the same object always gives the same text."""
    from .io import _finite, _json_default

    return json.dumps(_finite(obj), sort_keys=True, separators=(",", ":"), default=_json_default, allow_nan=False)


def sha256(obj) -> str:
    return hashlib.sha256(canonical_json(obj).encode()).hexdigest()


def now() -> str:
    return datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")


def read_manifest(run_dir) -> dict | None:
    """The manifest of ``run_dir``, or None when it has none (or not a pipescan one)."""
    p = Path(run_dir) / MANIFEST
    try:
        m = json.loads(p.read_text())
    except (OSError, ValueError):
        return None
    return m if isinstance(m, dict) and m.get("format") == FORMAT else None


def is_dataset(run_dir) -> bool:
    """Whether ``run_dir`` holds a pipescan dataset: a manifest, or (written before manifests
    existed) a ``run.json`` with pipescan's keys beside a ``frames/`` folder."""
    run_dir = Path(run_dir)
    if read_manifest(run_dir) is not None:
        return True
    try:
        legacy = json.loads((run_dir / "run.json").read_text())
    except (OSError, ValueError):
        return False
    return isinstance(legacy, dict) and {"pipescan", "config", "seed"} <= legacy.keys() and (run_dir / "frames").is_dir()


def write_manifest(run_dir, manifest: dict) -> None:
    from .io import write_json

    manifest = dict(manifest, updated=now())
    write_json(Path(run_dir) / MANIFEST, manifest)
