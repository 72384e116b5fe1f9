"""The thin process shell around a step node: zenoh session, handshake, lockstep clock, deadlines,
liveliness, abort. All physics is in the step node; all bytes are made in `hybridlab.interface.codec`.

Lockstep (docs/architecture.md): the data flow is the clock. A node computes step k+1 only when it holds every
input of step k (`hybridlab.config.plan`). Each input stream's step index must advance by exactly one:
a gap is a lost message, a repeat or a step back is a duplicate or reordering, and both abort the run.
Nothing waits forever: a watchdog thread wakes the waiting main thread on the step deadline, on an abort
message and on the loss of another node's liveliness token, and the run then ends with AbortError
naming the node and the step.

Stepping happens in zenoh's receiving thread (`_Stepper`): the inbox's callback checks the sample and, when
a stage's inputs are complete, computes it and publishes, with no hand-over to another thread and no
polling (a poller that is not next in line takes the CPU of the one that computes, and collapses when
other programs share the cores). The main thread does the handshake, then only waits: for the end, an
abort, or a Batch to send to the recorder (off the critical path).
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import struct
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import zenoh

from hybridlab.config.plan import Signal
from hybridlab.config.run import RunConfig
from hybridlab.errors import AbortError, CodecError, ConfigError
from hybridlab.interface import codec, keys
from hybridlab.interface import messages as msg
from hybridlab.interface.transport import declare_publisher, is_matching
from hybridlab.nodes.roles.base import Rows, StepNode
from hybridlab.nodes.runtime.lockstep import Schedule, lockstep

HELLO_PERIOD = 0.1  # s between Hello repeats until Start
#: s to wait for the Done of a node whose liveliness token went: a finished node's token may vanish
#: before its Done arrives (they take different paths). The nodes and the coordinator both wait this long.
LOST_GRACE = 0.3
FIRST_STEP_DEADLINE = 10.0  # s
STALL = "stalled:"  # reason prefix of a stall report
VERDICT_WAIT = 0.5  # s a node that reported a stall waits for the coordinator's verdict


@dataclass(frozen=True)
class NodeReport:
    role: str
    steps: int
    wall_time: float
    overruns: int


class _Watch:
    """Shared between the zenoh callbacks, the watchdog thread and the stepping thread."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.abort: AbortError | None = None
        self.start: msg.Start | None = None
        self.alive: set[str] = set()
        self.progress = time.monotonic()
        self.deadline = float("inf")
        self.waiting_for = ""
        self.step = 0
        self.done = False
        self.start_wait = threading.Event()
        self.wake = threading.Event()  # a callback asks the watchdog to wake the stepping thread
        self.stall_sent = 0.0  # when this node reported a stall (0: not yet)
        self.stall: AbortError | None = None
        self.relayed = False  # the abort came from another node's Abort message
        self.finished: set[str] = set()  # roles whose Done arrived
        self.lost: dict[str, float] = {}  # role -> when its liveliness token went
        self.overruns = 0  # realtime steps that came late

    def fail(self, node: str, step: int, reason: str) -> None:
        with self.lock:
            if self.abort is None:
                self.abort = AbortError(node, step, reason)


#: CPUs to pin this node process to ("1", "0,2"; "" or "off": not pinned), set by the launcher
#: (`hybridlab.nodes.runtime.launcher`: the lab roles share one CPU by default). Applied once the node is
#: built, to every thread of the process (zenoh's, which do the stepping (`_Stepper`), included):
#: the roles load their equations on every CPU and step on one.
NODE_CPUS_ENV = "HYBRIDLAB_NODE_CPUS"


def _cpu_set(cpus: str) -> set[int] | None:
    """The CPUs of NODE_CPUS_ENV's value that this process may use (None: not pinned)."""
    if cpus.strip().lower() in ("", "off"):
        return None
    try:
        wanted = {int(c) for c in cpus.split(",")}
    except ValueError:
        raise ConfigError(f"{NODE_CPUS_ENV}={cpus!r} is not a list of CPU numbers") from None
    return wanted & os.sched_getaffinity(0) or os.sched_getaffinity(0)


