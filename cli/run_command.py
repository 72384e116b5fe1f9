"""`hybridlab run`, `hybridlab node` and `hybridlab router`: the distributed emulator's entry points."""

from __future__ import annotations

import argparse
import multiprocessing
import signal
import sys
import threading
import time
from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np
import zenoh

from hybridlab.analysis.monolithic import SolverOptions, simulate
from hybridlab.analysis.summary import summarise
from hybridlab.cli.compile_command import compile_solver
from hybridlab.cli.lab_args import lab_from_args, structure_from_args
from hybridlab.cli.summary_text import summary_text
from hybridlab.config.fmu_mapping import FmuMapping
from hybridlab.config.run import Limits, RunConfig, default_max_kinetic_energy, new_run_id
from hybridlab.errors import EXIT_ABORTED, AbortError
from hybridlab.interface.transport import Security, zenoh_config
from hybridlab.mechanics.parameters import CraneParameters
from hybridlab.nodes.roles.fmu import resolve_run
from hybridlab.nodes.runtime.launcher import launch
from hybridlab.nodes.runtime.warmup import is_compiled
from hybridlab.recorder import process as recorder_process

if TYPE_CHECKING:
    from hybridlab.analysis.monolithic import Solution
    from hybridlab.view.rerun_live import LiveView

DEFAULT_OMEGA = 1.75  # rad/s, the crane's ground frequency when --omega is not given


def config_from_args(args: argparse.Namespace) -> RunConfig:
    omega = DEFAULT_OMEGA if args.omega is None else args.omega
    params = CraneParameters().with_excitation(A=args.amplitude, Omega=omega)
    structure = structure_from_args(args)
    if structure is not None and args.omega is not None:  # --omega drives the linear structure too
        structure = replace(structure, Omega=args.omega)
    energy = args.max_kinetic_energy
    if energy is None and structure is None:
        energy = default_max_kinetic_energy(params)
    stroke, velocity, force = (
        v or (None, None) for v in (args.max_stroke, args.max_velocity, args.max_force)
    )
    limits = Limits(
        stroke_m=stroke[0],
        stroke_rad=stroke[1],
        velocity_m_s=velocity[0],
        velocity_rad_s=velocity[1],
        force_N=force[0],
        moment_Nm=force[1],
        kinetic_energy_J=energy,
    )
    return RunConfig(
        run_id=args.run_id or new_run_id(args.system),
        structure=structure,
        system=args.system,
        dt=args.dt,
        duration=args.duration,
        dt_out=args.dt_out,
        max_substep=args.max_substep,
        extrapolation=args.extrapolation,
        step_deadline=args.deadline,
        realtime=args.realtime,
        limits=limits,
        lab=lab_from_args(args),
        params=params,
        specimen=specimen_from_args(args),
    )


def specimen_from_args(args: argparse.Namespace) -> FmuMapping | None:
    """The FMU mapping of `--specimen FILE` (its fmu path relative to the file's folder); None without."""

    path = getattr(args, "specimen", None)
    return FmuMapping.load(path, "--specimen") if path is not None else None


def router_command(args: argparse.Namespace) -> int:
    """A zenoh router as a plain process (a Python session in router mode): the multi-machine topology."""

    stop = threading.Event()
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: stop.set())

    security = Security(
        users_file=args.users_file,
        writers=[w for w in args.writers.split(",") if w],
        readers=[r for r in args.readers.split(",") if r],
    )
    with zenoh.open(
        zenoh_config(mode="router", listen=args.listen, connect=args.connect, security=security)
    ) as session:
        print(f"router {session.info.zid()} listening on {', '.join(args.listen)}", flush=True)
        while not stop.wait(0.2):
            pass
    return 0


class _Bar:
    """Progress on stderr: a bar with the time left on a terminal, a line every 10% otherwise."""

    def __init__(self, config: RunConfig) -> None:
        self.config, self.start, self.tty = config, time.monotonic(), sys.stderr.isatty()
        self.last_decile = -1
        self.stepping: float | None = None  # when step 0 was reported

    def __call__(self, step: int, t: float) -> None:
        if self.stepping is None:  # the time left is estimated from the steps' own rate
            self.stepping = time.monotonic()
        frac = step / max(1, self.config.steps)
        el = time.monotonic() - self.stepping
        left = f"{el * (1 - frac) / frac:.1f} s left" if frac > 0 else "starting"
        if self.tty:
            bar = "#" * int(30 * frac)
            print(
                f"\r[{bar:<30}] t = {t:8.3f} s  {100 * frac:5.1f}%  {left:>14}",
                end="",
                file=sys.stderr,
            )
        elif int(10 * frac) > self.last_decile:
            self.last_decile = int(10 * frac)
            print(
                f"progress: step {step}/{self.config.steps} (t = {t:.3f} s), {left}",
                file=sys.stderr,
            )

    def status(self, text: str) -> None:
        """A line saying what the run waits for before its first step (compiling, roles starting)."""
        if text:
            el = time.monotonic() - self.start
            print(f"{chr(13) if self.tty else ''}[{el:6.1f} s] {text}", file=sys.stderr, flush=True)

    def close(self) -> None:
        if self.tty:
            print(file=sys.stderr)


