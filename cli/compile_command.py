"""`hybridlab compile`: fill numba's cache ahead of the first run (an image build, a lab PC's set-up).

A run compiles what it lacks by itself (the launcher, once, before its roles start); this does it
before any run, for a run configuration or for systems, and for the monolithic solver that a run's
summary compares with.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

from hybridlab.errors import ConfigError

SYSTEMS = ("RS", "HS1", "HS2", "HS3", "linear")


def add_parser(sub: Any) -> None:
    c = sub.add_parser(
        "compile",
        help="compile the equations into numba's cache before the first run (e.g. while building an image)",
    )
    c.add_argument("--config", type=Path, help="a run configuration (config.json) to compile for")
    c.add_argument(
        "--systems",
        default="HS1",
        help=f"comma-separated systems, of {', '.join(SYSTEMS)} (default HS1; not with --config)",
    )


def compile_solver(system: str) -> None:
    """Compile (or load) the monolithic solver for `system` and RS: a short solve of each."""
    # lazy: this module builds `hybridlab compile`'s parser for every command, and runs alone in the
    # process `hybridlab run` spawns to compile the solver
    from hybridlab.analysis.monolithic import SolverOptions, simulate
    from hybridlab.config.run import RunConfig

    config = RunConfig(run_id="compile", system=system)
    opts = SolverOptions(dt_out=config.dt_out)
    for name in dict.fromkeys((system, "RS")):
        simulate(name, config.params, duration=10 * config.dt_out, options=opts)


def compile_command(args: argparse.Namespace) -> int:
    # lazy: this module builds `hybridlab compile`'s parser for every command
    from hybridlab.config.run import RunConfig
    from hybridlab.nodes.runtime.warmup import compile_run

    if args.config is not None:
        configs = [RunConfig.load(args.config)]
    else:
        names = [s.strip() for s in args.systems.split(",") if s.strip()]
        bad = [s for s in names if s not in SYSTEMS]
        if bad or not names:
            raise ConfigError(f"--systems {args.systems!r}: expected some of {', '.join(SYSTEMS)}")
        configs = [RunConfig(run_id=f"compile-{s}", system=s) for s in names]
    for config in configs:
        took = compile_run(config)
        started = time.perf_counter()
        if config.structure is None:  # the run's summary: the system and RS, monolithically
            compile_solver(config.system)
        solver = time.perf_counter() - started
        print(f"{config.system}: lab roles {took:.1f} s, monolithic solver {solver:.1f} s", flush=True)
    return 0
