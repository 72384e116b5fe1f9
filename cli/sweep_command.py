"""`hybridlab sweep`: the paper's Section 4 frequency sweep on Dask, then its table, figures and report.

A local cluster (one single-threaded worker process per core, on 127.0.0.1) is started and closed here,
unless `--scheduler tcp://HOST:PORT` names an existing one. Every worker first loads the numba code
(`sweep.warm_up`), so the compile or cache load is not counted against the first runs.
"""

from __future__ import annotations

import argparse
import logging
import os
import re
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, TextIO

from distributed import Client, LocalCluster

from hybridlab.errors import ConfigError
from hybridlab.studies.figures import write_figures
from hybridlab.studies.report import write_report
from hybridlab.studies.sweep import (
    PAPER_GRID,
    QUICK_DURATION,
    QUICK_GRID,
    Progress,
    RunSettings,
    RunStore,
    SweepConfig,
    SweepOutcome,
    collect_rows,
    parse_omega_spec,
    parse_systems,
    run_sweep,
    warm_up,
    write_table,
)
from hybridlab.studies.verify import compare, kinds, regular_omegas, report_section, sample, submit, write

SCHEDULER = re.compile(r"^(tcp|tls)://[^\s:/]+:\d{1,5}$")


def config_from_args(args: argparse.Namespace) -> SweepConfig:
    """The sweep the arguments ask for; ConfigError listing every bad value."""
    problems: list[str] = []
    omegas: tuple[float, ...] = ()
    systems: tuple[str, ...] = ()
    spec = args.omega if args.omega is not None else (QUICK_GRID if args.quick else PAPER_GRID)
    parsers = ((parse_omega_spec, spec, "--omega"), (parse_systems, args.systems, "--systems"))
    for parse, text, flag in parsers:
        try:
            value = parse(text, flag)
        except ConfigError as e:
            problems += e.problems
            continue
        if parse is parse_omega_spec:
            omegas = value
        else:
            systems = value
    if args.scheduler is not None and not SCHEDULER.match(args.scheduler):
        problems.append(f"--scheduler {args.scheduler!r}: expected tcp://HOST:PORT")
    if args.workers is not None and args.workers < 1:
        problems.append(f"--workers = {args.workers} must be >= 1")
    if args.workers is not None and args.scheduler is not None:
        problems.append("--workers only applies to the local cluster, not to --scheduler")
    duration = args.duration if args.duration is not None else (QUICK_DURATION if args.quick else 1000.0)
    try:
        settings = RunSettings(
            amplitude=args.amplitude,
            duration=duration,
            rtol=args.rtol,
            atol=args.atol,
            dt_out=args.dt_out,
            perturbation=args.perturbation,
            spectrum_duration=duration,
            stages=args.stages,
            resolve_growth=args.resolve_growth,
        )
    except ConfigError as e:
        problems += e.problems
    if problems:
        raise ConfigError(problems)
    return SweepConfig(Path(args.out), omegas, systems, settings)


@contextmanager
def dask_client(scheduler: str | None, workers: int | None) -> Iterator[Any]:
    """A distributed.Client on `scheduler`, or on a local cluster that is closed on the way out."""

    if scheduler is not None:
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError) as e:
            raise ConfigError(f"--scheduler {scheduler!r}: cannot connect ({e})") from None
        try:
            yield client
        finally:
            client.close()
        return
    cluster = LocalCluster(
        n_workers=workers or os.cpu_count() or 1,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        dashboard_address=None,
        silence_logs=logging.ERROR,
    )
    try:
        client = Client(cluster)
        try:
            yield client
        finally:
            client.close()
    finally:
        cluster.close()


