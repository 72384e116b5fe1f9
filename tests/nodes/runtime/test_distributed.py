"""Real node processes over real zenoh on loopback: the distributed run reproduces the in-process
lockstep run bit for bit, and a killed node ends the whole run quickly, naming the node."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from hybridlab.config.run import RunConfig
from hybridlab.errors import ConfigError
from hybridlab.nodes.runtime.inprocess import run_inprocess
from hybridlab.nodes.runtime.launcher import launch
from hybridlab.recorder.process import command as recorder_command


@pytest.mark.parametrize("system", ["HS1", "RS", "HS3"])
def test_distributed_run_equals_the_inprocess_lockstep_run_bit_for_bit(system: str, tmp_path: Path) -> None:
    cfg = RunConfig(run_id=f"bits-{system}-{os.getpid()}", system=system, duration=0.05, dt_out=0.01)
    res = launch(cfg, tmp_path, recorder=recorder_command)
    ref = run_inprocess(cfg)
    assert set(res.exit_codes.values()) == {0}
    assert set(res.trajectory.states) == set(ref.states)
    for role, states in ref.states.items():
        assert np.array_equal(res.trajectory.states[role], states), role


def _stderr_lines(proc: subprocess.Popen[str]) -> list[str]:
    """The process's stderr lines as they come, collected by a daemon thread."""
    lines: list[str] = []
    assert proc.stderr is not None
    stream = proc.stderr
    reader = threading.Thread(target=lambda: lines.extend(iter(stream.readline, "")), daemon=True)
    reader.start()
    lines.append("")  # a marker: the reader's thread is lines' only other writer
    _READERS[id(lines)] = reader
    return lines


_READERS: dict[int, threading.Thread] = {}


def _joined(lines: list[str]) -> str:
    reader = _READERS.pop(id(lines), None)
    if reader is not None:
        reader.join(10)
    return "".join(lines)


def _wait_stepping(proc: subprocess.Popen[str], lines: list[str], until: float) -> None:
    """Until the launcher's progress shows a step past 0 (it prints every 10 % of the run)."""
    while time.monotonic() < until and not any(re.match(r"progress: step [1-9]", ln) for ln in lines):
        assert proc.poll() is None, "".join(lines)
        time.sleep(0.05)


def _wait_pids(pids_file: Path, deadline: float) -> dict[str, int]:
    """The launcher's pids.json, once it is written (empty if not by `deadline`)."""
    pids: dict[str, int] = {}
    while not pids and time.monotonic() < deadline:
        if pids_file.exists():
            pids = json.loads(pids_file.read_text() or "{}")
        time.sleep(0.05)
    return pids


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    # a zombie is gone for our purposes once reaped by its parent (the launcher)
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split()[2] != "Z"
    except OSError:
        return False


@pytest.mark.parametrize("victim", ["physical", "actuator", "computational", "recorder"])
def test_killing_a_node_aborts_the_run_naming_it_and_leaves_nothing(victim: str, tmp_path: Path) -> None:
    run_id = f"kill-{victim}-{os.getpid()}"
    cmd = [
        sys.executable,
        "-m",
        "hybridlab.cli",
        "run",
        "--system",
        "HS1",
        "--duration",
        "20",
        "--run-id",
        run_id,
        "--out",
        str(tmp_path),
    ]
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True, text=True
    )
    pids_file = tmp_path / run_id / "pids.json"
    pids: dict[str, int] = {}
    try:
        deadline = time.monotonic() + 60
        pids = _wait_pids(pids_file, deadline)
        assert pids, "the launcher never started its nodes"
        lines = _stderr_lines(proc)
        _wait_stepping(proc, lines, deadline + 60)
        os.kill(pids[victim], signal.SIGKILL)
        killed = time.monotonic()
        proc.wait(timeout=30)
        elapsed = time.monotonic() - killed
        out, err = "", _joined(lines)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(10)
        for pid in pids.values():
            if _alive(pid):
                os.killpg(pid, signal.SIGKILL)
    assert proc.returncode == 3, (out, err)
    assert "aborted" in err and victim in err.splitlines()[-1], err
    assert elapsed < 10.0  # about a second on an idle machine; the bound only guards against a hang
    assert not [r for r, pid in pids.items() if _alive(pid)]
    from hybridlab.recorder.reader import read_run

    rec = read_run(tmp_path / run_id / "run.mcap")  # readable up to the fault (salvaged if need be)
    assert rec.count > 0
    assert rec.recovered == (victim == "recorder")


