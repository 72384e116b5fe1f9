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


@contextlib.contextmanager
def router_process(*args: str, env: dict[str, str] | None = None) -> Iterator[str]:
    """A zenoh router as its own process (`hybridlab router --listen EP ARGS`) on a free loopback port;
    yields its endpoint and ends it by its process group. (A router session inside the test process,
    beside a coordinator, made runs abort at step 0 about one time in five.)"""
    endpoint = free_tcp_endpoint()
    proc = subprocess.Popen(
        [sys.executable, "-m", "hybridlab.cli", "router", "--listen", endpoint, *args],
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