class ProgressBar:
    """One line on stderr: a bar, runs done, failures, elapsed and an estimate of the time left."""

    def __init__(self, stream: TextIO | None = None, width: int = 30) -> None:
        # sys.stderr as it is when the bar is made (a default bound at import would keep a stream
        # that has since been replaced and closed)
        self.stream, self.width = (sys.stderr if stream is None else stream), width
        self.tty = self.stream.isatty()
        self.last_print = 0.0

    def __call__(self, p: Progress) -> None:
        frac = p.done / p.total if p.total else 1.0
        bar = "#" * round(frac * self.width)
        eta = "?" if p.eta is None else _clock(p.eta)
        fail = f", {p.failed} failed" if p.failed else ""
        line = (
            f"[{bar:<{self.width}}] {p.done}/{p.total} runs{fail}, {_clock(p.elapsed)} elapsed,"
            f" ~{eta} left ({p.last})"
        )
        now = time.monotonic()
        if self.tty:
            self.stream.write("\r" + line[:160].ljust(160))
        elif now - self.last_print >= 2.0 or p.done == p.total:
            self.stream.write(line + "\n")
            self.last_print = now
        self.stream.flush()

    def close(self) -> None:
        if self.tty:
            self.stream.write("\n")


def _clock(seconds: float) -> str:
    s = round(seconds)
    return f"{s // 3600}:{s % 3600 // 60:02d}:{s % 60:02d}" if s >= 3600 else f"{s // 60}:{s % 60:02d}"


def sweep_command(args: argparse.Namespace) -> int:
    """Run the sweep, then write norms.csv, the figures and report.md. 0 if every run succeeded, else 1."""

    config = config_from_args(args)
    RunStore(config.out).check_manifest(config.settings)
    n = len(config.omegas)
    print(
        f"sweep: {', '.join(config.systems)} at {n} values of Omega ({config.omegas[0]:g} .. "
        f"{config.omegas[-1]:g}), A = {config.settings.amplitude:g}, t = 0..{config.settings.duration:g},"
        f" rtol {config.settings.rtol:g} -> {config.out}/",
        flush=True,
    )
    bar = ProgressBar()
    with dask_client(args.scheduler, args.workers) as client:
        workers = len(client.scheduler_info()["workers"])
        warm = client.run(warm_up, config.systems)
        print(
            f"dask: {workers} workers at {client.scheduler_info()['address']}; numba code loaded in"
            f" {max(warm.values()):.1f} s",
            flush=True,
        )
        try:
            outcome = run_sweep(config, client, progress=bar)
        finally:
            bar.close()
        checks = _verify(config, client, args.verify, args.verify_factor)
    rows = collect_rows(config)
    table = write_table(rows, config.out / "norms.csv")
    figures = write_figures(rows, config)
    report = write_report(rows, config, figures, outcome=outcome, workers=workers, checks=checks)
    if checks:
        with open(report, "a") as f:
            f.write("\n" + report_section(checks, config.settings, args.verify_factor))
    _summary(outcome, table, report)
    return 1 if outcome.failures else 0


def _verify(config: SweepConfig, client: Any, n: int, factor: float) -> list[dict[str, Any]]:
    """`--verify N`: N sampled Omega solved again at tolerances / factor; verification.csv."""

    omegas = sample(regular_omegas(config), n)
    if not omegas:
        return []
    start = time.perf_counter()
    checks = compare(config, submit(client, config, omegas, factor))
    path = write(checks, config.out / "verification.csv")
    regular, swung, _ = kinds(checks)
    worst = f"{max(r['worst_relative_difference'] for r in regular):.1e}" if regular else "n/a"
    pole = "".join(
        f"; {r['system']} at Omega = {r['Omega']:g}, its payload near the pole:"
        f" {r['worst_relative_difference']:.1e}"
        for r in swung
    )
    print(
        f"accuracy check: {len(omegas)} values of Omega at rtol / {factor:g}"
        f" in {time.perf_counter() - start:.1f} s;"
        f" worst relative norm difference where RS is not chaotic: {worst}{pole} ({path})",
        flush=True,
    )
    return checks


def _summary(outcome: SweepOutcome, table: Path, report: Path) -> None:
    print(
        f"done: {outcome.computed} runs computed in {outcome.wall_time:.1f} s"
        f" ({outcome.worker_time:.1f} worker-s), {outcome.stored_before} already stored,"
        f" {len(outcome.failures)} failed"
    )
    for f in outcome.failures:
        where = f" at Omega = {f['Omega']:g}" if "Omega" in f else ""
        print(f"hybridlab: run failed: {f['system']}{where}: {f['error']}", file=sys.stderr)
    print(f"table: {table}\nreport: {report}")
