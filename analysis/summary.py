"""A run's summary as a value: rates, the paper's error norms against monolithic RS, the emulator's
difference to the monolithic solution of its own system, the benchmark criteria J1-J5 and TI per
actuator channel, the instability monitor's windows, and whether the run diverged.

`summarise` computes it for a live run (`hybridlab run`), a recording (`hybridlab replay`) and the
tests alike; only the command line turns it into text (`hybridlab.cli.summary_text`).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from hybridlab.analysis.criteria import CHANNELS, UNITS, JointSignals, joint_tracking, response_criteria
from hybridlab.analysis.instability import InstabilityReport, compare_with_reference, monitor
from hybridlab.analysis.linear_hybrid import LinearComparison, compare_run, decay_rate
from hybridlab.analysis.monolithic import Solution, SolverOptions, simulate
from hybridlab.analysis.norms import error_norms
from hybridlab.analysis.step_times import StepTimes
from hybridlab.analysis.trajectory import Trajectory
from hybridlab.config.lab import ChannelLab, Lab
from hybridlab.config.run import RunConfig

#: the linear structure's transient must have decayed to this fraction of its start before the fit
SETTLED = 1e-3


@dataclass(frozen=True)
class ChannelCriteria:
    """The benchmark criteria of one actuator channel: J1 [ms] (delay of achieved behind command), J2,
    J3 [%] (RMS, peak tracking error from the pose at t = 0), J4, J5 [%] (RMS, peak error of the P-side
    pose against RS), TI [unit^2] (tracking indicator, > 0: lag). NaN where not known."""

    joint: str
    channel: str  # "x", "y" or "delta"
    unit: str
    J1: float
    J2: float
    J3: float
    J4: float
    J5: float
    TI: float


@dataclass(frozen=True)
class PoseScale:
    """Why E^HI_x and J4 of x differ by orders of magnitude at a joint: Eq. (164) divides by the pose
    itself (its RMS `level` [m]), J4 by its motion from t = 0 (RMS `motion` [m])."""

    joint: str
    level: float
    motion: float


@dataclass(frozen=True)
class LinearSummary:
    """A linear structure's run against its closed form (paper-notes N15), fitted over the last
    `window` s of `duration` s; `decay` [1/s] is the slowest mode's decay rate, `settled_from` [s] the
    duration from which the start-up transient has decayed to SETTLED, `transient_left` the fraction
    of it left when the fit window opens."""

    omega: float
    window: float
    duration: float
    comparison: LinearComparison
    decay: float
    settled_from: float
    transient_left: float

    @property
    def settled(self) -> bool:
        return self.duration >= self.settled_from


@dataclass(frozen=True)
class RunSummary:
    """What `hybridlab run` and `hybridlab replay` report of a run.

    `steps` of `total_steps` were run (fewer for an aborted run's recording), covering `duration` s in
    `wall_time` s. `state_difference` is the relative L2 difference of the emulator's states to the
    monolithic solution of the same system (None: no norms, a linear structure or a single sample);
    `norms`/`monolithic_norms` the final error norms of the emulator and of the monolithic system
    against RS (empty for RS itself). `diverged` says why a run diverged ("" if it did not).
    """

    system: str
    steps: int
    total_steps: int
    wall_time: float
    duration: float
    realtime: bool = False
    overruns: int = 0
    step_times: StepTimes | None = None
    linear: LinearSummary | None = None
    state_difference: float | None = None
    norms: dict[str, float] = field(default_factory=dict)
    monolithic_norms: dict[str, float] = field(default_factory=dict)
    ideal_lab: bool = True
    servo_hydraulic: bool = False
    pose_scales: tuple[PoseScale, ...] = ()
    criteria: tuple[ChannelCriteria, ...] = ()
    has_signals: bool = False
    growth: tuple[tuple[str, InstabilityReport], ...] = ()
    diverged: str = ""

    @property
    def rate(self) -> float:
        """Steps per second of wall time."""
        return self.steps / max(self.wall_time, 1e-9)

    @property
    def realtime_factor(self) -> float:
        """Simulated seconds per second of wall time."""
        return self.duration / max(self.wall_time, 1e-9)


def is_ideal(lab: Lab) -> bool:
    """A lab without imperfections on any channel (the paper's best case)."""
    return lab.default == ChannelLab() and all(lab.resolved(n) == ChannelLab() for n, _ in lab.channels)


def divergence(config: RunConfig, norms: dict[str, float], mono_norms: dict[str, float], diff: float) -> str:
    """Why a run that completed has nonetheless diverged, or "": a norm that is not finite, or a norm
    above 1 where the monolithic system's is not, in a run with a lab's imperfections (with the ideal
    lab the emulator follows the monolithic system to ~1e-6, and a norm above 1 is the paper's own, as
    HS2's in its Fig. 9)."""
    bad = [k for k, v in norms.items() if not np.isfinite(v)]
    if bad or not np.isfinite(diff):
        return f"{', '.join(bad) or 'the state difference'} not finite"
    if is_ideal(config.lab):
        return ""
    above = [(k, v) for k, v in norms.items() if v > 1 and not mono_norms.get(k, np.inf) > 1]
    if not above:
        return ""
    k, v = max(above, key=lambda kv: kv[1])
    return (
        f"{k} = {v:.4g} (monolithic {mono_norms[k]:.4g}): {len(above)} error norm(s) above 1 with the "
        "lab's imperfections"
    )


def linear_summary(config: RunConfig, traj: Trajectory) -> LinearSummary:
    """The interface mass's steady amplitude and phase at Omega against the closed form with the run's
    actuator and delay and the ideal one, over the last min(2 s, duration / 2)."""
    st = config.structure
    assert st is not None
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
    return LinearSummary(st.Omega, window, duration, c, sigma, float(needed), left)


def channel_criteria(
    config: RunConfig, sol: Solution, rs: Solution, signals: JointSignals | None
) -> tuple[ChannelCriteria, ...]:
    """J1-J3 and TI from the per-step command and achieved poses (`signals`; NaN without them), J4 and
    J5 of the P-side interface pose against RS on the state-sample grid, per cut joint and channel."""
    out = []
    for cut in sol.system.split.cuts:
        j = cut.joint
        pair = (signals or {}).get(j)
        tracking = joint_tracking(*pair, config.dt) if pair is not None else {}
        reference, response = rs.interface(j, "C"), sol.interface(j, "P")
        for i, q in enumerate(CHANNELS):
            j4, j5 = response_criteria(reference[:, i], response[:, i])
            c = tracking.get(q)
            j1, j2, j3, ti = (c.J1, c.J2, c.J3, c.TI) if c is not None else (np.nan,) * 4
            out.append(ChannelCriteria(j, q, UNITS[q], j1, j2, j3, j4, j5, ti))
    return tuple(out)


def pose_scales(rs: Solution, joints: tuple[str, ...]) -> tuple[PoseScale, ...]:
    """The `joints` whose x pose (RS, C side) sits more than 10 times further from 0 than it moves."""
    out = []
    for j in joints:
        x = rs.interface(j, "C")[:, 0]
        level, motion = float(np.sqrt(np.mean(x**2))), float(np.sqrt(np.mean((x - x[0]) ** 2)))
        if motion > 0 and level > 10 * motion:
            out.append(PoseScale(j, level, motion))
    return tuple(out)


def summarise(
    config: RunConfig,
    traj: Trajectory,
    signals: JointSignals | None = None,
    references: tuple[Solution, Solution | None] | None = None,
    step_times: StepTimes | None = None,
) -> RunSummary:
    """The summary of a run of `config` that produced `traj`.

    `signals`: the per-step command and achieved poses of every cut joint (a recording's); by default
    those the trajectory carries. `references`: the monolithic solutions of the system and of RS, if
    already solved (else they are solved here). A partial trajectory (a recording's, fewer `steps`
    than config.steps) is compared over its own length. The monolithic system is the paper's best
    case: its PI + spring-mass-damper actuator and no lab imperfections, whatever the run's lab.
    `step_times`: the distribution of the wall time of a step; by default the trajectory's.
    """
    if signals is None:
        signals = traj.signals
    if step_times is None:
        step_times = traj.step_times
    steps = int(getattr(traj, "steps", config.steps))  # a RecordedTrajectory's own length
    duration = config.duration if steps == config.steps else config.t(steps)
    base = RunSummary(
        system=config.system,
        steps=steps,
        total_steps=config.steps,
        wall_time=traj.wall_time,
        duration=duration,
        realtime=config.realtime,
        overruns=traj.overruns,
        step_times=step_times,
        ideal_lab=is_ideal(config.lab),
    )
    if config.structure is not None:
        return replace(base, linear=linear_summary(config, traj))
    if len(traj.t) < 2:
        return base
    sol = traj.solution()
    opts = SolverOptions(dt_out=config.dt_out)
    if references is None or duration != config.duration:  # a partial run: over its own length
        references = (simulate(config.system, config.params, duration=duration, options=opts), None)
    mono = references[0]
    a, b = sol.state_vector(), mono.state_vector()
    diff = float(np.sqrt(np.sum((a - b) ** 2) / np.sum(b**2)))
    if config.system == "RS":
        return replace(base, state_difference=diff, diverged="" if np.isfinite(diff) else
                     "the state difference is not finite")  # fmt: skip
    rs = references[1] or simulate("RS", config.params, duration=duration, options=opts)
    norms = error_norms(rs, sol).final()
    mono_norms = error_norms(rs, mono).final()
    lab = config.lab
    actuators = {lab.resolved(n).actuator for n, _ in lab.channels} | {lab.default.actuator}
    diverged = divergence(config, norms, mono_norms, diff)
    growth: tuple[tuple[str, InstabilityReport], ...] = ()
    if not diverged and np.all(np.isfinite(sol.y)):
        ref = monitor(rs)
        growth = tuple(
            (f"{config.system} {label}", compare_with_reference(monitor(s), ref))
            for label, s in (("emulator", sol), ("monolithic", mono))
        )
    return replace(
        base,
        state_difference=diff,
        norms=norms,
        monolithic_norms=mono_norms,
        servo_hydraulic="servo-hydraulic" in actuators,
        pose_scales=pose_scales(rs, tuple(cut.joint for cut in sol.system.split.cuts)),
        criteria=channel_criteria(config, sol, rs, signals),
        has_signals=bool(signals),
        growth=growth,
        diverged=diverged,
    )
