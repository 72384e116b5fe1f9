"""The solver's compile-once step across processes: the same small solve in fresh processes that share one
numba cache folder (a new temporary one unless ``--cache-dir`` is given).

    python benchmarks/bench_solver_cache.py [--runs 2] [--cache-dir DIR]

Each process imports hybridlab.solver, compiles or loads the integration loop and the workspace's
functions (``api._ensure_compiled``), then solves van der Pol (mu = 1000, 5 stages; its small callback is
compiled in every process).  Printed per process: the wall time of each part and whether the loop came
from the cache.  The first process compiles, every later one must load.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile

CHILD = r"""
import json, time
t0 = time.perf_counter()
import numpy as np
from numba import njit
from hybridlab.solver import api, core, solve_radau
t1 = time.perf_counter()
api._ensure_compiled()
t2 = time.perf_counter()

@njit
def vdp(t, y, p, out):
    out[0] = y[1]
    out[1] = p[0] * (1.0 - y[0] * y[0]) * y[1] - y[0]

r = solve_radau(vdp, (0.0, 20.0), np.array([2.0, 0.0]), np.linspace(0, 20, 401), params=np.array([1e3]),
                stages=5)
t3 = time.perf_counter()
print(json.dumps({"import": t1 - t0, "loop": t2 - t1, "solve": t3 - t2, "status": r.status,
                  "loaded": sum(core.integrate.stats.cache_hits.values()) > 0}))
"""


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=2, help="processes, one after the other (2)")
    ap.add_argument("--cache-dir", help="numba cache folder (default: a new temporary one)")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, NUMBA_CACHE_DIR=args.cache_dir or tmp)
        print(f"{'process':>7} {'import s':>9} {'loop s':>8} {'solve s':>8}  loop from cache")
        for k in range(args.runs):
            out = subprocess.run(
                [sys.executable, "-c", CHILD],
                env=env,
                capture_output=True,
                text=True,
                timeout=900,
                check=True,
            )
            r = json.loads(out.stdout.strip().splitlines()[-1])
            print(f"{k + 1:>7} {r['import']:9.2f} {r['loop']:8.2f} {r['solve']:8.2f}  {r['loaded']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
