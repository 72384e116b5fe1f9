"""`hybridlab run`, `hybridlab node` and `hybridlab router`: the distributed emulator's entry points."""

from __future__ import annotations

import argparse
import multiprocessing
import os
import signal
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from hybridlab.config.run import RunConfig, new_run_id
from hybridlab.errors import AbortError, ConfigError
from hybridlab.jsonfile import read_json

if TYPE_CHECKING:
    from hybridlab.analysis.criteria import JointSignals
    from hybridlab.analysis.monolithic import Solution
    from hybridlab.analysis.step_times import StepTimes
    from hybridlab.config.fmu_mapping import FmuMapping
    from hybridlab.nodes.roles.base import StepNode
    from hybridlab.recorder.reader import Recording

EXIT_ABORTED = 3  # an aborted run, and a completed one that diverged (`Summary.diverged`)
DEFAULT_OMEGA = 1.75  # rad/s, the crane's ground frequency when --omega is not given
#: `hybridlab run`'s default divergence guard, in units of `kinetic_energy_scale`: 1,430 J for the
#: paper's crane, 20 times the largest kinetic energy of RS at Omega = 1.75, 5.05, 7 and 10 over t = 300
#: (71 J, at 7) and 30 times that of any node of HS1-HS3 at Omega = 1.75 to 9 over t = 20 (46 J); HS1
#: with the ATS unlimited (`--ats-drift none`) passes it at t = 2.5 s (3,300 J by t = 20).
KINETIC_ENERGY_GUARD = 2.0


def kinetic_energy_scale(params: object) -> float:
    """The crane's energy scale [J]: the potential energy of lifting the cabin, boom and payload by
    the cable length, (m_r + m_b + m_m) g R_0, plus the kinetic energy of the whole crane moving at the
    ground's peak velocity, M (A Omega)^2 / 2 (M: every mass of Table A.2, the four support frames'
    M_top + M_bottom each)."""
    from hybridlab.mechanics.parameters import CraneParameters

    assert isinstance(params, CraneParameters)
    m, ex = params.inertias, params.excitation
    upper = m.m_r + m.m_b + m.m_m
    total = 4 * (m.M_top + m.M_bottom) + upper
    return upper * params.g * params.lengths.R_0 + 0.5 * total * (ex.A * ex.Omega) ** 2


def default_max_kinetic_energy(params: object) -> float:
    """`--max-kinetic-energy`'s default [J]: KINETIC_ENERGY_GUARD times `kinetic_energy_scale`."""
    return KINETIC_ENERGY_GUARD * kinetic_energy_scale(params)


def config_from_args(args: argparse.Namespace) -> RunConfig:
    from hybridlab.cli.lab_args import lab_from_args
    from hybridlab.config.run import Limits
    from hybridlab.mechanics.parameters import CraneParameters

    omega = DEFAULT_OMEGA if args.omega is None else args.omega
    params = CraneParameters().with_excitation(A=args.amplitude, Omega=omega)
    structure = structure_from_args(args)
    if structure is not None and args.omega is not None:  # --omega drives the linear structure too
        from dataclasses import replace

        from hybridlab.mechanics.linear import LinearStructure

        assert isinstance(structure, LinearStructure)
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
    from hybridlab.config.fmu_mapping import FmuMapping

    path = getattr(args, "specimen", None)
    return FmuMapping.load(path, "--specimen") if path is not None else None


def _zenoh_conf(mode: str, listen: list[str], connect: list[str]):  # type: ignore[no-untyped-def]
    from hybridlab.interface.transport import zenoh_config

    return zenoh_config(mode=mode, listen=listen, connect=connect)  # type: ignore[arg-type]


def node_command(args: argparse.Namespace) -> int:
    """One lab role as this process (also what `hybridlab run` starts for every role)."""
    from hybridlab.nodes.runtime.inprocess import make_node
    from hybridlab.nodes.runtime.shell import log, run_node

    config = RunConfig.load(args.config)
    if args.role == "coordinator":
        from hybridlab.nodes.runtime.coordinator import run_coordinator

        traj = run_coordinator(
            _zenoh_conf(args.mode, args.listen, args.connect),
            config,
            peer_mode=args.mode == "peer",
            listeners=("recorder",) if args.with_recorder else (),
        )
        print(f"run {config.run_id}: {config.steps} steps, wall {traj.wall_time:.2f} s", flush=True)
        return 0

    def build() -> StepNode:  # after the session is up, so the role is seen starting meanwhile
        from hybridlab.nodes.runtime.warmup import prepare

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
    from hybridlab.config.run import RunConfig
    from hybridlab.mechanics.linear import LinearStructure

    path = getattr(args, "structure", None)
    if args.system != "linear":
        if path is not None:
            raise ConfigError(f"--structure {path}: only for --system linear, not {args.system!r}")
        return None
    if path is None:
        return LinearStructure()
    data = read_json(path, "--structure")
    return RunConfig.from_dict({"run_id": "x", "system": "linear", "structure": data}).structure


