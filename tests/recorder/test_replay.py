"""Replay and substitution (`recorder/replay.py`) on every recording hybridlab can produce: complete,
aborted by an interlock, aborted by a dead node, and a recorder killed with SIGKILL mid-run and then
recovered. Each is a real distributed run (`hybridlab run` processes on the loopback peer mesh) and a
real MCAP file; processes are killed by the PID the launcher wrote to pids.json, and every wait is
bounded."""

from __future__ import annotations

import contextlib
import json
import os
import re
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from hybridlab.cli import main
from hybridlab.config.lab import ChannelLab, Lab
from hybridlab.config.plan import plan_of
from hybridlab.config.run import Limits, RunConfig
from hybridlab.nodes.runtime.launcher import launch
from hybridlab.recorder.process import command as recorder_command
from hybridlab.recorder.reader import read_run
from hybridlab.recorder.replay import lockstep_digest, substitute, trajectory_from_recording

ROLES = ("computational", "actuator", "physical")


@dataclass
class Killed:
    """A `hybridlab run` whose process `victim` was killed with SIGKILL at about `at_step`."""

    run_dir: Path
    returncode: int
    stderr: str
    at_step: int


def _run_and_kill(tmp: Path, run_id: str, victim: str, when: int, steps: int = 3000) -> Killed:
    """`hybridlab run` HS1 of `steps` steps; SIGKILL `victim` once the progress passes step `when`."""
    cmd = [sys.executable, "-m", "hybridlab.cli", "run", "--system", "HS1", "--duration", str(steps * 1e-3)]
    cmd += ["--run-id", run_id, "--out", str(tmp)]
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True
    )
    lines: list[str] = []
    passed = threading.Event()

    def read() -> None:
        assert proc.stderr is not None
        for line in proc.stderr:
            lines.append(line)
            m = re.match(r"progress: step (\d+)/", line)
            if m and int(m.group(1)) >= when:
                passed.set()

    reader = threading.Thread(target=read, daemon=True)
    reader.start()
    at = -1
    try:
        assert passed.wait(240), "".join(lines)
        pids = json.loads((tmp / run_id / "pids.json").read_text())
        at = int(re.findall(r"progress: step (\d+)/", "".join(lines))[-1])
        os.kill(pids[victim], signal.SIGKILL)
        proc.wait(60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(10)
            _end_children(tmp / run_id / "pids.json")
    reader.join(10)
    return Killed(tmp / run_id, proc.returncode, "".join(lines), at)


def _end_children(pids_file: Path) -> None:
    """SIGKILL the process group of every child the launcher wrote down (each its own group), if alive."""
    if not pids_file.exists():
        return
    for pid in json.loads(pids_file.read_text()).values():
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(pid, signal.SIGKILL)


@pytest.fixture(scope="module")
def interlocked(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """An HS1 run stopped by the actuator's stroke interlock at about step 260 of 3000."""
    tmp = tmp_path_factory.mktemp("interlock")
    config = RunConfig(
        run_id=f"stroke-{os.getpid()}", system="HS1", duration=3.0, limits=Limits(stroke_m=0.002)
    )
    from hybridlab.errors import AbortError

    with pytest.raises(AbortError, match="interlock: stroke"):
        launch(config, tmp, recorder=recorder_command)
    return tmp / config.run_id / "run.mcap"


@pytest.fixture(scope="module")
def dead_node(tmp_path_factory: pytest.TempPathFactory) -> Killed:
    return _run_and_kill(tmp_path_factory.mktemp("dead"), f"dead-{os.getpid()}", "physical", 900)


@pytest.fixture(scope="module")
def dead_recorder(tmp_path_factory: pytest.TempPathFactory) -> Killed:
    return _run_and_kill(tmp_path_factory.mktemp("deadrec"), f"deadrec-{os.getpid()}", "recorder", 1500)


def _replay(path: Path, capsys: pytest.CaptureFixture[str], *extra: str) -> tuple[int, str]:
    code = main(["replay", str(path), *extra])
    return code, capsys.readouterr().out


def _norms(out: str) -> dict[str, float]:
    return {m[0]: float(m[1]) for m in re.findall(r"^(E\S+)\s+(\S+)\s+\S+$", out, re.M)}


def test_replay_of_an_interlocked_run_analyses_it_to_the_abort(
    interlocked: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    rec = read_run(interlocked)
    traj = trajectory_from_recording(rec)
    assert traj.abort is not None and traj.abort.node == "actuator"
    assert 0 < traj.steps <= traj.abort.step < traj.config.steps and not traj.complete
    code, out = _replay(interlocked, capsys)
    assert code == 3, out
    assert f"partial recording: states to step {traj.steps} of 3000" in out
    assert f"the run was aborted at step {traj.abort.step}: actuator: interlock: stroke" in out
    norms = _norms(out)
    assert len(norms) == 8 and all(np.isfinite(list(norms.values()))), out
    assert re.search(r"^base\.x \[m\]\s+\d", out, re.M), out  # the criteria table, J1 a number


@pytest.mark.parametrize("role", ROLES)
def test_substitute_on_an_interlocked_run(interlocked: Path, role: str) -> None:
    report = substitute(read_run(interlocked), role)
    assert report.matches, report.line()
    assert report.outputs > 200 and report.states > 20
    if role == "actuator":  # the role that tripped: its re-run trips at the same step, same reason
        assert "reproduced the recorded abort: actuator" in report.line()


def test_a_dead_node_aborts_the_run_and_its_recording_is_analysed(
    dead_node: Killed, capsys: pytest.CaptureFixture[str]
) -> None:
    assert dead_node.returncode == 3, dead_node.stderr
    last = dead_node.stderr.strip().splitlines()[-1]
    m = re.match(r"hybridlab: run aborted at step (\d+): physical: ", last)
    assert m and int(m.group(1)) >= dead_node.at_step, last
    path = dead_node.run_dir / "run.mcap"
    code, out = _replay(path, capsys)
    assert code == 3 and "partial recording: states to step" in out and "physical" in out, out
    assert len(_norms(out)) == 8
    for role in ROLES:
        report = substitute(read_run(path), role)
        assert report.matches and report.steps >= dead_node.at_step - 100, report.line()


def test_a_killed_recorder_is_reported_at_its_step_and_its_recovered_file_replays(
    dead_recorder: Killed, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert dead_recorder.returncode == 3, dead_recorder.stderr
    last = dead_recorder.stderr.strip().splitlines()[-1]
    m = re.match(r"hybridlab: run aborted at step (\d+): recorder: process killed by SIGKILL", last)
    assert m, last
    step = int(m.group(1))
    assert dead_recorder.at_step <= step < 3000, (step, dead_recorder.at_step)
    path = dead_recorder.run_dir / "run.mcap"
    fixed = tmp_path / "fixed.mcap"
    assert main(["recover", str(path), "--out", str(fixed)]) == 0
    capsys.readouterr()
    for f in (path, fixed):  # the killed file as it is, and the recovered one
        traj = trajectory_from_recording(read_run(f))
        # small chunks: the file keeps the run up to within a few hundred steps of the kill
        assert step - 500 <= traj.steps <= step, (f, traj.steps, step)
        code, out = _replay(f, capsys)
        assert code == 3 and f"partial recording: states to step {traj.steps} of 3000" in out, out
        assert len(_norms(out)) == 8
        for role in ROLES:
            report = substitute(read_run(f), role)
            assert report.matches and report.steps >= traj.steps, report.line()
        code, out = _replay(f, capsys, "--substitute", "physical")
        assert code == 0 and "all match bit for bit" in out


def test_replay_reports_the_overruns_the_live_run_counted(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """dt = 1e-5 s paced to the wall clock cannot keep up: nearly every step overruns."""
    argv = ["run", "--system", "HS1", "--duration", "0.02", "--dt", "1e-5", "--dt-out", "0.001"]
    assert main([*argv, "--realtime", "--run-id", "paced", "--out", str(tmp_path)]) == 0
    live = re.search(r"^overruns\s+(\d+) of 2000", capsys.readouterr().out, re.M)
    assert live and int(live.group(1)) > 100
    code, out = _replay(tmp_path / "paced" / "run.mcap", capsys)
    assert code == 0 and f"overruns         {live.group(1)} of 2000" in out, out


def test_a_noisy_run_repeats_every_lockstep_payload(tmp_path: Path) -> None:
    """Two runs of one configuration and noise seed: every lockstep payload (Command, Achieved,
    MeasuredForce, NodeState) is the same byte for byte; the file is not (wall-clock times)."""
    lab = Lab(default=ChannelLab(displacement_noise=1e-5, force_noise=0.5), seed=7)
    config = RunConfig(run_id=f"noisy-{os.getpid()}", system="HS1", duration=0.3, lab=lab)
    digests, sizes = [], []
    for i in range(2):
        res = launch(config, tmp_path / str(i), recorder=recorder_command)
        rec = read_run(res.run_dir / "run.mcap")
        digests.append(lockstep_digest(rec))
        sizes.append((res.run_dir / "run.mcap").read_bytes())
    n_signals = len(plan_of("HS1").signals)
    assert digests[0] == digests[1] and digests[0][1] == n_signals * 301 + len(ROLES) * 31
    assert sizes[0] != sizes[1]  # log and publish times, Hello's session ids, Done's wall time
    other = RunConfig(run_id=config.run_id, system="HS1", duration=0.3, lab=Lab(default=lab.default, seed=8))
    res = launch(other, tmp_path / "other", recorder=recorder_command)
    assert lockstep_digest(read_run(res.run_dir / "run.mcap")) != digests[0]


def test_replay_of_a_complete_run_prints_its_digest_and_exits_0(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    config = RunConfig(run_id=f"whole-{os.getpid()}", system="HS1", duration=0.2)
    res = launch(config, tmp_path, recorder=recorder_command)
    code, out = _replay(res.run_dir / "run.mcap", capsys)
    assert code == 0 and "partial" not in out, out
    assert re.search(r"^recording: \d+ lockstep messages, payload SHA-256 [0-9a-f]{64}$", out, re.M)
    started = time.monotonic()
    assert main(["replay", str(res.run_dir / "run.mcap"), "--substitute", "computational"]) == 0
    assert time.monotonic() - started < 120