def _pin_to(cpus: set[int] | None) -> None:
    """Pin every thread of this process (threads made later inherit it from theirs)."""
    if cpus is None:
        return
    for task in os.listdir("/proc/self/task"):
        with contextlib.suppress(ProcessLookupError, FileNotFoundError):  # a thread that just ended
            os.sched_setaffinity(int(task), cpus)


#: The scheduler slice [us] a node asks for ("" or "off": the kernel's default). Linux's EEVDF scheduler
#: (6.6 on; a slice of one's own from 6.12) runs a woken task first when its virtual deadline, its
#: vruntime plus its slice, is the earliest: a node that computes ~100 us per step and then sleeps gets
#: the CPU at once instead of waiting out the slice (~1.4 ms here) of whatever else runs there. It asks
#: for no more CPU than its fair share, needs no privilege, and is inherited by zenoh's threads (set
#: before zenoh.open). Where the kernel does not know it, the request is ignored.
NODE_SLICE_ENV = "HYBRIDLAB_NODE_SLICE_US"
DEFAULT_SLICE_US = 100
# struct sched_attr: size, policy, flags, nice, priority, runtime (the slice), deadline, period, util
_SCHED_ATTR = struct.Struct("IIQiIQQQII")
_SYS_SCHED_SETATTR = {"x86_64": 314, "aarch64": 274}


def request_slice(value: str) -> bool:
    """Ask for a scheduler slice of `value` us for this thread and the threads it starts; True if granted."""
    if value.strip().lower() in ("", "off"):
        return False
    try:
        slice_ns = int(float(value) * 1000)
    except ValueError:
        raise ConfigError(f"{NODE_SLICE_ENV}={value!r} is not a number of microseconds") from None
    number = _SYS_SCHED_SETATTR.get(os.uname().machine)
    if number is None or sys.platform != "linux" or os.sched_getscheduler(0) != os.SCHED_OTHER:
        return False
    attr = _SCHED_ATTR.pack(
        _SCHED_ATTR.size, os.SCHED_OTHER, 0, os.getpriority(os.PRIO_PROCESS, 0), 0, slice_ns, 0, 0, 0, 0
    )
    libc = ctypes.CDLL(None, use_errno=True)
    return bool(libc.syscall(number, 0, ctypes.create_string_buffer(attr, len(attr)), 0) == 0)


def log(role: str, text: str) -> None:
    print(f"[{role}] {text}", file=sys.stderr, flush=True)


