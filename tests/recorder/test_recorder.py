"""The MCAP recorder, its reader/salvage and replay, on real runs over zenoh on loopback.

Topology of these tests: a zenoh router process; the run's processes are its clients
(`launch(..., connect=[router], recorder=...)`) and so is the recorder (a thread calling `record`, or a
`hybridlab record` process for the SIGKILL test). Every wait is bounded; processes are ended by their
process group id.
"""

from __future__ import annotations

import json
import os
import queue
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import zenoh
from mcap.reader import make_reader

from hybridlab.analysis.summary import summarise
from hybridlab.cli import main
from hybridlab.cli.summary_text import summary_text
from hybridlab.config.plan import plan_of
from hybridlab.config.run import RunConfig
from hybridlab.errors import ConfigError, RunError
from hybridlab.interface import codec, keys
from hybridlab.interface import messages as m
from hybridlab.interface.schema import schema
from hybridlab.interface.transport import declare_publisher, free_tcp_endpoint, wait_matching, zenoh_config
from hybridlab.nodes.runtime.launcher import LaunchResult, launch
from hybridlab.recorder.process import command as recorder_command
from hybridlab.recorder.reader import read_run, recover
from hybridlab.recorder.recorder import RecordStats, record
from hybridlab.recorder.replay import publish, step_signals, substitute, trajectory_from_recording


class _Recorder:
    """`record` in a thread; `.stats` once it returns."""

    def __init__(
        self, conf: zenoh.Config, run_id: str, path: Path, config_json: str | None, all_keys: bool = False
    ) -> None:
        self.ready, self.stop = threading.Event(), threading.Event()
        self.stats: RecordStats | None = None
        self.error: BaseException | None = None

        def target() -> None:
            try:
                self.stats = record(
                    conf,
                    run_id,
                    path,
                    config_json=config_json,
                    stop=self.stop,
                    startup_timeout=30.0,
                    ready=self.ready,
                    all_keys=all_keys,
                )
            except BaseException as e:
                self.error = e

        self.thread = threading.Thread(target=target, daemon=True)
        self.thread.start()
        assert self.ready.wait(10), "the recorder never subscribed"

    def join(self, timeout: float = 15.0) -> RecordStats:
        self.thread.join(timeout)
        if self.thread.is_alive():
            self.stop.set()
            self.thread.join(5)
            pytest.fail("the recorder did not end by itself")
        if self.error is not None:
            raise self.error
        assert self.stats is not None
        return self.stats


@dataclass
class Live:
    config: RunConfig
    result: LaunchResult
    stats: RecordStats
    path: Path


@pytest.fixture(scope="module")
def live(router: str, tmp_path_factory: pytest.TempPathFactory) -> Live:
    """A real HS1 run (0.2 s, 200 steps) with the recorder attached through the router."""
    tmp = tmp_path_factory.mktemp("live")
    config = RunConfig(run_id=f"rec-{os.getpid()}", system="HS1", duration=0.2, dt_out=0.01)
    path = tmp / "run.mcap"
    rec = _Recorder(zenoh_config(mode="client", connect=[router]), config.run_id, path, config.to_json())
    try:
        result = launch(config, tmp, connect=[router], recorder=recorder_command)
    finally:
        stats = rec.join()
    return Live(config, result, stats, path)


def _expected_counts(config: RunConfig) -> dict[str, int]:
    plan, run = plan_of(config.system), config.run_id
    counts = {keys.signal(run, s.producer, s.consumer, s.kind): config.steps + 1 for s in plan.signals}
    for role in plan.roles:
        counts[keys.state(run, role)] = config.steps // config.state_every + 1
        counts[keys.control(run, "done", role)] = 1
    return counts