def test_run_command_end_to_end_prints_the_summary_and_realtime_overruns(tmp_path: Path) -> None:
    cmd = [
        sys.executable,
        "-m",
        "hybridlab.cli",
        "run",
        "--system",
        "HS2",
        "--omega",
        "1.0",
        "--duration",
        "0.1",
        "--realtime",
        "--out",
        str(tmp_path),
    ]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    out = done.stdout
    for needle in (
        "steps            100",
        "real-time factor",
        "overruns",
        "step time        p50 ",
        "emulator vs monolithic HS2",
        "E^HI_delta[boom]",
    ):
        assert needle in out, out
    run_dir = next(tmp_path.iterdir())
    assert {p.name for p in run_dir.iterdir()} >= {"config.json", "pids.json", "trajectory.npz"}


def test_bad_input_gives_one_line_errors(tmp_path: Path) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text('{"run_id": "x", "system": "HS7", "dt": 0}')
    for args in (
        ["run", "--system", "HS9", "--duration", "0.1", "--out", str(tmp_path)],
        ["node", "physical", "--config", str(bad)],
        ["node", "crane-operator", "--config", str(bad)],
        ["run", "--dt", "-1"],
    ):
        done = subprocess.run(
            [sys.executable, "-m", "hybridlab.cli", *args], capture_output=True, text=True, timeout=120
        )
        assert done.returncode == 2, (args, done.stderr)
        lines = done.stderr.strip().splitlines()
        assert len(lines) == 1 and "Traceback" not in done.stderr, done.stderr


@pytest.mark.parametrize("victim", ["physical", "actuator"])
def test_a_stalled_node_is_named_after_the_step_deadline(victim: str, tmp_path: Path) -> None:
    run_id = f"stop-{victim}-{os.getpid()}"
    cmd = [
        sys.executable,
        "-m",
        "hybridlab.cli",
        "run",
        "--system",
        "HS1",
        "--duration",
        "20",
        "--deadline",
        "0.5",
        "--run-id",
        run_id,
        "--out",
        str(tmp_path),
    ]
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True, text=True
    )
    pids: dict[str, int] = {}
    try:
        deadline = time.monotonic() + 60
        pids = _wait_pids(tmp_path / run_id / "pids.json", deadline)
        assert pids
        lines = _stderr_lines(proc)
        # freeze it only once the run steps (before that the startup timeout applies, and a frozen
        # process is noticed by its lease instead)
        _wait_stepping(proc, lines, deadline + 60)
        os.kill(pids[victim], signal.SIGSTOP)  # frozen: its sockets stay open, only the deadline sees it
        proc.wait(timeout=60)
        err = _joined(lines)
    finally:
        for pid in pids.values():
            if _alive(pid):
                os.kill(pid, signal.SIGKILL)
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(10)
    assert proc.returncode == 3, err
    assert f": {victim}: stalled" in err.splitlines()[-1], err


def test_two_runs_of_one_config_give_identical_payload_sequences(tmp_path: Path) -> None:
    """Recorded by the MCAP recorder the launcher starts: every signal and state channel carries the
    same bytes, message for message, in two runs of one configuration."""
    from hybridlab.recorder.reader import read_run

    cfg = RunConfig(run_id=f"twice-{os.getpid()}", system="HS3", duration=0.1)
    payloads = []
    for i in range(2):
        res = launch(cfg, tmp_path / str(i), recorder=recorder_command)
        rec = read_run(res.run_dir / "run.mcap")
        payloads.append(
            {
                topic: [m.data for m in sorted(ms, key=lambda m: m.step)]
                for topic, ms in rec.messages.items()
                if "/sig/" in topic or "/state/" in topic
            }
        )
    assert payloads[0].keys() == payloads[1].keys() and len(payloads[0]) == 6 + 3
    for topic, seq in payloads[0].items():
        assert len(seq) == (cfg.steps + 1 if "/sig/" in topic else cfg.steps // cfg.state_every + 1)
        assert seq == payloads[1][topic], topic


def test_the_peer_mesh_over_unix_sockets_is_the_same_run(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """HYBRIDLAB_MESH=unix: the mesh over Unix sockets in a private directory, removed after the run."""
    import tempfile

    monkeypatch.setenv("HYBRIDLAB_MESH", "unix")
    monkeypatch.setenv("TMPDIR", str(tmp_path))
    tempfile.tempdir = None  # re-read TMPDIR
    try:
        cfg = RunConfig(run_id=f"unix-{os.getpid()}", system="HS1", duration=0.05, dt_out=0.01)
        res = launch(cfg, tmp_path / "runs")
    finally:
        tempfile.tempdir = None
    ref = run_inprocess(cfg)
    assert set(res.exit_codes.values()) == {0}
    for role, states in ref.states.items():
        assert np.array_equal(res.trajectory.states[role], states), role
    assert not list(tmp_path.glob("hybridlab-*")), "the socket directory is left behind"
    monkeypatch.setenv("HYBRIDLAB_MESH", "udp")
    with pytest.raises(ConfigError, match="HYBRIDLAB_MESH='udp' \\(expected tcp or unix\\)"):
        launch(cfg, tmp_path / "runs2")