#: the linear structure's transient must have decayed to this fraction of its start before the fit
SETTLED = 1e-3


def linear_summary(config: RunConfig, traj: object) -> list[str]:
    """A linear structure's run against its closed form (paper-notes N15): the interface mass's steady
    amplitude and phase at Omega, the closed form with the run's actuator and delay, the ideal one.
    A run too short for its slowest mode to decay to SETTLED before the fit window says so."""
    from hybridlab.analysis.linear_hybrid import compare_run, decay_rate
    from hybridlab.analysis.trajectory import Trajectory

    assert isinstance(traj, Trajectory) and config.structure is not None
    st = config.structure
    x = traj.states["computational"][:, st.n - 1]
    duration = float(traj.t[-1])
    window = min(2.0, 0.5 * duration)
    c = compare_run(
        st, config.params.actuator, traj.t, x, delay=config.lab.channel("base", "x").delay,
        dt=config.dt, order=config.force_extrapolation(), window=window,
    )  # fmt: skip
    sigma = decay_rate(st)
    needed = window + np.log(1 / SETTLED) / sigma if sigma > 0 else np.inf
    left = float(np.exp(-sigma * (duration - window)))
    lines = [
        f"linear structure, Omega = {st.Omega:g} rad/s, steady state over the last {window:g} s:",
        f"  {'':<34}{'amplitude':>12}{'phase [rad]':>13}",
        f"  {'run':<34}{c.amplitude:>12.6g}{c.phase:>13.6f}",
        f"  {'closed form, its actuator and delay':<34}{c.amplitude_closed:>12.6g}{c.phase_closed:>13.6f}",
        f"  {'closed form, ideal actuator':<34}{c.amplitude_exact:>12.6g}{c.phase_exact:>13.6f}",
        f"  run vs closed form: amplitude {c.amplitude_error:+.3e} relative, phase {c.phase_error:+.3e} rad",
    ]
    if duration < needed:
        lines.append(
            f"  not settled: the slowest mode decays as exp(-{sigma:.3g} t), so {100 * left:.2g} % of the "
            f"start-up transient is left when the fit window opens at t = {duration - window:g} s; the "
            f"comparison holds from a duration of {needed:.3g} s"
        )
    lines.append(
        f"  critical delay of the actuator loop: {1e3 * c.tau_cr:.3f} ms "
        f"(c_eff = 0 estimate {1e3 * c.tau_cr_approx:.3f} ms)"
    )
    return lines


def _is_ideal(lab: object) -> bool:
    """A lab without imperfections on any channel (the paper's best case)."""
    from hybridlab.config.lab import ChannelLab, Lab

    assert isinstance(lab, Lab)
    return lab.default == ChannelLab() and all(lab.resolved(n) == ChannelLab() for n, _ in lab.channels)


class _References:
    """The monolithic solutions a run's summary compares with (its system and RS), solved in a thread
    while the distributed run goes: the lab roles step on their own CPU, and on a first run the
    solver's compilation then overlaps the run instead of following it."""

    def __init__(self, config: RunConfig) -> None:
        self.config = config
        self.compiler: multiprocessing.process.BaseProcess | None = None
        from hybridlab.nodes.runtime.warmup import is_compiled

        if config.structure is None and not is_compiled(config):
            # A first run: the solver compiles in a process of its own, on the other CPU, while the
            # launcher compiles the lab roles; the thread below then only loads it.
            from hybridlab.cli.compile_command import compile_solver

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
        from hybridlab.analysis.monolithic import SolverOptions, simulate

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
    from hybridlab.nodes.roles.fmu import resolve_run
    from hybridlab.nodes.runtime.launcher import launch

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
        from hybridlab.view.rerun_live import LiveView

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
            record=not args.no_record,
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
    result = summarise(config, traj, traj.signals, references.get(), file_step_times(mcap, config))
    print(result.text)
    np.savez_compressed(res.run_dir / "trajectory.npz", t=traj.t, **traj.states)
    print(f"saved {res.run_dir}" + (f" (recording: {mcap})" if mcap.exists() else ""))
    if result.diverged:
        print(f"hybridlab: run diverged: {result.diverged}", file=sys.stderr)
        return EXIT_ABORTED
    return 0


def _close_live(live: object) -> None:
    """Close the live view; if it was lost, one line says so (the run went on without it)."""
    if live is None:
        return
    from hybridlab.view.rerun_live import LiveView

    assert isinstance(live, LiveView)
    live.close()
    if live.lost is not None:
        print(f"hybridlab: live view lost ({live.lost}); the run went on without it", file=sys.stderr)


