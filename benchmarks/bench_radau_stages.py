"""The 3-stage (order 5) against the 5-stage (order 9) Radau IIA of hybridlab.analysis.radau on one crane run.

    python benchmarks/bench_radau_stages.py [--system HS1] [--omega 1.75] [--duration 1000]
        [--rtols 1e-6 1e-7 1e-8 1e-9] [--stages 3 5] [--repeat 2] [--reference-rtol 1e-11] [--target 3.2e-5]

``solve_radau`` is called as ``simulate`` calls it (``fd_scale = atol / rtol``, ``min_jac_age = 10``,
``second_order = nq``), with ``atol = rtol / 100``, output every 0.01 s.  Accuracy is the relative L2
difference over every output time of the state vector a_s of Eq. (B.2) (as in bench_monolithic.py) from a
reference: the 5-stage and the 3-stage method at ``--reference-rtol`` (atol 100 times smaller), whose
agreement is printed; the 5-stage one is the reference.  Each solve is repeated ``--repeat`` times and the
best wall time is kept (the machine may be shared); numba compilation is excluded by a short warm-up
solve.  Last, for each method, the wall time needed for an L2 error of ``--target`` (3.2e-5: scipy's
Radau at rtol 1e-8 on HS1 to t = 1000), interpolated log-log between the two rtols that bracket it.
"""

from __future__ import annotations

import argparse
import itertools
import sys
import time
from dataclasses import dataclass

import numpy as np

from hybridlab.analysis.monolithic import Solution
from hybridlab.analysis.radau import solve_radau
from hybridlab.analysis.systems import System, load_system
from hybridlab.mechanics.parameters import CraneParameters


@dataclass(frozen=True)
class Run:
    stages: int
    rtol: float
    wall: float  # best of the repeats, s
    y: np.ndarray
    nsteps: int
    nfev: int
    njev: int
    nlu: int


@dataclass(frozen=True)
class Problem:
    system: System
    params: CraneParameters
    p: np.ndarray
    y0: np.ndarray
    t_eval: np.ndarray
    duration: float

    def solve(self, stages: int, rtol: float, repeat: int = 1) -> Run:
        """Best of ``repeat`` solves with ``atol = rtol / 100``, the options of ``simulate``."""
        atol = rtol / 100
        best = np.inf
        for _ in range(repeat):
            start = time.perf_counter()
            res = solve_radau(
                self.system.module.rhs,
                (0.0, self.duration),
                self.y0,
                self.t_eval,
                rtol=rtol,
                atol=atol,
                params=self.p,
                fd_scale=atol / rtol,
                min_jac_age=10,
                second_order=self.system.nq,
                stages=stages,
            )
            best = min(best, time.perf_counter() - start)
            if res.status != 0:
                raise RuntimeError(f"stages {stages}, rtol {rtol:g}: {res.message}")
        return Run(stages, rtol, best, res.y, res.nsteps, res.nfev, res.njev, res.nlu)

    def state_vector(self, y: np.ndarray) -> np.ndarray:
        """a_s of Eq. (B.2) at every output time (Solution.state_vector)."""
        sol = Solution(self.system, self.params, self.t_eval, y, np.empty((y.shape[0], 0)), False, 0.0)
        return sol.state_vector()

    def rel_l2(self, y: np.ndarray, y_ref: np.ndarray) -> float:
        x, r = self.state_vector(y), self.state_vector(y_ref)
        return float(np.sqrt(np.sum((x - r) ** 2) / np.sum(r**2)))


def make_problem(system: str, omega: float, duration: float, dt_out: float = 0.01) -> Problem:
    params = CraneParameters().with_excitation(Omega=omega)
    sys_ = load_system(system)
    n_out = round(duration / dt_out)
    t_eval = np.linspace(0.0, n_out * dt_out, n_out + 1)
    return Problem(sys_, params, sys_.parameter_vector(params), sys_.initial_state(params), t_eval, duration)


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
    prob = make_problem(args.system, args.omega, args.duration)
    short = make_problem(args.system, args.omega, 0.5)
    for stages in sorted({*args.stages, 3, 5}):  # compile or load the core, and the right-hand side
        short.solve(stages, 1e-8)
    print(f"references (rtol {args.reference_rtol:g}) ...", file=sys.stderr, flush=True)
    ref5 = prob.solve(5, args.reference_rtol)
    ref3 = prob.solve(3, args.reference_rtol)
    agree = prob.rel_l2(ref3.y, ref5.y)
    print(f"{args.system}, Omega = {args.omega:g}, t = 0..{args.duration:g}, dt_out 0.01, atol = rtol/100")
    print(
        f"reference: 5 stages at rtol {args.reference_rtol:g} ({ref5.wall:.1f} s, {ref5.nsteps} steps); "
        f"3 stages there ({ref3.wall:.1f} s, {ref3.nsteps} steps) differs by L2 {agree:.2e}"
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
            run = prob.solve(stages, rtol, args.repeat)
            err = prob.rel_l2(run.y, ref5.y)
            end = prob.rel_l2(run.y[-1:], ref5.y[-1:])
            runs.append(run)
            errors.append(err)
            print(
                f"{stages:>6}{rtol:>8.0e}{run.wall:>9.2f}{run.nsteps:>9}{run.nfev:>10}{run.njev:>8}{run.nlu:>8}"
                f"{err:>11.2e}{end:>12.2e}",
                flush=True,
            )
        wall = wall_at_error(runs, errors, args.target)
        print(f"{'':>6}wall time for L2 error {args.target:g}: {wall:.2f} s (log-log interpolated)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
