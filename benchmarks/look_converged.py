"""One pass against a converged frame (render.spp: auto), as log radiance and as the sensor sees it.

Run by hand: ``.venv/bin/python benchmarks/look_converged.py MATERIAL WIDTH HEIGHT [OUT.png]``
(docs/converged_polished.jpg: ``polished_steel 320 240``). The scene is ``accuracy_converged.py``'s;
the exposure is metered on the converged frame's passes as a run meters its first frame.
"""
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import numpy as np, cv2
from accuracy_converged import setup_for
from pipescan.camera.converge import render_converged
from pipescan.camera.sensor import simulate, to_png_array
from pipescan.render import auto_exposure_for, with_exposure, _radiance_in, _sensor_wavelengths
from pipescan.rng import child_rng
mat = sys.argv[1]; W, H = int(sys.argv[2]), int(sys.argv[3])
setup, r, T = setup_for(mat, W, H, Path(tempfile.mkdtemp()), {})
one = r.render(T, seed=7)
conv = render_converged(r, setup.sensor, 7, lambda m: auto_exposure_for(setup, m)["exposure_s"], pose=T)
c = conv["meta"]["convergence"]; print(mat, c["passes"], c["dots"]["ratio"], c["background"]["ratio"], c["exposure_s"])
s2 = with_exposure(setup, c["exposure_s"])
tiles = []
for img in (one, conv):
    rad = img["radiance"]
    # the radiance tone-mapped (log) to show the render's own noise, and the sensor image
    R = rad[..., 0]; v = np.log10(np.maximum(R, R.max() * 1e-5) / (R.max() * 1e-5)) / 5
    tiles.append(cv2.applyColorMap((np.clip(v, 0, 1) * 255).astype(np.uint8), cv2.COLORMAP_INFERNO))
    sens = simulate(_radiance_in(s2, rad), s2.sensor, s2.camera.f_number, _sensor_wavelengths(s2), child_rng(1, "sensor", 0))
    png = to_png_array(sens.get("rgb", sens["dn"]), s2.sensor).astype(np.float64)
    g = np.clip((png / np.percentile(png, 99.9)) ** 0.5 * 255, 0, 255).astype(np.uint8)
    tiles.append(g[..., ::-1] if g.ndim == 3 else cv2.cvtColor(g, cv2.COLOR_GRAY2BGR))
top = np.hstack(tiles[:2]); bot = np.hstack(tiles[2:])
out = np.vstack([top, bot])
for (x, y, t) in ((5, 15, "1 pass: log radiance"), (W + 5, 15, "1 pass: sensor (gamma 0.5)"), (5, H + 15, f"converged, {c['passes']} passes"), (W + 5, H + 15, "converged: sensor")):
    cv2.putText(out, t, (x, y), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (255, 255, 255), 1)
cv2.imwrite(sys.argv[4] if len(sys.argv) > 4 else f"look_{mat}.png", out)
