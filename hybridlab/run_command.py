"""`hybridlab run`, `hybridlab node` and `hybridlab router`: the distributed emulator's entry points."""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import threading
import time
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from hybridlab.errors import AbortError, ConfigError
from hybridlab.nodes.config import RunConfig, new_run_id

if TYPE_CHECKING:
    from hybridlab.analysis.criteria import JointSignals
    from hybridlab.analysis.monolithic import Solution
    from hybridlab.nodes.base import StepNode

EXIT_ABORTED = 3


def config_from_args(args: argparse.Namespace) -> RunConfig:
    from hybridlab.lab_args import lab_from_args
    from hybridlab.mechanics.parameters import CraneParameters
    from hybridlab.nodes.config import Limits

    params = CraneParameters().with_excitation(A=args.amplitude, Omega=args.omega)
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
        kinetic_energy_J=args.max_kinetic_energy,
    )
    return RunConfig(
        run_id=args.run_id or new_run_id(args.system),
        structure=structure_from_args(args),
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
    )


def _zenoh_conf(mode: str, listen: list[str], connect: list[str]):  # type: ignore[no-untyped-def]
    from hybridlab.interface.transport import zenoh_config

    return zenoh_config(mode=mode, listen=listen, connect=connect)  # type: ignore[arg-type]


def node_command(args: argparse.Namespace) -> int:
    """One lab role as this process (also what `hybridlab run` starts for every role)."""
    from hybridlab.nodes.inprocess import make_node
    from hybridlab.nodes.shell import log, run_node

    config = RunConfig.load(args.config)
    if args.role == "coordinator":
        from hybridlab.nodes.coordinator import run_coordinator

        traj = run_coordinator(
            _zenoh_conf(args.mode, args.listen, args.connect),
            config,
            peer_mode=args.mode == "peer",
            listeners=("recorder",) if args.with_recorder else (),
        )
        print(f"run {config.run_id}: {config.steps} steps, wall {traj.wall_time:.2f} s", flush=True)
        return 0
    def build() -> StepNode:  # after the session is up, so the role is seen starting meanwhile
        from hybridlab.nodes.warmup import prepare

        prepare(config)
        return make_node(config, args.role)

    try:
        profile = os.environ.get("HYBRIDLAB_PROFILE")  # a directory: write ROLE.prof (cProfile) there
        if profile:
            import cProfile

            with cProfile.Profile() as prof:
                rep = run_node(_zenoh_conf(args.mode, args.listen, args.connect), config, build, args.role)
            prof.dump_stats(str(Path(profile) / f"{args.role}.prof"))
        else:
            rep = run_node(_zenoh_conf(args.mode, args.listen, args.connect), config, build, args.role)
    except AbortError as e:
        log(args.role, f"aborted: {e}")
        return EXIT_ABORTED
    log(args.role, f"done: {rep.steps} steps in {rep.wall_time:.3f} s, {rep.overruns} overruns")
    return 0


def router_command(args: argparse.Namespace) -> int:
    """A zenoh router as a plain process (a Python session in router mode): the multi-machine topology."""
    import zenoh

    stop = threading.Event()
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: stop.set())
    from hybridlab.interface.transport import Security, zenoh_config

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


def structure_from_args(args: argparse.Namespace) -> object:
    """The linear structure of `--system linear` (its defaults, or `--structure FILE`); None otherwise."""
    from hybridlab.mechanics.linear import LinearStructure
    from hybridlab.nodes.config import RunConfig

    path = getattr(args, "structure", None)
    if args.system != "linear":
        if path is not None:
            raise ConfigError(f"--structure {path}: only for --system linear, not {args.system!r}")
        return None
    if path is None:
        return LinearStructure()
    try:
        data = json.loads(Path(path).read_text())
    except OSError as e:
        raise ConfigError(f"--structure {path}: {e.strerror}") from None
    except json.JSONDecodeError as e:
        raise ConfigError(f"--structure {path}: not valid JSON ({e.msg} at line {e.lineno})") from None
    except UnicodeDecodeError:
        raise ConfigError(f"--structure {path}: not UTF-8 text (expected JSON)") from None
    return RunConfig.from_dict({"run_id": "x", "system": "linear", "structure": data}).structure


