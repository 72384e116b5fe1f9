"""The `hybridlab` command end to end, as a user runs it (real subprocesses)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

CLI = [sys.executable, "-m", "hybridlab.cli"]


def run(*args: str, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*CLI, *args], capture_output=True, text=True, timeout=timeout, check=False)


def test_simulate_prints_the_norm_table() -> None:
    r = run("simulate", "--system", "HS1", "--omega", "1.75", "--duration", "5")
    assert r.returncode == 0, r.stderr
    assert "HS1 against RS, Omega = 1.75" in r.stdout
    for name in ("E_s^WS", "E_E^WS", "E^HI_delta[base]", "E^HS_y[base]"):
        assert name in r.stdout


def test_simulate_json_and_time_series(tmp_path: Path) -> None:
    out = tmp_path / "hs3.npz"
    r = run("simulate", "--system", "HS3", "--omega", "1.0", "--duration", "2", "--json", "--out", str(out))
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["system"] == "HS3" and "E^HS_x[boom]" in d["norms"]
    data = np.load(out)
    names = list(data["names"])
    assert data["table"].shape == (201, len(names))
    assert "base.downstream.x" in names and "T" in names


def test_modes_lists_modes_and_peaks() -> None:
    r = run("modes", "--system", "RS", "--duration", "100", "--peaks", "8")
    assert r.returncode == 0, r.stderr
    assert "linear modes" in r.stdout and "largest peaks" in r.stdout


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["simulate", "--system", "HS9"], "unknown system 'HS9' (expected one of RS, HS1, HS2, HS3)"),
        (["simulate", "--duration", "-5"], "--duration = '-5' must be a positive finite number"),
        (["simulate", "--omega", "nan"], "--omega = 'nan' must be a finite number >= 0"),
        (["simulate", "--rtol", "abc"], "--rtol = 'abc' is not a number"),
        (["simulate", "--duration", "1", "--out", "x.txt"], "expected a .npz or .csv file name"),
        (["modes", "--peaks", "0"], "--peaks = 0 must be >= 1"),
        (["simulate", "--stages", "4"], "argument --stages: invalid choice: 4 (choose from 3, 5)"),
        (["sweep", "--quick", "--stages", "x"], "argument --stages: invalid int value: 'x'"),
    ],
)
def test_bad_input_is_one_line(args: list[str], message: str) -> None:
    r = run(*args)
    assert r.returncode == 2
    assert message in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert "Traceback" not in r.stderr


# ---- every failure a user can cause: one line, exit status 2, before anything starts ----


def in_process(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    """hybridlab.cli.main(args) in this process: (exit status, stdout, stderr)."""
    from hybridlab.cli import main

    try:
        code = main(list(args))
    except SystemExit as e:  # argparse: --help, --version, a bad flag
        code = e.code if isinstance(e.code, int) else 2
    out = capsys.readouterr()
    return code, out.out, out.err


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["simulate", "--out", "/nonexistent/dir/x.npz"], "directory '/nonexistent/dir' does not exist"),
        (["node", "computational", "--config", "nofile.json"], "--config 'nofile.json' is not a file"),
        (["run", "--dt", "-1e-3"], "--dt = '-1e-3' must be a positive finite number"),
        (["run", "--delay", "-1e-3", "--no-record"], "--delay = -0.001 must be a non-negative"),
        (["delays", "--delays", "-1,2"], "--delays-ms '-1,2': every delay must be from 0 to 1000 ms"),
        (["simulate", "--rtol", "2"], "--rtol = '2' must be below 1"),
        (["sweep", "--verify", "-1"], "--verify = -1 must be >= 0"),
        (["run", "--rerun", "out.txt"], "--rerun 'out.txt': expected nothing (a new viewer)"),
        (["node", "physical", "--config", "README.md", "--mode", "client"], "--mode client needs --connect"),
        (["node", "pilot", "--config", "README.md"], "role = 'pilot' (expected one of"),
    ],
)
def test_bad_input_is_refused_in_one_line_before_anything_starts(
    capsys: pytest.CaptureFixture[str], args: list[str], message: str
) -> None:
    code, _, err = in_process(capsys, *args)
    assert code == 2, err
    assert message in err and len(err.strip().splitlines()) == 1, err


def test_paths_that_cannot_be_written_or_read_are_refused(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    a_file = tmp_path / "a-file"
    a_file.write_text("x")
    for args, message in (
        (["run", "--out", str(a_file)], "is a file (expected a directory"),
        (["view", str(a_file), "--save", str(tmp_path / "t.txt")], "expected a file name ending in .rrd"),
        (["replay", str(tmp_path / "none.mcap")], "is not a file (expected an MCAP recording)"),
        (["replay", str(a_file), "--speed", "2"], "--speed paces --publish: give --publish too"),
    ):
        code, _, err = in_process(capsys, *args)
        assert code == 2 and message in err and len(err.strip().splitlines()) == 1, (args, err)


def test_node_cpus_must_be_cpus_of_this_machine(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    beyond = max(os.sched_getaffinity(0)) + 5
    monkeypatch.setenv("HYBRIDLAB_NODE_CPUS", str(beyond))
    code, _, err = in_process(capsys, "run", "--duration", "0.01", "--out", str(tmp_path))
    assert code == 2 and f"HYBRIDLAB_NODE_CPUS='{beyond}': expected CPUs among" in err, err
    assert not any(tmp_path.iterdir())  # refused before the run was set up


def _takes_a_number(action: object) -> bool:
    """Whether a flag's type turns "1" or "0.5" into a number (or numbers: X,R pairs)."""
    kind = getattr(action, "type", None)
    if kind is None or kind in (str, Path):
        return False
    for text in ("1", "0.5"):
        try:
            v = kind(text)
        except Exception:
            continue
        values = v if isinstance(v, tuple) else (v,)
        return all(isinstance(x, int | float) or x is None for x in values)
    return False


