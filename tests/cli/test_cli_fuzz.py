"""The command line driven with random flags and values (a seeded generator): whatever is typed, the
answer is an exit status of 0, 2 or 3, and a failure is one line, never a traceback.

Every subcommand is fuzzed in this process through `hybridlab.cli.main`, with its own argument checks
and configuration building real; the step that would start processes or a long computation (the
launcher, a node's or router's zenoh session, the recorder, the sweep's cluster, the solver, numba's
compilation, the Rerun viewer, sympy) is replaced by one that stops the command there, counted as a
success. Each command line has a time limit; the count of tried command lines is printed.
"""

from __future__ import annotations

import argparse
import contextlib
import random
import signal
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from hybridlab.cli import build_parser, main

SEED = 16
COMMAND_LINES = 400
TIME_LIMIT = 20.0  # s for one command line (the slowest wait for a router: HYBRIDLAB_CONNECT_TIMEOUT)

NUMBERS = ("0", "1", "2", "7", "-1", "-5", "-1e-3", "1e-3", "2.5e-4", "0.5", "1e-20", "1e6", "100000",
           "nan", "inf", "-inf", "1e309", "abc", "", " ", "1,2", "-1,2", "0,,1", "1:2", "3:1:0.5",
           "0.1:10:0.05", "0x10", "1_000")  # fmt: skip
WORDS = ("HS1", "HS2", "HS3", "RS", "linear", "HS9", "none", "ats", "horiuchi", "psychic", "pi-smd",
         "servo-hydraulic", "peer", "client", "router", "lab", "lab,viewer", ",", "spawn", "coordinator",
         "computational", "recorder", "tcp/127.0.0.1:1", "tcp/nohost", "tcp/127.0.0.1:99999", "udp/1.2.3.4:5",
         "unixsock-stream/relative", "rerun+http://127.0.0.1:1/proxy", "grpc://x", "x.txt", "t.rrd",
         "out.npz", "out.csv", "tcp://127.0.0.1:1", "-", "--", "é", "a" * 300)  # fmt: skip
ROLES = ("computational", "actuator", "physical", "coordinator", "pilot", "")
ENVIRONMENT = {
    "HYBRIDLAB_NODE_CPUS": ("0", "0,1", "off", "", "7", "99", "x", "-1"),
    "HYBRIDLAB_MESH": ("tcp", "unix", "carrier-pigeon"),
    "HYBRIDLAB_PEER_PORT": ("7450", "1", "70000", "x"),
    "HYBRIDLAB_ZENOH_USER": ("lab", ""),
    "HYBRIDLAB_ZENOH_PASSWORD_FILE": ("/nonexistent/password",),
}


class _Started(Exception):
    """Raised where the command would start processes or a long computation."""


def _started(*_: Any, **__: Any) -> Any:
    raise _Started


