"""Cost of one right-hand-side evaluation of each system, the unit of the monolithic solver's work.

    python benchmarks/bench_rhs.py [--calls 200000]

Calls the generated `rhs` of RS, HS1, HS2 and HS3 at Table A.5's state in a compiled loop (no Python
between calls, as the numba Radau calls it) and prints microseconds per call; compile time excluded.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from numba import njit

from hybridlab.mechanics.parameters import CraneParameters
from hybridlab.mechanics.systems import load_system


def per_call(system: str, calls: int) -> float:
    """Seconds per `rhs` call of `system`, best of three loops of `calls` calls."""
    s = load_system(system)
    params = CraneParameters()
    p, y = s.parameter_vector(params), s.initial_state(params)
    out = np.empty_like(y)
    rhs = s.module.rhs

    @njit
    def loop(n: int, y: np.ndarray, p: np.ndarray, out: np.ndarray) -> None:
        for i in range(n):
            rhs(1e-6 * i, y, p, out)

    loop(10, y, p, out)
    best = np.inf
    for _ in range(3):
        start = time.perf_counter()
        loop(calls, y, p, out)
        best = min(best, (time.perf_counter() - start) / calls)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=200_000)
    args = ap.parse_args()
    for system in ("RS", "HS1", "HS2", "HS3"):
        n = len(load_system(system).initial_state(CraneParameters()))
        print(f"{system:4} n = {n:2}  {per_call(system, args.calls) * 1e6:6.2f} us per call")


if __name__ == "__main__":
    main()