def test_the_recording_has_every_channel_schema_count_and_step_sequence(live: Live) -> None:
    config, run = live.config, live.config.run_id
    assert live.stats.reason == "done"
    assert live.stats.received == live.stats.written and live.stats.rejected == 0 and live.stats.gaps == 0
    expected = _expected_counts(config)
    roles = plan_of(config.system).roles
    with open(live.path, "rb") as f:
        reader = make_reader(f)
        summary_ = reader.get_summary()
        assert summary_ is not None and summary_.statistics is not None
        channels = {c.topic: c for c in summary_.channels.values()}
        counts = {
            summary_.channels[cid].topic: n for cid, n in summary_.statistics.channel_message_counts.items()
        }
        kinds_seen = set()
        for topic, channel in channels.items():
            kind = keys.parse(topic).kind
            assert kind is not None
            kinds_seen.add(kind)
            sch = summary_.schemas[channel.schema_id]
            assert (sch.name, sch.data) == schema(kind)
            assert sch.encoding == "protobuf" and channel.message_encoding == "protobuf"
            assert channel.metadata == {"kind": kind}
        # one schema per kind
        assert len(summary_.schemas) == len(kinds_seen)
        assert set(channels) == set(expected) | {
            keys.control(run, "start"),
            *(keys.control(run, "hello", r) for r in roles),
        }
        for topic, n in expected.items():
            assert counts[topic] == n, topic
        sequences: dict[str, list[int]] = {}
        for _, channel, message in reader.iter_messages(log_time_order=False):
            sequences.setdefault(channel.topic, []).append(message.sequence)
            kind = keys.parse(channel.topic).kind
            decoded = codec.decode(kind or "", message.data)
            assert message.sequence == decoded.step
            # log time: the simulation time t_k, so each step plays at its own time; publish time: the
            # wall clock when the node sent it (after 2020)
            assert message.log_time == round(decoded.t * 1e9), channel.topic
            assert message.publish_time > 1_577_836_800 * 10**9, channel.topic
        for s in plan_of(config.system).signals:
            assert sequences[keys.signal(run, s.producer, s.consumer, s.kind)] == list(
                range(config.steps + 1)
            )
        for r in roles:
            assert sequences[keys.state(run, r)] == list(range(0, config.steps + 1, config.state_every))
        meta = {md.name: md.metadata for md in reader.iter_metadata()}
        attachments = {a.name: a.data for a in reader.iter_attachments()}
    assert RunConfig.from_dict(json.loads(meta["run"]["config_json"])) == config
    assert meta["run"]["config_hash"] == config.hash() and meta["run"]["run_id"] == run
    assert {"hybridlab", "zenoh", "numpy", "python"} <= set(meta["run"])
    assert attachments["config.json"] == config.to_json().encode()
    assert meta["end"]["reason"] == "done" and "abort" not in meta


def test_replay_reproduces_the_live_run_and_its_error_norms_exactly(
    live: Live, capsys: pytest.CaptureFixture[str]
) -> None:
    rec = read_run(live.path)
    assert not rec.recovered and rec.config() == live.config
    traj = trajectory_from_recording(rec)
    ref = live.result.trajectory
    assert np.array_equal(traj.t, ref.t)
    assert set(traj.states) == set(ref.states)
    for role, states in ref.states.items():
        assert states.tobytes() == traj.states[role].tobytes(), role
    assert main(["replay", str(live.path)]) == 0
    out = capsys.readouterr().out
    # the live summary takes J1-J3 and TI from the launcher's own recording (as `hybridlab run` does),
    # the replay from the other recorder's file: the same messages, so the same digits
    signals = step_signals(read_run(live.result.run_dir / "run.mcap"))
    assert set(signals) == {"base"} and signals["base"][0].shape == (live.config.steps + 1, 3)
    live_summary = summary_of(live.config, ref, signals)
    timeless = [ln for ln in live_summary.splitlines() if not ln.startswith(("wall", "real"))]
    assert len(timeless) > 5
    for line in timeless:  # steps, the difference to the monolithic run, every norm and criterion
        assert line in out.splitlines(), line
    table = _criteria_table(live_summary)
    assert [row.split()[0] for row in table[1:]] == ["base.x", "base.y", "base.delta"]
    for row in table[1:]:  # J1..J5 and TI, each a number: every channel of HS1 moves
        values = [float(v) for v in row.split()[2:]]
        assert len(values) == 6 and all(np.isfinite(values)), row
        assert 0 < values[0] < 50, row  # J1: the PI actuator lags by milliseconds
    assert "n/a" in _criteria_table(summary_of(live.config, ref, {}))[1]  # no per-step signals: no J1-J3, TI


