"""The ``ring`` detector on rendered frames across camera geometry (field of view x distance).

Run by hand:  .venv/bin/python benchmarks/accuracy_ring_geometries.py [--spp 2] [--out out/ring_geometries]

It backs the table "Rendered frames across camera geometry" in ``docs/detectors.md``. The scenes
and robot positions are those of ``tests/test_detect_rendered.py``: a 100 mm pipe at 0.2 mm chord
tolerance, three straight frames (``straight`` scene, s = 0.5, 0.8, 1.1 m), one frame 10 mm before
the right tee of ``tee_right`` and the first frame of the 90 deg right bend of ``elbow_right_90``;
IMX477 sensor, 640 x 480, ``ptracer`` at ``--spp``, depth 6, seed 5. For each geometry the
detector is calibrated on its three straight frames, then:

- ring radius: the fitted circle's radius on the first straight frame, px;
- D: the diameter read on each straight frame, mm (truth 100 mm);
- tee, bend (entry): the label (and open sides) on those frames.

About 40 s per geometry here (27 frames in all), so about 6 min for the nine rows.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

GEOMETRIES = [(90, 0.15), (40, 0.40), (60, 0.25), (100, 0.10), (45, 0.20), (90, 0.30), (30, 0.50), (60, 0.50), (100, 0.50)]
TOL = 2e-4


def positions():
    from pipescan.scene.network import load_network

    tee = next(f for f in load_network("tee_right", TOL).features if f.kind == "tee")
    bend = next(f for f in load_network("elbow_right_90", TOL).features if f.kind == "elbow")
    return {"straight": ("straight", [0.5, 0.8, 1.1]), "tee": ("tee_right", [tee.s_start - 0.01]),
            "bend": ("elbow_right_90", [bend.s_start])}


def render(root: Path, fov: float, d: float, spp: int) -> dict:
    from pipescan.dataset import load_run
    from pipescan.render import prepare, run

    out = {}
    for name, (net, s) in positions().items():
        cfg = {"network": net, "chord_tol_mm": TOL * 1000, "seed": 5,
               "trajectory": {"start_m": s[0], "spacing_m": max(1e-3, (s[-1] - s[0]) / max(1, len(s) - 1)),
                              "max_frames": len(s)},
               "ring_head": {"count": 127, "radius_m": 0.015, "tilt_deg": 30},
               "camera": {"fov_x_deg": fov, "distance_behind_ring_m": d, "width": 640, "height": 480},
               "render": {"spp": spp, "max_depth": 6}, "sensor": {"preset": "imx477"}}
        dest = root / f"fov{fov:g}_d{d:g}" / name
        run(prepare(cfg), dest, progress=False)
        out[name] = load_run(dest)
    return out


def main(argv=None) -> list:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spp", type=int, default=2)
    ap.add_argument("--out", default="out/ring_geometries")
    args = ap.parse_args(argv)
    from pipescan.detect import make_detector

    rows = []
    for fov, d in GEOMETRIES:
        frames = render(Path(args.out), fov, d, args.spp)
        det = make_detector("ring")
        det.calibrate([f.camera for f in frames["straight"]])
        straight = [det.detect(f.camera) for f in frames["straight"]]
        circle = straight[0].details.get("circle") or {}
        tee = det.detect(frames["tee"][0].camera)
        bend = det.detect(frames["bend"][0].camera)

        def lab(x):
            return f"{x.label} ({', '.join(x.sides)})" if x.sides else x.label

        rows.append({"fov_deg": fov, "distance_m": d, "radius_px": circle.get("radius_px"),
                     "D_mm": [x.diameter_mm for x in straight], "straight": [x.label for x in straight],
                     "tee": lab(tee), "bend": lab(bend)})
        r = rows[-1]
        rad = f"{r['radius_px']:.0f} px" if r["radius_px"] else "-"
        dd = ", ".join("-" if v is None else f"{v:.2f}" for v in r["D_mm"])
        print(f"| {fov:g}°, {d:.2f} m | {rad} | {dd} | {r['tee']} | {r['bend']} |", flush=True)
    print(f"(load avg at end {os.getloadavg()[0]:.2f}; straight labels: {[r['straight'] for r in rows]})")
    return rows


if __name__ == "__main__":
    main()
