"""The `hybridlab` command. Argument parsing and turning errors into one-line messages live only here."""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from hybridlab.errors import ConfigError, HybridlabError
from hybridlab.lab_args import add_lab_args


def _number(name: str, *, allow_zero: bool) -> Callable[[str], float]:
    """argparse type: a finite number > 0 (or >= 0), with an error naming the flag and the value."""
    expected = "a finite number >= 0" if allow_zero else "a positive finite number"

    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} = {text!r} is not a number") from None
        if not math.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
            raise argparse.ArgumentTypeError(f"{name} = {text!r} must be {expected}")
        return v

    return parse


def _positive(name: str) -> Callable[[str], float]:
    return _number(name, allow_zero=False)


def _non_negative(name: str) -> Callable[[str], float]:
    return _number(name, allow_zero=True)


def _pair(name: str) -> Callable[[str], tuple[float | None, float | None]]:
    """argparse type: "X" or "X,R": a translational and an optional rotational positive limit."""
    one = _positive(name)

    def parse(text: str) -> tuple[float | None, float | None]:
        parts = text.split(",")
        if len(parts) > 2:
            raise argparse.ArgumentTypeError(f"{name} = {text!r}: expected X or X,R")
        values = [one(p) if p.strip() else None for p in parts]
        return values[0], (values[1] if len(values) == 2 else None)

    return parse