def linear_summary(config: RunConfig, traj: object) -> list[str]:
    """A linear structure's run against its closed form (paper-notes N15): the interface mass's steady
    amplitude and phase at Omega, the closed form with the run's actuator and delay, the ideal one."""
    from hybridlab.analysis.linear_hybrid import compare_run
    from hybridlab.nodes.trajectory import Trajectory

    assert isinstance(traj, Trajectory) and config.structure is not None
    st = config.structure
    x = traj.states["computational"][:, st.n - 1]
    window = min(2.0, 0.5 * config.duration)
    c = compare_run(
        st, config.params.actuator, traj.t, x, delay=config.lab.channel("base", "x").delay,
        dt=config.dt, order=config.force_extrapolation(), window=window,
    )  # fmt: skip
    return [
        f"linear structure, Omega = {st.Omega:g} rad/s, steady state over the last {window:g} s:",
        f"  {'':<34}{'amplitude':>12}{'phase [rad]':>13}",
        f"  {'run':<34}{c.amplitude:>12.6g}{c.phase:>13.6f}",
        f"  {'closed form, its actuator and delay':<34}{c.amplitude_closed:>12.6g}{c.phase_closed:>13.6f}",
        f"  {'closed form, ideal actuator':<34}{c.amplitude_exact:>12.6g}{c.phase_exact:>13.6f}",
        f"  run vs closed form: amplitude {c.amplitude_error:+.3e} relative, phase {c.phase_error:+.3e} rad",
        f"  critical delay of the actuator loop: {1e3 * c.tau_cr:.3f} ms "
        f"(c_eff = 0 estimate {1e3 * c.tau_cr_approx:.3f} ms)",
    ]


