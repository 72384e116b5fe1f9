"""Shared fixtures: the paper's parameters and solver options for the physics checks; zenoh routers."""

from __future__ import annotations

import contextlib
import os
import queue
import signal
import subprocess
import sys
import threading
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from hybridlab.analysis.monolithic import SolverOptions
from hybridlab.interface.transport import free_tcp_endpoint
from hybridlab.mechanics.parameters import CraneParameters


@pytest.fixture(scope="session")
def paper() -> CraneParameters:
    return CraneParameters()


@pytest.fixture(scope="session")
def tight() -> SolverOptions:
    return SolverOptions(rtol=1e-10, atol=1e-12, dt_out=0.01)


#: a Python router from a zenohd config file (argv: config file, listen endpoint, users file), the stand-in
#: for zenohd (not on PyPI) that runs deploy/zenohd.json5 itself
CONFIG_ROUTER = """
import signal, sys, threading
import zenoh
from hybridlab.interface.transport import router_config_from_file
config_file, endpoint, users_file = sys.argv[1:4]
stop = threading.Event()
for sig in (signal.SIGTERM, signal.SIGINT):
    signal.signal(sig, lambda *_: stop.set())
with zenoh.open(router_config_from_file(config_file, listen=[endpoint], users_file=users_file)) as session:
    print(f"router {session.info.zid()} listening on {endpoint}", flush=True)
    while not stop.wait(0.2):
        pass
"""


@contextlib.contextmanager
def _router_subprocess(argv: Callable[[str], list[str]], env: dict[str, str] | None) -> Iterator[str]:
    """The router `argv(endpoint)` starts, on a free loopback port, as its own process group: yields the
    endpoint once it printed its "router ..." line (within 30 s), and ends the group by its id."""
    endpoint = free_tcp_endpoint()
    proc = subprocess.Popen(
        argv(endpoint),
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
        start_new_session=True,
        env=env,
    )
    try:
        lines: queue.Queue[str] = queue.Queue()
        threading.Thread(
            target=lambda: lines.put(proc.stdout.readline() if proc.stdout else ""), daemon=True
        ).start()
        try:
            assert lines.get(timeout=30).startswith("router"), "the router did not start"
        except queue.Empty:
            pytest.fail("the router did not start within 30 s")
        yield endpoint
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(5)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(5)


@contextlib.contextmanager
def router_process(*args: str, env: dict[str, str] | None = None) -> Iterator[str]:
    """A zenoh router as its own process (`hybridlab router --listen EP ARGS`) on a free loopback port;
    yields its endpoint and ends it by its process group. (A router session inside the test process,
    beside a coordinator, made runs abort at step 0 about one time in five.)"""
    with _router_subprocess(
        lambda endpoint: [sys.executable, "-m", "hybridlab.cli", "router", "--listen", endpoint, *args], env
    ) as endpoint:
        yield endpoint


@contextlib.contextmanager
def config_router_process(
    config_file: str | os.PathLike[str], users_file: str | os.PathLike[str], env: dict[str, str] | None = None
) -> Iterator[str]:
    """A zenoh router as its own process built from a zenohd config file (such as deploy/zenohd.json5)
    with its listen endpoint replaced by a free loopback port and its users file by `users_file`; yields
    the endpoint and ends it by its process group."""
    with _router_subprocess(
        lambda endpoint: [sys.executable, "-c", CONFIG_ROUTER, str(config_file), endpoint, str(users_file)],
        env,
    ) as endpoint:
        yield endpoint


@pytest.fixture(scope="module")
def router() -> Iterator[str]:
    """One plain zenoh router process for a test module."""
    with router_process() as endpoint:
        yield endpoint


@pytest.fixture
def make_router() -> Iterator[Callable[..., str]]:
    """start(*args, env=None) -> endpoint: routers with options, all ended after the test."""
    with contextlib.ExitStack() as stack:
        yield lambda *args, env=None: stack.enter_context(router_process(*args, env=env))


@pytest.fixture
def make_config_router() -> Iterator[Callable[..., str]]:
    """start(config_file, users_file, env=None) -> endpoint: routers from zenohd config files
    (`config_router_process`), all ended after the test."""
    with contextlib.ExitStack() as stack:
        yield lambda config_file, users_file, env=None: stack.enter_context(
            config_router_process(config_file, users_file, env)
        )


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The example FMUs (fmus/build.py) built once into a temporary folder: linear_specimen.fmu,
    servo_hydraulic.fmu, linear_specimen-fmi3.fmu (FMI 3.0), and the faulty ones of the edge tests
    (linear_specimen-win64.fmu, filed for another platform; linear_specimen-me.fmu, model exchange
    only)."""
    out = tmp_path_factory.mktemp("fmus")
    script = Path(__file__).resolve().parents[1] / "fmus" / "build.py"
    variants: tuple[list[str], ...] = (
        [],
        ["--suffix=-fmi3", "--fmi=3"],
        ["--suffix=-win64", "--platform=win64"],
        ["--suffix=-me", "--model-exchange-only"],
    )
    for extra in variants:
        model = ["--model", "linear_specimen"] if extra else []
        cmd = [sys.executable, str(script), "--out", str(out), *model, *extra]
        subprocess.run(cmd, check=True, capture_output=True, timeout=300)
    return out