class _Parser(argparse.ArgumentParser):
    """argparse that reports a bad argument as one line and exit status 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(2, f"hybridlab: error: {message}\n")


def _solver_args(p: argparse.ArgumentParser, rtol: float = 1e-8, atol: float = 1e-10) -> None:
    p.add_argument("--rtol", type=_positive("--rtol"), default=rtol, help=f"relative tolerance ({rtol:g})")
    p.add_argument("--atol", type=_positive("--atol"), default=atol, help=f"absolute tolerance ({atol:g})")
    p.add_argument("--dt-out", type=_positive("--dt-out"), default=0.01, help="output step (0.01)")
    p.add_argument(
        "--stages",
        type=int,
        choices=(3, 5),
        default=5,
        help="Radau IIA stages: 5 (order 9, default) or 3 (order 5, scipy's method)",
    )
    p.add_argument(
        "--resolve-growth",
        action="store_true",
        help="solve every window of a growing fast mode again with a step limit (paper-notes N19)",
    )


def build_parser() -> argparse.ArgumentParser:
    ap = _Parser(prog="hybridlab", description="Hybrid-test emulator of the station boom crane.")
    sub = ap.add_subparsers(dest="command", required=True, parser_class=_Parser)

    s = sub.add_parser("simulate", help="monolithic run of one system and the paper's error norms against RS")
    s.add_argument("--system", default="HS1", help="RS, HS1, HS2 or HS3 (default HS1)")
    s.add_argument(
        "--omega", type=_non_negative("--omega"), default=1.75, help="ground frequency Omega (1.75)"
    )
    s.add_argument(
        "--amplitude", type=_non_negative("--amplitude"), default=0.1, help="ground amplitude A (0.1)"
    )
    s.add_argument("--duration", type=_positive("--duration"), default=200.0, help="end time (200)")
    s.add_argument("--json", action="store_true", help="print the norms as JSON")
    s.add_argument("--out", type=Path, help="save the time series (.npz or .csv)")
    _solver_args(s)

    m = sub.add_parser("modes", help="linear modes about static equilibrium and the free-vibration peaks")
    m.add_argument("--system", default="RS", help="RS, HS1, HS2 or HS3 (default RS)")
    m.add_argument("--duration", type=_positive("--duration"), default=400.0, help="free-vibration run (400)")
    m.add_argument("--peaks", type=int, default=8, help="number of spectrum peaks (8)")
    m.add_argument("--json", action="store_true", help="print as JSON")

    w = sub.add_parser("sweep", help="the paper's frequency sweep on Dask: norms table, Figs. 8-16, report")
    w.add_argument("--systems", default="RS,HS1,HS2,HS3", help="systems to run (RS is always the reference)")
    w.add_argument("--omega", help="START:STOP:STEP or W1,W2,... (default 0.1:10:0.05, the paper's grid)")
    w.add_argument("--duration", type=_positive("--duration"), help="end time of every run (1000)")
    w.add_argument(
        "--amplitude", type=_non_negative("--amplitude"), default=0.1, help="ground amplitude A (0.1)"
    )
    w.add_argument("--out", type=Path, default=Path("sweep"), help="output directory (sweep/)")
    w.add_argument("--scheduler", help="tcp://HOST:PORT of an existing Dask scheduler (default: local)")
    w.add_argument("--workers", type=int, help="worker processes of the local cluster (default: cores)")
    w.add_argument(
        "--perturbation", type=_positive("--perturbation"), default=1e-9, help="chaos test change of phi(0)"
    )
    w.add_argument("--quick", action="store_true", help="coarse grid and short runs (tests, CI)")
    w.add_argument(
        "--verify",
        type=int,
        default=0,
        metavar="N",
        help="accuracy check: N sampled Omega at tighter tolerances",
    )
    w.add_argument(
        "--verify-factor", type=_positive("--verify-factor"), default=100.0, help="tolerances / this (100)"
    )
    # the sweep's own default: its norms hold to 1e-4 of rtol 1e-7 (--verify), and the full grid takes
    # under 10 minutes on 2 cores (README); analysis.sweep.RunSettings has the same
    _solver_args(w, rtol=1e-5, atol=1e-7)

    r = sub.add_parser("run", help="the distributed emulator: every lab role its own zenoh process")
    r.add_argument("--system", default="HS1", help="RS, HS1, HS2, HS3, or linear (default HS1)")
    r.add_argument(
        "--omega",
        type=_non_negative("--omega"),
        help="ground frequency Omega, rad/s (1.75; with --system linear the structure's excitation, "
        "default its own, 10)",
    )
    r.add_argument(
        "--amplitude", type=_non_negative("--amplitude"), default=0.1, help="ground amplitude A (0.1)"
    )
    r.add_argument("--duration", type=_positive("--duration"), default=20.0, help="end time, s (20)")
    r.add_argument("--dt", type=_positive("--dt"), default=1e-3, help="lockstep step, s (1e-3)")
    r.add_argument("--dt-out", type=_positive("--dt-out"), default=0.01, help="state sample step, s (0.01)")
    r.add_argument(
        "--max-substep",
        type=_positive("--max-substep"),
        default=2.5e-4,
        help="longest RK4 sub-step inside a node's step, s (2.5e-4)",
    )
    r.add_argument(
        "--extrapolation",
        type=int,
        help="order of the measured-force extrapolation (1; 0 for HS3 at dt > 1e-3)",
    )
    r.add_argument("--deadline", type=_positive("--deadline"), default=1.0, help="step deadline, s (1)")
    r.add_argument("--realtime", action="store_true", help="pace steps to the wall clock, report overruns")
    r.add_argument("--run-id", help="run id (default: SYSTEM-UTCTIME-RANDOM)")
    r.add_argument(
        "--connect",
        action="append",
        default=[],
        metavar="tcp/HOST:PORT",
        help="use the zenoh router(s) at this endpoint instead of the embedded peer mesh",
    )
    r.add_argument("--out", type=Path, default=Path("runs"), help="output directory (runs/)")
    r.add_argument("--no-record", action="store_true", help="run without the MCAP recorder")
    r.add_argument(
        "--max-stroke",
        type=_pair("--max-stroke"),
        metavar="M[,RAD]",
        help="interlock: actuator stroke from its start, translation [m] (and rotation [rad])",
    )
    r.add_argument(
        "--max-velocity",
        type=_pair("--max-velocity"),
        metavar="M/S[,RAD/S]",
        help="interlock: actuator velocity [m/s] (and [rad/s])",
    )
    r.add_argument(
        "--max-force",
        type=_pair("--max-force"),
        metavar="N[,NM]",
        help="interlock: load cell force [N] (and moment [N m])",
    )
    r.add_argument(
        "--max-kinetic-energy",
        type=_positive("--max-kinetic-energy"),
        metavar="J",
        help="divergence guard: kinetic energy of a substructure node [J] (default: twice the crane's "
        "energy scale, 1,430 J at the default A and Omega; README)",
    )
    r.add_argument(
        "--rerun",
        nargs="?",
        const="spawn",
        metavar="TARGET",
        help="stream what `view` shows to Rerun as the run goes: a new viewer (no TARGET), a running one "
        "(grpc:// or rerun+http:// URL), or FILE.rrd",
    )

    r.add_argument(
        "--structure",
        type=Path,
        metavar="FILE",
        help="with --system linear: JSON of the linear structure (paper-notes N15; default: its defaults)",
    )
    r.add_argument(
        "--specimen",
        type=Path,
        metavar="MAPPING",
        help="the physical specimen as a co-simulation FMU: JSON of its mapping (README, 'Your own FMU')",
    )
    add_lab_args(r)

    d = sub.add_parser(
        "delays", help="error norms against a lab's transport delay, with and without compensation"
    )
    d.add_argument("--system", default="HS1", help="RS, HS1, HS2 or HS3 (default HS1)")
    d.add_argument(
        "--omega", type=_non_negative("--omega"), default=1.75, help="ground frequency Omega (1.75)"
    )
    d.add_argument(
        "--duration", type=_positive("--duration"), default=20.0, help="end time of every run, s (20)"
    )
    d.add_argument("--dt", type=_positive("--dt"), default=1e-3, help="lockstep step, s (1e-3)")
    d.add_argument(
        "--delays", default="0,1,2,3,5,7,10", help="delays in ms, comma-separated (0,1,2,3,5,7,10)"
    )
    d.add_argument(
        "--compensations", default="none,horiuchi,ats", help="compensators to compare (none,horiuchi,ats)"
    )
    d.add_argument("--workers", type=int, help="processes (default: one per core)")
    d.add_argument(
        "--out", type=Path, default=Path("docs/figures/delay"), help="output stem (.csv .png .svg)"
    )
    d.add_argument("--structure", type=Path, metavar="FILE", help="with --system linear: its JSON (N15)")
    add_lab_args(d, delay=False)

    n = sub.add_parser("node", help="one lab role as this process (for other machines, docker-compose)")
    n.add_argument("role", help="computational, actuator, physical or coordinator")
    n.add_argument("--config", type=Path, required=True, help="the run's config.json")
    n.add_argument("--mode", choices=("peer", "client"), default="peer", help="zenoh mode (peer)")
    n.add_argument("--listen", action="append", default=[], metavar="tcp/HOST:PORT", help="listen endpoint")
    n.add_argument("--connect", action="append", default=[], metavar="tcp/HOST:PORT", help="connect endpoint")
    n.add_argument(
        "--with-recorder", action="store_true", help="coordinator: wait for the recorder before Start"
    )

    z = sub.add_parser("router", help="a zenoh router as a plain process (Python session in router mode)")
    z.add_argument("--listen", action="append", default=[], metavar="tcp/HOST:PORT", help="listen endpoint")
    z.add_argument("--connect", action="append", default=[], metavar="tcp/HOST:PORT", help="other routers")
    z.add_argument("--users-file", help="zenoh user:password dictionary: clients must authenticate")
    z.add_argument("--writers", default="", help="users allowed to publish on hybridlab/** (comma list)")
    z.add_argument("--readers", default="", help="users allowed only to subscribe to hybridlab/**")

    from hybridlab.record_command import add_parsers as add_record_parsers

    add_record_parsers(sub)  # record, recover, replay

    from hybridlab.view_command import add_parser as add_view_parser

    add_view_parser(sub)  # view

    from hybridlab.compile_command import add_parser as add_compile_parser

    add_compile_parser(sub)  # compile

    d = sub.add_parser("derive", help="re-derive the equations with sympy and regenerate the code")
    d.add_argument("--out", type=Path, help="directory to write (default: the installed package's)")
    return ap


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        if args.command == "simulate":
            from hybridlab.commands import simulate_command

            return simulate_command(args)
        if args.command == "modes":
            from hybridlab.commands import modes_command

            return modes_command(args)
        if args.command == "sweep":
            from hybridlab.sweep_command import sweep_command

            return sweep_command(args)
        if args.command in ("run", "node", "router"):
            from hybridlab import run_command as rc

            if args.command == "node":
                rc.check_role(args.role)
            return {"run": rc.run_command, "node": rc.node_command, "router": rc.router_command}[
                args.command
            ](args)
        if args.command in ("record", "recover", "replay"):
            from hybridlab import record_command as rec

            return {
                "record": rec.record_command,
                "recover": rec.recover_command,
                "replay": rec.replay_command,
            }[args.command](args)
        if args.command == "delays":
            from hybridlab.delays_command import delays_command

            return delays_command(args)
        if args.command == "view":
            from hybridlab.view_command import view_command

            return view_command(args)
        if args.command == "compile":
            from hybridlab.compile_command import compile_command

            return compile_command(args)
        from hybridlab.mechanics.derive import main as derive_main

        return derive_main(["--out", str(args.out)] if args.out else [])
    except ConfigError as e:
        print(f"hybridlab: error: {e}", file=sys.stderr)
        return 2
    except HybridlabError as e:
        print(f"hybridlab: run failed: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("hybridlab: interrupted", file=sys.stderr)
        return 130
    except OSError as e:
        print(f"hybridlab: error: {e.strerror or e}: {e.filename or ''}".rstrip(": "), file=sys.stderr)
        return 1


def dump_json(obj: object) -> str:
    return json.dumps(obj, indent=2, allow_nan=True)


if __name__ == "__main__":
    raise SystemExit(main())
