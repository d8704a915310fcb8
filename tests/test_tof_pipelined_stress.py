"""Stress test of ``ToFSimulator.simulate_many``: hundreds of pipelined runs with varied trajectory
lengths and wavefront sizes, a truth function that itself casts rays with Dr.Jit, and a consumer
that makes and frees Mitsuba objects and runs the garbage collector between frames. Every run
must give exactly the frames of single calls.

The conditions are the ones that broke the earlier worker-thread pipeline: ``dr.freeze`` walks
every object in Mitsuba's registry, so another thread making or freeing one during a frozen call
aborted the process or raised ``assign_with_registry(): The number of registry entries ...``; and
one frozen function replayed for another batch size returned the arrays of that size (a 44-frame
wavefront came back with 64 frames). ``make stress`` runs this file 100 times in new processes, 200 runs each.
"""

from __future__ import annotations

import gc
import os

import numpy as np
import pytest

from pipescan.ringhead import RingHead

from helpers import THOROUGH

# 20 runs in CI (each a different mix of batch sizes; ~15 s: a smoke test, the proof is by hand);
# 200 with PIPESCAN_THOROUGH=1, and make stress runs 200 in each of 100 new processes
N_RUNS = int(os.environ.get("PIPESCAN_STRESS_RUNS", "200" if THOROUGH else "20"))


@pytest.fixture(scope="module")
def setup(variant):
    import mitsuba as mi

    from pipescan.scene.network import Network
    from pipescan.tof import ToFSimulator, load_preset
    from pipescan.tof import scenes as S

    net = Network.from_file("scenes/tee_right.yaml", chord_tol_m=5e-4)

    def truth(o, d):
        r = net.raycaster.cast(o, d)
        return {"true_range_m": r["range_m"], "hit_kind": r["hit_kind"], "incidence_deg": r["incidence_deg"]}

    sc = S.scene(pipe=S.tube_mesh(0.05, segments=64, bsdf=S.rough_steel(0.3)))
    sim = ToFSimulator(sc, RingHead(count=16), load_preset("vl53l4cd", max_bounces=2), truth_fn=truth)
    poses = np.tile(np.eye(4), (13, 1, 1))
    poses[:, 0, 3] = np.linspace(0.1, 0.4, 13)
    seeds = [np.random.SeedSequence(3, spawn_key=(k,)) for k in range(13)]
    ref = [sim(T, s) for T, s in zip(poses, seeds)]
    return mi, sim, poses, seeds, ref


def test_simulate_many_equals_single_frames_under_stress(setup):
    mi, sim, poses, seeds, ref = setup
    rng = np.random.default_rng(2024)
    sphere = {"type": "scene", "s": {"type": "sphere", "bsdf": {"type": "diffuse"}}}
    for run in range(N_RUNS):
        n = int(rng.integers(1, len(poses) + 1))
        batch = int(rng.integers(1, 9))
        got = []
        for f in sim.simulate_many(poses[:n], seeds[:n], batch=batch):
            got.append(f)
            # the consumer uses Dr.Jit and makes and drops Mitsuba objects between frames
            tmp = mi.load_dict(sphere)
            tmp.ray_intersect(mi.Ray3f([0, 0, -5], [0, 0, 1])).t.numpy()
            del tmp
            if rng.random() < 0.3:
                gc.collect()
        assert len(got) == n, f"run {run}: {len(got)} frames for {n} poses (batch {batch})"
        for k, (a, r) in enumerate(zip(got, ref)):
            where = f"run {run}, frame {k}, n {n}, batch {batch}"
            assert np.array_equal(a.meta["histogram"], r.meta["histogram"]), where
            for col in ("range_m", "signal", "sigma_m", "true_range_m"):
                assert np.array_equal(a.table[col], r.table[col], equal_nan=True), f"{where}: {col}"
            assert np.array_equal(a.table["hit_kind"], r.table["hit_kind"]), where
            assert np.array_equal(a.meta["T_world_from_robot"], poses[k]), where
