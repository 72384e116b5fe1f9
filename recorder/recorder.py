"""The recorder: every message of one run, from zenoh to one MCAP file (layout: `recorder.mcap_writer`).

    record(conf, run_id, path, config_json=..., stop=..., startup_timeout=...) -> RecordStats
    hybridlab record --run-id ID --out FILE.mcap [--config config.json] [--connect ...] [--mode ...]

How it stays off the critical path and never silently loses a message:

- The subscriber on keys.everything(run_id) uses a bounded zenoh FIFO channel (QUEUE_CAPACITY samples),
  not a Python callback: zenoh's network thread only pushes the sample into the FIFO (no Python, no GIL,
  no disk). One writer thread (the caller's) takes samples out, decodes them with the codec and writes
  them. If the disk is too slow and the FIFO fills, zenoh blocks the push; with the BLOCK congestion
  control of every lockstep publisher (`interface.transport`) that throttles the publishers instead of
  dropping samples.
- Counting: `received` samples taken from zenoh = `written` valid messages + `rejected` ones, always.
  Loss upstream of the recorder is detected too: on every signal channel the step must advance by one
  and on every state channel by state_every (dt_out / dt); each missing step counts in `gaps`.
- Bad bytes on a run key (CodecError, or a key outside the namespace's layout) are counted, logged once
  per key (logger "hybridlab.recorder") and kept raw on the channel "/rejected/KEY" (no schema), so the
  recording shows exactly what arrived.

The recorder declares the liveliness token keys.alive(run_id, "recorder") after its subscriber, so a
coordinator that sees the token knows the recorder is subscribed. It stops, finishing the file
cleanly, when every role listed in the run's Start message (or, before a Start arrives, in the
configuration's plan) has sent Done, on the first Abort (then
with a metadata record "abort": node, step, t, reason, reporter), when `stop` is set, or after
`startup_timeout` seconds without any message (RunError if nothing at all was received).
"""

from __future__ import annotations

import json
import logging
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import zenoh

from hybridlab.config.fmu_mapping import fmu_metadata
from hybridlab.config.plan import plan_of
from hybridlab.config.run import RunConfig
from hybridlab.errors import CodecError, ConfigError, RunError
from hybridlab.interface import codec, keys
from hybridlab.interface import messages as msg
from hybridlab.recorder.mcap_writer import CHUNK_SIZE, RunWriter, log_time_of

ROLE = "recorder"
#: samples the zenoh FIFO holds before it blocks the network thread (and so throttles BLOCK publishers)
QUEUE_CAPACITY = 65_536
POLL = 0.002  # s between looks at an empty FIFO
BATCH = 1_024  # samples taken at most between looks at stop/timeouts
LINGER = 0.1  # s of quiet after the run's end (all Done, or Abort) before the file is closed
MAX_LINGER = 1.0  # s at most after the run's end
log = logging.getLogger("hybridlab.recorder")


@dataclass
class RecordStats:
    """What one recording got. received == written + rejected; gaps counts missing steps."""

    path: Path
    run_id: str
    reason: str = ""  # "done", "abort", "stopped" or "timeout"
    received: int = 0
    written: int = 0
    rejected: int = 0
    ignored: int = 0  # zenoh DELETE samples (no payload): not messages, not recorded
    gaps: int = 0
    disorder: int = 0  # steps repeated or going back on a signal or state channel
    channels: dict[str, int] = field(default_factory=dict)
    roles: tuple[str, ...] = ()
    done: tuple[str, ...] = ()
    abort: msg.Abort | None = None
    config_hash: str = ""
    warnings: list[str] = field(default_factory=list)
    seconds: float = 0.0
    bytes: int = 0

    def line(self) -> str:
        """One line for the command line."""
        extra = (
            f", abort: {self.abort.node} at step {self.abort.step}: {self.abort.reason}" if self.abort else ""
        )
        return (
            f"recorded {self.written} messages on {len(self.channels)} channels of run {self.run_id} to "
            f"{self.path} ({self.bytes / 1024:.0f} KiB, {self.seconds:.2f} s; received {self.received}, "
            f"rejected {self.rejected}, gaps {self.gaps}; ended: {self.reason}{extra})"
        )


def parse_config_json(config_json: str | None, run_id: str) -> tuple[str, int | None, tuple[str, ...]]:
    """(config hash, state_every, roles) of a run configuration JSON; ("", None, ()) without one.

    ConfigError if it is not a valid RunConfig or names another run.
    """
    if config_json is None:
        return "", None, ()
    try:
        data = json.loads(config_json)
    except json.JSONDecodeError as e:
        raise ConfigError(f"run configuration is not valid JSON ({e.msg} at line {e.lineno})") from None
    config = RunConfig.from_dict(data)
    if config.run_id != run_id:
        raise ConfigError(f"run configuration is of run {config.run_id!r}, not {run_id!r}")
    return config.hash(), config.state_every, tuple(plan_of(config.system).roles)


