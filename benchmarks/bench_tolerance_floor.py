"""The monolithic solver's tolerance floor (paper-notes N18): HS1 at Omega = 1.75 solved at a list of
(rtol, atol) pairs, each compared with the solution at the floor (rtol 1e-12, atol 1e-14).

    .venv/bin/python benchmarks/bench_tolerance_floor.py --duration 1000 --pairs 1e-11:1e-13,1e-13:1e-15

Prints, per pair, the wall time, the step count and the relative L2 distance of the states to the floor's
solution. The library solves below the floor (only the commands refuse it), so this measures it.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from hybridlab.analysis.monolithic import TOLERANCE_FLOOR, SolverOptions, simulate
from hybridlab.mechanics.parameters import CraneParameters


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=100.0, help="end time, s (100)")
    p.add_argument("--omega", type=float, default=1.75, help="ground frequency, rad/s (1.75)")
    p.add_argument("--pairs", default="1e-11:1e-13,1e-13:1e-15,1e-13:1e-16", help="RTOL:ATOL,...")
    args = p.parse_args()
    params = CraneParameters().with_excitation(Omega=args.omega)

    def solve(rtol: float, atol: float) -> tuple[np.ndarray, float, int]:
        started = time.perf_counter()
        sol = simulate("HS1", params, duration=args.duration, options=SolverOptions(rtol=rtol, atol=atol))
        return sol.state_vector(), time.perf_counter() - started, int(sol.stats["nsteps"])

    floor = (TOLERANCE_FLOOR["rtol"], TOLERANCE_FLOOR["atol"])
    ref, wall, steps = solve(*floor)
    print(f"HS1, Omega = {args.omega:g}, t = {args.duration:g}")
    print(f"{'rtol':>8} {'atol':>8} {'wall [s]':>9} {'steps':>10} {'L2 to floor':>12}")
    print(f"{floor[0]:>8g} {floor[1]:>8g} {wall:>9.1f} {steps:>10,} {'(floor)':>12}")
    for pair in args.pairs.split(","):
        rtol, atol = (float(x) for x in pair.split(":"))
        y, wall, steps = solve(rtol, atol)
        d = float(np.sqrt(np.sum((y - ref) ** 2) / np.sum(ref**2)))
        print(f"{rtol:>8g} {atol:>8g} {wall:>9.1f} {steps:>10,} {d:>12.2e}", flush=True)


if __name__ == "__main__":
    main()
