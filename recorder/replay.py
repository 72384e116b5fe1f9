"""Replaying a recording: the run's result from the file alone, re-publication on zenoh, and re-running
one role against the recorded messages of the others.

    trajectory_from_recording(rec) -> RecordedTrajectory  (hybridlab replay FILE: the live run's summary)
    signal_series(rec) -> {(kind, joint): SignalSeries}   every interface signal, each step once
    step_signals(rec) -> JointSignals                     command and achieved pose of every cut joint
    publish(rec, conf, speed=None) -> PublishStats        (hybridlab replay FILE --publish [--speed X])
    substitute(rec, role) -> SubstituteReport             (hybridlab replay FILE --substitute ROLE)

`substitute` is in-process (no zenoh): the node is built with
`hybridlab.nodes.runtime.inprocess.make_node` and stepped by `lockstep_against`, the shell's lockstep
(`hybridlab.nodes.runtime.lockstep`) fed with the recorded messages of the others.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import zenoh

from hybridlab.analysis.trajectory import Trajectory
from hybridlab.config.plan import Signal, plan_of
from hybridlab.errors import AbortError, ConfigError, RunError
from hybridlab.interface import keys
from hybridlab.interface import messages as msg
from hybridlab.interface.transport import declare_publisher, is_matching
from hybridlab.nodes.roles.base import Rows, StepNode
from hybridlab.nodes.runtime.lockstep import lockstep
from hybridlab.recorder.reader import RecordedMessage, Recording

PUBLISH_LINGER = 0.5  # s the session stays open after the last put, so the tx queues drain


def _states(rec: Recording, config: Any, role: str) -> dict[int, np.ndarray]:
    return {m.message.step: np.asarray(m.message.values) for m in rec.on(keys.state(config.run_id, role))}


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
            values = np.asarray(message.values)
            for i, joint in enumerate(message.joints):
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
    """A Trajectory read from a recording (with its per-step command and achieved poses, `signals`), for
    `hybridlab.cli.run_command.summary`.

    A partial recording (a run aborted by an interlock or a dead node, a salvaged file) gives the
    states from step 0 up to `steps`, the last step whose state sample every role recorded; `missing`
    says in one line each what the recording lacks, `abort` is the run's recorded verdict (or None)."""

    steps: int = 0
    missing: tuple[str, ...] = ()
    abort: msg.Abort | None = None

    @property
    def complete(self) -> bool:
        return self.steps == self.config.steps


def recorded_abort(rec: Recording) -> msg.Abort | None:
    """The run's abort verdict: the coordinator's Abort message (else the first one recorded, else the
    recorder's "abort" metadata record); None for a run that was not aborted."""
    aborts = [m.message for m in rec.order if isinstance(m.message, msg.Abort)]
    verdict = [a for a in aborts if a.reporter == "coordinator"]
    if verdict or aborts:
        return (verdict or aborts)[0]
    md = rec.metadata.get("abort")
    if md:
        try:
            step = int(md.get("step", "0"))
            t = float(md.get("t", "nan"))
        except ValueError:
            step, t = 0, float("nan")
        who = (md.get("reporter", ""), md.get("node", ""), md.get("reason", ""))
        return msg.Abort(rec.run_id, step, t, *who)
    return None


def _prefix(steps: Any, every: int, n: int) -> int:
    """How many of the samples 0, every, 2 every, ... (at most n) are all in `steps`."""
    k = 0
    while k < n and k * every in steps:
        k += 1
    return k