class _Tracker:
    """Per-channel step checks and the run's control state (Start roles, Done, Abort)."""

    def __init__(self, stats: RecordStats, state_every: int | None, roles: tuple[str, ...]) -> None:
        self.stats = stats
        self.state_every = state_every
        self.next: dict[str, int] = {}
        # the roles whose Done ends the run: the Start message's, or the configuration's until then
        # (a recorder that joined after Start still ends with the run)
        self.roles: set[str] | None = set(roles) if roles else None
        self.done: set[str] = set()

    def see(self, key: str, m: msg.Message) -> None:
        if isinstance(m, msg.Command | msg.Achieved | msg.MeasuredForce | msg.NodeState):
            step = m.step
            expected = self.next.get(key, 0)
            if step > expected:
                every = self.state_every if isinstance(m, msg.NodeState) else 1
                if every:
                    self.stats.gaps += (step - expected) // every
            elif step < expected:
                self.stats.disorder += 1
            if isinstance(m, msg.NodeState):
                self.next[key] = max(expected, step + (self.state_every or 1))
            else:
                self.next[key] = max(expected, step + 1)
        elif isinstance(m, msg.Start):
            self.roles = set(m.roles)
            self.stats.roles = m.roles
            if self.stats.config_hash and m.config_hash != self.stats.config_hash:
                warning = (
                    f"Start carries config hash {m.config_hash}, "
                    f"the recorded config has {self.stats.config_hash}"
                )
                if warning not in self.stats.warnings:
                    self.stats.warnings.append(warning)
                    log.warning(warning)
        elif isinstance(m, msg.Done):
            self.done.add(m.role)
        elif isinstance(m, msg.Abort) and self.stats.abort is None:
            self.stats.abort = m

    @property
    def ended(self) -> str:
        if self.stats.abort is not None:
            return "abort"
        if self.roles is not None and self.roles <= self.done:
            return "done"
        return ""


def record(
    conf: zenoh.Config,
    run_id: str,
    path: Path,
    *,
    config_json: str | None = None,
    stop: threading.Event | None = None,
    startup_timeout: float = 60.0,
    ready: threading.Event | None = None,
    chunk_size: int = CHUNK_SIZE,
    all_keys: bool = False,
) -> RecordStats:
    """Record every message of run `run_id` into the MCAP file `path` until the run ends.

    `conf` is the zenoh configuration of the recorder's session (peer or client). `config_json` (the
    run's config.json) is stored as metadata and attachment; replay needs it. `stop` ends the recording
    early; `ready` is set once the subscriber and liveliness token are declared. Returns the counts;
    the file is finished (with summary) in every case. ConfigError for a bad run id or configuration,
    RunError if zenoh or the file fails, or if nothing was received within `startup_timeout` seconds.
    """
    keys.validate_name("run id", run_id)
    if not (startup_timeout > 0):
        raise ConfigError(f"startup timeout {startup_timeout!r} must be a positive number of seconds")
    config_hash, state_every, roles = parse_config_json(config_json, run_id)
    path = Path(path)
    stats = RecordStats(path=path, run_id=run_id, config_hash=config_hash)
    tracker = _Tracker(stats, state_every, roles)
    writer = RunWriter(path, chunk_size=chunk_size)
    started = time.monotonic()
    try:
        writer.add_run_metadata(run_id, config_json, config_hash)
        for name, data in fmu_metadata(config_json).items():  # each FMU's name, guid, version
            writer.add_metadata(name, data)
        try:
            session = zenoh.open(conf)
        except zenoh.ZError as e:
            raise RunError(f"recorder cannot open a zenoh session: {e}") from None
        with session:
            # The nodes batch their signals and states on log/ROLE for the recorder (off the critical
            # path); control messages come as sent. all_keys: every key as sent (a replay, a foreign
            # publisher), at the cost of being a second subscriber of every lockstep message.
            exprs = (
                [keys.everything(run_id)] if all_keys else [keys.log_all(run_id), keys.control_all(run_id)]
            )
            subs = [session.declare_subscriber(e, zenoh.handlers.FifoChannel(QUEUE_CAPACITY)) for e in exprs]
            token = session.liveliness().declare_token(keys.alive(run_id, ROLE))
            if ready is not None:
                ready.set()
            try:
                _drain(subs, writer, stats, tracker, stop, startup_timeout, run_id)
            finally:
                token.undeclare()
                for sub in subs:
                    sub.undeclare()
        if stats.abort is not None:
            a = stats.abort
            writer.add_metadata(
                "abort",
                {
                    "node": a.node,
                    "step": str(a.step),
                    "t": repr(a.t),
                    "reason": a.reason,
                    "reporter": a.reporter,
                },
            )
        stats.done = tuple(sorted(tracker.done))
        stats.written, stats.rejected = writer.written, writer.rejected
        stats.channels = dict(writer.counts)
        writer.add_metadata(
            "end",
            {
                "reason": stats.reason,
                "received": str(stats.received),
                "written": str(stats.written),
                "rejected": str(stats.rejected),
                "gaps": str(stats.gaps),
                "disorder": str(stats.disorder),
                "roles": ",".join(stats.roles),
                "done": ",".join(stats.done),
            },
        )
    finally:
        writer.finish()
    stats.seconds = time.monotonic() - started
    try:
        stats.bytes = path.stat().st_size
    except OSError:
        stats.bytes = 0
    if stats.received == 0 and stats.reason == "timeout":
        raise RunError(
            f"no message of run {run_id} within {startup_timeout:g} s (an empty recording is in {path})"
        )
    return stats


