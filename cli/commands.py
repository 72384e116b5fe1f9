"""The work behind each sub-command: plain functions of parsed arguments, returning an exit status."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from hybridlab.analysis.instability import InstabilityReport, compare_with_reference, monitor
from hybridlab.analysis.modes import free_vibration_spectrum, linear_poles, spectrum_peaks
from hybridlab.analysis.monolithic import Solution, SolverOptions, simulate, tolerance_problems
from hybridlab.analysis.norms import error_norms
from hybridlab.errors import ConfigError
from hybridlab.mechanics.parameters import CraneParameters
from hybridlab.mechanics.splits import get_split

POLE_WARNING = 0.1


def _options(args: argparse.Namespace) -> SolverOptions:
    problems = tolerance_problems(args.rtol, args.atol)
    if problems:
        raise ConfigError(problems)
    return SolverOptions(
        rtol=args.rtol,
        atol=args.atol,
        dt_out=args.dt_out,
        stages=args.stages,
        resolve_growth=bool(getattr(args, "resolve_growth", False)),
    )


def save_time_series(path: Path, sol: Solution) -> None:
    """Every state and observable of `sol`: .npz (arrays + names) or .csv (one column per signal)."""
    names = ["t", *sol.system.coordinates, *(c + "_d" for c in sol.system.coordinates)]
    names += [f"actuator[{i}]" for i in range(sol.system.n_state - 2 * sol.system.nq)]
    names += list(sol.system.observables)
    table = np.column_stack([sol.t, sol.y, sol.observed])
    if path.suffix == ".csv":
        np.savetxt(path, table, delimiter=",", header=",".join(names), comments="")
    elif path.suffix == ".npz":
        np.savez_compressed(path, table=table, names=np.array(names), system=sol.system.name)
    else:
        raise ConfigError(f"--out {str(path)!r}: expected a .npz or .csv file name")


def growth_report(sol: Solution, ref: Solution) -> InstabilityReport:
    """The instability monitor's windows of `sol`, each marked as RS's too or the loop's (`ref`: RS)."""
    rep = sol.growth or monitor(sol)
    if sol.system.name == "RS":
        return rep
    return compare_with_reference(rep, ref.growth or monitor(ref))


def growth_lines(rep: InstabilityReport, stats: dict[str, float]) -> list[str]:
    """The windows for a summary, and whether a step limit resolved them (simulate --resolve-growth)."""
    lines = rep.summary_lines()
    if "unresolved_windows" in stats:
        lines.append(
            f"  solved with a step limit over {stats['resolved_windows']:.0f} window(s);"
            f" unresolved: {stats['unresolved_windows']:.0f}"
        )
    elif rep.windows:
        lines.append("  the solver's steps do not follow these modes (--resolve-growth solves them again)")
    return lines


def simulate_command(args: argparse.Namespace) -> int:
    get_split(args.system)
    if args.out is not None and args.out.suffix not in (".npz", ".csv"):
        raise ConfigError(f"--out {str(args.out)!r}: expected a .npz or .csv file name")
    params = CraneParameters().with_excitation(A=args.amplitude, Omega=args.omega)
    opts = _options(args)
    hyb = simulate(args.system, params, duration=args.duration, options=opts)
    ref = hyb if args.system == "RS" else simulate("RS", params, duration=args.duration, options=opts)
    norms = {} if args.system == "RS" else error_norms(ref, hyb).final()
    growth = growth_report(hyb, ref)
    if args.out is not None:
        save_time_series(args.out, hyb)
    summary = {
        "system": args.system,
        "Omega": args.omega,
        "A": args.amplitude,
        "duration": args.duration,
        "rtol": args.rtol,
        "atol": args.atol,
        "stages": args.stages,
        "norms": norms,
        "wall_time_s": {"hybrid": hyb.wall_time, "reference": ref.wall_time},
        "solver": hyb.stats,
        "growth": growth.as_dict(),
    }
    if args.json:
        print(json.dumps(summary, indent=2))
        return 0
    print(
        f"{args.system} against RS, Omega = {args.omega:g}, A = {args.amplitude:g}, t = 0..{args.duration:g}"
        f"  (rtol {args.rtol:g}, atol {args.atol:g}, {args.stages}-stage Radau IIA)"
    )
    if norms:
        print(f"  {'norm':<22}{'value':>12}")
        for k, v in norms.items():
            print(f"  {k:<22}{v:>12.6f}")
    print(
        f"  solve: {hyb.wall_time:.2f} s ({hyb.stats.get('nsteps', 0)} steps),"
        f" reference {ref.wall_time:.2f} s"
    )
    if args.out is not None:
        print(f"  time series: {args.out}")
    print("\n".join(f"  {line}" for line in growth_lines(growth, hyb.stats)))
    near_pole = min(hyb.stats["min_abs_sin_phi"], ref.stats["min_abs_sin_phi"])
    if near_pole < POLE_WARNING:
        print(
            f"  warning: the payload came within |sin(phi)| = {near_pole:.3g} of the pole of its spherical"
            " coordinates (docs/paper-notes.md N10)"
        )
    return 0


def modes_command(args: argparse.Namespace) -> int:
    get_split(args.system)
    if args.peaks < 1:
        raise ConfigError(f"--peaks = {args.peaks} must be >= 1")
    params = CraneParameters()
    modes, real = linear_poles(args.system, params)
    omega, S = free_vibration_spectrum(args.system, params, duration=args.duration)
    peaks = spectrum_peaks(omega, S, count=args.peaks)
    if args.json:
        print(
            json.dumps(
                {
                    "system": args.system,
                    "modes": [m.__dict__ for m in modes],
                    "real_poles": [r.__dict__ for r in real],
                    "peaks": [p.__dict__ for p in peaks],
                },
                indent=2,
            )
        )
        return 0
    print(f"{args.system}: linear modes about static equilibrium, the oscillatory ones (real poles apart)")
    print(f"  {'omega':>12} {'zeta':>10} {'omega_d':>12}  dominant")
    for m in modes:
        print(f"  {m.omega:12.5g} {m.zeta:10.4f} {m.omega_d:12.5g}  {m.dominant}")
    if real:
        print(f"{args.system}: real poles (no oscillation; rate = -lambda, time constant = 1/rate)")
        print(f"  {'rate [1/s]':>12} {'tau [s]':>12}  dominant")
        for r in real:
            print(f"  {r.rate:12.5g} {r.time_constant:12.5g}  {r.dominant}")
    print(f"{args.system}: free vibration (u_g2 = 0, Table A.5), t = 0..{args.duration:g}, largest peaks")
    print(f"  {'omega':>10} {'relative':>10}")
    for pk in peaks:
        print(f"  {pk.omega:10.4f} {pk.amplitude:10.4f}")
    return 0
