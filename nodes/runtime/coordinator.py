"""The coordinator: run configuration, start barrier, health, stop and abort.

It is not a clock (a per-step tick would cost two hops): it waits for every role's Hello
(protocol version, config hash, and in peer mode a direct link to every other node), sends Start,
then only watches: it collects the nodes' sampled states (progress and the result), notices a node
whose liveliness token disappears before its Done, relays aborts, and ends when every role is Done.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import zenoh

from hybridlab.analysis.trajectory import Trajectory
from hybridlab.config.plan import plan_of
from hybridlab.config.run import RunConfig
from hybridlab.errors import AbortError, CodecError, ConfigError
from hybridlab.interface import codec, keys
from hybridlab.interface import messages as msg
from hybridlab.interface.transport import declare_publisher
from hybridlab.nodes.runtime.shell import STALL
from hybridlab.nodes.runtime.signals import InterfaceSignals

ROLE = "coordinator"
STALL_WINDOW = 0.15  # s to gather stall reports before naming the culprit
START_REPEAT = 0.1  # s between repeats of Start until every role has begun
LOST_GRACE = 0.3  # s to wait for the Done of a node whose token went (it may have just finished)
Progress = Callable[[int, float], None]
Samples = Callable[[list[int], dict[str, list[np.ndarray]]], None]  # steps, role -> state at each step
Batches = Callable[[msg.Batch], None]  # a Batch a node sent for the recorder (keys.log), decoded
Status = Callable[[str], None]  # a line saying what the run waits for


@dataclass
class _Board:
    lock: threading.Lock = field(default_factory=threading.Lock)
    hellos: dict[str, msg.Hello] = field(default_factory=dict)
    done: dict[str, msg.Done] = field(default_factory=dict)
    states: dict[str, dict[int, np.ndarray]] = field(default_factory=dict)
    alive: set[str] = field(default_factory=set)
    abort: AbortError | None = None
    last_step: dict[str, int] = field(default_factory=dict)
    changed: threading.Event = field(default_factory=threading.Event)
    lost: dict[str, float] = field(default_factory=dict)
    stalls: dict[str, tuple[str, int, str, float]] = field(default_factory=dict)  # reporter -> report

    def fail(self, e: AbortError) -> None:
        with self.lock:
            if self.abort is None:
                self.abort = e
        self.changed.set()


def run_coordinator(
    conf: zenoh.Config,
    config: RunConfig,
    *,
    peer_mode: bool = True,
    progress: Progress | None = None,
    external: Callable[[], AbortError | None] | None = None,
    on_abort: Callable[[AbortError], None] | None = None,
    listeners: tuple[str, ...] = (),
    on_samples: Samples | None = None,
    on_batch: Batches | None = None,
    status: Status | None = None,
) -> Trajectory:
    """Coordinate one run; returns the sampled trajectory or raises AbortError naming node and step.

    `external` is polled for a failure noticed outside zenoh (the launcher's view of its children);
    `on_abort` is called with the verdict before the abort is sent and the session closes; Start waits
    for the liveliness token of every role in `listeners` (the recorder), so they miss nothing;
    `on_samples` gets the state samples as they complete (a live view); `on_batch` every node's Batch
    of sent messages, in zenoh's thread (a live view's per-step signals: keep it short).
    """
    run, roles = config.run_id, plan_of(config.system).roles
    board = _Board(states={r: {} for r in roles})
    with zenoh.open(conf) as session:

        def on_control(sample: zenoh.Sample) -> None:
            try:
                parsed = keys.parse(str(sample.key_expr))
                m = codec.decode(parsed.kind or "", sample.payload.to_bytes())
            except (CodecError, ConfigError):
                return
            if isinstance(m, msg.Hello) and m.role in roles:
                problem = None
                if m.protocol_version != msg.PROTOCOL_VERSION:
                    problem = f"protocol version {m.protocol_version}, expected {msg.PROTOCOL_VERSION}"
                elif m.config_hash != config.hash():
                    problem = f"config hash {m.config_hash} differs from the run's {config.hash()}"
                if problem:
                    board.fail(AbortError(m.role, 0, problem))
                with board.lock:
                    board.hellos[m.role] = m
            elif isinstance(m, msg.Abort) and m.reporter != ROLE:
                if m.reason.startswith(STALL):
                    with board.lock:
                        board.stalls.setdefault(m.reporter, (m.node, m.step, m.reason, time.monotonic()))
                else:
                    board.fail(AbortError(m.node, m.step, m.reason))
            elif isinstance(m, msg.Done):
                with board.lock:
                    board.done[m.role] = m
            else:
                return  # its own Start, a node's relayed Abort copy: nothing changed
            board.changed.set()

        def on_state(sample: zenoh.Sample) -> None:
            try:
                m = codec.decode("state", sample.payload.to_bytes())
            except CodecError:
                return
            if isinstance(m, msg.NodeState) and m.role in board.states:
                with board.lock:
                    board.states[m.role][m.step] = np.asarray(m.values)
                    board.last_step[m.role] = m.step
                board.changed.set()

        def on_alive(sample: zenoh.Sample) -> None:
            role = str(sample.key_expr).rsplit("/", 1)[-1]
            if sample.kind == zenoh.SampleKind.PUT:
                board.alive.add(role)
                board.lost.pop(role, None)
            else:
                board.alive.discard(role)
                if role in roles:
                    board.lost[role] = time.monotonic()
            board.changed.set()

        signals = InterfaceSignals(config)

        def on_log(sample: zenoh.Sample) -> None:
            try:
                batch = codec.decode("batch", sample.payload.to_bytes())
            except CodecError:
                return
            if isinstance(batch, msg.Batch):
                with board.lock:
                    signals.add_batch(batch)
                if on_batch is not None:
                    on_batch(batch)

        subs = [
            session.declare_subscriber(keys.control_all(run), on_control),
            session.declare_subscriber(keys.log_all(run), on_log),
            session.declare_subscriber(f"hybridlab/{run}/state/*", on_state),
            session.liveliness().declare_subscriber(keys.alive_all(run), on_alive, history=True),
        ]
        token = session.liveliness().declare_token(keys.alive(run, ROLE))
        start_pub = declare_publisher(session, keys.control(run, "start"))
        abort_pub = declare_publisher(session, keys.control(run, "abort", ROLE))
        try:
            _barrier(session, config, roles, board, peer_mode, external, listeners, status)
            start = codec.encode(msg.Start(run_id=run, config_hash=config.hash(), roles=roles))
            start_pub.put(start)
            started = time.perf_counter()
            _watch(
                config, roles, board, progress, external, lambda: start_pub.put(start), on_samples,
                signals.complete,
            )  # fmt: skip
            wall = time.perf_counter() - started
        except AbortError as e:
            if on_abort is not None:
                on_abort(e)
            abort_pub.put(codec.encode(msg.Abort(run, e.step, config.t(e.step), ROLE, e.node, e.reason)))
            time.sleep(0.05)  # let the abort reach every node before this session closes
            raise
        finally:
            token.undeclare()
            for s in subs:
                s.undeclare()
    every = config.state_every
    n = config.steps // every + 1
    wanted = range(0, n * every, every)
    states = {}
    for r in roles:
        got = board.states[r]
        missing = [k for k in wanted if k not in got]
        if missing:
            raise AbortError(r, missing[0], f"{len(missing)} state samples never arrived")
        states[r] = np.array([got[k] for k in range(0, n * every, every)])
    overruns = max((d.overruns for d in board.done.values()), default=0)
    with board.lock:
        joint_signals, step_times = signals.joint_signals(), signals.step_times()
    return Trajectory(config, np.arange(n) * config.dt_out, states, wall, overruns, joint_signals, step_times)


def _culprit(stalls: dict[str, tuple[str, int, str, float]]) -> AbortError:
    """The stalled node: one that others wait for and that itself waits for nobody (it reported nothing);
    else the one named in the earliest report."""
    waited = [v for v in sorted(stalls.values(), key=lambda v: v[3])]
    for node, step, _reason, _t in waited:
        if node not in stalls:
            return AbortError(node, step, f"stalled: sent nothing for step {step} within the step deadline")
    node, step, reason, _t = waited[0]
    return AbortError(node, step, reason)


def _reached(board: _Board, e: AbortError) -> int:
    """The step at which a process the launcher saw fail stopped the run: a role's last state sample,
    or for another process (the recorder) the step every role had reached."""
    with board.lock:
        if e.node in board.last_step:
            return board.last_step[e.node]
        if board.last_step:
            return min(board.last_step.get(r, 0) for r in board.states)
    return e.step


def _check_external(board: _Board, external: Callable[[], AbortError | None] | None) -> None:
    if external is not None:
        e = external()
        if e is not None:
            board.fail(AbortError(e.node, _reached(board, e), e.reason))
    if board.abort is not None:
        raise board.abort


def _barrier(
    session: zenoh.Session,
    config: RunConfig,
    roles: tuple[str, ...],
    board: _Board,
    peer_mode: bool,
    external: Callable[[], AbortError | None] | None,
    listeners: tuple[str, ...] = (),
    status: Status | None = None,
) -> None:
    """Wait for every role's Hello and for the liveliness token of every listener (the recorder); in
    peer mode also until every node is linked to every other process (nodes, coordinator, listeners).

    A role whose token is up but whose Hello has not come is starting (loading or compiling its
    equations): it is waited for as long as its token stays, however slow the machine. A role whose
    token goes before its Hello died while starting (an abort after LOST_GRACE, as during the run); one
    never seen at all is given up startup_timeout after the barrier began, and the links of a peer mesh
    are given that long after the last Hello. `status` hears what the run waits for when that changes.
    """
    began = time.monotonic()
    hellos_complete: float | None = None
    me = str(session.info.zid())
    said = ""
    while True:
        _check_external(board, external)
        now = time.monotonic()
        with board.lock:
            hellos = dict(board.hellos)
            alive = set(board.alive)
            lost = dict(board.lost)
        for r, when in lost.items():
            if r not in hellos and r not in alive and now - when > LOST_GRACE:
                raise AbortError(r, 0, "process lost while starting (liveliness token gone)")
        listening = all(r in alive for r in listeners)
        absent = [r for r in (*roles, *listeners) if r not in alive and r not in hellos]
        starting = [r for r in roles if r in alive and r not in hellos]
        if len(hellos) == len(roles) and listening:
            hellos_complete = hellos_complete or now
            zids = {h.zid for h in hellos.values()} | {me}
            others = len(roles) + len(listeners)  # the other nodes, the coordinator, the listeners
            linked = (not peer_mode) or all(
                zids - {h.zid} <= set(h.peers) and len(h.peers) >= others for h in hellos.values()
            )
            if linked:
                return
            if now - hellos_complete > config.startup_timeout:
                raise AbortError(
                    roles[0], 0, f"not linked to every process within {config.startup_timeout:g} s"
                )
        elif absent and now - began > config.startup_timeout:
            raise AbortError(absent[0], 0, f"never joined the run within {config.startup_timeout:g} s")
        text = _waiting_text(starting, absent)
        if status is not None and text != said:
            said = text
            status(text)
        board.changed.wait(0.05)
        board.changed.clear()


def _waiting_text(starting: list[str], absent: list[str]) -> str:
    """What the start barrier waits for, in words ("" once only the links are missing)."""
    parts = []
    if starting:
        parts.append(f"{', '.join(starting)} starting (loading the compiled equations)")
    if absent:
        parts.append(f"{', '.join(absent)} to join")
    return "waiting for " + "; ".join(parts) if parts else ""


def _watch(
    config: RunConfig,
    roles: tuple[str, ...],
    board: _Board,
    progress: Progress | None,
    external: Callable[[], AbortError | None] | None,
    restart: Callable[[], None],
    on_samples: Samples | None = None,
    settled: Callable[[], bool] = lambda: True,
) -> None:
    """Watch the run to its end; Start is repeated until every role has sent its step-0 state. Once
    every role is Done, the last state samples (a Done may overtake its node's last state: another
    callback) and whatever `settled` waits for are given LOST_GRACE to arrive, on the open session,
    before the last samples go to `on_samples`."""
    quiet = max(5.0, 5 * config.step_deadline)  # no news from any node for this long: abort
    last_news, last_seen, last_start = time.monotonic(), -1, time.monotonic()
    emitted, last_emit = -1, 0.0

    def emit(upto: int) -> int:
        """Hand on_samples the state samples after `emitted` up to step `upto` that every role sent."""
        every = config.state_every
        ks = [k for k in range(emitted + 1, upto + 1) if k % every == 0]
        with board.lock:
            ks = [k for k in ks if all(k in board.states[r] for r in roles)]
            states = {r: [board.states[r][k] for k in ks] for r in roles}
        if ks and on_samples is not None:
            on_samples(ks, states)
        return ks[-1] if ks else emitted

    while True:
        _check_external(board, external)
        with board.lock:
            finished = len(board.done) == len(roles)
        if finished:
            every = config.state_every
            wanted = range(0, config.steps + 1, every)
            late = time.monotonic() + LOST_GRACE
            while time.monotonic() < late:
                with board.lock:
                    complete = all(k in board.states[r] for r in roles for k in wanted)
                if complete and settled():
                    break
                board.changed.wait(0.01)
                board.changed.clear()
            if on_samples is not None:
                emit(config.steps)
            return
        with board.lock:
            if board.stalls and time.monotonic() - min(v[3] for v in board.stalls.values()) > STALL_WINDOW:
                raise _culprit(board.stalls)
            for r, when in board.lost.items():
                if r not in board.done and time.monotonic() - when > LOST_GRACE:
                    raise AbortError(r, board.last_step.get(r, 0), "process lost (liveliness token gone)")
            step = min(board.last_step.get(r, 0) for r in roles)
            started = all(0 in board.states[r] for r in roles)
        if not started and time.monotonic() - last_start > START_REPEAT:
            restart()
            last_start = time.monotonic()
        if step != last_seen:
            last_seen, last_news = step, time.monotonic()
            if progress is not None:
                progress(step, config.t(step))
            if on_samples is not None and time.monotonic() - last_emit > 0.1:
                emitted, last_emit = emit(step), time.monotonic()
        elif time.monotonic() - last_news > quiet and not board.done:
            raise AbortError(
                min(roles, key=lambda r: board.last_step.get(r, 0)), step, f"no progress for {quiet:g} s"
            )
        board.changed.wait(0.05)
        board.changed.clear()