def run_node(
    conf: zenoh.Config, config: RunConfig, node: StepNode | Callable[[], StepNode], role: str | None = None
) -> NodeReport:
    """Run `node` for the whole of `config` on a zenoh session opened with `conf`.

    `node` may be a function that builds it (with `role` named): the session is then opened and this
    role's liveliness token declared first, so that while the node loads or compiles its equations the
    others see it alive and starting, not absent.
    """
    role = node.role if isinstance(node, StepNode) else role
    if role is None:
        raise ConfigError("run_node: a node builder needs its role")
    run = config.run_id
    watch = _Watch()
    cpus = _cpu_set(os.environ.get(NODE_CPUS_ENV, ""))
    request_slice(os.environ.get(NODE_SLICE_ENV, str(DEFAULT_SLICE_US)))  # (zenoh's threads inherit it)
    with zenoh.open(conf) as session:
        token = session.liveliness().declare_token(keys.alive(run, role))
        if not isinstance(node, StepNode):
            try:
                node = node()
            except BaseException:
                token.undeclare()
                raise
        _pin_to(cpus)
        expected_peers = set(node.plan.roles) | {"coordinator"}
        wake_key = keys.signal(run, "watchdog", role, "command")
        stepper = _Stepper(config, node, watch, wake_key)
        # the inbox: its callback steps the node (kept referenced by the stepper until the session closes)
        stepper.inbox = session.declare_subscriber(
            keys.inputs_of(run, role), zenoh.handlers.Callback(stepper.on_sample, indirect=False)
        )

        def on_control(sample: zenoh.Sample) -> None:
            try:
                parsed = keys.parse(str(sample.key_expr))
                m = codec.decode(parsed.kind or "", sample.payload.to_bytes())
            except (CodecError, ConfigError) as e:
                log(role, f"ignored a bad control message on {sample.key_expr}: {e}")
                return
            if isinstance(m, msg.Start):
                if m.config_hash != config.hash():
                    watch.fail(
                        "coordinator", 0, f"config hash {m.config_hash} differs from {role}'s {config.hash()}"
                    )
                watch.start = m
                watch.start_wait.set()
            elif isinstance(m, msg.Done):
                watch.finished.add(m.role)
                return
            elif isinstance(m, msg.Abort) and m.reporter != role:
                if m.reason.startswith(STALL) and m.reporter != "coordinator":
                    return  # another node's stall report: the coordinator names the culprit
                watch.relayed = watch.abort is None
                watch.fail(m.node, m.step, m.reason)
                watch.start_wait.set()
            else:
                return
            watch.wake.set()

        def on_alive(sample: zenoh.Sample) -> None:
            other = str(sample.key_expr).rsplit("/", 1)[-1]
            if sample.kind == zenoh.SampleKind.PUT:
                watch.alive.add(other)
            elif other in watch.alive and other in expected_peers:
                watch.alive.discard(other)
                watch.lost[other] = time.monotonic()  # judged by the watchdog after LOST_GRACE

        ctl = session.declare_subscriber(keys.control_all(run), on_control)
        live = session.liveliness().declare_subscriber(keys.alive_all(run), on_alive, history=True)
        pubs = {
            s: declare_publisher(session, keys.signal(run, s.producer, s.consumer, s.kind))
            for s in node.outputs
        }
        state_pub = declare_publisher(session, keys.state(run, role))
        ctl_pub = {
            v: declare_publisher(session, keys.control(run, v, role)) for v in ("hello", "abort", "done")
        }

        stop = threading.Event()

        def watchdog() -> None:
            while not stop.wait(0.02):
                if watch.wake.is_set():  # (the callbacks leave waking the main thread to this one)
                    watch.wake.clear()
                    stepper.event.set()
                for other, when in list(watch.lost.items()):
                    if (
                        other not in watch.finished
                        and not watch.done
                        and time.monotonic() - when > LOST_GRACE
                    ):
                        when_ = "while starting " if watch.start is None else ""
                        watch.fail(other, watch.step, f"process lost {when_}(liveliness token gone)")
                        stepper.event.set()
                now = time.monotonic()
                if watch.abort is None and not watch.stall_sent and now - watch.progress > watch.deadline:
                    # Report the stall; the coordinator, which hears every report, names the node that
                    # everyone waits for but that waits for nobody (VERDICT_WAIT later, else this one).
                    watch.stall_sent = now
                    watch.stall = AbortError(
                        watch.waiting_for or role,
                        watch.step,
                        f"{STALL} no input from {watch.waiting_for or 'the coordinator'} "
                        f"within {watch.deadline:g} s",
                    )
                    ctl_pub["abort"].put(
                        codec.encode(
                            msg.Abort(
                                run,
                                watch.step,
                                config.t(watch.step),
                                role,
                                watch.stall.node,
                                watch.stall.reason,
                            )
                        )
                    )
                if watch.stall_sent and watch.abort is None and now - watch.stall_sent > VERDICT_WAIT:
                    assert watch.stall is not None
                    watch.fail(watch.stall.node, watch.stall.step, watch.stall.reason)
                    stepper.event.set()

        dog = threading.Thread(target=watchdog, name=f"{role}-watchdog", daemon=True)
        dog.start()
        try:
            report = _lockstep(session, config, node, watch, stepper, pubs, state_pub, ctl_pub)
        except AbortError as e:
            if not watch.relayed:  # this node noticed it: tell every other node and the coordinator
                with contextlib.suppress(zenoh.ZError):
                    ctl_pub["abort"].put(
                        codec.encode(msg.Abort(run, e.step, config.t(e.step), role, e.node, e.reason))
                    )
            raise
        finally:
            watch.done = True
            stop.set()
            dog.join(1.0)
            for obj in (token, live, ctl):
                obj.undeclare()
            stepper.close()  # a late sample steps nothing; the inbox goes with the session
    return report


BATCH_STEPS = 50  # steps of messages a node sends the recorder in one Batch