def trajectory_from_recording(rec: Recording) -> RecordedTrajectory:
    """The run's Trajectory from its recorded NodeState messages, exactly as the coordinator builds it,
    with the per-step interface signals (`step_signals`).

    For a complete recording its states equal the live run's bit for bit; a partial one gives the
    states up to the last step that every role recorded, and says what is missing and why (the
    recorded abort, a salvaged file). wall_time is the longest wall time a node reported in its Done,
    overruns the most any node reported. ConfigError naming the file if the configuration is missing
    or a role has not even its step-0 state sample (then there is nothing to analyse).
    """
    config = rec.config()
    every = config.state_every
    n = config.steps // every + 1
    got = {role: _states(rec, config, role) for role in plan_of(config.system).roles}
    have = {role: _prefix(g, every, n) for role, g in got.items()}
    m = min(have.values())
    abort = recorded_abort(rec)
    why = f"; the run was aborted at step {abort.step}: {abort.node}: {abort.reason}" if abort else ""
    if m == 0:
        role = min(have, key=lambda r: have[r])
        raise ConfigError(
            f"{rec.path}: no state sample of {role} at step 0, nothing to analyse{why}{_truncated(rec)}"
        )
    missing = []
    if m < n:
        last = (m - 1) * every
        short = sorted(r for r, h in have.items() if h == m)
        first = f", {', '.join(short)} the first to stop" if len(short) < len(have) else ""
        missing.append(
            f"partial recording: states to step {last} of {config.steps} (t = {config.t(last):g} of "
            f"{config.duration:g} s; {m} of {n} samples{first}){why}"
            f"{_truncated(rec)}; the norms and criteria are over t = 0..{config.t(last):g} s"
        )
        for role, g in got.items():
            later = sorted(k for k in g if k > last)
            if later:
                missing.append(
                    f"{len(later)} later state samples of {role} (steps {later[0]}..{later[-1]}) are left out"
                )
    states = {role: np.array([g[k] for k in range(0, m * every, every)]) for role, g in got.items()}
    walls = [x.message.wall_time for x in rec.order if isinstance(x.message, msg.Done)]
    overruns = [x.message.overruns for x in rec.order if isinstance(x.message, msg.Done)]
    wall = max(walls) if walls else 0.0
    if not wall > 0:
        span = [x.publish_time for x in rec.order]  # the wall clock (log time is sim time)
        wall = max(1e-9, (max(span) - min(span)) * 1e-9) if span else 1e-9
    return RecordedTrajectory(
        config,
        np.arange(m) * config.dt_out,
        states,
        wall,
        max(overruns, default=0),
        signals=step_signals(rec),
        steps=config.steps if m == n else (m - 1) * every,  # every sample there: the whole run
        missing=tuple(missing),
        abort=abort,
    )


def lockstep_digest(rec: Recording) -> tuple[str, int]:
    """(SHA-256 hex, count) of every lockstep payload (Command, Achieved, MeasuredForce, NodeState) by
    key and step: what two runs of one configuration and one noise seed share byte for byte. The wall
    clock (log and publish times, Hello's session ids, Done's wall time, the metadata) is left out."""
    import hashlib

    lockstep = (*SIGNAL_KINDS, "state")
    items = sorted(
        (x.topic, x.step, x.data) for x in rec.order if x.message is not None and x.kind in lockstep
    )
    h = hashlib.sha256()
    for topic, step, data in items:
        h.update(f"{topic}\0{step}\0{len(data)}\0".encode())
        h.update(data)
    return h.hexdigest(), len(items)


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


def lockstep_against(
    node: StepNode, steps: int, recorded: Callable[[Signal, int], np.ndarray]
) -> Iterator[tuple[int, Rows, bool]]:
    """Step `node` through `steps` steps of `hybridlab.nodes.runtime.lockstep`, its inputs from a recording.

    `recorded(signal, k)` is the recorded row array of input `signal` at step k. Yields (k, rows, last)
    for each stage's outputs at step k as the shell publishes them; `last` is True after the node's final
    stage of step k (when the shell publishes the node's state, and node.state() is the state at t_k).
    """
    out: list[tuple[int, Rows, bool]] = []
    final = node.stages[-1]
    schedule = lockstep(node, steps, lambda k, i, rows: out.append((k, rows, i == final)), lambda k: None)
    inputs = node.inputs
    needs = next(schedule)
    while True:
        try:
            needs = schedule.send({inputs[n]: recorded(inputs[n], k) for n, k in needs})
        except StopIteration:
            yield from out
            return
        yield from out
        out.clear()


@dataclass(frozen=True)
class Mismatch:
    what: str  # the signal key or the state key
    step: int
    detail: str


