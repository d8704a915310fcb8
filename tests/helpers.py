"""Small helpers for building test networks."""

from __future__ import annotations

import os

from pipescan.scene.network import Network

# PIPESCAN_THOROUGH=1 (make test-thorough): the long versions of the randomized and stress tests.
# CI runs the short ones; the long ones run by hand before a release.
THOROUGH = os.environ.get("PIPESCAN_THOROUGH") == "1"

MATS = {"m", "n"}


def net(*segments, bore_mm=100, wall_mm=4, **top) -> Network:
    return Network.from_dict({"name": "t", "bore_mm": bore_mm, "wall_mm": wall_mm, "material": "m",
                              "segments": list(segments), **top}, known_materials=MATS)
