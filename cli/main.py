"""The `hybridlab` command. Argument parsing and turning errors into one-line messages live only here."""

from __future__ import annotations

import argparse
import importlib
import json
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

from hybridlab import __version__
from hybridlab.cli.arg_types import non_negative as _non_negative
from hybridlab.cli.arg_types import positive as _positive
from hybridlab.cli.arg_types import whole as _whole
from hybridlab.cli.compile_command import add_parser as add_compile_parser
from hybridlab.cli.lab_args import add_lab_args
from hybridlab.cli.record_command import add_parsers as add_record_parsers
from hybridlab.cli.view_command import add_parser as add_view_parser
from hybridlab.errors import ConfigError, HybridlabError, exit_status
from hybridlab.nodes.runtime import role as role_process

#: every HYBRIDLAB_* variable the command reads, shown by `hybridlab --help`
ENVIRONMENT_HELP = """environment:
  HYBRIDLAB_ZENOH_USER, HYBRIDLAB_ZENOH_PASSWORD
                        zenoh credentials of the nodes, launcher and recorder (a secured router)
  HYBRIDLAB_ZENOH_USER_FILE, HYBRIDLAB_ZENOH_PASSWORD_FILE
                        the same read from files (e.g. Docker secrets); set one of each pair only
  HYBRIDLAB_CONNECT_TIMEOUT
                        seconds a client waits for its router to accept connections (5)
  HYBRIDLAB_PEER_PORT   first loopback port of a run started by hand in peer mode (7450): the
                        coordinator listens on it, computational, actuator, physical, recorder
                        and replay on the next ones, each connecting to all the others
  HYBRIDLAB_MESH        run's peer mesh: tcp (loopback TCP, default) or unix (Unix sockets)
  HYBRIDLAB_NODE_CPUS   CPUs the lab roles of `run` are pinned to: a list such as 0 or 0,1, or off
                        (default: the least busy CPU)
  HYBRIDLAB_NODE_SLICE_US
                        scheduler slice a node asks for, microseconds (100), or off
  HYBRIDLAB_PROFILE     a directory: every node writes its cProfile statistics ROLE.prof there
exit status: 0 done, 2 bad input (one line naming it), 3 run aborted (the reason and the step)"""

PEER_LISTEN_HELP = (
    "listen endpoint (peer mode without --listen and --connect: the loopback mesh of HYBRIDLAB_PEER_PORT)"
)


