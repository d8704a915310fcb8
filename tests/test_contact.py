"""Contact sheets of a run (PNG with one column per frame)."""

import subprocess
import sys

import cv2
import numpy as np
import yaml


def test_contact_sheet_from_a_tiny_run(tmp_path):
    cfg = {"network": "straight", "chord_tol_mm": 0.2, "seed": 1, "trajectory": {"start_m": 0.3, "spacing_m": 0.2, "max_frames": 3},
           "ring_head": {"count": 16}, "camera": {"width": 64, "height": 48}, "render": {"spp": 1, "max_depth": 3},
           "tof": {"preset": "ideal"}}
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(cfg))
    r = subprocess.run([sys.executable, "-m", "pipescan.render", str(tmp_path / "c.yaml"), "--out", str(tmp_path / "run"), "--quiet"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    r = subprocess.run([sys.executable, "-m", "pipescan.contact", str(tmp_path / "run"), "--out", str(tmp_path / "sheet.png")],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    img = cv2.imread(str(tmp_path / "sheet.png"))
    # Three frames, a camera row and a ToF row: 2.6 x 3 by 2.5 x 2 + 0.4 inches at 110 dpi.
    assert img.shape == (round(5.4 * 110), round(7.8 * 110), 3)
    # Each column has its polar range plot below: the valid ranges are drawn in tab:blue
    # (31, 119, 180) there and nowhere above (the sensor images are grey and red).
    b, g, r = (img[..., k].astype(int) for k in range(3))
    blue = (np.abs(r - 31) < 40) & (np.abs(g - 119) < 40) & (np.abs(b - 180) < 40)
    h, w = blue.shape
    for c in range(3):
        col = blue[:, c * w // 3:(c + 1) * w // 3]
        assert col[h // 2:].sum() > 20, c
        assert col[: int(0.4 * h)].sum() == 0, c
        # above it, the camera image with the ring of red laser dots
        dots = (r > 40) & (r > 2 * g + 10) & (r > 2 * b + 10)
        assert dots[: h // 2, c * w // 3:(c + 1) * w // 3].sum() > 10, c


def test_detect_run_example_on_a_straight_run(tmp_path):
    cfg = {"network": "straight", "chord_tol_mm": 0.2, "seed": 2, "trajectory": {"start_m": 0.3, "spacing_m": 0.2, "max_frames": 4},
           "ring_head": {"count": 127}, "camera": {"width": 320, "height": 240, "fov_x_deg": 90}, "render": {"spp": 1, "max_depth": 4},
           "tof": {"preset": "vrep-proximity"}}
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(cfg))
    r = subprocess.run([sys.executable, "-m", "pipescan.render", str(tmp_path / "c.yaml"), "--out", str(tmp_path / "run"), "--quiet"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    r = subprocess.run([sys.executable, "examples/detect_run.py", str(tmp_path / "run"), "--calibrate", "2"],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    rows = [line.split() for line in r.stdout.splitlines()[1:]]
    assert len(rows) == 4
    for row in rows:  # frame, s, truth, ring, study-pattern, beam-residual, study-quadrant, D
        assert row[2] == "straight" and row[3] == "straight" and row[5] == "straight" and row[6] == "straight", row
        assert abs(float(row[7]) - 100.0) < 1.5