def _first_signal_key(config: RunConfig) -> str | None:
    """The key of the first stage's message, published as each step starts (None: no lockstep)."""
    from hybridlab.config.plan import plan_of
    from hybridlab.interface import keys

    signals = plan_of(config.system).signals
    if not signals:
        return None
    first = signals[0]  # (sorted by producer stage: stage 0's output)
    return keys.signal(config.run_id, first.producer, first.consumer, first.kind)


def _step_times(steps: list[int], publish_ns: list[int]) -> StepTimes | None:
    from hybridlab.analysis.step_times import StepTimes, step_intervals

    intervals = step_intervals(np.array(steps, dtype=np.int64), np.array(publish_ns, dtype=np.int64))
    return StepTimes.of(intervals) if intervals.size else None


def recorded_step_times(rec: Recording, config: RunConfig) -> StepTimes | None:
    """The step-time distribution of a recorded run (`hybridlab.analysis.step_times`): the intervals
    between the publish times of the first stage's messages of consecutive steps (None if the run has
    no lockstep signal or too few steps)."""
    key = _first_signal_key(config)
    recorded = rec.on(key) if key is not None else []
    return _step_times([m.step for m in recorded], [m.publish_time for m in recorded])


def file_step_times(mcap: Path, config: RunConfig) -> StepTimes | None:
    """`recorded_step_times` of a finished run's MCAP file, reading only that one channel's records
    (their sequence is the step, undecoded). None without a file, or if it cannot be read so."""
    key = _first_signal_key(config)
    if key is None or not mcap.exists():
        return None
    from mcap.exceptions import McapError
    from mcap.reader import make_reader

    steps, times = [], []
    try:
        with open(mcap, "rb") as f:
            for _schema, _channel, m in make_reader(f).iter_messages(topics=[key], log_time_order=False):
                steps.append(m.sequence)
                times.append(m.publish_time)
    except (McapError, OSError):
        return None
    return _step_times(steps, times)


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


@dataclass(frozen=True)
class Summary:
    """A run's summary: the text, and why the run diverged ("" if it did not)."""

    text: str
    diverged: str = ""


def divergence(config: RunConfig, norms: dict[str, float], mono_norms: dict[str, float], diff: float) -> str:
    """Why a run that completed has nonetheless diverged, or "": a norm that is not finite, or a norm
    above 1 where the monolithic system's is not, in a run with a lab's imperfections (with the ideal
    lab the emulator follows the monolithic system to ~1e-6, and a norm above 1 is the paper's own, as
    HS2's in its Fig. 9)."""
    bad = [k for k, v in norms.items() if not np.isfinite(v)]
    if bad or not np.isfinite(diff):
        return f"{', '.join(bad) or 'the state difference'} not finite"
    if _is_ideal(config.lab):
        return ""
    above = [(k, v) for k, v in norms.items() if v > 1 and not mono_norms.get(k, np.inf) > 1]
    if not above:
        return ""
    k, v = max(above, key=lambda kv: kv[1])
    return (
        f"{k} = {v:.4g} (monolithic {mono_norms[k]:.4g}): {len(above)} error norm(s) above 1 with the "
        "lab's imperfections"
    )


def summary(
    config: RunConfig,
    traj: object,
    signals: JointSignals | None = None,
    references: tuple[Solution, Solution | None] | None = None,
    step_times: StepTimes | None = None,
) -> str:
    """The text of `summarise`."""
    return summarise(config, traj, signals, references, step_times).text


def _x_footnote(rs: Solution, cuts: tuple[object, ...]) -> list[str]:
    """Why E^HI_x and J4 of x differ by orders of magnitude: Eq. (164) divides by the pose itself,
    J4 by its motion from t = 0 (the cabin base sits at x = 1 m and moves about a millimetre)."""
    out = []
    for cut in cuts:
        j = cut.joint  # type: ignore[attr-defined]
        x = rs.interface(j, "C")[:, 0]
        level, motion = float(np.sqrt(np.mean(x**2))), float(np.sqrt(np.mean((x - x[0]) ** 2)))
        if motion > 0 and level > 10 * motion:
            out.append(
                f"  E^HI_x, E^HS_x[{j}] are relative to the pose x (RMS {level:.3g} m, Eqs. 164-165), J4, J5"
                f" of {j}.x to its motion from t = 0 (RMS {motion:.2g} m): {level / motion:.2g} times apart"
            )
    return out


