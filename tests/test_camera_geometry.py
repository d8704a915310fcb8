"""Where the dots land: centroids vs the cv2 projection of ray-cast beam hits, poses, seeds."""

from __future__ import annotations

import numpy as np
import pytest

from pipescan.camera.lasers import LaserConfig
from pipescan.camera.optics import CameraConfig
from pipescan.camera.render import (
    DotRingRenderer,
    cylinder_pipe,
    diffuse_bsdf,
    plane_wall,
)
from pipescan.ringhead import RingHead

from helpers import no_registry_churn

pytestmark = pytest.mark.usefixtures("variant")


def _pose(x=0.0, roll_deg=0.0, yaw_deg=0.0, y=0.0):
    a, b = np.deg2rad(roll_deg), np.deg2rad(yaw_deg)
    Rx = np.array([[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]])
    Rz = np.array([[np.cos(b), -np.sin(b), 0], [np.sin(b), np.cos(b), 0], [0, 0, 1]])
    T = np.eye(4)
    T[:3, :3] = Rz @ Rx
    T[:3, 3] = (x, y, 0.0)
    return T


def dot_centroids(img: np.ndarray, uv_pred: np.ndarray, half: int = 7) -> np.ndarray:
    """Intensity-weighted centroid of the R channel in a window around each predicted dot."""
    r = img[..., 0].astype(np.float64)
    out = []
    for u0, v0 in uv_pred:
        iu, iv = round(u0), round(v0)
        u_lo, u_hi = max(iu - half, 0), min(iu + half + 1, r.shape[1])
        v_lo, v_hi = max(iv - half, 0), min(iv + half + 1, r.shape[0])
        w = r[v_lo:v_hi, u_lo:u_hi]
        vv, uu = np.mgrid[v_lo:v_hi, u_lo:u_hi]
        out.append(((w * uu).sum() / w.sum(), (w * vv).sum() / w.sum()))
    return np.array(out)


RING = RingHead(count=8, radius_m=0.015, tilt_deg=30.0, phase_deg=10.0)
LASER = LaserConfig(divergence_mrad=60.0)  # dots about 4 px across here: sub-pixel centroids need a few pixels


@pytest.mark.parametrize("dist", [(0.0, 0.0, 0.0, 0.0, 0.0), (-0.2, 0.05, 0.002, -0.001, 0.0)], ids=["ideal", "distorted"])
def test_centroids_match_projection_flat_wall(dist):
    cam = CameraConfig(width=160, height=120, fov_x_deg=60.0, distance_behind_ring_m=0.1, dist=dist)
    shapes = {"wall": plane_wall([0.1, 0.0, 0.0], [-1.0, 0.0, 0.0], 0.5, diffuse_bsdf(0.5))}
    pose = _pose(x=0.0, roll_deg=7.0, yaw_deg=4.0)
    r = DotRingRenderer(shapes, RING, LASER, cam, spp=16, max_depth=8, pose=pose)
    img = r.render(seed=3)["radiance"]
    hits = r.beam_hits()
    assert hits["valid"].all()
    uv = r.project(hits["points"])
    c = dot_centroids(img, uv)
    err = np.linalg.norm(c - uv, axis=1)
    # docs/camera.md: the dots' centroids match cv2.projectPoints of the beam hits to < 0.05 px
    assert err.max() < 0.05, (err, c, uv)
    # ... through the pinhole K written out: fx = (W/2) / tan(fov_x/2), principal point ((W-1)/2, (H-1)/2)
    fx = 80.0 / np.tan(np.radians(30.0))
    np.testing.assert_allclose(r.K, [[fx, 0, 79.5], [0, fx, 59.5], [0, 0, 1]], rtol=1e-12)
    # the dot at phi = 10 deg (robot right) is on the image right
    assert uv[0, 0] > cam.K()[0, 2]