class _Log:
    """Every message a node sends, batched for the recorder (`keys.log`): one put per BATCH_STEPS steps
    instead of a second subscriber on every lockstep key. `add` is called by the stepping thread;
    `take` (under the stepper's lock) and `send` by the main thread, off the critical path."""

    def __init__(self, pub: Any, config: RunConfig, role: str) -> None:
        self.pub = pub  # on keys.log(run, role)
        self.config, self.role = config, role
        self.entries: list[tuple[str, bytes, int]] = []  # (key, payload, publish time)
        self.step = 0

    def add(self, key: str, data: bytes, step: int) -> None:
        """Remember a message just put (its MCAP publish time: now)."""
        self.entries.append((key, data, time.time_ns()))
        self.step = step

    def take(self) -> msg.Batch | None:
        """The messages remembered so far as one Batch (None if there are none), and forget them."""
        entries, self.entries = self.entries, []
        if not entries:
            return None
        c = self.config
        keys_, payloads, times = zip(*entries, strict=True)
        return msg.Batch(c.run_id, self.step, c.t(self.step), self.role, keys_, payloads, times)

    def send(self, batch: msg.Batch | None) -> None:
        if batch is not None:
            self.pub.put(codec.encode(batch))


_KEPT: set[int] = set()  # zenoh threads whose Python thread state is kept


def _keep_thread_state() -> None:
    """Keep the Python thread state of the zenoh thread that calls back (once per thread).

    zenoh-python takes the GIL for each call with PyGILState_Ensure and drops it with
    PyGILState_Release, which on a thread that Python did not start creates and destroys a thread
    state every time (and with it the frame stack): every step then starts cold. One extra Ensure,
    never released, keeps it (measured ~10-15% more steps/s).
    """
    ident = threading.get_ident()
    if ident not in _KEPT:
        _KEPT.add(ident)
        ctypes.pythonapi.PyGILState_Ensure()


