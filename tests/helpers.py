"""Small helpers for building test networks."""

from __future__ import annotations

import contextlib
import gc
import os

from pipescan.scene.network import Network

# PIPESCAN_THOROUGH=1 (make test-thorough): the long versions of the randomized and stress tests.
# CI runs the short ones; the long ones run by hand before a release.
THOROUGH = os.environ.get("PIPESCAN_THOROUGH") == "1"

MATS = {"m", "n"}


def net(*segments, bore_mm=100, wall_mm=4, **top) -> Network:
    return Network.from_dict({"name": "t", "bore_mm": bore_mm, "wall_mm": wall_mm, "material": "m",
                              "segments": list(segments), **top}, known_materials=MATS)


@contextlib.contextmanager
def no_registry_churn():
    """Keep Mitsuba's object registry fixed while a test counts kernel compilations.

    A kernel's virtual calls dispatch over every live BSDF, emitter and shape, so when the cyclic
    garbage collector frees an earlier test's Mitsuba object mid-loop, the next frame compiles a
    new kernel (probe: freeing one unrelated ``mi.load_dict({"type": "spot"})`` between frames 1
    and 2 of a steady render gives compiles [1, 0, 1, 0]). That is the registry changing, not the
    renderer; collect the garbage first and hold the collector off while counting."""
    gc.collect()
    gc.disable()
    try:
        yield
    finally:
        gc.enable()


def straight_spec(folder, material: str, bore_mm: float = 100, length_mm: float = 2000):
    """Write a network spec of one straight pipe of ``material`` into ``folder``; return its path."""
    from pathlib import Path

    spec = Path(folder) / f"straight_{material}.yaml"
    spec.write_text(f"name: straight_{material}\nbore_mm: {bore_mm:g}\nwall_mm: 4\nmaterial: {material}\n"
                    f"segments:\n  - {{kind: straight, length_mm: {length_mm:g}}}\n")
    return spec