def test_centroids_match_projection_in_a_pipe():
    cam = CameraConfig(width=160, height=120, fov_x_deg=50.0, distance_behind_ring_m=0.1)
    shapes = {"pipe": cylinder_pipe(0.05, -0.5, 1.0, diffuse_bsdf(0.5))}
    r = DotRingRenderer(shapes, RING, LaserConfig(divergence_mrad=40.0), cam, spp=16, max_depth=2)
    pose = _pose(x=0.02, roll_deg=-5.0, y=0.004)
    img = r.render(pose, seed=5)["radiance"]
    hits = r.beam_hits()
    # Analytic range for the offset, rolled robot: solve |(o + t d)_yz| = R for each beam.
    o = (pose[:3, :3] @ RING.origins().T).T + pose[:3, 3]
    d = (pose[:3, :3] @ RING.directions().T).T
    a = (d[:, 1:] ** 2).sum(1)
    b = 2 * (o[:, 1:] * d[:, 1:]).sum(1)
    c = (o[:, 1:] ** 2).sum(1) - 0.05**2
    t_exact = (-b + np.sqrt(b * b - 4 * a * c)) / (2 * a)
    assert np.max(np.abs(hits["range_m"] - t_exact)) < 1e-5
    uv = r.project(hits["points"])
    err = np.linalg.norm(dot_centroids(img, uv) - uv, axis=1)
    assert err.max() < 0.05, err  # docs/camera.md: < 0.05 px


def _pipe_renderer(pose=None, **kw):
    cam = CameraConfig(width=48, height=36, fov_x_deg=60.0, distance_behind_ring_m=0.1)
    shapes = {"pipe": cylinder_pipe(0.05, -0.5, 1.0, diffuse_bsdf(0.6))}
    args = {"spp": 4, "max_depth": 5, "pose": pose}
    args.update(kw)
    return DotRingRenderer(shapes, RingHead(count=12), LaserConfig(divergence_mrad=20.0), cam, **args)


def test_pose_update_equals_fresh_load():
    P = _pose(x=0.03, roll_deg=10.0, yaw_deg=3.0, y=0.005)
    moved = _pipe_renderer()
    moved.render(seed=1)  # render once at the load pose, then move
    a = moved.render(P, seed=7)
    fresh = _pipe_renderer(pose=P, write_load_pose=False)  # the pose exactly as load_dict set it
    b = fresh.render(seed=7)
    assert np.allclose(a["meta"]["T_world_from_robot"], P)
    ra, rb = a["radiance"], b["radiance"]
    assert ra.max() > 0
    assert np.allclose(ra, rb, rtol=1e-4, atol=1e-6 * ra.max())


def test_seeds_bitwise_with_path_tracer():
    r = _pipe_renderer(integrator="path", spp=2)
    a, b, c = (r.render(seed=s)["radiance"] for s in (4, 4, 5))
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_seeds_reproducible_and_distinct():
    r = _pipe_renderer()
    a = r.render(seed=11)["radiance"]
    b = r.render(seed=11)["radiance"]
    c = r.render(seed=12)["radiance"]
    # Light tracing splats into the film with atomic adds from parallel threads, so the float32 sums
    # may differ in their order: the same seed gives the same paths, equal to ~1e-6 relative.
    tol = 1e-5 * a.max()
    assert np.abs(a - b).max() <= tol
    assert np.abs(a - c).max() > 1e3 * tol  # different Monte Carlo noise
    # the noise differs but the mean does not (Monte Carlo, same scene)
    assert abs(a.sum() - c.sum()) < 0.1 * a.sum()


def test_meta_has_calibration():
    r = _pipe_renderer()
    out = r.render(seed=0)
    m = out["meta"]
    assert out["radiance"].shape == (36, 48, 3) and out["radiance"].dtype == np.float32
    for key in ("K", "dist", "width", "height", "T_robot_from_camera", "T_world_from_robot", "ring_head", "laser",
                "integrator", "spp", "variant", "seed", "exposure_s"):
        assert key in m
    assert m["K"].shape == (3, 3) and len(m["dist"]) == 5
    assert m["integrator"] == "ptracer" and m["seed"] == 0


def test_no_kernel_compilation_after_first_frame():
    # no_registry_churn: the one failure of this test in fresh-clone CI ([0, 0, 1, 0]) was an
    # earlier test's Mitsuba object freed by the garbage collector mid-loop (see the helper)
    with no_registry_churn():
        r = _pipe_renderer(track_kernels=True)
        compiled, hashes = [], []
        for k in range(6):
            r.render(_pose(x=0.01 * k, roll_deg=3.0 * k), seed=k)
            compiled.append(r.stats["kernels_compiled"])
            hashes.append(r.stats["kernel_hashes"])
    assert compiled[1:] == [0] * 5, compiled
    # the same kernels every frame (a warm disk cache would hide a new kernel from the compile count)
    assert len(hashes[0]) >= 1 and all(h == hashes[0] for h in hashes), hashes