def _criteria_table(text: str) -> list[str]:
    """The header and the channel rows of a summary's criteria table."""
    lines = text.splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.startswith("criteria"))
    end = next(i for i in range(start + 1, len(lines)) if lines[i].startswith(" "))
    return lines[start:end]


def test_the_view_shows_the_summarys_tracking_criteria(live: Live, tmp_path: Path) -> None:
    from rerun.chunk import RrdReader

    from hybridlab.view.rerun_view import save_rrd

    save_rrd(live.path, tmp_path / "view.rrd")
    text = ""
    for chunk in RrdReader(tmp_path / "view.rrd").stream():
        if chunk.is_static and chunk.entity_path == "/criteria":
            text = chunk.to_record_batch().column("TextDocument:text").to_pylist()[-1][0]
    assert text, "the view has no criteria document"
    rows = [ln.split("|") for ln in text.splitlines() if ln.startswith("| base")]
    shown = {cells[1].split()[1]: [c.strip() for c in cells[2:6]] for cells in rows}  # channel -> values
    table = _criteria_table(summary_of(live.config, trajectory_from_recording(read_run(live.path))))
    assert len(shown) == 3 and len(table) == 4
    for row in table[1:]:  # J1, J2, J3 and TI, the same digits
        name, cells = row.split()[0], row.split()[2:]
        assert shown[name.split(".")[1]] == [*cells[:3], cells[5]], row