class _References:
    """The monolithic solutions a run's summary compares with (its system and RS), solved in a thread
    while the distributed run goes: the lab roles step on their own CPU, and on a first run the
    solver's compilation then overlaps the run instead of following it."""

    def __init__(self, config: RunConfig) -> None:
        self.config = config
        self.compiler: multiprocessing.process.BaseProcess | None = None

        if config.structure is None and not is_compiled(config):
            # A first run: the solver compiles in a process of its own, on the other CPU, while the
            # launcher compiles the lab roles; the thread below then only loads it.

            self.compiler = multiprocessing.get_context("spawn").Process(
                target=compile_solver, args=(config.system,), name="compile-solver", daemon=True
            )
            self.compiler.start()
        self.result: tuple[Solution, Solution | None] | None = None
        self.error: BaseException | None = None
        self.thread = threading.Thread(target=self._solve, name="monolithic-references", daemon=True)

    def start(self) -> None:
        """Begin solving (once the run steps: not to slow its roles' start-up)."""
        if self.config.structure is None and self.thread.ident is None:
            self.thread.start()

    def _solve(self) -> None:

        c = self.config
        opts = SolverOptions(dt_out=c.dt_out)
        if self.compiler is not None:
            self.compiler.join()  # (if it failed, the solve below compiles, and reports any error)
        try:
            mono = simulate(c.system, c.params, duration=c.duration, options=opts)
            rs = simulate("RS", c.params, duration=c.duration, options=opts) if c.system != "RS" else None
            self.result = (mono, rs)
        except BaseException as e:  # re-raised by get(), in the entry point's thread
            self.error = e

    def get(self) -> tuple[Solution, Solution | None] | None:
        """The (system, RS) solutions, waiting for them; None for a structure that has none."""
        self.start()
        if self.thread.ident is None:
            return None
        self.thread.join()
        if self.error is not None:
            raise self.error
        return self.result


def run_command(args: argparse.Namespace) -> int:

    config = resolve_run(config_from_args(args))  # every FMU checked against its modelDescription
    references = _References(config)
    bar = _Bar(config)
    omega = config.structure.Omega if config.structure is not None else config.params.excitation.Omega
    print(
        f"run {config.run_id}: {config.system}, Omega = {omega:g} rad/s, "
        f"{config.steps} steps of dt = {config.dt:g} s, config hash {config.hash()}",
        flush=True,
    )
    live = None
    if args.rerun:
        from hybridlab.view.rerun_live import LiveView  # lazy: imports Rerun, only with --rerun

        live = LiveView(config, args.rerun)

    def progress(step: int, t: float) -> None:
        references.start()  # (once the run steps)
        bar(step, t)

    try:
        res = launch(
            config,
            args.out,
            connect=args.connect or None,
            progress=progress,
            recorder=None if args.no_record else recorder_process.command,
            on_samples=live.feed if live is not None else None,
            on_batch=live.on_batch if live is not None else None,
            status=bar.status,
        )
    except AbortError as e:
        bar.close()
        _close_live(live)
        print(f"hybridlab: run aborted at step {e.step}: {e.node}: {e.reason}", file=sys.stderr)
        return EXIT_ABORTED
    bar.close()
    _close_live(live)
    traj = res.trajectory
    mcap = res.run_dir / "run.mcap"
    if references.thread.is_alive():
        print("computing the monolithic references (the first run also compiles the solver)", file=sys.stderr)
    result = summarise(config, traj, references=references.get())
    print(summary_text(result))
    np.savez_compressed(res.run_dir / "trajectory.npz", t=traj.t, **traj.states)
    print(f"saved {res.run_dir}" + (f" (recording: {mcap})" if mcap.exists() else ""))
    if result.diverged:
        print(f"hybridlab: run diverged: {result.diverged}", file=sys.stderr)
        return EXIT_ABORTED
    return 0


def _close_live(live: LiveView | None) -> None:
    """Close the live view; if it was lost, one line says so (the run went on without it)."""
    if live is None:
        return
    live.close()
    if live.lost is not None:
        print(f"hybridlab: live view lost ({live.lost}); the run went on without it", file=sys.stderr)


__all__ = ["router_command", "run_command"]
