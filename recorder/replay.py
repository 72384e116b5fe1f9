"""Replaying a recording: the run's result from the file alone, re-publication on zenoh, and re-running
one role against the recorded messages of the others.

    trajectory_from_recording(rec) -> RecordedTrajectory  (hybridlab replay FILE: the live run's summary)
    signal_series(rec) -> {(kind, joint): SignalSeries}   every interface signal, each step once
    step_signals(rec) -> JointSignals                     command and achieved pose of every cut joint
    publish(rec, conf, speed=None) -> PublishStats        (hybridlab replay FILE --publish [--speed X])
    substitute(rec, role) -> SubstituteReport             (hybridlab replay FILE --substitute ROLE)

`substitute` is in-process (no zenoh): the node is built with `hybridlab.nodes.inprocess.make_node` and
stepped by `lockstep_against`, the one function that mirrors the shell's lockstep protocol
(`hybridlab.nodes.shell._lockstep`); a change of the node API is made there.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import zenoh

from hybridlab.errors import ConfigError, RunError
from hybridlab.interface import keys
from hybridlab.interface import messages as msg
from hybridlab.interface.transport import declare_publisher, is_matching
from hybridlab.nodes.trajectory import Trajectory
from hybridlab.recorder.reader import RecordedMessage, Recording

PUBLISH_LINGER = 0.5  # s the session stays open after the last put, so the tx queues drain


def _states(rec: Recording, config: Any, role: str) -> dict[int, np.ndarray]:
    return {
        m.message.step: np.asarray(m.message.values)  # type: ignore[union-attr]
        for m in rec.on(keys.state(config.run_id, role))
    }


def _truncated(rec: Recording) -> str:
    return " (the file was salvaged: its end is missing)" if rec.recovered else ""


SIGNAL_KINDS: tuple[str, ...] = ("command", "achieved", "measured_force")


@dataclass(frozen=True)
class SignalSeries:
    """One signal kind at one cut joint, one row per recorded step (sorted, each step once)."""

    kind: str
    joint: str
    steps: np.ndarray  # (n,) int64
    t: np.ndarray  # (n,) s
    values: np.ndarray  # (n, columns) as in the message's COLUMNS


def signal_series(rec: Recording) -> dict[tuple[str, str], SignalSeries]:
    """Every interface signal of a recording by (kind, joint), each step once, in step order."""
    rows: dict[tuple[str, str], dict[int, tuple[float, np.ndarray]]] = {}
    for topic, messages in rec.messages.items():
        if not messages or messages[0].kind not in SIGNAL_KINDS:
            continue
        try:
            parsed = keys.parse(topic)
        except ConfigError:
            continue
        if parsed.category != "sig":
            continue
        for item in messages:
            message = item.message
            if message is None:
                continue
            values = np.asarray(message.values)  # type: ignore[union-attr]
            for i, joint in enumerate(message.joints):  # type: ignore[union-attr]
                rows.setdefault((item.kind, joint), {}).setdefault(message.step, (message.t, values[i]))
    out = {}
    for (kind, joint), by_step in rows.items():
        steps = np.array(sorted(by_step), dtype=np.int64)
        out[kind, joint] = SignalSeries(
            kind,
            joint,
            steps,
            np.array([by_step[k][0] for k in steps], dtype=float),
            np.array([by_step[k][1] for k in steps], dtype=float),
        )
    return out


def step_signals(
    rec: Recording, series: dict[tuple[str, str], SignalSeries] | None = None
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Per cut joint: (command, achieved) poses (n, 3) = (x [m], y [m], delta [rad]) at steps 0..n-1, the
    input of `hybridlab.analysis.criteria` (JointSignals). n is the length of the run of steps from 0
    that both signals hold (all of them for a complete recording); a joint without both is left out."""
    series = signal_series(rec) if series is None else series
    out = {}
    for (kind, joint), cmd in series.items():
        ach = series.get(("achieved", joint))
        if kind != "command" or ach is None:
            continue
        common, ic, ia = np.intersect1d(cmd.steps, ach.steps, assume_unique=True, return_indices=True)
        n = int(np.sum(common == np.arange(len(common))))  # sorted and unique: the steps 0..n-1
        if n > 0:
            out[joint] = (cmd.values[ic[:n], :3], ach.values[ia[:n], :3])
    return out


@dataclass(frozen=True)
class RecordedTrajectory(Trajectory):
    """A Trajectory read from a recording, with what only the recording has: the command and achieved
    pose of every cut joint at every step (JointSignals), for `hybridlab.run_command.summary`."""

    signals: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)