class _Stepper:
    """The lockstep, driven by the inputs: the inbox's zenoh callback checks every sample and, once
    armed, computes and publishes every stage whose inputs are complete, in the thread that received
    the last of them (no hand-over to another thread, nothing polls). The main thread only waits on
    `event`: the run finished, failed, needs a flush to the recorder, or the watchdog woke it.

    The callback runs in zenoh's network thread (zenoh-python's Callback(indirect=False), marked
    unstable there; the default, indirect=True, hands every sample to a Python thread: ~25% slower).
    With ZENOH_RUNTIME = LOW_LATENCY_RUNTIME that thread also sends, after the callback returns. It
    puts only the lockstep's own messages (one in flight per edge) and states; the recorder's Batch,
    the bulk that a slow recorder could block (CongestionControl.BLOCK), is put by the main thread.
    With the roles on one CPU the rate is CPU-bound, so the hot path is kept short: per-input state by
    index, lookups done once (`_publishers`), the codec's struct path for signals (benchmarks/README.md,
    `bench_emulator.py`, has the rates)."""

    def __init__(self, config: RunConfig, node: StepNode, watch: _Watch, wake_key: str) -> None:
        run = config.run_id
        self.run, self.role, self.watch, self.wake_key = run, node.role, watch, wake_key
        self.lock = threading.Lock()
        self.event = threading.Event()
        # Per input stream, by its index in node.inputs (lists, not dicts keyed by Signal: a Signal's
        # hash is a Python call, and these are looked up several times per sample)
        self.signals = node.inputs
        self.by_key = {
            keys.signal(run, s.producer, s.consumer, s.kind): n for n, s in enumerate(self.signals)
        }
        self.pending: list[dict[int, np.ndarray]] = [{} for _ in self.signals]
        self.next_index: list[int] = [0 for _ in self.signals]
        self.schedule: Schedule | None = None
        self.needed: list[tuple[int, int]] = []
        self.error: BaseException | None = None
        self.finished = self.closed = self.flush_due = False
        self.inbox: Any = None

    def arm(self, schedule: Schedule) -> None:
        """Start stepping along `schedule` (it yields the inputs it needs next, gets their rows)."""
        with self.lock:
            self.schedule = schedule
            self._guard(self._first)

    def close(self) -> None:
        with self.lock:
            self.closed = True

    def on_sample(self, sample: zenoh.Sample) -> None:
        if threading.get_ident() not in _KEPT:
            _keep_thread_state()
        with self.lock:
            if self.closed:
                return
            if self.watch.abort is not None:
                self.event.set()
                return
            self._guard(self._take, sample)

    def _guard(self, action: Callable[..., None], *args: Any) -> None:
        """Run `action(*args)` (under the lock); any exception ends the stepping and goes to the main
        thread."""
        try:
            action(*args)
            if self.schedule is not None and not self.closed:
                self._advance()
        except BaseException as e:
            self.error, self.closed = e, True
            self.event.set()

    def _first(self) -> None:
        assert self.schedule is not None
        self.needed = next(self.schedule)

    def _take(self, sample: zenoh.Sample) -> None:
        """Check one input: its key, its bytes, its run, its step index (the next one of its stream)."""
        role, watch = self.role, self.watch
        key = str(sample.key_expr)
        n = self.by_key.get(key)
        if n is None:
            if key == self.wake_key:
                self.event.set()
                return
            raise AbortError(role, watch.step, f"unexpected message on {key}")
        sig = self.signals[n]
        try:
            m = codec.decode(sig.kind, sample.payload.to_bytes())
        except CodecError as e:
            raise AbortError(role, watch.step, f"bad message from {sig.producer}: {e}") from None
        if m.run_id != self.run:
            raise AbortError(role, watch.step, f"message of run {m.run_id!r} on run {self.run!r}")
        expected = self.next_index[n]
        if m.step != expected:
            what = "lost" if m.step > expected else "duplicated or reordered"
            raise AbortError(
                sig.producer, watch.step, f"{sig.kind} step {m.step} received, {expected} expected ({what})"
            )
        self.next_index[n] = expected + 1
        self.pending[n][expected] = m.values  # (an array: the codec makes it)
        watch.progress = time.monotonic()

    def _advance(self) -> None:
        """Feed the schedule for as long as the inputs it needs are all here."""
        assert self.schedule is not None
        pending, signals, monotonic = self.pending, self.signals, time.monotonic
        while True:
            needed = self.needed
            for n, i in needed:
                if i not in pending[n]:
                    self.watch.waiting_for = signals[n].producer
                    return
            rows = {signals[n]: pending[n].pop(i) for n, i in needed}
            self.watch.progress = monotonic()
            try:
                self.needed = self.schedule.send(rows)
            except StopIteration:
                self.finished = self.closed = True
                self.event.set()
                return

    def request_flush(self) -> None:
        self.flush_due = True
        self.event.set()


def _publishers(
    config: RunConfig,
    node: StepNode,
    pubs: dict[Signal, Any],
    state_pub: Any,
    outbox: _Log,
    request_flush: Callable[[], None],
    watch: _Watch,
) -> tuple[Callable[[int, int, Rows], None], Callable[[int], None], Callable[[int], None]]:
    """publish(k, i, rows): encode and put stage i's step-k messages; publish_state(k): the node's state
    every state_every steps, and a flush to the recorder every BATCH_STEPS. Both remember what they
    put in `outbox`; begin_step(k): the watchdog's step and deadline. (Everything per signal is looked
    up here once: they run on every step.) In a realtime run the first role's first stage waits for its
    step's wall-clock time before it puts."""
    run, role, t_of = config.run_id, node.role, config.t
    encode = codec.encode
    out = {
        s: (msg.KINDS[s.kind], s.joints, pubs[s].put, keys.signal(run, s.producer, s.consumer, s.kind))
        for s in node.outputs
    }
    state_key, every, steps = keys.state(run, role), config.state_every, config.steps

    def publish(k: int, i: int, rows: Rows) -> None:
        t = t_of(k)
        for s, v in rows.items():
            kind, joints, put, key = out[s]
            data = encode(kind(run, k, t, joints, v))
            put(data)
            outbox.add(key, data, k)

    clock = [0.0]  # when step 0 -> 1 started (perf_counter)
    if config.realtime and role == node.plan.stages[0].role:
        first, send = node.stages[0], publish

        def publish(k: int, i: int, rows: Rows) -> None:
            if k and i == first:  # step k - 1 -> k computed: wait for t_k in wall-clock time
                lag = clock[0] + k * config.dt - time.perf_counter()
                if lag > 0:
                    time.sleep(lag)
                else:
                    watch.overruns += 1
            send(k, i, rows)

    def begin_step(k: int) -> None:
        watch.step = k
        if k == 0:
            clock[0] = time.perf_counter()
        elif k == 2:  # the first exchanges are done: the step deadline from now on
            watch.deadline = config.step_deadline

    def publish_state(k: int) -> None:
        if k % every == 0:
            data = encode(msg.NodeState(run, k, t_of(k), role, node.state()))
            state_pub.put(data)
            outbox.add(state_key, data, k)
        if k % BATCH_STEPS == 0 or k == steps:
            request_flush()

    return publish, publish_state, begin_step


