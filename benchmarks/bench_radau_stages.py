"""The 3-stage (order 5) against the 5-stage (order 9) Radau IIA of hybridlab.solver on one crane run.

    python benchmarks/bench_radau_stages.py [--system HS1] [--omega 1.75] [--duration 1000]
        [--rtols 1e-6 1e-7 1e-8 1e-9] [--stages 3 5] [--repeat 2] [--reference-rtol 1e-11] [--target 3.2e-5]

Every solve is ``simulate`` itself (the solver options a user gets), at ``atol = rtol / 100``, output
every 0.01 s; its wall time is the solver's.  Accuracy is the relative L2 difference over every output
time of the state vector a_s of Eq. (B.2) (``rel_l2`` of bench_monolithic.py) from a reference: the
5-stage and the 3-stage method at ``--reference-rtol`` (atol 100 times smaller), whose agreement is
printed; the 5-stage one is the reference.  Each solve is repeated ``--repeat`` times and the best wall
time is kept (the machine may be shared); numba compilation is excluded by a short warm-up solve.  Last,
for each method, the wall time needed for an L2 error of ``--target`` (3.2e-5: scipy's Radau at rtol 1e-8
on HS1 to t = 1000), interpolated log-log between the two rtols that bracket it.
"""

from __future__ import annotations

import argparse
import itertools
import sys
from dataclasses import dataclass

import numpy as np
from bench_monolithic import end_rel, rel_l2  # the same accuracy measure (this folder is on sys.path)

from hybridlab.analysis.monolithic import Solution, SolverOptions, simulate
from hybridlab.mechanics.parameters import CraneParameters


@dataclass(frozen=True)
class Run:
    stages: int
    rtol: float
    wall: float  # best of the repeats, s
    solution: Solution


def solve(
    system: str, params: CraneParameters, duration: float, stages: int, rtol: float, repeat: int = 1
) -> Run:
    """Best of ``repeat`` ``simulate`` calls with ``atol = rtol / 100``."""
    options = SolverOptions(rtol=rtol, atol=rtol / 100, stages=stages)
    best = np.inf
    for _ in range(repeat):
        sol = simulate(system, params, duration=duration, options=options)
        best = min(best, sol.wall_time)
    return Run(stages, rtol, best, sol)


def wall_at_error(runs: list[Run], errors: list[float], target: float) -> float:
    """Wall time at L2 error ``target``, log-log interpolated between bracketing runs (nan if none)."""
    pairs = sorted(zip(errors, (r.wall for r in runs), strict=True))
    for (e0, w0), (e1, w1) in itertools.pairwise(pairs):
        if e0 <= target <= e1 and e0 < e1:
            u = (np.log(target) - np.log(e0)) / (np.log(e1) - np.log(e0))
            return float(np.exp(np.log(w0) + u * (np.log(w1) - np.log(w0))))
    return float("nan")


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--system", default="HS1", help="RS, HS1, HS2 or HS3 (default HS1)")
    ap.add_argument("--omega", type=float, default=1.75, help="ground frequency Omega (1.75)")
    ap.add_argument("--duration", type=float, default=1000.0, help="end time (1000)")
    ap.add_argument("--rtols", type=float, nargs="+", default=[1e-6, 1e-7, 1e-8, 1e-9])
    ap.add_argument("--stages", type=int, nargs="+", default=[3, 5])
    ap.add_argument("--repeat", type=int, default=2, help="solves per point, best wall time kept (2)")
    ap.add_argument("--reference-rtol", type=float, default=1e-11, help="reference tolerance (1e-11)")
    ap.add_argument("--target", type=float, default=3.2e-5, help="L2 error for the wall-time comparison")
    return ap.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    params = CraneParameters().with_excitation(Omega=args.omega)
    for stages in sorted({*args.stages, 3, 5}):  # compile or load the core, and the right-hand side
        solve(args.system, params, 0.5, stages, 1e-8)
    print(f"references (rtol {args.reference_rtol:g}) ...", file=sys.stderr, flush=True)
    ref5 = solve(args.system, params, args.duration, 5, args.reference_rtol)
    ref3 = solve(args.system, params, args.duration, 3, args.reference_rtol)
    agree = rel_l2(ref3.solution, ref5.solution)
    print(f"{args.system}, Omega = {args.omega:g}, t = 0..{args.duration:g}, dt_out 0.01, atol = rtol/100")
    print(
        f"reference: 5 stages at rtol {args.reference_rtol:g} ({ref5.wall:.1f} s,"
        f" {ref5.solution.stats['nsteps']} steps); 3 stages there ({ref3.wall:.1f} s,"
        f" {ref3.solution.stats['nsteps']} steps) differs by L2 {agree:.2e}"
    )
    head = (
        f"{'stages':>6}{'rtol':>8}{'wall s':>9}{'steps':>9}{'nfev':>10}{'njev':>8}{'nlu':>8}"
        f"{'L2 vs ref':>11}{'end vs ref':>12}"
    )
    print(head)
    print("-" * len(head))
    for stages in args.stages:
        runs, errors = [], []
        for rtol in args.rtols:
            print(f"  stages {stages}, rtol {rtol:g} ...", file=sys.stderr, flush=True)
            run = solve(args.system, params, args.duration, stages, rtol, args.repeat)
            err = rel_l2(run.solution, ref5.solution)
            end = end_rel(run.solution, ref5.solution)
            runs.append(run)
            errors.append(err)
            st = run.solution.stats
            print(
                f"{stages:>6}{rtol:>8.0e}{run.wall:>9.2f}{st['nsteps']:>9}{st['nfev']:>10}{st['njev']:>8}"
                f"{st['nlu']:>8}{err:>11.2e}{end:>12.2e}",
                flush=True,
            )
        wall = wall_at_error(runs, errors, args.target)
        print(f"{'':>6}wall time for L2 error {args.target:g}: {wall:.2f} s (log-log interpolated)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
