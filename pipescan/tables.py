"""Analysis tables of a rendered run, as Parquet files at the dataset root.

- ``frames.parquet``: one row per frame: ``frame``, ``s_m``, the pose (``x_m``, ``y_m``, ``z_m`` and
  the 4x4 ``T_world_from_robot`` row-major as 16 columns ``T00``..``T33``) and the ground truth
  (``segment``, ``segment_kind``, ``diameter_m``, ``current_feature``, ``next_feature``,
  ``distance_to_next_m``, ``previous_feature``, ``distance_from_previous_m``); with converged camera
  frames (``render.spp: auto``) also ``render_passes``, ``render_converged``, ``render_noise_dots`` and
  ``render_noise_background`` (render sigma / sensor sigma).
- ``beams.parquet``: one row per beam per frame: ``frame``, ``beam_id``, ``phi_deg`` and, with a ToF
  ring, its table (``range_m``, ``status``, ``signal``, ``ambient``, ``sigma_m``, ``true_range_m``,
  ``hit_kind``, ``incidence_deg``); with a camera, the dot truth as ``dot_range_m``,
  ``dot_hit_kind``, ``dot_incidence_deg``.

Why Parquet: typed columns (float64 stays float64, so the ToF tables survive bit for bit), one file
per table, compressed, and read directly by pandas, polars, DuckDB, Arrow and R. HDF5 would be
heavier to depend on and less uniform across tools; CSV loses types and precision.

The tables are built from the per-frame files (which stay the source of truth), so a resumed run
gets the same tables as an uninterrupted one.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

FRAMES_TABLE = "frames.parquet"
BEAMS_TABLE = "beams.parquet"
TOF_COLUMNS = ("range_m", "status", "signal", "ambient", "sigma_m", "true_range_m", "hit_kind", "incidence_deg")


def _feature(f):
    return None if not f else f"{f.get('kind')}@{f.get('s_start_m')}"


def _tables(run_dir: Path):
    fdir = run_dir / "frames"
    idx = sorted(int(p.stem.split("_")[1]) for p in fdir.glob("frame_*.json"))
    frows, beams = [], []
    for k in idx:
        meta = json.loads((fdir / f"frame_{k:05d}.json").read_text())
        T = np.asarray(meta["T_world_from_robot"], dtype=float)
        t = meta.get("truth") or {}
        row = {"frame": k, "s_m": float(meta["s_m"]), "x_m": T[0, 3], "y_m": T[1, 3], "z_m": T[2, 3]}
        row |= {f"T{i}{j}": T[i, j] for i in range(4) for j in range(4)}
        row |= {"segment": t.get("segment"), "segment_kind": t.get("segment_kind"), "diameter_m": t.get("diameter_m"),
                "current_feature": _feature(t.get("current_feature")), "next_feature": _feature(t.get("next_feature")),
                "distance_to_next_m": t.get("distance_to_next_m"),
                "previous_feature": _feature(t.get("previous_feature")),
                "distance_from_previous_m": t.get("distance_from_previous_m")}
        conv = (meta.get("camera") or {}).get("convergence")
        if conv:  # render.spp auto: how the frame converged (pipescan.camera.converge)
            row |= {"render_passes": conv["passes"], "render_converged": conv["converged"],
                    "render_noise_dots": conv["dots"]["ratio"], "render_noise_background": conv["background"]["ratio"]}
        frows.append(row)
        b = {}
        npz = fdir / f"tof_{k:05d}.npz"
        if npz.exists():
            with np.load(npz) as d:
                b = {c: d[c] for c in d.files}
        cam = meta.get("camera") or {}
        bt = cam.get("beam_truth")
        if bt:
            n = len(bt["range_m"])
            b.setdefault("beam_id", np.arange(n))
            b["dot_range_m"] = np.array([np.inf if v is None else v for v in bt["range_m"]], dtype=float)
            b["dot_hit_kind"] = np.asarray(bt["hit_kind"]).astype(str)
            b["dot_incidence_deg"] = np.array([np.nan if v is None else v for v in bt["incidence_deg"]], dtype=float)
        if b:
            n = len(b["beam_id"])
            beams.append({"frame": np.full(n, k, dtype=np.int64)} | b)
    return frows, beams


def write_tables(run_dir) -> None:
    """Write ``frames.parquet`` and ``beams.parquet`` from the per-frame files, atomically."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from .io import atomic_path

    run_dir = Path(run_dir)
    frows, beams = _tables(run_dir)
    cols = list(dict.fromkeys(c for r in frows for c in r)) if frows else ["frame"]
    ft = pa.table({c: [r.get(c) for r in frows] for c in cols})
    with atomic_path(run_dir / FRAMES_TABLE, suffix=".parquet") as tmp:
        pq.write_table(ft, tmp)
    if beams:
        names = list(dict.fromkeys(c for b in beams for c in b))
        bt = pa.table({c: np.concatenate([np.asarray(b[c]) if c in b else np.full(len(b["frame"]), np.nan)
                                          for b in beams]) for c in names})
        with atomic_path(run_dir / BEAMS_TABLE, suffix=".parquet") as tmp:
            pq.write_table(bt, tmp)


def read_table(run_dir, name: str) -> dict[str, np.ndarray]:
    """A table as a dict of numpy columns (``name``: ``"frames"`` or ``"beams"``)."""
    import pyarrow.parquet as pq

    t = pq.read_table(Path(run_dir) / f"{name}.parquet")
    return {c: t.column(c).to_numpy(zero_copy_only=False) for c in t.column_names}