WAIT = 0.05  # s the main thread waits on the stepper between looks at an abort


def _lockstep(
    session: zenoh.Session,
    config: RunConfig,
    node: StepNode,
    watch: _Watch,
    stepper: _Stepper,
    pubs: dict[Signal, Any],
    state_pub: Any,
    ctl_pub: dict[str, Any],
) -> NodeReport:
    role, run = node.role, config.run_id
    # Handshake: Hello (repeated) until the coordinator's Start. A peer whose liveliness token is up is
    # alive, if still starting (loading or compiling its equations): it is waited for without a time
    # limit, since a dead one's token goes (the watchdog's "process lost"). Only a peer never seen at
    # all is given up on, startup_timeout after this node became ready.
    watch.deadline = float("inf")
    watch.waiting_for = "coordinator"
    absent_since = time.monotonic()

    def give_up_on(peer: str, what: str) -> None:
        nonlocal absent_since
        if watch.abort is not None:
            raise watch.abort
        if peer in watch.alive:
            absent_since = time.monotonic()
        elif time.monotonic() - absent_since > config.startup_timeout:
            raise AbortError(peer, 0, f"never joined the run within {config.startup_timeout:g} s ({what})")

    for s, pub in pubs.items():  # a put reaches only subscribers its publisher already knows
        while not is_matching(pub):
            give_up_on(s.consumer, f"no subscriber to {s.kind}")
            time.sleep(0.002)
    zid = str(session.info.zid())
    while watch.start is None:
        give_up_on("coordinator", "no Start")
        hello = msg.Hello(
            run_id=run,
            role=role,
            protocol_version=msg.PROTOCOL_VERSION,
            config_hash=config.hash(),
            pid=os.getpid(),
            zid=zid,
            peers=tuple(str(z) for z in session.info.peers_zid()),
            state_names=node.state_names,
        )
        ctl_pub["hello"].put(codec.encode(hello))
        watch.start_wait.wait(HELLO_PERIOD)  # (inputs that arrive meanwhile wait in the stepper)
    if watch.abort is not None:
        raise watch.abort
    # The first exchange may wait for the slowest node to see Start (it is repeated until every
    # role has sent its step-0 state): a longer deadline for it, the step deadline from then on.
    watch.deadline = max(FIRST_STEP_DEADLINE, config.step_deadline)
    watch.progress = time.monotonic()

    outbox = _Log(declare_publisher(session, keys.log(run, role)), config, role)
    publish, publish_state, begin_step = _publishers(
        config, node, pubs, state_pub, outbox, stepper.request_flush, watch
    )

    def flush() -> None:
        with stepper.lock:
            batch = outbox.take()
        outbox.send(batch)

    start = time.perf_counter()
    try:
        stepper.arm(lockstep(node, config.steps, publish, publish_state, begin_step))
        while True:
            stepper.event.wait(WAIT)
            stepper.event.clear()
            if stepper.flush_due:
                stepper.flush_due = False
                flush()
            if stepper.error is not None:
                raise stepper.error
            if watch.abort is not None:
                raise watch.abort
            if stepper.finished:
                break
    except AbortError:
        stepper.close()
        with contextlib.suppress(zenoh.ZError):  # the recorder keeps what was sent up to the fault
            flush()
        raise
    wall = time.perf_counter() - start
    flush()
    watch.done = True
    ctl_pub["done"].put(
        codec.encode(msg.Done(run, config.steps, config.t(config.steps), role, wall, watch.overruns))
    )
    return NodeReport(role, config.steps, wall, watch.overruns)
