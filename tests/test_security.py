"""A router with authentication and access control: only the run's own nodes may publish on its keys.

The router (`hybridlab router --users-file F --writers lab --readers guest`) authenticates every client
by user and password (credentials from the environment, never from the repository): a session without
credentials or with a wrong password cannot connect, an authenticated one without permission ("guest")
cannot inject a command (its put reaches nobody), and the lab's own nodes run a whole run through it.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest
import zenoh

from hybridlab.errors import ConfigError
from hybridlab.interface import keys
from hybridlab.interface.transport import PASSWORD_ENV, USER_ENV, Security, zenoh_config

LAB, GUEST = ("lab", "lab-secret-1"), ("guest", "guest-secret-2")


@pytest.fixture
def router(tmp_path: Path, make_router: Callable[..., str]) -> str:
    users = tmp_path / "users.txt"  # made by the test, as a deployment's secret would be
    users.write_text(f"{LAB[0]}:{LAB[1]}\n{GUEST[0]}:{GUEST[1]}\n")
    env = {k: v for k, v in os.environ.items() if k not in (USER_ENV, PASSWORD_ENV)}
    return make_router("--users-file", str(users), "--writers", LAB[0], "--readers", GUEST[0], env=env)


def _client(endpoint: str, cred: tuple[str, str] | None) -> zenoh.Session:
    sec = Security(user=cred[0], password=cred[1]) if cred else Security()
    conf = zenoh_config(mode="client", connect=[endpoint], security=sec)
    conf.insert_json5("connect/timeout_ms", "2000")  # a refused client fails fast
    return zenoh.open(conf)


def test_only_authenticated_writers_can_inject(router: str) -> None:
    key = keys.signal("run1", "computational", "actuator", "command")
    got: list[bytes] = []
    with _client(router, LAB) as lab:
        sub = lab.declare_subscriber(keys.everything("run1"), lambda s: got.append(s.payload.to_bytes()))
        time.sleep(0.5)
        for cred in (None, (LAB[0], "not-the-password")):  # no credentials, a wrong password
            with pytest.raises(zenoh.ZError):
                _client(router, cred)
        with _client(router, GUEST) as guest:
            time.sleep(0.3)
            guest.put(key, b"guest")  # authenticated, but not allowed to publish: denied, silently
            time.sleep(0.3)
        with _client(router, LAB) as writer:
            time.sleep(0.3)
            writer.put(key, b"lab")
            deadline = time.monotonic() + 5
            while not got and time.monotonic() < deadline:
                time.sleep(0.05)
        time.sleep(0.3)
        sub.undeclare()
    assert got == [b"lab"]


def test_a_whole_run_through_the_secured_router(router: str, tmp_path: Path) -> None:
    env = os.environ | {USER_ENV: LAB[0], PASSWORD_ENV: LAB[1]}
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "hybridlab.cli",
            "run",
            "--duration",
            "0.2",
            "--connect",
            router,
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        timeout=180,
        env=env,
    )
    assert done.returncode == 0, done.stderr
    assert "steps            200" in done.stdout


def test_half_credentials_are_a_config_error() -> None:
    with pytest.raises(ConfigError, match="both a user and a password"):
        Security(user="lab")