def summarise(
    config: RunConfig,
    traj: object,
    signals: JointSignals | None = None,
    references: tuple[Solution, Solution | None] | None = None,
    step_times: StepTimes | None = None,
) -> Summary:
    """Steps, wall time, real-time factor, the paper's norms against monolithic RS, the emulator's
    difference to the monolithic solution of the same system, and the benchmark criteria J1-J5 and TI per
    actuator channel. `signals`: the per-step command and achieved poses of every cut joint (a recording's,
    `hybridlab.recorder.replay.step_signals`); by default those the trajectory carries. `references`:
    the monolithic solutions of the system and of RS, if already solved (else they are solved here).
    A partial trajectory (a recording's, `RecordedTrajectory.steps` < config.steps) is compared over
    its own length. The monolithic system is the paper's best case: its PI + spring-mass-damper
    actuator and no lab imperfections, whatever the run's lab. `step_times`: the distribution of the
    wall time of a step (`recorded_step_times`, `file_step_times`), if known."""
    from hybridlab.analysis.monolithic import SolverOptions, simulate
    from hybridlab.analysis.norms import error_norms
    from hybridlab.analysis.trajectory import Trajectory

    assert isinstance(traj, Trajectory)
    if signals is None:
        signals = getattr(traj, "signals", None)  # a hybridlab.recorder.replay.RecordedTrajectory
    steps = int(getattr(traj, "steps", config.steps))
    duration = config.duration if steps == config.steps else config.t(steps)
    sol = traj.solution()
    opts = SolverOptions(dt_out=config.dt_out)
    wall = max(traj.wall_time, 1e-9)
    lines = [
        f"steps            {steps}" + ("" if steps == config.steps else f" of {config.steps}"),
        f"wall time        {traj.wall_time:.3f} s ({steps / wall:,.0f} steps/s)",
        f"real-time factor {duration / wall:.2f}x",
    ]
    if config.realtime:
        lines.append(f"overruns         {traj.overruns} of {steps} steps missed the wall clock")
    if step_times is not None:
        lines.append(f"step time        {step_times.line()}")
    if config.structure is not None:
        return Summary("\n".join(lines + linear_summary(config, traj)))
    if len(traj.t) < 2:
        lines.append("no norms: the trajectory holds only the state at t = 0")
        return Summary("\n".join(lines))
    if references is None or duration != config.duration:  # a partial run: over its own length
        references = (simulate(config.system, config.params, duration=duration, options=opts), None)
    mono = references[0]
    a, b = sol.state_vector(), mono.state_vector()
    diff = float(np.sqrt(np.sum((a - b) ** 2) / np.sum(b**2)))
    lines.append(f"emulator vs monolithic {config.system}: relative L2 state difference {diff:.3e}")
    diverged = "" if np.isfinite(diff) else "the state difference is not finite"
    if config.system != "RS":
        rs = references[1] or simulate("RS", config.params, duration=duration, options=opts)
        norms = error_norms(rs, sol).final()
        mono_norms = error_norms(rs, mono).final()
        lines.append(f"{'error norm':<22}{'distributed':>14}{'monolithic':>14}")
        for k, v in norms.items():
            lines.append(f"{k:<22}{v:>14.6g}{mono_norms[k]:>14.6g}")
        if not _is_ideal(config.lab):
            lab = config.lab
            actuators = {lab.resolved(n).actuator for n, _ in lab.channels} | {lab.default.actuator}
            lines.append(
                "  monolithic: the paper's best case, its PI + spring-mass-damper actuator and no lab"
                " imperfections"
                + ("; the run's actuator is servo-hydraulic" if "servo-hydraulic" in actuators else "")
            )
        lines += _x_footnote(rs, sol.system.split.cuts)
        lines += _criteria_lines(config, sol, rs, signals)
        diverged = divergence(config, norms, mono_norms, diff)
        if not diverged and np.all(np.isfinite(sol.y)):
            lines += _growth_lines(config, sol, mono, rs)
    if diverged:
        lines.append(f"DIVERGED: {diverged}")
    return Summary("\n".join(lines), diverged)


def _growth_lines(config: RunConfig, sol: Solution, mono: Solution, rs: Solution) -> list[str]:
    """The instability monitor's windows along the emulator's states and the monolithic solution, each
    marked as RS's too or the loop's (hybridlab.analysis.instability, paper-notes N19)."""
    from hybridlab.analysis.instability import compare_with_reference, monitor

    ref = monitor(rs)
    lines: list[str] = []
    for label, s in (("emulator", sol), ("monolithic", mono)):
        rep = compare_with_reference(monitor(s), ref)
        lines += rep.summary_lines(f"{config.system} {label}")
    return lines


def check_role(role: str) -> str:
    roles = ("computational", "actuator", "physical", "coordinator")
    if role not in roles:
        raise ConfigError(f"role = {role!r} (expected one of {', '.join(roles)})")
    return role


__all__ = ["Path", "Summary", "node_command", "router_command", "run_command", "summarise", "summary"]