class _References:
    """The monolithic solutions a run's summary compares with (its system and RS), solved in a thread
    while the distributed run goes: the lab roles step on their own CPU, and on a first run the
    solver's compilation then overlaps the run instead of following it."""

    def __init__(self, config: RunConfig) -> None:
        self.config = config
        self.result: tuple[Solution, Solution | None] | None = None
        self.error: BaseException | None = None
        self.thread = threading.Thread(target=self._solve, name="monolithic-references", daemon=True)

    def start(self) -> None:
        """Begin solving (once the run steps: not to slow its roles' start-up)."""
        if self.config.structure is None and self.thread.ident is None:
            self.thread.start()

    def _solve(self) -> None:
        from hybridlab.analysis.monolithic import SolverOptions, simulate

        c = self.config
        opts = SolverOptions(dt_out=c.dt_out)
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
    from hybridlab.nodes.launcher import launch

    config = config_from_args(args)
    references = _References(config)
    bar = _Bar(config)
    print(
        f"run {config.run_id}: {config.system}, Omega = {config.params.excitation.Omega}, "
        f"{config.steps} steps of dt = {config.dt:g} s, config hash {config.hash()}",
        flush=True,
    )
    live = None
    if args.rerun:
        from hybridlab.recorder.rerun_live import LiveView

        live = LiveView(config, args.rerun)
    try:
        res = launch(
            config,
            args.out,
            connect=args.connect or None,
            progress=lambda step, t: (references.start(), bar(step, t)),
            record=not args.no_record,
            on_samples=live.feed if live is not None else None,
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
    print(summary(config, traj, traj.signals, references.get()))
    np.savez_compressed(res.run_dir / "trajectory.npz", t=traj.t, **traj.states)
    print(f"saved {res.run_dir}" + (f" (recording: {mcap})" if mcap.exists() else ""))
    return 0


def _close_live(live: object) -> None:
    """Close the live view; if it was lost, one line says so (the run went on without it)."""
    if live is None:
        return
    from hybridlab.recorder.rerun_live import LiveView

    assert isinstance(live, LiveView)
    live.close()
    if live.lost is not None:
        print(f"hybridlab: live view lost ({live.lost}); the run went on without it", file=sys.stderr)


def _criteria_lines(
    config: RunConfig, sol: Solution, rs: Solution, signals: JointSignals | None
) -> list[str]:
    """The benchmark criteria per actuator channel (hybridlab.analysis.criteria): J1-J3 and TI from the
    per-step command and achieved poses (`signals`; n/a without them), J4 and J5 of the P-side interface
    pose against RS on the state-sample grid."""
    from hybridlab.analysis.criteria import CHANNELS, UNITS, joint_tracking, response_criteria

    def row(name: str, values: list[float]) -> str:
        specs = (".4g",) * 5 + (".3e",)
        cells = [format(v, f) if np.isfinite(v) else "n/a" for v, f in zip(values, specs, strict=True)]
        return f"{name:<18}" + "".join(f"{c:>10}" for c in cells[:5]) + f"{cells[5]:>11}"

    head = ("J1 [ms]", "J2 [%]", "J3 [%]", "J4 [%]", "J5 [%]")
    lines = [f"{'criteria':<18}" + "".join(f"{h:>10}" for h in head) + f"{'TI':>11}"]
    for cut in sol.system.split.cuts:
        j = cut.joint
        pair = (signals or {}).get(j)
        tracking = joint_tracking(*pair, config.dt) if pair is not None else {}
        reference, response = rs.interface(j, "C"), sol.interface(j, "P")
        for i, q in enumerate(CHANNELS):
            j4, j5 = response_criteria(reference[:, i], response[:, i])
            c = tracking.get(q)
            j1, j2, j3, ti = (c.J1, c.J2, c.J3, c.TI) if c is not None else (np.nan,) * 4
            lines.append(row(f"{j}.{q} [{UNITS[q]}]", [j1, j2, j3, j4, j5, ti]))
    lines += [
        "  J1: delay of achieved behind command; J2, J3: RMS, peak tracking error, from the pose at t = 0"
        + ("" if signals else " (J1-J3, TI need the per-step messages: n/a here)"),
        "  J4, J5: RMS, peak error of the P-side pose vs RS; TI: tracking indicator [unit^2] (> 0: lag)",
    ]
    return lines


def summary(
    config: RunConfig,
    traj: object,
    signals: JointSignals | None = None,
    references: tuple[Solution, Solution | None] | None = None,
) -> str:
    """Steps, wall time, real-time factor, the paper's norms against monolithic RS, the emulator's
    difference to the monolithic solution of the same system, and the benchmark criteria J1-J5 and TI per
    actuator channel. `signals`: the per-step command and achieved poses of every cut joint (a recording's,
    `hybridlab.recorder.replay.step_signals`); by default those the trajectory carries. `references`:
    the monolithic solutions of the system and of RS, if already solved (else they are solved here)."""
    from hybridlab.analysis.monolithic import SolverOptions, simulate
    from hybridlab.analysis.norms import error_norms
    from hybridlab.nodes.trajectory import Trajectory

    assert isinstance(traj, Trajectory)
    if signals is None:
        signals = getattr(traj, "signals", None)  # a hybridlab.recorder.replay.RecordedTrajectory
    sol = traj.solution()
    opts = SolverOptions(dt_out=config.dt_out)
    lines = [
        f"steps            {config.steps}",
        f"wall time        {traj.wall_time:.3f} s ({config.steps / traj.wall_time:,.0f} steps/s)",
        f"real-time factor {config.duration / traj.wall_time:.2f}x",
    ]
    if config.realtime:
        lines.append(f"overruns         {traj.overruns} of {config.steps} steps missed the wall clock")
    if config.structure is not None:
        return "\n".join(lines + linear_summary(config, traj))
    if references is None:
        references = (simulate(config.system, config.params, duration=config.duration, options=opts), None)
    mono = references[0]
    a, b = sol.state_vector(), mono.state_vector()
    diff = float(np.sqrt(np.sum((a - b) ** 2) / np.sum(b**2)))
    lines.append(f"emulator vs monolithic {config.system}: relative L2 state difference {diff:.3e}")
    if config.system != "RS":
        rs = references[1] or simulate("RS", config.params, duration=config.duration, options=opts)
        norms = error_norms(rs, sol).final()
        mono_norms = error_norms(rs, mono).final()
        lines.append(f"{'error norm':<22}{'distributed':>14}{'monolithic':>14}")
        for k, v in norms.items():
            lines.append(f"{k:<22}{v:>14.6g}{mono_norms[k]:>14.6g}")
        lines += _criteria_lines(config, sol, rs, signals)
    return "\n".join(lines)


def check_role(role: str) -> str:
    roles = ("computational", "actuator", "physical", "coordinator")
    if role not in roles:
        raise ConfigError(f"role = {role!r} (expected one of {', '.join(roles)})")
    return role


__all__ = ["Path", "node_command", "router_command", "run_command"]