def _drain(
    subs: list[zenoh.Subscriber],
    writer: RunWriter,
    stats: RecordStats,
    tracker: _Tracker,
    stop: threading.Event | None,
    idle_timeout: float,
    run_id: str,
) -> None:
    """The writer loop: take samples from the FIFO, decode, write, until the run ends."""
    kinds: dict[str, str] = {}  # key -> message kind (keys.parse of every key once)
    warned: set[str] = set()
    last = time.monotonic()
    ended_at: float | None = None
    while True:
        got = 0
        for sub in subs:
            n = 0
            while n < BATCH:
                sample = sub.try_recv()
                if sample is None:
                    break
                n += 1
                _take(sample, writer, stats, tracker, kinds, warned, run_id)
            got += n
        now = time.monotonic()
        if got:
            last = now
        if ended_at is None and tracker.ended:
            ended_at = now
        if ended_at is not None and (now - last >= LINGER or now - ended_at >= MAX_LINGER):
            stats.reason = tracker.ended
            return
        if stop is not None and stop.is_set():
            stats.reason = tracker.ended or "stopped"
            return
        if now - last > idle_timeout:
            stats.reason = "timeout"
            return
        if not got:
            time.sleep(POLL)


def _take(
    sample: zenoh.Sample,
    writer: RunWriter,
    stats: RecordStats,
    tracker: _Tracker,
    kinds: dict[str, str],
    warned: set[str],
    run_id: str,
) -> None:
    if sample.kind != zenoh.SampleKind.PUT:
        stats.ignored += 1
        return
    now = time.time_ns()
    key = str(sample.key_expr)
    data = sample.payload.to_bytes()
    if "/log/" in key:  # a node's Batch: every message in it as if it had come on its own key
        try:
            batch = codec.decode("batch", data)
            if batch.run_id != run_id or keys.parse(key).kind != "batch":
                raise CodecError(f"batch of run {batch.run_id!r} on {key!r}")
        except (CodecError, ConfigError) as e:
            stats.received += 1
            _reject(writer, warned, key, data, now, "batch", e)
            return
        assert isinstance(batch, msg.Batch)
        for k, d, sent in zip(batch.keys, batch.payloads, batch.publish_times, strict=True):
            _take_bytes(k, d, now, sent, writer, stats, tracker, kinds, warned, run_id)
        return
    # a message that came as sent carries no send time: the recorder's wall clock stands for it
    _take_bytes(key, data, now, now, writer, stats, tracker, kinds, warned, run_id)


def _take_bytes(
    key: str,
    data: bytes,
    now: int,
    sent: int,
    writer: RunWriter,
    stats: RecordStats,
    tracker: _Tracker,
    kinds: dict[str, str],
    warned: set[str],
    run_id: str,
) -> None:
    stats.received += 1
    try:
        kind = kinds.get(key)
        if kind is None:
            parsed = keys.parse(key)
            if parsed.kind is None:
                raise ConfigError(f"key {key!r} carries no message")
            kind = kinds[key] = parsed.kind
        m = codec.decode(kind, data)
        if m.run_id != run_id:
            raise CodecError(f"message of run {m.run_id!r} on a key of run {run_id!r}")
    except (CodecError, ConfigError) as e:
        _reject(writer, warned, key, data, now, "message", e)
        return
    writer.write(key, kind, data, log_time_of(m.t), sent, m.step)  # log time: simulation time
    tracker.see(key, m)


def _reject(
    writer: RunWriter, warned: set[str], key: str, data: bytes, now: int, what: str, error: Exception
) -> None:
    """Keep bad bytes raw on /rejected/KEY and log it once per key."""
    writer.reject(key, data, now)
    if key not in warned:
        warned.add(key)
        log.warning("rejected a bad %s on %s (kept raw on /rejected/%s): %s", what, key, key, error)
