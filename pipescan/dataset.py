"""Reading a rendered run back: frames as detector inputs, with their ground truth.

``load_run(DIR)`` returns one :class:`RunFrame` per frame written by ``python -m pipescan.render``:
the sensor image as a :class:`~pipescan.frames.CameraFrame` (with the metadata detectors need:
``K``, ``dist``, poses, ring head, sensor), the ToF table as a :class:`~pipescan.frames.RangeFrame`,
and the frame's ground truth. ``load_manifest(DIR)`` gives the run's manifest
(:mod:`pipescan.manifest`) and ``load_tables(DIR)`` its Parquet tables (:mod:`pipescan.tables`).

``load_run`` warns (:class:`IncompleteRunWarning`) when the run did not complete (killed, failed or
still running: resume it with ``--resume``) and refuses a mixed dataset (:class:`MixedRunError`):
frames whose config hash is not the manifest's, or frames beyond the planned ones.
"""

from __future__ import annotations

import json
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .frames import CameraFrame, RangeFrame


@dataclass
class RunFrame:
    index: int
    s_m: float
    truth: dict
    camera: CameraFrame | None
    tof: RangeFrame | None


def _arrays(meta: dict, keys) -> dict:
    out = dict(meta)
    for k in keys:
        if k in out and out[k] is not None:
            out[k] = np.asarray(out[k], dtype=float)
    return out


def load_frame(run_dir, index: int) -> RunFrame:
    import cv2

    fdir = Path(run_dir) / "frames"
    meta = json.loads((fdir / f"frame_{index:05d}.json").read_text())
    cam = tof = None
    png = fdir / f"cam_{index:05d}.png"
    if png.exists() and "camera" in meta:
        img = cv2.imread(str(png), cv2.IMREAD_UNCHANGED)
        if img.ndim == 3:
            img = img[..., ::-1].copy()  # BGR on disk order -> RGB
        cam_meta = _arrays(meta["camera"], ("K", "dist", "T_robot_from_camera", "T_world_from_robot"))
        cam = CameraFrame(image=img, meta=cam_meta)
    npz = fdir / f"tof_{index:05d}.npz"
    if npz.exists() and "tof" in meta:
        with np.load(npz) as d:
            table = {k: d[k] for k in d.files}
        tmeta = _arrays(meta["tof"], ("T_world_from_robot",))
        if tmeta.get("no_return_value") is None:  # JSON null: the preset's value was NaN or inf
            tmeta["no_return_value"] = float(tmeta.get("preset_config", {}).get("firmware", {}).get("no_return_value_m") or np.nan)
        tof = RangeFrame(table=table, meta=tmeta)
    return RunFrame(meta["frame"], meta["s_m"], meta["truth"], cam, tof)


class IncompleteRunWarning(UserWarning):
    """The run has not completed: some frames are missing."""


class MixedRunError(ValueError):
    """The folder holds frames of more than one run."""


def load_manifest(run_dir) -> dict | None:
    """The run's manifest (None for a run written before manifests existed)."""
    from .manifest import read_manifest

    return read_manifest(run_dir)


def load_tables(run_dir) -> dict[str, dict[str, np.ndarray]]:
    """``{"frames": {...}, "beams": {...}}``: the run's tables as numpy columns (those that exist)."""
    from .tables import BEAMS_TABLE, FRAMES_TABLE, read_table

    run_dir = Path(run_dir)
    return {name: read_table(run_dir, name) for name, f in (("frames", FRAMES_TABLE), ("beams", BEAMS_TABLE))
            if (run_dir / f).is_file()}


def check_run(run_dir) -> list[int]:
    """The indices of the run's complete frames, after checking the run is not mixed (raises
    :class:`MixedRunError`) and warning when it is incomplete."""
    run_dir = Path(run_dir)
    fdir = run_dir / "frames"
    idx = sorted(int(p.stem.split("_")[1]) for p in fdir.glob("frame_*.json"))
    m = load_manifest(run_dir)
    if m is None:
        return idx
    want = m.get("config_sha256")
    planned = {k for k, *_ in m.get("frames", [])} or set(range(int(m.get("expected_frames") or 0)))
    mixed = []
    for i in idx:
        try:
            h = json.loads((fdir / f"frame_{i:05d}.json").read_text()).get("config_sha256")
        except ValueError:
            h = None
        if h != want or i not in planned:
            mixed.append(i)
    if mixed:
        raise MixedRunError(f"{run_dir}: frames {mixed[:10]}{'...' if len(mixed) > 10 else ''} do not belong to the "
                            f"run its manifest describes (config sha256 {str(want)[:12]}...): the folder mixes runs")
    expected = int(m.get("expected_frames") or 0)
    if m.get("status") != "complete" or len(idx) < expected:
        warnings.warn(f"{run_dir}: incomplete run (status {m.get('status')}, {len(idx)} of {expected} frames); "
                      "continue it with python -m pipescan.render CONFIG --out DIR --resume",
                      IncompleteRunWarning, stacklevel=3)
    return idx


def load_run(run_dir) -> list[RunFrame]:
    """Every frame of a run (see the module doc for the checks)."""
    return [load_frame(run_dir, i) for i in check_run(run_dir)]
