"""``python -m pipescan.scene SPEC [--out DIR]``: validate, build, export and draw a network.

Exit status 0 on success, 2 on an invalid spec (nothing is written), 1 on other failures.
Writes ``<name>.ply/.obj/.glb``, ``<name>.xml`` + per-material PLYs (Mitsuba), ``<name>.png``
(overview) and ``<name>.json`` (summary and features) into ``DIR`` (default ``out/scenes/<name>``).
All files are first written to a temporary folder and moved into ``DIR`` only when every one of
them has been written (files of the same names in ``DIR`` are replaced; others are left alone).
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
import time
from pathlib import Path

from ..errors import ConfigError
from ..io import write_json


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pipescan.scene", description=__doc__.splitlines()[0])
    ap.add_argument("spec", help="network spec (YAML) or the name of one in scenes/")
    ap.add_argument("--out", help="output folder (default out/scenes/<name>)")
    ap.add_argument("--chord-tol-mm", type=float, default=None, help="tessellation: largest radial chord error, mm")
    ap.add_argument("--formats", default="ply,obj,glb", help="mesh formats, comma separated")
    ap.add_argument("--no-draw", action="store_true", help="skip the overview picture")
    ap.add_argument("--validate-only", action="store_true", help="only validate the spec")
    args = ap.parse_args(argv)

    from .network import load_network

    try:
        if args.chord_tol_mm is not None and not args.chord_tol_mm > 0:
            raise ConfigError("command line", "--chord-tol-mm", args.chord_tol_mm, "a tolerance > 0 mm")
        net = load_network(args.spec, None if args.chord_tol_mm is None else args.chord_tol_mm / 1000)
    except ConfigError as exc:
        print(f"error: invalid network spec: {exc}", file=sys.stderr)
        return 2
    print(f"{net.name}: {len(net.spec.segments)} segments, path {net.length:.3f} m, {len(net.features)} features — valid")
    if args.validate_only:
        return 0
    out = Path(args.out) if args.out else Path("out/scenes") / net.name
    t0 = time.perf_counter()
    mesh = net.mesh
    t_build = time.perf_counter() - t0
    print(f"built wall mesh: {len(mesh.faces)} triangles, {mesh.n_around} around, in {t_build:.2f} s")

    from .export import export_meshes, export_mitsuba

    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        formats = [f.strip() for f in args.formats.split(",") if f.strip()]
        export_meshes(net, tmp, formats)
        export_mitsuba(net, tmp, final_dir=out)
        if not args.no_draw:
            from .draw import draw_overview

            draw_overview(net, tmp / f"{net.name}.png")
        summary = net.summary() | {"triangles": len(mesh.faces), "n_around": mesh.n_around, "build_s": t_build,
                                   "chord_tol_mm": net.chord_tol_m * 1000, "spec": net.spec.source}
        write_json(tmp / f"{net.name}.json", summary)
        out.mkdir(parents=True, exist_ok=True)
        for p in tmp.iterdir():
            p.replace(out / p.name)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    for p in sorted(out.iterdir()):
        print(f"  wrote {p}")
    print(json.dumps({f"{i}:{f['kind']}": round(f["s_start_m"], 3) for i, f in enumerate(net.summary()["features"])}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
