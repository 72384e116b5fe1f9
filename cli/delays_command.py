"""`hybridlab delays`: the paper's error norms against a lab's transport delay, with and without each
compensator (the delay study's figure), as a table on stdout and `--out`.csv/.png/.svg."""

from __future__ import annotations

import argparse
import time

from hybridlab.cli.lab_args import lab_from_args, structure_from_args
from hybridlab.config.lab import COMPENSATORS
from hybridlab.config.run import RunConfig
from hybridlab.errors import ConfigError
from hybridlab.mechanics.parameters import CraneParameters
from hybridlab.studies.delay_study import LINEAR_ERRORS, save, study, table

NORMS = ("E_s^WS", "E_E^WS")


def _delays(spec: str) -> list[float]:
    try:
        values = [float(x) for x in spec.split(",") if x.strip()]
    except ValueError:
        raise ConfigError(
            f"--delays-ms {spec!r}: expected milliseconds separated by commas, e.g. 0,1,2,5"
        ) from None
    if not values or any(not 0 <= v < 1e3 for v in values):
        raise ConfigError(f"--delays-ms {spec!r}: every delay must be from 0 to 1000 ms")
    return [1e-3 * v for v in values]


def delays_command(args: argparse.Namespace) -> int:
    delays = _delays(args.delays)
    comps = tuple(c.strip() for c in args.compensations.split(",") if c.strip())
    bad = [c for c in comps if c not in COMPENSATORS]
    if bad or not comps:
        raise ConfigError(
            f"--compensations {args.compensations!r}: expected some of {', '.join(COMPENSATORS)}"
        )
    if args.workers is not None and args.workers < 1:
        raise ConfigError(f"--workers = {args.workers}: expected a whole number of processes from 1")
    params = CraneParameters().with_excitation(Omega=args.omega)
    config = RunConfig(
        run_id="delays", system=args.system, dt=args.dt, duration=args.duration, params=params,
        lab=lab_from_args(args), structure=structure_from_args(args),
    )  # fmt: skip
    norms = LINEAR_ERRORS if config.structure is not None else NORMS
    if config.system == "RS":
        raise ConfigError("--system RS has no actuator to delay (expected HS1, HS2 or HS3)")
    start = time.perf_counter()
    points = study(config, delays, comps, workers=args.workers)
    wall = time.perf_counter() - start
    ch = config.lab.default
    omega = config.structure.Omega if config.structure is not None else args.omega
    title = (
        f"{config.system}, Omega = {omega:g}, t = {args.duration:g}, dt = {args.dt:g}; "
        f"actuator {ch.actuator}, "
        + (f"force filter {ch.force_filter:g} Hz" if ch.force_filter else "no force filter")
    )
    print(title)
    print(table(points, norms))
    for p in points:
        if p.diverged:
            print(f"  {1e3 * p.delay:g} ms, {p.compensation}: {p.failure}")
    paths = save(points, args.out, norms, title)
    print(f"{len(points)} runs in {wall:.1f} s; saved {', '.join(str(p) for p in paths)}")
    return 0