def _rtol(text: str) -> float:
    """--rtol: a relative tolerance, above 0 and below 1."""
    v = _positive("--rtol")(text)
    if v >= 1:
        raise argparse.ArgumentTypeError(f"--rtol = {text!r} must be below 1 (a relative tolerance)")
    return v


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
    p.add_argument(
        "--rtol", type=_rtol, default=rtol, help=f"relative tolerance, dimensionless, 0 < rtol < 1 ({rtol:g})"
    )
    p.add_argument(
        "--atol",
        type=_positive("--atol"),
        default=atol,
        help=f"absolute tolerance, in each state's unit (m, rad, m/s, rad/s) ({atol:g})",
    )
    p.add_argument("--dt-out", type=_positive("--dt-out"), default=0.01, help="output step, s (0.01)")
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
    ap = _Parser(
        prog="hybridlab",
        description="Hybrid-test emulator of the station boom crane.",
        epilog=ENVIRONMENT_HELP,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument("--version", action="version", version=f"hybridlab {__version__}")
    sub = ap.add_subparsers(dest="command", required=True, parser_class=_Parser, metavar="COMMAND")

    _add_simulate(sub)
    _add_modes(sub)
    _add_sweep(sub)
    _add_run(sub)
    _add_delays(sub)
    _add_node(sub)
    _add_router(sub)
    add_record_parsers(sub)  # record, recover, replay
    add_view_parser(sub)  # view
    add_compile_parser(sub)  # compile

    d = sub.add_parser("derive", help="re-derive the equations with sympy and regenerate the code")
    d.add_argument("--out", type=Path, help="directory to write (default: the installed package's)")
    return ap


def _add_simulate(sub: argparse._SubParsersAction) -> None:
    """`hybridlab simulate`: one monolithic run and its norms."""
    s = sub.add_parser("simulate", help="monolithic run of one system and the paper's error norms against RS")
    s.add_argument("--system", default="HS1", help="RS, HS1, HS2 or HS3 (default HS1)")
    s.add_argument(
        "--omega", type=_non_negative("--omega"), default=1.75, help="ground frequency Omega, rad/s (1.75)"
    )
    s.add_argument(
        "--amplitude",
        type=_non_negative("--amplitude"),
        default=0.1,
        help="ground amplitude A of u_g2, m (0.1)",
    )
    s.add_argument("--duration", type=_positive("--duration"), default=200.0, help="end time, s (200)")
    s.add_argument("--json", action="store_true", help="print the norms as JSON")
    s.add_argument("--out", type=Path, help="save the time series (.npz or .csv)")
    _solver_args(s)


def _add_modes(sub: argparse._SubParsersAction) -> None:
    """`hybridlab modes`: linear modes and free-vibration peaks."""
    m = sub.add_parser("modes", help="linear modes about static equilibrium and the free-vibration peaks")
    m.add_argument("--system", default="RS", help="RS, HS1, HS2 or HS3 (default RS)")
    m.add_argument(
        "--duration", type=_positive("--duration"), default=400.0, help="free-vibration run, s (400)"
    )
    m.add_argument("--peaks", type=_whole("--peaks", least=1), default=8, help="number of spectrum peaks (8)")
    m.add_argument("--json", action="store_true", help="print as JSON")


def _add_sweep(sub: argparse._SubParsersAction) -> None:
    """`hybridlab sweep`: the frequency sweep, its table, figures and report."""
    w = sub.add_parser("sweep", help="the paper's frequency sweep on Dask: norms table, Figs. 8-16, report")
    w.add_argument("--systems", default="RS,HS1,HS2,HS3", help="systems to run (RS is always the reference)")
    w.add_argument(
        "--omega", help="START:STOP:STEP or W1,W2,..., rad/s (default 0.1:10:0.05, the paper's grid)"
    )
    w.add_argument("--duration", type=_positive("--duration"), help="end time of every run, s (1000)")
    w.add_argument(
        "--amplitude",
        type=_non_negative("--amplitude"),
        default=0.1,
        help="ground amplitude A of u_g2, m (0.1)",
    )
    w.add_argument("--out", type=Path, default=Path("sweep"), help="output directory (sweep/)")
    w.add_argument("--scheduler", help="tcp://HOST:PORT of an existing Dask scheduler (default: local)")
    w.add_argument(
        "--workers",
        type=_whole("--workers", least=1),
        help="worker processes of the local cluster (default: cores)",
    )
    w.add_argument(
        "--perturbation",
        type=_positive("--perturbation"),
        default=1e-9,
        help="chaos test change of phi(0), rad (1e-9)",
    )
    w.add_argument("--quick", action="store_true", help="coarse grid and short runs (tests, CI)")
    w.add_argument(
        "--verify",
        type=_whole("--verify", least=0),
        default=0,
        metavar="N",
        help="accuracy check: N sampled Omega at tighter tolerances",
    )
    w.add_argument(
        "--verify-factor",
        type=_positive("--verify-factor"),
        default=100.0,
        help="the check's tolerances are the sweep's / this, dimensionless (100)",
    )
    # the sweep's own default: its norms hold to 1e-4 of rtol 1e-7 (--verify), and the full grid takes
    # under 10 minutes on 2 cores (README); analysis.sweep.RunSettings has the same
    _solver_args(w, rtol=1e-5, atol=1e-7)


def _add_run(sub: argparse._SubParsersAction) -> None:
    """`hybridlab run`: the distributed emulator."""
    r = sub.add_parser("run", help="the distributed emulator: every lab role its own zenoh process")
    r.add_argument("--system", default="HS1", help="RS, HS1, HS2, HS3, or linear (default HS1)")
    r.add_argument(
        "--omega",
        type=_non_negative("--omega"),
        help="ground frequency Omega, rad/s (1.75; with --system linear the structure's excitation, "
        "default its own, 10)",
    )
    r.add_argument(
        "--amplitude",
        type=_non_negative("--amplitude"),
        default=0.1,
        help="ground amplitude A of u_g2, m (0.1)",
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
        choices=(0, 1),
        help="order of the measured-force extrapolation: 0 or 1 (1; 0 for HS3 at dt > 1e-3)",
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
    r.add_argument("--out", type=Path, default=Path("runs"), help="output directory, made if absent (runs/)")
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
        "(a rerun+http://HOST:PORT/proxy URL), or FILE.rrd; a viewer lost mid-run never ends the run",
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


def _add_delays(sub: argparse._SubParsersAction) -> None:
    """`hybridlab delays`: the delay study."""
    d = sub.add_parser(
        "delays", help="error norms against a lab's transport delay, with and without compensation"
    )
    d.add_argument("--system", default="HS1", help="RS, HS1, HS2 or HS3 (default HS1)")
    d.add_argument(
        "--omega", type=_non_negative("--omega"), default=1.75, help="ground frequency Omega, rad/s (1.75)"
    )
    d.add_argument(
        "--duration", type=_positive("--duration"), default=20.0, help="end time of every run, s (20)"
    )
    d.add_argument("--dt", type=_positive("--dt"), default=1e-3, help="lockstep step, s (1e-3)")
    d.add_argument(
        "--delays-ms",
        "--delays",
        dest="delays",
        default="0,1,2,3,5,7,10",
        help="transport delays, ms, comma-separated (0,1,2,3,5,7,10)",
    )
    d.add_argument(
        "--compensations", default="none,horiuchi,ats", help="compensators to compare (none,horiuchi,ats)"
    )
    d.add_argument("--workers", type=_whole("--workers", least=1), help="processes (default: one per core)")
    d.add_argument(
        "--out", type=Path, default=Path("docs/figures/delay"), help="output stem (.csv .png .svg)"
    )
    d.add_argument("--structure", type=Path, metavar="FILE", help="with --system linear: its JSON (N15)")
    add_lab_args(d, delay=False)


def _add_node(sub: argparse._SubParsersAction) -> None:
    """`hybridlab node`: one lab role as this process."""
    n = sub.add_parser("node", help="one lab role as this process (for other machines, docker-compose)")
    role_process.add_arguments(n, listen_help=PEER_LISTEN_HELP)


def _add_router(sub: argparse._SubParsersAction) -> None:
    """`hybridlab router`: a zenoh router as a plain process."""
    z = sub.add_parser("router", help="a zenoh router as a plain process (Python session in router mode)")
    z.add_argument("--listen", action="append", default=[], metavar="tcp/HOST:PORT", help="listen endpoint")
    z.add_argument("--connect", action="append", default=[], metavar="tcp/HOST:PORT", help="other routers")
    z.add_argument("--users-file", help="zenoh user:password dictionary: clients must authenticate")
    z.add_argument(
        "--writers", default="", help="users of --users-file allowed to publish on hybridlab/** (comma list)"
    )
    z.add_argument(
        "--readers", default="", help="users of --users-file allowed only to subscribe to hybridlab/**"
    )


def _negative_values(parser: argparse.ArgumentParser, argv: list[str]) -> list[str]:
    """argv with "--flag -1e-3" written "--flag=-1e-3" wherever --flag takes a value: argparse takes a
    token that starts with "-" and is not a plain number (-1e-3, -1,2) for a flag, so such a value would
    be "expected one argument" instead of refused as out of range, naming the flag."""
    sub = next((a for a in parser._actions if isinstance(a, argparse._SubParsersAction)), None)
    command = next((t for t in argv if not t.startswith("-")), None)
    target = sub.choices.get(command) if sub is not None and command is not None else None
    takes_value = {
        o
        for a in (*parser._actions, *(target._actions if target else ()))
        if a.nargs != 0
        for o in a.option_strings
    }
    out: list[str] = []
    i = 0
    while i < len(argv):
        tok = argv[i]
        nxt = argv[i + 1] if i + 1 < len(argv) else ""
        if tok in takes_value and len(nxt) > 1 and nxt[0] == "-" and (nxt[1].isdigit() or nxt[1] == "."):
            out.append(f"{tok}={nxt}")
            i += 2
            continue
        out.append(tok)
        i += 1
    return out


def _preflight(args: argparse.Namespace) -> None:
    """Refuse, before anything starts, the input the parser alone cannot judge: files and directories
    that cannot be written or read, flags that only make sense with another, the live view's target, the
    CPUs of HYBRIDLAB_NODE_CPUS; and fill in the by-hand peer mesh's endpoints. ConfigError listing all."""
    from hybridlab.cli import preflight  # lazy: its checks import zenoh, needed only by some commands

    problems = preflight.problems(args)
    if problems:
        raise ConfigError(problems)
    preflight.default_endpoints(args)
    preflight.check_router(args)


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(_negative_values(parser, list(sys.argv[1:] if argv is None else argv)))
    return exit_status(lambda: _run(args), _zenoh_error)


def _run(args: argparse.Namespace) -> int:
    _preflight(args)
    return _dispatch(args)


def _zenoh_error(e: BaseException) -> HybridlabError | None:
    """A zenoh error as a ConfigError (`exit_status`'s translation)."""
    from hybridlab.interface.transport import zenoh_config_error  # lazy: imports zenoh, once a call failed

    return zenoh_config_error(e)


#: each command's function, "module:function": a command's module is imported only when it runs, so
#: `hybridlab --help` and the light commands do not load numba, zenoh, Dask or Rerun
COMMANDS = {
    "simulate": "hybridlab.cli.commands:simulate_command",
    "modes": "hybridlab.cli.commands:modes_command",
    "sweep": "hybridlab.cli.sweep_command:sweep_command",
    "run": "hybridlab.cli.run_command:run_command",
    "node": "hybridlab.nodes.runtime.role:run",
    "router": "hybridlab.cli.run_command:router_command",
    "record": "hybridlab.cli.record_command:record_command",
    "recover": "hybridlab.cli.record_command:recover_command",
    "replay": "hybridlab.cli.record_command:replay_command",
    "delays": "hybridlab.cli.delays_command:delays_command",
    "view": "hybridlab.cli.view_command:view_command",
    "compile": "hybridlab.cli.compile_command:compile_command",
    "derive": "hybridlab.cli.main:derive_command",
}


def _dispatch(args: argparse.Namespace) -> int:
    module, function = COMMANDS[args.command].split(":")
    command: Callable[[argparse.Namespace], int] = getattr(importlib.import_module(module), function)
    return command(args)


def derive_command(args: argparse.Namespace) -> int:
    """`hybridlab derive`: the equations re-derived with sympy and the generated code rewritten."""
    from hybridlab.mechanics.derive import main as derive_main  # lazy: imports sympy

    return derive_main(["--out", str(args.out)] if args.out else [])


def dump_json(obj: object) -> str:
    return json.dumps(obj, indent=2, allow_nan=True)


if __name__ == "__main__":
    raise SystemExit(main())