def trajectory_from_recording(rec: Recording) -> RecordedTrajectory:
    """The run's Trajectory from its recorded NodeState messages, exactly as the coordinator builds it,
    with the per-step interface signals (`step_signals`).

    Its states equal the live run's bit for bit; wall_time is the longest wall time a node reported in
    its Done. ConfigError naming the file if the configuration or a state sample is missing.
    """
    from hybridlab.nodes.plan import plan_of

    config = rec.config()
    every = config.state_every
    n = config.steps // every + 1
    states: dict[str, np.ndarray] = {}
    for role in plan_of(config.system).roles:
        got = _states(rec, config, role)
        missing = [k for k in range(0, n * every, every) if k not in got]
        if missing:
            raise ConfigError(
                f"{rec.path}: {len(missing)} of {n} state samples of {role} are missing "
                f"(first at step {missing[0]}){_truncated(rec)}"
            )
        states[role] = np.array([got[k] for k in range(0, n * every, every)])
    walls = [m.message.wall_time for m in rec.order if isinstance(m.message, msg.Done)]
    wall = max(walls) if walls else 0.0
    if not wall > 0:
        span = [m.publish_time for m in rec.order]  # the wall clock (log time is sim time)
        wall = max(1e-9, (max(span) - min(span)) * 1e-9) if span else 1e-9
    return RecordedTrajectory(config, np.arange(n) * config.dt_out, states, wall, signals=step_signals(rec))


# ---- re-publication ----


@dataclass(frozen=True)
class PublishStats:
    messages: int
    keys: int
    seconds: float
    matched: bool  # some subscriber matched before the first put


def publish(
    rec: Recording,
    conf: zenoh.Config,
    *,
    speed: float | None = None,
    wait: float = 10.0,
    progress: Callable[[int, int], None] | None = None,
) -> PublishStats:
    """Re-publish every valid recorded message on its own key, in step order, byte for byte.

    As fast as zenoh's BLOCK congestion control allows, or with `speed` paced at `speed` times the
    recorded sim time (message of step k at t_k / speed after the first). Waits up to `wait` seconds
    for a subscriber before the first put (a put reaches only subscribers already known). Rejected
    bytes are not re-published. RunError if zenoh fails.
    """
    if speed is not None and not (speed > 0 and np.isfinite(speed)):
        raise ConfigError(f"speed {speed!r} must be a positive finite number")
    ordered = rec.in_step_order()
    started = time.monotonic()
    try:
        session = zenoh.open(conf)
    except zenoh.ZError as e:
        raise RunError(f"replay cannot open a zenoh session: {e}") from None
    with session:
        pubs = {m.topic: None for m in ordered}
        publishers = {topic: declare_publisher(session, topic) for topic in pubs}
        deadline = time.monotonic() + wait
        matched = False
        while publishers and time.monotonic() < deadline:
            if any(is_matching(p) for p in publishers.values()):
                matched = True
                break
            time.sleep(0.005)
        if matched:
            time.sleep(0.05)  # the other declarations of the same subscriber arrive together
        t0 = time.perf_counter()
        for i, m in enumerate(ordered):
            if speed is not None:
                sim = m.message.t if m.message is not None else 0.0
                lag = t0 + sim / speed - time.perf_counter()
                if lag > 0:
                    time.sleep(lag)
            publishers[m.topic].put(m.data)
            if progress is not None and i % 1000 == 0:
                progress(i, len(ordered))
        time.sleep(PUBLISH_LINGER)
        for p in publishers.values():
            p.undeclare()
    return PublishStats(len(ordered), len(publishers), time.monotonic() - started, matched)


# ---- substitution ----

Rows = dict[Any, np.ndarray]


def lockstep_against(
    node: Any, steps: int, recorded: Callable[[Any, int], np.ndarray]
) -> Iterator[tuple[int, Rows, bool]]:
    """Step `node` through a run like `hybridlab.nodes.shell._lockstep`, its inputs from a recording.

    `recorded(signal, k)` is the recorded row array of input `signal` at step k. Yields (k, rows, last)
    for each stage's outputs at step k as the shell publishes them; `last` is True after the final stage
    of step k (when the shell publishes the node's state). Inputs at step k -> k+1: a lagged signal's
    step-k message, any other signal's step-(k+1) message; initial(...) gets the step-0 messages of
    the producers staged before the node.

    THE place to adapt to a change of the node API. Nodes with stages (node.stages, stage_inputs(i),
    initial_stage(i, rows), step_stage(k, i, rows)) step once per stage; others use initial/step.
    """
    stages = getattr(node, "stages", None)
    if stages is None:
        yield 0, node.initial({s: recorded(s, 0) for s in node.inputs if not s.lagged}), True
        for k in range(steps):
            rows = node.step(k, {s: recorded(s, k if s.lagged else k + 1) for s in node.inputs})
            yield k + 1, rows, True
        return
    plan = [(i, node.stage_inputs(i)) for i in stages]
    for n, (i, ins) in enumerate(plan):
        rows = node.initial_stage(i, {s: recorded(s, 0) for s in ins if not s.lagged})
        yield 0, rows, n == len(plan) - 1
    for k in range(steps):
        for n, (i, ins) in enumerate(plan):
            rows = node.step_stage(k, i, {s: recorded(s, k if s.lagged else k + 1) for s in ins})
            yield k + 1, rows, n == len(plan) - 1


@dataclass(frozen=True)
class Mismatch:
    what: str  # the signal key or the state key
    step: int
    detail: str


