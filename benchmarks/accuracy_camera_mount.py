"""Sensitivity of the ``ring`` detector to a camera mounting error (the camera off its nominal pose).

Run by hand:  .venv/bin/python benchmarks/accuracy_camera_mount.py

Synthetic laser-dot images (:mod:`pipescan.detect.synthetic`, no renderer): a straight 100 mm pipe,
the 127-dot ring (r0 15 mm, 30 deg), a 640 x 480 camera 0.15 m behind the ring with a 100 deg
field of view. Each image is drawn from the *true* camera pose (the nominal one with the error of
:func:`pipescan.camera.mounts.mount_error`), and the detector gets the *nominal* pose, as a deployed
robot's would. It prints the diameter error and label against camera offset (mm, left and up) and
tilt (deg, yaw and pitch), and the slopes at zero: mm of diameter per mm of offset and per degree
of tilt (central differences of +-0.1 mm and +-0.05 deg).
"""

from __future__ import annotations

import numpy as np


def frame_with_error(cam, scene, offset_m=(0.0, 0.0), tilt_deg=(0.0, 0.0)):
    from pipescan.camera.mounts import mount_error
    from pipescan.detect.synthetic import project, render_spots
    from pipescan.frames import CameraFrame

    tr = cam.truth(scene)
    meta_true = dict(tr["meta"])
    meta_true["T_robot_from_camera"] = np.asarray(tr["meta"]["T_robot_from_camera"]) @ mount_error(offset_m, tilt_deg)
    uv = project(np.where(tr["visible"][:, None], tr["points"], np.nan), meta_true)
    H, W = cam.setup.height, cam.setup.width
    sig = np.clip(np.round(render_spots((H, W), uv, cam.amplitude, cam.sigma_px) + cam.background), 0, 255).astype(np.uint8)
    img = np.zeros((H, W, 3), np.uint8)
    img[..., 0] = sig
    return CameraFrame(img, tr["meta"])  # the nominal pose, as the robot believes


def main() -> dict:
    from pipescan.detect import make_detector
    from pipescan.detect.synthetic import CameraSetup, PipeScene, SyntheticCamera
    from pipescan.ringhead import RingHead

    cam = SyntheticCamera(ring=RingHead(count=127, radius_m=0.015, tilt_deg=30.0), setup=CameraSetup(fov_x_deg=100.0, distance_m=0.15))
    scene = PipeScene(bore_radius_m=0.05)
    det = make_detector("ring")
    det.calibrate([frame_with_error(cam, scene)])

    def read(off=(0.0, 0.0), tilt=(0.0, 0.0)):
        d = det.detect(frame_with_error(cam, scene, off, tilt))
        return d.label, (d.diameter_mm - 100.0) if d.diameter_mm is not None else float("nan")

    rows = []
    print("| mounting error | label | diameter error (mm) |")
    print("|---|---|---|")
    for name, off, tilt in [("none", (0, 0), (0, 0))] + [(f"offset left {v:g} mm", (v / 1e3, 0), (0, 0)) for v in (0.5, 1, 2, 3)] + \
            [(f"offset up {v:g} mm", (0, v / 1e3), (0, 0)) for v in (1, 3)] + \
            [(f"yaw {v:g} deg", (0, 0), (v, 0)) for v in (0.25, 0.5, 1, 2)] + [(f"pitch {v:g} deg", (0, 0), (0, v)) for v in (0.5, 1, 2)]:
        lab, err = read(off, tilt)
        rows.append((name, lab, err))
        print(f"| {name} | {lab} | {err:+.3f} |")
    h_m, h_deg = 1e-4, 0.05
    slopes = {
        "per mm of lateral offset": (read((h_m, 0))[1] - read((-h_m, 0))[1]) / (2 * h_m * 1e3),
        "per mm of vertical offset": (read((0, h_m))[1] - read((0, -h_m))[1]) / (2 * h_m * 1e3),
        "per degree of yaw": (read(tilt=(h_deg, 0))[1] - read(tilt=(-h_deg, 0))[1]) / (2 * h_deg),
        "per degree of pitch": (read(tilt=(0, h_deg))[1] - read(tilt=(0, -h_deg))[1]) / (2 * h_deg),
    }
    for k, v in slopes.items():
        print(f"diameter sensitivity {k}: {v:+.3f} mm")
    return {"rows": rows, "slopes": slopes}


if __name__ == "__main__":
    main()