@dataclass
class SubstituteReport:
    """Whether a role re-run live against the recording reproduced its recorded outputs bit for bit.

    For a partial recording the re-run covers `steps` of the run's `run_steps`: as far as the recorded
    inputs go. `abort` is the recorded abort the re-run reproduced (the same node failing at the same
    step with the same reason), `not_compared` the outputs it produced past the recording's end."""

    role: str
    steps: int
    run_steps: int = 0
    outputs: int = 0  # output messages compared
    states: int = 0  # state samples compared
    differing: int = 0
    mismatches: list[Mismatch] = field(default_factory=list)  # the first few
    seconds: float = 0.0
    abort: str = ""
    not_compared: int = 0

    @property
    def matches(self) -> bool:
        return self.differing == 0 and (self.outputs > 0 or bool(self.abort))

    def line(self) -> str:
        if self.steps >= self.run_steps:
            part = ""
        elif self.abort:
            part = f" (of {self.run_steps}: it stops where the recorded run stopped)"
        else:
            part = f" (the recording's inputs end at step {self.steps} of {self.run_steps})"
        head = (
            f"substitute {self.role}: re-ran {self.steps} steps against the recording{part}, compared "
            f"{self.outputs} output messages and {self.states} state samples"
        )
        tail = f"; reproduced the recorded abort: {self.abort}" if self.abort else ""
        if self.not_compared:
            tail += f"; {self.not_compared} outputs past the recording's end not compared"
        if self.matches:
            return f"{head}: all match bit for bit ({self.seconds:.2f} s){tail}"
        first = self.mismatches[0] if self.mismatches else None
        where = f"; first: {first.what} at step {first.step}: {first.detail}" if first else ""
        return f"{head}: {self.differing} differ{where}{tail}"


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

    Every output message of the role and every state sample it recorded must equal the re-run's bit for
    bit. A partial recording (aborted run, salvaged file) is re-run as far as its recorded inputs go;
    where the recorded run was aborted by this role, the re-run must fail at the same step for the same
    reason. ConfigError for an unknown role, or a recording without the step-0 inputs of the role.
    """
    # lazy: the lab roles and their equations load only for a substitute, not for every replay or view
    from hybridlab.nodes.runtime.inprocess import make_node

    config = rec.config()
    roles = plan_of(config.system).roles
    if role not in roles:
        raise ConfigError(f"role {role!r} is not in {config.system} (expected one of {', '.join(roles)})")
    node = make_node(config, role)
    run = config.run_id

    def rows_of(signal: Any) -> dict[int, np.ndarray]:
        key = keys.signal(run, signal.producer, signal.consumer, signal.kind)
        return {m.message.step: np.asarray(m.message.values) for m in rec.on(key)}

    inputs = {s: rows_of(s) for s in node.inputs}
    outputs = {s: rows_of(s) for s in node.outputs}
    # step k -> k+1 needs a lagged input's step k and any other input's step k + 1
    reach = [_prefix(got, 1, config.steps + 1) - (0 if s.lagged else 1) for s, got in inputs.items()]
    steps = min([config.steps, *reach])
    if steps < 0 or any(0 not in got for got in inputs.values()):
        absent = [keys.signal(run, s.producer, s.consumer, s.kind) for s, g in inputs.items() if 0 not in g]
        raise ConfigError(
            f"{rec.path}: the recording has no step-0 message on {', '.join(absent) or 'an input'} of "
            f"{role}: nothing to re-run{_truncated(rec)}"
        )
    names = {s: keys.signal(run, s.producer, s.consumer, s.kind) for s in node.outputs}
    state_key = keys.state(run, role)
    states = _states(rec, config, role)
    report = SubstituteReport(role, steps, config.steps)
    abort = recorded_abort(rec)

    def differ(what: str, k: int, detail: str) -> None:
        report.differing += 1
        if len(report.mismatches) < MAX_MISMATCHES:
            report.mismatches.append(Mismatch(what, k, detail))

    last_output = {s: max(got, default=-1) for s, got in outputs.items()}
    last_state = max(states, default=-1)
    produced: set[tuple[Any, int]] = set()
    started = time.perf_counter()
    try:
        for k, rows, last in lockstep_against(node, steps, lambda s, k: inputs[s][k]):
            for s, values in rows.items():
                if s not in outputs:
                    differ(str(s), k, "an output the recording does not have")
                    continue
                produced.add((s, k))
                if k not in outputs[s]:
                    if k > last_output[s]:
                        report.not_compared += 1
                    else:
                        differ(names[s], k, "produced but missing from the recording")
                    continue
                report.outputs += 1
                if not _bit_equal(values, outputs[s][k]):
                    differ(names[s], k, _detail(values, outputs[s][k]))
            if last and k % config.state_every == 0 and k <= last_state:
                report.states += 1
                if k not in states:
                    differ(state_key, k, "state sample missing from the recording")
                elif not _bit_equal(node.state(), states[k]):
                    differ(state_key, k, _detail(node.state(), states[k]))
    except RunError as e:
        failed = len({k for _, k in produced}) - 1  # the step the re-run failed to complete
        reason = e.reason if isinstance(e, AbortError) else str(e)
        if abort is None or abort.node != role or abort.reason != reason:
            raise RunError(f"substitute {role} failed after step {failed}: {reason}") from None
        report.abort = f"{role} at step {abort.step}: {abort.reason}"
        steps = report.steps = failed
    for s, got in outputs.items():
        for k in sorted(got):
            if k <= steps and (s, k) not in produced:
                differ(names[s], k, "recorded but not produced by the re-run")
    report.seconds = time.perf_counter() - started
    return report


def recorded_summary(rec: Recording) -> tuple[Any, Any]:
    """(config, trajectory) of a recording, for `hybridlab.cli.run_command.summary(config, trajectory)`."""
    return rec.config(), trajectory_from_recording(rec)


__all__ = [
    "Mismatch",
    "PublishStats",
    "RecordedMessage",
    "RecordedTrajectory",
    "SignalSeries",
    "SubstituteReport",
    "lockstep_against",
    "lockstep_digest",
    "publish",
    "recorded_abort",
    "recorded_summary",
    "signal_series",
    "step_signals",
    "substitute",
    "trajectory_from_recording",
]