@dataclass
class SubstituteReport:
    """Whether a role re-run live against the recording reproduced its recorded outputs bit for bit."""

    role: str
    steps: int
    outputs: int = 0  # output messages compared
    states: int = 0  # state samples compared
    differing: int = 0
    mismatches: list[Mismatch] = field(default_factory=list)  # the first few
    seconds: float = 0.0

    @property
    def matches(self) -> bool:
        return self.differing == 0 and self.outputs > 0

    def line(self) -> str:
        head = (
            f"substitute {self.role}: re-ran {self.steps} steps against the recording, compared "
            f"{self.outputs} output messages and {self.states} state samples"
        )
        if self.matches:
            return f"{head}: all match bit for bit ({self.seconds:.2f} s)"
        first = self.mismatches[0] if self.mismatches else None
        where = f"; first: {first.what} at step {first.step}: {first.detail}" if first else ""
        return f"{head}: {self.differing} differ{where}"


def _bit_equal(a: np.ndarray, b: np.ndarray) -> bool:
    """Equal shape and identical IEEE doubles (stricter than np.array_equal: -0.0 != 0.0, NaN == NaN)."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    return a.shape == b.shape and a.tobytes() == b.tobytes()


def _detail(got: np.ndarray, want: np.ndarray) -> str:
    got, want = np.asarray(got, dtype=np.float64), np.asarray(want, dtype=np.float64)
    if got.shape != want.shape:
        return f"shape {got.shape}, recorded {want.shape}"
    with np.errstate(invalid="ignore"):
        return f"max |difference| {float(np.nanmax(np.abs(got - want))):.3e}"


MAX_MISMATCHES = 10


def substitute(rec: Recording, role: str) -> SubstituteReport:
    """Re-run `role` in-process against the recorded messages of the others; compare with its recording.

    Every output message of the role (steps 0..N) and every state sample must equal the recorded ones
    bit for bit. ConfigError for an unknown role or a recording that lacks an input or output.
    """
    from hybridlab.nodes.inprocess import make_node
    from hybridlab.nodes.plan import plan_of

    config = rec.config()
    roles = plan_of(config.system).roles
    if role not in roles:
        raise ConfigError(f"role {role!r} is not in {config.system} (expected one of {', '.join(roles)})")
    node = make_node(config, role)
    run, steps = config.run_id, config.steps

    def rows_of(signal: Any) -> dict[int, np.ndarray]:
        key = keys.signal(run, signal.producer, signal.consumer, signal.kind)
        got = {m.message.step: np.asarray(m.message.values) for m in rec.on(key)}  # type: ignore[union-attr]
        missing = [k for k in range(steps + 1) if k not in got]
        if missing:
            raise ConfigError(
                f"{rec.path}: {len(missing)} of {steps + 1} messages on {key} are missing "
                f"(first at step {missing[0]}){_truncated(rec)}"
            )
        return got

    inputs = {s: rows_of(s) for s in node.inputs}
    outputs = {s: rows_of(s) for s in node.outputs}
    names = {s: keys.signal(run, s.producer, s.consumer, s.kind) for s in node.outputs}
    state_key = keys.state(run, role)
    states = _states(rec, config, role)
    report = SubstituteReport(role, steps)

    def differ(what: str, k: int, detail: str) -> None:
        report.differing += 1
        if len(report.mismatches) < MAX_MISMATCHES:
            report.mismatches.append(Mismatch(what, k, detail))

    produced: set[tuple[Any, int]] = set()
    started = time.perf_counter()
    try:
        for k, rows, last in lockstep_against(node, steps, lambda s, k: inputs[s][k]):
            for s, values in rows.items():
                if s not in outputs:
                    differ(str(s), k, "an output the recording does not have")
                    continue
                produced.add((s, k))
                report.outputs += 1
                if not _bit_equal(values, outputs[s][k]):
                    differ(names[s], k, _detail(values, outputs[s][k]))
            if last and k % config.state_every == 0:
                report.states += 1
                if k not in states:
                    differ(state_key, k, "state sample missing from the recording")
                elif not _bit_equal(node.state(), states[k]):
                    differ(state_key, k, _detail(node.state(), states[k]))
    except RunError as e:
        raise RunError(f"substitute {role} failed: {e}") from None
    for s in outputs:
        for k in range(steps + 1):
            if (s, k) not in produced:
                differ(names[s], k, "recorded but not produced by the re-run")
    report.seconds = time.perf_counter() - started
    return report


def recorded_summary(rec: Recording) -> tuple[Any, Any]:
    """(config, trajectory) of a recording, for `hybridlab.run_command.summary(config, trajectory)`."""
    return rec.config(), trajectory_from_recording(rec)


__all__ = [
    "Mismatch",
    "PublishStats",
    "RecordedMessage",
    "RecordedTrajectory",
    "SignalSeries",
    "SubstituteReport",
    "lockstep_against",
    "publish",
    "recorded_summary",
    "signal_series",
    "step_signals",
    "substitute",
    "trajectory_from_recording",
]