def test_help_gives_units_choices_environment_and_version(capsys: pytest.CaptureFixture[str]) -> None:
    import argparse
    import re

    from hybridlab.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    units = ("[", ", s", " s)", " s,", "rad/s", ", m", ", rad", ", ms", "dimensionless", "number of",
             "processes", "seed", "order", "times the", "N sampled")  # fmt: skip
    for name, p in sub.choices.items():
        for a in p._actions:
            if not a.option_strings or a.nargs == 0:
                continue
            if a.choices is not None and a.metavar is not None:  # else argparse shows {a,b,...}
                assert all(str(c) in (a.help or "") for c in a.choices), (name, a.option_strings)
            if _takes_a_number(a) and a.choices is None:
                assert any(u in (a.help or "") for u in units), f"{name} {a.option_strings[0]}: {a.help}"
    code, out, _ = in_process(capsys, "--help")
    assert code == 0
    source = "".join(
        f.read_text()
        for d in ("hybridlab", "cli", "config", "nodes", "interface", "recorder", "view")
        for f in Path(d).rglob("*.py")
    )
    named = set(re.findall(r"HYBRIDLAB_[A-Z_]+[A-Z]", source)) | {
        f"{v}_FILE" for v in ("HYBRIDLAB_ZENOH_USER", "HYBRIDLAB_ZENOH_PASSWORD")
    }
    assert named >= {"HYBRIDLAB_NODE_CPUS", "HYBRIDLAB_MESH", "HYBRIDLAB_PEER_PORT"}
    missing = sorted(v for v in named if v not in out)
    assert not missing, f"not in hybridlab --help: {missing}"
    code, out, _ = in_process(capsys, "--version")
    assert code == 0 and re.fullmatch(r"hybridlab \d+\.\d+\.\d+\n", out)


# ---- a run started by hand, as the README writes it: default peer mode, no endpoints given ----


def _free_port_block(n: int) -> int:
    """The first of `n` consecutive loopback ports that are free now."""
    import socket

    for _ in range(50):
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            base = s.getsockname()[1]
        if base + n > 65535:
            continue
        try:
            socks = []
            for port in range(base, base + n):
                sock = socket.socket()
                socks.append(sock)
                sock.bind(("127.0.0.1", port))
            return base
        except OSError:
            continue
        finally:
            for sock in socks:
                sock.close()
    raise AssertionError("no block of free loopback ports")


class _Processes:
    """Processes started by a test, each its own process group, ended by its group id."""

    def __init__(self, env: dict[str, str], logs: Path) -> None:
        self.env, self.logs, self.procs = env, logs, {}  # type: ignore[var-annotated]

    def start(self, name: str, *args: str) -> subprocess.Popen[bytes]:
        log = open(self.logs / f"{name}.log", "wb")  # noqa: SIM115 - closed by the process's end
        p = subprocess.Popen(
            [*CLI, *args], stdout=log, stderr=subprocess.STDOUT, env=self.env, start_new_session=True
        )
        log.close()
        self.procs[name] = p
        return p

    def wait(self, name: str, timeout: float) -> int:
        return self.procs[name].wait(timeout)

    def log(self, name: str) -> str:
        return (self.logs / f"{name}.log").read_text()

    def end(self) -> None:
        import signal

        for p in self.procs.values():
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGKILL)
            p.wait(10)


@pytest.fixture
def by_hand(tmp_path: Path) -> Iterator[_Processes]:
    from hybridlab.interface.transport import PEER_PROCESSES

    env = os.environ | {"HYBRIDLAB_PEER_PORT": str(_free_port_block(len(PEER_PROCESSES)))}
    procs = _Processes(env, tmp_path)
    try:
        yield procs
    finally:
        procs.end()


