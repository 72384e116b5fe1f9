"""Monolithic solve of one system: scipy's Radau (the baseline) against ours, both checked against a tight
reference solve.

    python benchmarks/bench_monolithic.py [--duration 1000] [--omega 1.75] [--system HS1] [--rtol 1e-7]
                                          [--skip-baseline]

Rows: the baseline ``solve_ivp(method="Radau")`` on the numba right-hand side (rtol 1e-8, atol 1e-10);
"ours", the default solver (``hybridlab.solver``, 5-stage Radau IIA) at ``--rtol`` (1e-7, atol =
rtol / 100), the tolerance at which it is at least as accurate as the baseline here; "ours-3", the 3-stage
method of the same solver (with simulate's options) at the baseline's tolerances; "ours-1e-8", the default
solver at the baseline's tolerances; the reference (5 stages, rtol 1e-10, atol 1e-12) and a tighter solve
(rtol 1e-11, atol 1e-13) to show that the reference has converged. Accuracy is the relative L2 difference,
over the whole run, of the state vector a_s of Eq. (B.2) from the reference's; the error norms of Eqs.
(163)-(165) of each hybrid run are taken against one tight RS run. Wall times exclude numba compilation
(every solver is warmed up by a short run first). The last lines compare ours with the baseline: the
speed-up and whether ours' error is at most the baseline's.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass

import numpy as np

from hybridlab.analysis.monolithic import Method, Solution, SolverOptions, simulate
from hybridlab.analysis.norms import error_norms
from hybridlab.mechanics.parameters import CraneParameters

BASELINE = SolverOptions(rtol=1e-8, atol=1e-10, method="scipy-radau")
OURS_3 = SolverOptions(rtol=1e-8, atol=1e-10, method="radau", stages=3)
OURS_AT_BASELINE_TOL = SolverOptions(rtol=1e-8, atol=1e-10, method="radau")
REFERENCE = SolverOptions(rtol=1e-10, atol=1e-12, method="radau")
TIGHTER = SolverOptions(rtol=1e-11, atol=1e-13, method="radau")
CONVERGED = 1e-4  # the reference counts as converged when the tighter solve agrees to this


@dataclass(frozen=True)
class Run:
    """One solve of the benchmarked system and its paper error norms (empty for RS)."""

    label: str
    options: SolverOptions
    solution: Solution
    norms: dict[str, float]


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--system", default="HS1", help="RS, HS1, HS2 or HS3 (default HS1)")
    ap.add_argument("--omega", type=float, default=1.75, help="ground frequency Omega (1.75)")
    ap.add_argument("--duration", type=float, default=1000.0, help="end time (1000)")
    ap.add_argument("--rtol", type=float, default=1e-7, help="rtol of ours (1e-7; atol = rtol / 100)")
    ap.add_argument("--skip-baseline", action="store_true", help="do not run scipy's Radau (slow)")
    return ap.parse_args(argv)


def warm_up(system: str, params: CraneParameters, methods: set[Method]) -> None:
    """Compile (or load from numba's cache) everything the timed solves use."""
    for method in sorted(methods):
        for name in {system, "RS"}:
            for stages in (3, 5) if method == "radau" else (3,):
                simulate(name, params, duration=0.5, options=SolverOptions(method=method, stages=stages))


def solve(
    label: str,
    system: str,
    params: CraneParameters,
    duration: float,
    options: SolverOptions,
    rs_reference: Solution | None,
) -> Run:
    print(f"  {label} (rtol {options.rtol:g}, {options.stages} stages) ...", file=sys.stderr, flush=True)
    sol = simulate(system, params, duration=duration, options=options)
    norms = {} if rs_reference is None else error_norms(rs_reference, sol).final()
    return Run(label, options, sol, norms)


def rel_l2(a: Solution, b: Solution) -> float:
    """sqrt(sum |a_s - b_s|^2 / sum |b_s|^2) over every output time: the state vector a_s of Eq. (B.2)."""
    x, y = a.state_vector(), b.state_vector()
    return float(np.sqrt(np.sum((x - y) ** 2) / np.sum(y**2)))


def end_rel(a: Solution, b: Solution) -> float:
    """|a_s - b_s| / |b_s| at the last output time."""
    x, y = a.state_vector()[-1], b.state_vector()[-1]
    return float(np.linalg.norm(x - y) / np.linalg.norm(y))


def solver_table(runs: list[Run], reference: Run, baseline: Run | None, ours: Run) -> list[str]:
    head = (
        f"{'solve':<11}{'method':<13}{'stages':>7}{'rtol':>7}{'wall s':>9}{'speed-up':>10}{'steps':>9}"
        f"{'nfev':>10}{'njev':>8}{'nlu':>8}{'L2 vs ref':>11}{'end vs ref':>12}"
    )
    lines = [head, "-" * len(head)]
    for r in runs:
        s, st = r.solution, r.solution.stats
        speed = f"{baseline.solution.wall_time / s.wall_time:.1f}x" if baseline is not None else "-"
        diff = "-" if r is reference else f"{rel_l2(s, reference.solution):.2e}"
        end = "-" if r is reference else f"{end_rel(s, reference.solution):.2e}"
        lines.append(
            f"{r.label:<11}{r.options.method:<13}{st['stages']:>7}{r.options.rtol:>7.0e}{s.wall_time:>9.2f}"
            f"{speed:>10}{st['nsteps']:>9}{st['nfev']:>10}{st['njev']:>8}{st['nlu']:>8}{diff:>11}{end:>12}"
        )
    if baseline is not None:
        speed_up = baseline.solution.wall_time / ours.solution.wall_time
        e_ours = rel_l2(ours.solution, reference.solution)
        e_base = rel_l2(baseline.solution, reference.solution)
        verdict = "at most" if e_ours <= e_base else "LARGER than"
        lines.append(f"speed-up of ours over the baseline: {speed_up:.1f}x")
        lines.append(f"ours' L2 error {e_ours:.2e} is {verdict} the baseline's {e_base:.2e}")
    return lines


def norms_table(runs: list[Run], reference: Run) -> list[str]:
    """Final error norms of every run, and the largest relative deviation from the reference run's."""
    if not reference.norms:
        return []
    others = [r for r in runs if r is not reference]
    head = f"{'final norm vs RS':<20}{reference.label:>13}" + "".join(f"{r.label:>13}" for r in others)
    lines = [head, "-" * len(head)]
    worst = dict.fromkeys([r.label for r in others], 0.0)
    for key, ref_value in reference.norms.items():
        row = f"{key:<20}{ref_value:>13.6e}"
        for r in others:
            row += f"{r.norms[key]:>13.6e}"
            worst[r.label] = max(worst[r.label], abs(r.norms[key] - ref_value) / abs(ref_value))
        lines.append(row)
    lines.append(f"{'max rel. dev.':<20}{'-':>13}" + "".join(f"{worst[r.label]:>13.1e}" for r in others))
    return lines


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    params = CraneParameters().with_excitation(Omega=args.omega)
    methods: set[Method] = {"radau"} if args.skip_baseline else {"radau", "scipy-radau"}
    warm_up(args.system, params, methods)
    print(f"{args.system}, Omega = {args.omega:g}, t = 0..{args.duration:g}", file=sys.stderr)
    hybrid = args.system != "RS"
    rs_ref = simulate("RS", params, duration=args.duration, options=REFERENCE) if hybrid else None
    runs: list[Run] = []
    baseline = None
    if not args.skip_baseline:
        baseline = solve("baseline", args.system, params, args.duration, BASELINE, rs_ref)
        runs.append(baseline)
    ours_options = SolverOptions(rtol=args.rtol, atol=args.rtol / 100, method="radau")
    ours = solve("ours", args.system, params, args.duration, ours_options, rs_ref)
    ours_3 = solve("ours-3", args.system, params, args.duration, OURS_3, rs_ref)
    ours_tol = solve("ours-1e-8", args.system, params, args.duration, OURS_AT_BASELINE_TOL, rs_ref)
    reference = solve("reference", args.system, params, args.duration, REFERENCE, rs_ref)
    tighter = solve("tighter", args.system, params, args.duration, TIGHTER, rs_ref)
    runs += [ours, ours_3, ours_tol, reference, tighter]
    print(
        f"{args.system}, Omega = {args.omega:g}, A = {params.excitation.A:g}, t = 0..{args.duration:g},"
        f" output step {ours_options.dt_out:g}"
    )
    print("\n".join(solver_table(runs, reference, baseline, ours)))
    converged = rel_l2(tighter.solution, reference.solution)
    verdict = "converged" if converged < CONVERGED else f"NOT converged to {CONVERGED:g}: sensitive run"
    print(f"reference vs tighter (rtol 1e-11): L2 {converged:.2e} -> reference {verdict}")
    if rs_ref is not None:
        print()
        print("\n".join(norms_table(runs, reference)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
