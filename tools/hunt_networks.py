"""Hunt for random networks that break the wall mesh: the property test's strategy and checks
(``tests/test_scene_joins.py``), run over other seeds and more examples than CI runs.

Run by hand:  .venv/bin/python tools/hunt_networks.py [--seed S ...] [--examples N]

Hypothesis's generate phase only (no shrinking), so every failing network is printed as drawn.
Hypothesis's example sequence for one seed differs between contexts (this script, pytest), so a
failure seen in one need not show in the other: hunt over several seeds.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def hunt(seed: int, examples: int) -> list:
    from hypothesis import HealthCheck, Phase, given
    from hypothesis import seed as hseed
    from hypothesis import settings
    from hypothesis import strategies as st
    from hypothesis.errors import UnsatisfiedAssumption

    import test_scene_joins as J

    fails = []

    @hseed(seed)
    @settings(max_examples=examples, deadline=None, database=None, phases=[Phase.generate],
              suppress_health_check=list(HealthCheck))
    @given(spec=J.networks(), chunks=st.integers(1, 3))
    def run(spec, chunks):
        try:
            J._check_random_network(spec, chunks)
        except UnsatisfiedAssumption:
            raise
        except Exception as e:  # every kind of failure is a finding
            fails.append({"spec": spec, "chunk_segments": chunks, "error": f"{type(e).__name__}: {e}"[:400]})

    run()
    return fails


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, action="append", help="hypothesis seed (repeatable; default 1..3)")
    ap.add_argument("--examples", type=int, default=300)
    args = ap.parse_args(argv)
    sys.path.insert(0, str(ROOT / "tests"))
    from pipescan.backend import select_variant

    select_variant(None, "rgb")
    total = 0
    for s in args.seed or [1, 2, 3]:
        t0 = time.perf_counter()
        fails = hunt(s, args.examples)
        total += len(fails)
        print(f"seed {s}: {args.examples} networks, {len(fails)} failures, {time.perf_counter() - t0:.0f} s")
        for f in fails:
            print("  ", f)
    return 1 if total else 0


if __name__ == "__main__":
    sys.exit(main())