def test_hybridlab_run_and_replay_print_the_same_summary(
    router: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["run", "--system", "HS1", "--duration", "0.1", "--out", str(tmp_path), "--connect", router]
    assert main(argv) == 0
    live = capsys.readouterr().out.splitlines()
    (mcap,) = tmp_path.glob("*/run.mcap")
    assert main(["replay", str(mcap)]) == 0
    replayed = capsys.readouterr().out.splitlines()
    start = next(i for i, ln in enumerate(live) if ln.startswith("steps"))
    end = next(i for i, ln in enumerate(live) if ln.startswith("saved"))
    timeless = [ln for ln in live[start:end] if not ln.startswith(("wall", "real"))]
    # the replay's own lines about the file (its lockstep digest) start with "recording:"
    assert timeless == [ln for ln in replayed[1:] if not ln.startswith(("wall", "real", "recording:"))]
    table = _criteria_table("\n".join(timeless))
    assert len(table) == 4 and not any("n/a" in row for row in table)


@pytest.mark.parametrize("role", ["computational", "actuator", "physical"])
def test_substitute_reproduces_every_role_bit_for_bit(live: Live, role: str) -> None:
    report = substitute(read_run(live.path), role)
    assert report.matches, report.line()
    assert report.outputs == len(plan_of("HS1").outputs(role)) * (live.config.steps + 1)
    assert report.states == live.config.steps // live.config.state_every + 1


def test_substitute_notices_a_changed_input_and_the_cli_reports_a_match(
    live: Live, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["replay", str(live.path), "--substitute", "computational"]) == 0
    assert "all match bit for bit" in capsys.readouterr().out
    rec = read_run(live.path)
    key = keys.signal(live.config.run_id, "physical", "computational", "measured_force")
    msgs = rec.messages[key]
    k = 50
    old = msgs[k].message
    assert isinstance(old, m.MeasuredForce)
    changed = m.MeasuredForce(old.run_id, old.step, old.t, old.joints, old.values * (1 + 1e-12))
    msgs[k] = type(msgs[k])(**{**msgs[k].__dict__, "message": changed})
    report = substitute(rec, "computational")
    assert not report.matches and report.mismatches[0].step > k - 2


def test_a_replay_published_on_zenoh_is_recorded_again_byte_for_byte(live: Live, tmp_path: Path) -> None:
    rec = read_run(live.path)
    endpoint = free_tcp_endpoint()
    again = _Recorder(
        zenoh_config(mode="peer", listen=[endpoint]), live.config.run_id, tmp_path / "again.mcap", None, True
    )
    st = publish(rec, zenoh_config(mode="peer", connect=[endpoint]), wait=10)
    stats = again.join()
    assert st.matched and st.messages == rec.count
    assert stats.reason == "done" and stats.gaps == 0
    rec2 = read_run(tmp_path / "again.mcap")
    assert set(rec2.messages) == set(rec.messages)
    for topic, msgs in rec.messages.items():
        assert [x.data for x in rec2.messages[topic]] == [x.data for x in msgs], topic
        assert [x.sequence for x in rec2.messages[topic]] == [x.sequence for x in msgs], topic


def test_replay_publish_paced_by_the_cli(live: Live, tmp_path: Path) -> None:
    endpoint = free_tcp_endpoint()
    again = _Recorder(
        zenoh_config(mode="peer", listen=[endpoint]),
        live.config.run_id,
        tmp_path / "paced.mcap",
        live.config.to_json(),
        True,
    )
    started = time.monotonic()
    cmd = [sys.executable, "-m", "hybridlab.cli", "replay", str(live.path), "--publish", "--speed", "1"]
    proc = subprocess.run(
        [*cmd, "--connect", endpoint],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 0, proc.stderr
    stats = again.join()
    assert time.monotonic() - started >= live.config.duration
    assert stats.reason == "done"
    counts = {t: len(v) for t, v in read_run(tmp_path / "paced.mcap").messages.items()}
    assert counts == {t: len(v) for t, v in read_run(live.path).messages.items()}


def _wait_until_recording(proc: subprocess.Popen[str], timeout: float = 30.0) -> None:
    """Wait (bounded) for a `hybridlab record` process's "recording run" line on stderr."""
    lines: queue.Queue[str] = queue.Queue()

    def read_stderr() -> None:
        for ln in proc.stderr or []:
            lines.put(ln)

    threading.Thread(target=read_stderr, daemon=True).start()
    deadline = time.monotonic() + timeout
    while True:
        try:
            line = lines.get(timeout=max(0.01, deadline - time.monotonic()))
        except queue.Empty:
            pytest.fail(f"the recorder did not start within {timeout:g} s")
        if line.startswith("recording run"):
            return


def test_a_recorder_killed_mid_run_is_recovered(router: str, tmp_path: Path) -> None:
    config = RunConfig(run_id=f"kill-rec-{os.getpid()}", system="HS1", duration=2.0, dt_out=0.01)
    cfg_path = tmp_path / "config.json"
    config.save(cfg_path)
    path = tmp_path / "killed.mcap"
    cmd = [sys.executable, "-m", "hybridlab.cli", "record", "--run-id", config.run_id, "--out", str(path)]
    cmd += ["--config", str(cfg_path), "--mode", "client", "--connect", router]
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True
    )
    killed_at: list[int] = []

    def kill_half_way(step: int, t: float) -> None:
        if not killed_at and step >= config.steps // 2:
            os.killpg(proc.pid, signal.SIGKILL)
            killed_at.append(step)

    try:
        _wait_until_recording(proc)
        res = launch(config, tmp_path, connect=[router], progress=kill_half_way, recorder=recorder_command)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(10)
    assert killed_at, "the run ended before the recorder was killed"
    assert proc.returncode == -signal.SIGKILL
    assert set(res.exit_codes.values()) == {0}  # the run never noticed

    rec = read_run(path)
    assert rec.recovered and rec.count > 0 and rec.dropped_bytes >= 0
    run = config.run_id
    command = [x.step for x in rec.on(keys.signal(run, "computational", "actuator", "command"))]
    assert command == list(range(len(command))) and len(command) > 0
    # loses only what was not yet in a finished chunk: ~290 messages (~90 steps) plus any backlog
    assert len(command) >= killed_at[0] - 300, (len(command), killed_at)
    for s in plan_of("HS1").signals:  # every salvaged signal channel: steps 0..n, no gap
        steps = [x.step for x in rec.on(keys.signal(run, s.producer, s.consumer, s.kind))]
        assert steps == list(range(len(steps)))
    assert rec.config() == config  # metadata and attachment come first: they survive

    fixed = tmp_path / "fixed.mcap"
    assert main(["recover", str(path), "--out", str(fixed)]) == 0
    again = read_run(fixed)
    assert not again.recovered
    assert [x.data for x in again.order] == [x.data for x in rec.order]
    assert again.metadata["run"] == rec.metadata["run"] and again.attachments == rec.attachments
    st = recover(fixed)
    assert st.was_complete and st.messages == rec.count


def test_sigterm_ends_a_recorder_process_with_a_complete_file(tmp_path: Path) -> None:
    path = tmp_path / "term.mcap"
    cmd = [sys.executable, "-m", "hybridlab.cli", "record", "--run-id", "never-started", "--out", str(path)]
    proc = subprocess.Popen(
        [*cmd, "--listen", free_tcp_endpoint()],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        _wait_until_recording(proc)
        os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(15)
        out = proc.stdout.read() if proc.stdout else ""
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(5)
    assert proc.returncode == 0 and "ended: stopped" in out
    rec = read_run(path)
    assert not rec.recovered and rec.count == 0 and rec.metadata["end"]["reason"] == "stopped"


def _publisher_session(endpoint: str) -> zenoh.Session:
    return zenoh.open(zenoh_config(mode="peer", connect=[endpoint]))


def test_abort_bad_bytes_and_gaps_are_recorded(tmp_path: Path) -> None:
    run, endpoint = "synthetic-abort", free_tcp_endpoint()
    rec = _Recorder(zenoh_config(mode="peer", listen=[endpoint]), run, tmp_path / "a.mcap", None, True)
    with _publisher_session(endpoint) as s:
        start = declare_publisher(s, keys.control(run, "start"))
        cmd = declare_publisher(s, keys.signal(run, "computational", "actuator", "command"))
        abort = declare_publisher(s, keys.control(run, "abort", "coordinator"))
        assert wait_matching(cmd, 5)
        start.put(codec.encode(m.Start(run, "0123456789abcdef", ("computational", "actuator"))))
        for k in (0, 1, 2, 5):  # steps 3 and 4 lost
            cmd.put(codec.encode(m.Command(run, k, k * 1e-3, ("base",), np.full((1, 6), float(k)))))
        cmd.put(b"\xff\x00 not protobuf")
        abort.put(codec.encode(m.Abort(run, 5, 5e-3, "coordinator", "actuator", "process lost")))
        stats = rec.join()
    assert stats.reason == "abort" and stats.gaps == 2 and stats.rejected == 1
    assert stats.received == stats.written + stats.rejected == 7
    r = read_run(tmp_path / "a.mcap")
    assert r.metadata["abort"] == {
        "node": "actuator",
        "step": "5",
        "t": repr(5e-3),
        "reason": "process lost",
        "reporter": "coordinator",
    }
    (bad,) = r.rejected()
    assert bad.data == b"\xff\x00 not protobuf"
    assert bad.topic == "/rejected/" + keys.signal(run, "computational", "actuator", "command")


def test_a_recorder_without_messages_times_out_and_stop_ends_it(tmp_path: Path) -> None:
    conf = zenoh_config(mode="peer", listen=[free_tcp_endpoint()])
    with pytest.raises(RunError, match="no message of run quiet"):
        record(conf, "quiet", tmp_path / "q.mcap", startup_timeout=0.3)
    empty = read_run(tmp_path / "q.mcap")  # complete and valid, without a message
    assert not empty.recovered and empty.count == 0 and empty.metadata["end"]["reason"] == "timeout"
    ev = threading.Event()
    stop = threading.Timer(0.2, ev.set)
    stop.start()
    stats = record(zenoh_config(mode="peer"), "quiet", tmp_path / "s.mcap", stop=ev, startup_timeout=30)
    assert stats.reason == "stopped" and stats.received == 0
    with pytest.raises(ConfigError, match="not valid JSON"):
        record(conf, "quiet", tmp_path / "x.mcap", config_json="{", startup_timeout=1)


def test_a_file_that_is_not_mcap_or_truncated_is_a_one_line_error(
    live: Live, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    text = tmp_path / "notes.mcap"
    text.write_text("certainly not an MCAP file\n")
    torn = tmp_path / "torn.mcap"
    torn.write_bytes(live.path.read_bytes()[:2000])  # header and metadata, no complete chunk
    for path, what in ((text, "not an MCAP file"), (torn, "truncated")):
        for command in (
            ["replay", str(path)],
            ["recover", str(path)],
            ["replay", str(path), "--substitute", "physical"],
        ):
            assert main(command) == 2
            err = capsys.readouterr().err
            assert err.count("\n") == 1 and str(path) in err and what in err, err
    proc = subprocess.run(
        [sys.executable, "-m", "hybridlab.cli", "replay", str(torn)],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 2 and "Traceback" not in proc.stderr and proc.stderr.count("\n") == 1


def test_a_slow_disk_loses_nothing(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A 16-sample FIFO and a write that takes >= 0.1 ms: the FIFO blocks zenoh's network thread, and
    BLOCK congestion control holds the publisher back (once the socket buffers are full) instead of
    dropping anything."""
    import hybridlab.recorder.recorder as recorder_module
    from hybridlab.recorder.mcap_writer import RunWriter

    monkeypatch.setattr(recorder_module, "QUEUE_CAPACITY", 16)
    slow_write = RunWriter.write

    def write(self: RunWriter, *args: object) -> None:
        time.sleep(1e-4)  # a disk that takes 0.1 ms a message
        slow_write(self, *args)

    monkeypatch.setattr(RunWriter, "write", write)
    run, endpoint, n = "synthetic-slow", free_tcp_endpoint(), 4_000
    rec = _Recorder(zenoh_config(mode="peer", listen=[endpoint]), run, tmp_path / "slow.mcap", None, True)
    with _publisher_session(endpoint) as s:
        cmd = declare_publisher(s, keys.signal(run, "computational", "actuator", "command"))
        start = declare_publisher(s, keys.control(run, "start"))
        done = declare_publisher(s, keys.control(run, "done", "computational"))
        assert wait_matching(cmd, 5)
        start.put(codec.encode(m.Start(run, "0123456789abcdef", ("computational",))))
        t0 = time.perf_counter()
        for k in range(n):
            cmd.put(codec.encode(m.Command(run, k, k * 1e-3, ("base",), np.full((1, 6), float(k)))))
        put_time = time.perf_counter() - t0
        done.put(codec.encode(m.Done(run, n, n * 1e-3, "computational", put_time, 0)))
        stats = rec.join(30)
    assert stats.reason == "done" and stats.gaps == 0 and stats.written == n + 2
    steps = [x.step for x in read_run(tmp_path / "slow.mcap").on(str(cmd.key_expr))]
    assert steps == list(range(n))


def summary_of(*args: Any) -> str:
    """The text `hybridlab run` prints for a run (`summarise`, then `summary_text`)."""
    return summary_text(summarise(*args))