def test_a_run_started_by_hand_in_peer_mode_runs_and_is_recorded(by_hand: _Processes, tmp_path: Path) -> None:
    """README: `hybridlab node ROLE --config runs/<id>/config.json` for every role, the coordinator
    with --with-recorder, and `hybridlab record --run-id ID --out FILE --config ...`, each in its own
    terminal, no endpoints given; then `replay FILE --publish` into a second `record --all-keys` (and,
    with nobody recording, a replay that says so and exits 3)."""
    from hybridlab.config.run import RunConfig
    from hybridlab.recorder.reader import read_run

    config = RunConfig(run_id=f"byhand-{os.getpid()}", system="HS1", duration=0.05)
    path = tmp_path / config.run_id / "config.json"
    config.save(path)
    mcap = tmp_path / "run.mcap"
    by_hand.start("recorder", "record", "--run-id", config.run_id, "--out", str(mcap), "--config", str(path))
    for role in ("computational", "actuator", "physical"):
        by_hand.start(role, "node", role, "--config", str(path))
    by_hand.start("coordinator", "node", "coordinator", "--config", str(path), "--with-recorder")
    for name in ("coordinator", "computational", "actuator", "physical", "recorder"):
        assert by_hand.wait(name, 150) == 0, by_hand.log(name)
    assert "50 steps" in by_hand.log("coordinator")
    assert "done: 50 steps" in by_hand.log("physical")
    recorded = read_run(mcap)
    assert sum(len(m) for m in recorded.messages.values()) > 0

    by_hand.start("nobody", "replay", str(mcap), "--publish", "--wait", "1")  # nobody records it
    assert by_hand.wait("nobody", 60) == 3, by_hand.log("nobody")
    assert "replay reached nobody: no subscriber appeared within 1 s" in by_hand.log("nobody")

    copy = tmp_path / "copy.mcap"
    by_hand.start(
        "copy", "record", "--run-id", config.run_id, "--out", str(copy), "--all-keys", "--timeout", "30"
    )
    by_hand.start("replay", "replay", str(mcap), "--publish", "--wait", "60")
    assert by_hand.wait("replay", 120) == 0, by_hand.log("replay")
    assert by_hand.wait("copy", 120) == 0, by_hand.log("copy")
    assert "published" in by_hand.log("replay") and copy.stat().st_size > 0
    topics = {t for t, ms in read_run(copy).messages.items() if ms}
    assert topics == {t for t, ms in recorded.messages.items() if ms}


# ---- a live view that is lost never ends a run ----

VIEWER_STAND_IN = """
import sys, time
import rerun as rr
rr.init("viewer-stand-in")
print(rr.serve_grpc(grpc_port=int(sys.argv[1])), flush=True)
time.sleep(300)
"""


def _lost_view_run(tmp_path: Path, url: str, duration: str) -> subprocess.CompletedProcess[str]:
    done = run("run", "--duration", duration, "--rerun", url, "--out", str(tmp_path / "runs"), timeout=300)
    assert done.returncode == 0, done.stderr
    lost = [ln for ln in done.stderr.splitlines() if ln.startswith("hybridlab: live view lost")]
    assert len(lost) == 1 and "the run went on without it" in lost[0], done.stderr
    assert f"steps            {round(float(duration) * 1000)}" in done.stdout
    (run_dir,) = (tmp_path / "runs").iterdir()
    assert (run_dir / "trajectory.npz").stat().st_size > 0 and (run_dir / "run.mcap").stat().st_size > 0
    return done


def test_an_unreachable_viewer_loses_the_live_view_not_the_run(tmp_path: Path) -> None:
    from hybridlab.interface.transport import free_tcp_endpoint

    port = free_tcp_endpoint().rsplit(":", 1)[1]
    done = _lost_view_run(tmp_path, f"rerun+http://127.0.0.1:{port}/proxy", "0.1")
    assert "no viewer accepts connections" in done.stderr


def test_a_viewer_that_goes_away_mid_run_loses_the_live_view_not_the_run(tmp_path: Path) -> None:
    import signal
    import threading

    from hybridlab.interface.transport import free_tcp_endpoint

    port = free_tcp_endpoint().rsplit(":", 1)[1]
    viewer = subprocess.Popen(
        [sys.executable, "-c", VIEWER_STAND_IN, port],
        stdout=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        assert viewer.stdout is not None
        url = viewer.stdout.readline().strip()
        assert url.startswith("rerun+http://"), url
        runs = tmp_path / "runs"

        def end_viewer_once_running() -> None:  # the run's directory appears as it starts
            deadline = time.monotonic() + 200
            while time.monotonic() < deadline and not any(runs.glob("*/computational.log")):
                time.sleep(0.1)
            time.sleep(2.0)
            os.killpg(viewer.pid, signal.SIGKILL)

        killer = threading.Thread(target=end_viewer_once_running, daemon=True)
        killer.start()
        _lost_view_run(tmp_path, url, "3")
        killer.join(5)
        assert viewer.poll() is not None, "the viewer was ended only after the run"
    finally:
        if viewer.poll() is None:
            os.killpg(viewer.pid, signal.SIGKILL)
        viewer.wait(10)