@pytest.fixture
def dry(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> Path:
    """Every command stops where it would start processes, sessions or long computations."""
    import zenoh

    import hybridlab.cli.commands as commands
    import hybridlab.cli.sweep_command as sweep_command
    import hybridlab.mechanics.derive as derive
    import hybridlab.nodes.runtime.coordinator as coordinator
    import hybridlab.nodes.runtime.launcher as launcher
    import hybridlab.nodes.runtime.shell as shell
    import hybridlab.nodes.runtime.warmup as warmup
    import hybridlab.recorder.recorder as recorder
    import hybridlab.recorder.replay as replay
    import hybridlab.studies.delay_study as delay_study
    import hybridlab.view.rerun_live as rerun_live
    import hybridlab.view.rerun_view as rerun_view

    for module, name in (
        (launcher, "launch"), (shell, "run_node"), (coordinator, "run_coordinator"), (zenoh, "open"),
        (recorder, "record"), (replay, "publish"), (replay, "substitute"), (rerun_live, "LiveView"),
        (rerun_view, "save_rrd"), (rerun_view, "spawn_viewer"), (sweep_command, "dask_client"),
        (delay_study, "study"), (commands, "simulate"), (commands, "linear_poles"), (derive, "main"),
        (warmup, "compile_run"),
    ):  # fmt: skip
        monkeypatch.setattr(module, name, _started)
    monkeypatch.setenv("HYBRIDLAB_CONNECT_TIMEOUT", "0.2")
    for var in ENVIRONMENT:
        monkeypatch.delenv(var, raising=False)
    monkeypatch.chdir(tmp_path)
    (tmp_path / "a-dir").mkdir()
    (tmp_path / "empty.mcap").write_bytes(b"")
    (tmp_path / "junk.mcap").write_bytes(random.Random(SEED).randbytes(4096))
    (tmp_path / "text.json").write_text('{"run_id": 3}')
    (tmp_path / "lab.json").write_text('{"default": {"force_filter": 20}, "channels": {"base.q": {}}}')
    return tmp_path


def _paths(root: Path) -> list[str]:
    return [
        str(root / n) for n in ("a-dir", "empty.mcap", "junk.mcap", "text.json", "lab.json", "none.json")
    ] + [
        "/nonexistent/dir/x.npz",
        "",
    ]


def _value(action: argparse.Action, rng: random.Random, paths: list[str]) -> str:
    if action.choices is not None and rng.random() < 0.7:
        return str(rng.choice(list(action.choices)))
    if getattr(action.type, "__name__", "") == "Path" or rng.random() < 0.15:
        return rng.choice(paths)
    pool = NUMBERS if action.type not in (None, str) else (WORDS if rng.random() < 0.7 else NUMBERS)
    return rng.choice(pool)


def command_lines(rng: random.Random, root: Path) -> Iterator[tuple[list[str], dict[str, str]]]:
    """Random command lines over every subcommand, with a random environment."""
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    names = sorted(sub.choices)
    paths = _paths(root)
    while True:
        if rng.random() < 0.03:
            yield [rng.choice(["--help", "--version", "--nonsense", "frobnicate"])], {}
            continue
        name = rng.choice(names)
        p = sub.choices[name]
        argv = [name]
        for a in p._actions:
            if not a.option_strings and a.dest != "help":  # positionals
                argv.append(rng.choice(ROLES) if a.dest == "role" else rng.choice(paths))
        options = [a for a in p._actions if a.option_strings and a.dest != "help"]
        for a in rng.sample(options, k=min(len(options), rng.randint(0, 5))):
            argv.append(rng.choice(a.option_strings))
            if a.nargs != 0 and not (a.nargs == "?" and rng.random() < 0.3):
                argv.append(_value(a, rng, paths))
        if rng.random() < 0.05:
            argv.append(rng.choice(["--help", "--no-such-flag", "extra"]))
        env = {}
        if rng.random() < 0.3:
            var = rng.choice(sorted(ENVIRONMENT))
            env[var] = rng.choice(ENVIRONMENT[var])
        yield argv, env


@contextlib.contextmanager
def time_limit(seconds: float) -> Iterator[None]:
    def expire(*_: Any) -> None:
        raise TimeoutError(f"over {seconds:g} s")

    old = signal.signal(signal.SIGALRM, expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def test_no_command_line_gives_a_traceback(
    dry: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    rng = random.Random(SEED)
    tried, outcomes = 0, {"started": 0, 0: 0, 2: 0, 3: 0}
    for argv, env in command_lines(rng, dry):
        if tried == COMMAND_LINES:
            break
        tried += 1
        with monkeypatch.context() as m:
            for var, value in env.items():
                m.setenv(var, value)
            try:
                with time_limit(TIME_LIMIT):
                    code: object = main(argv)
            except _Started:
                code = "started"
            except SystemExit as e:  # argparse: --help, --version, a bad flag
                code = e.code
            except BaseException as e:  # a traceback the user would see
                pytest.fail(f"hybridlab {' '.join(argv)} (env {env}) raised {type(e).__name__}: {e}")
        err = capsys.readouterr().err
        context = f"hybridlab {' '.join(map(repr, argv))} (env {env}): exit {code}, stderr {err!r}"
        assert code in outcomes, context
        outcomes[code] += 1
        if code in (2, 3):
            lines = [ln for ln in err.splitlines() if ln.strip()]
            assert len(lines) == 1 and lines[0].startswith("hybridlab: "), context
        assert "Traceback" not in err, context
    print(f"\nfuzzed {tried} command lines: {outcomes}")
    assert tried == COMMAND_LINES
    assert outcomes[2] > 0 and outcomes["started"] > 0  # both the refusals and the starts were reached
