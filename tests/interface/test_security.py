"""A router with authentication and access control: only the run's own nodes may publish on its keys.

Two routers, with the same rules: `hybridlab router --users-file F --writers lab --readers guest` and the
container deployment's zenohd configuration, deploy/zenohd.json5, run as is by a Python router (zenohd
is not on PyPI) with a loopback endpoint and a users file made by deploy/make-secrets.sh. Each
authenticates every client by user and password (credentials from the environment or files named there,
never from the repository): a session without credentials or with a wrong password cannot connect, an
authenticated reader cannot inject a command (its put reaches nobody) but receives the writers' puts,
and the lab's own nodes run a whole run through it.
"""

from __future__ import annotations

import json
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
from hybridlab.interface.transport import (
    PASSWORD_ENV,
    PASSWORD_FILE_ENV,
    USER_ENV,
    USER_FILE_ENV,
    Security,
    access_control,
    router_config_from_file,
    zenoh_config,
)

LAB, GUEST = ("lab", "lab-secret-1"), ("guest", "guest-secret-2")
REPO = Path(__file__).resolve().parents[2]
DEPLOY_CONFIG = REPO / "deploy" / "zenohd.json5"
MAKE_SECRETS = REPO / "deploy" / "make-secrets.sh"
DELIVERY_WAIT = 20.0  # s for a writer's put to reach the subscribers through the router
CREDENTIAL_ENVS = (USER_ENV, PASSWORD_ENV, USER_FILE_ENV, PASSWORD_FILE_ENV)


def _env_without_credentials() -> dict[str, str]:
    return {k: v for k, v in os.environ.items() if k not in CREDENTIAL_ENVS}


def _subjects(config: zenoh.Config) -> dict[str, list[str]]:
    """Subject id -> usernames of a zenoh configuration's access control."""
    acl = json.loads(config.get_json("access_control"))
    return {subject["id"]: subject["usernames"] for subject in acl["subjects"]}


@pytest.fixture
def router(tmp_path: Path, make_router: Callable[..., str]) -> str:
    users = tmp_path / "users.txt"  # made by the test, as a deployment's secret would be
    users.write_text(f"{LAB[0]}:{LAB[1]}\n{GUEST[0]}:{GUEST[1]}\n")
    env = _env_without_credentials()
    return make_router("--users-file", str(users), "--writers", LAB[0], "--readers", GUEST[0], env=env)


@pytest.fixture
def secrets_dir(tmp_path: Path) -> Path:
    """The deployment's secrets, made the documented way (`sh deploy/make-secrets.sh DIR`)."""
    out = tmp_path / "secrets"
    done = subprocess.run(["sh", str(MAKE_SECRETS), str(out)], capture_output=True, text=True, timeout=30)
    assert done.returncode == 0, done.stderr
    return out


def _secret(secrets: Path, user: str) -> tuple[str, str]:
    return user, (secrets / f"{user}.password").read_text()


@pytest.fixture
def deploy_router(secrets_dir: Path, make_config_router: Callable[..., str]) -> str:
    """deploy/zenohd.json5 itself, on a loopback port, with the users file of `secrets_dir`."""
    return make_config_router(DEPLOY_CONFIG, secrets_dir / "zenoh_users", env=_env_without_credentials())


def _client(endpoint: str, cred: tuple[str, str] | None) -> zenoh.Session:
    sec = Security(user=cred[0], password=cred[1]) if cred else Security()
    conf = zenoh_config(mode="client", connect=[endpoint], security=sec)
    conf.insert_json5("connect/timeout_ms", "2000")  # a refused client fails fast
    return zenoh.open(conf)


def _only_writers_inject(endpoint: str, writer: tuple[str, str], reader: tuple[str, str]) -> None:
    """No credentials or a wrong password cannot connect; the reader's puts reach nobody, the writer's
    reach a writer's and a reader's subscriber. Bounded waits, no reliance on how fast declarations
    travel: the reader keeps putting while the writer's puts are awaited, then a writer's fence."""
    key = keys.signal("run1", "computational", "actuator", "command")
    got: dict[str, list[bytes]] = {"writer": [], "reader": []}

    def until(condition: Callable[[], bool], *puts: tuple[zenoh.Session, bytes]) -> None:
        deadline = time.monotonic() + DELIVERY_WAIT
        while not condition():
            assert time.monotonic() < deadline, f"not delivered within {DELIVERY_WAIT:g} s: {got}"
            for session, payload in puts:
                session.put(key, payload)
            time.sleep(0.05)

    for cred in (None, (writer[0], "not-the-password"), (reader[0], writer[1])):
        with pytest.raises(zenoh.ZError):
            _client(endpoint, cred)
    with _client(endpoint, writer) as lab, _client(endpoint, reader) as viewer:
        for name, session in (("writer", lab), ("reader", viewer)):

            def keep(s: zenoh.Sample, name: str = name) -> None:
                got[name].append(s.payload.to_bytes())

            session.declare_subscriber(keys.everything("run1"), keep)
        with _client(endpoint, reader) as guest, _client(endpoint, writer) as injector:
            until(lambda: all(b"lab" in g for g in got.values()), (guest, b"guest"), (injector, b"lab"))
            for _ in range(10):  # authenticated, but not allowed to publish: denied, silently
                guest.put(key, b"guest")
                time.sleep(0.02)
            until(lambda: all(b"fence" in g for g in got.values()), (injector, b"fence"))
    for name, payloads in got.items():
        assert set(payloads) == {b"lab", b"fence"}, f"the {name}'s subscriber got {payloads}"


def test_only_authenticated_writers_can_inject(router: str) -> None:
    _only_writers_inject(router, LAB, GUEST)


def test_deploy_router_config_lets_only_authenticated_writers_inject(
    deploy_router: str, secrets_dir: Path
) -> None:
    """deploy/zenohd.json5 as docker-compose's router runs it: a service's user (coordinator) may
    publish, the viewer only receives."""
    _only_writers_inject(deploy_router, _secret(secrets_dir, "coordinator"), _secret(secrets_dir, "viewer"))


def test_deploy_router_config_has_the_rules_of_hybridlab_router(tmp_path: Path) -> None:
    """One set of rules: the access_control block of deploy/zenohd.json5 is the one
    `hybridlab router --writers W --readers R` builds for its own subjects."""
    users = tmp_path / "users.txt"
    users.write_text("")
    deploy = router_config_from_file(str(DEPLOY_CONFIG), users_file=str(users))
    subjects = _subjects(deploy)
    users.write_text("".join(f"{u}:pw\n" for group in subjects.values() for u in group))  # all its users
    assert set(subjects) == {"writers", "readers"}
    rules = zenoh.Config()  # zenoh's normal form of both blocks: every optional field spelled out
    rules.insert_json5("access_control", json.dumps(access_control(subjects["writers"], subjects["readers"])))
    assert rules.get_json("access_control") == deploy.get_json("access_control")
    built = zenoh_config(
        mode="router",
        security=Security(users_file=str(users), writers=subjects["writers"], readers=subjects["readers"]),
    )
    assert built.get_json("access_control") == deploy.get_json("access_control")
    plain = zenoh.Config.from_file(str(DEPLOY_CONFIG))
    assert json.loads(plain.get_json("listen/endpoints")) == ["tcp/0.0.0.0:7447"]
    assert json.loads(plain.get_json("transport/auth/usrpwd/dictionary_file")) == "/run/secrets/zenoh_users"
    assert json.loads(plain.get_json("mode")) == "router"


def test_make_secrets_makes_every_user_of_the_deploy_config(secrets_dir: Path) -> None:
    lines = (secrets_dir / "zenoh_users").read_text().splitlines()
    users = dict(line.split(":", 1) for line in lines)
    subjects = _subjects(zenoh.Config.from_file(str(DEPLOY_CONFIG)))
    assert sorted(users) == sorted(subjects["writers"] + subjects["readers"])
    for user, password in users.items():
        assert len(password) >= 32 and (secrets_dir / f"{user}.password").read_text() == password
        assert (secrets_dir / f"{user}.password").stat().st_mode & 0o077 == 0, "readable by others"
    again = subprocess.run(["sh", str(MAKE_SECRETS), str(secrets_dir)], capture_output=True, text=True)
    assert again.returncode == 1 and "exists" in again.stderr, "existing secrets must not be overwritten"


def _run_through(endpoint: str, env: dict[str, str], out: Path) -> None:
    done = subprocess.run(
        [
            sys.executable,
            "-m",
            "hybridlab.cli",
            "run",
            "--duration",
            "0.2",
            "--connect",
            endpoint,
            "--out",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=180,
        env=env,
    )
    assert done.returncode == 0, done.stderr
    assert "steps            200" in done.stdout


def test_a_whole_run_through_the_secured_router(router: str, tmp_path: Path) -> None:
    _run_through(router, _env_without_credentials() | {USER_ENV: LAB[0], PASSWORD_ENV: LAB[1]}, tmp_path)


def test_a_whole_run_through_the_deploy_router_with_password_files(
    deploy_router: str, secrets_dir: Path, tmp_path: Path
) -> None:
    """The compose services' way: the user in the environment, the password in a (secret) file."""
    env = {USER_ENV: "coordinator", PASSWORD_FILE_ENV: str(secrets_dir / "coordinator.password")}
    _run_through(deploy_router, _env_without_credentials() | env, tmp_path / "run")


def test_half_credentials_are_a_config_error() -> None:
    with pytest.raises(ConfigError, match="both a user and a password"):
        Security(user="lab")


def test_credentials_from_files(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    for name in CREDENTIAL_ENVS:
        monkeypatch.delenv(name, raising=False)
    assert (Security.from_env().user, Security.from_env().password) == (None, None)
    user, password = tmp_path / "user", tmp_path / "password"
    user.write_text("lab\n")
    password.write_text("s3cret:with colon \n")  # only the trailing newline goes
    monkeypatch.setenv(USER_FILE_ENV, str(user))
    monkeypatch.setenv(PASSWORD_FILE_ENV, str(password))
    sec = Security.from_env()
    assert (sec.user, sec.password) == ("lab", "s3cret:with colon ")
    monkeypatch.setenv(PASSWORD_ENV, "also")
    with pytest.raises(ConfigError, match=f"set {PASSWORD_ENV} or {PASSWORD_FILE_ENV}, not both"):
        Security.from_env()
    monkeypatch.delenv(PASSWORD_ENV)
    monkeypatch.setenv(PASSWORD_FILE_ENV, str(tmp_path / "missing"))
    with pytest.raises(ConfigError, match="cannot be read") as exc:
        Security.from_env()
    assert "\n" not in str(exc.value)
    password.write_text("")
    monkeypatch.setenv(PASSWORD_FILE_ENV, str(password))
    with pytest.raises(ConfigError, match="is empty"):
        Security.from_env()


def test_bad_router_config_files_are_one_line_config_errors(tmp_path: Path) -> None:
    users = tmp_path / "users.txt"
    users.write_text(f"{LAB[0]}:{LAB[1]}\n")
    bad = {
        "missing.json5": None,
        "broken.json5": "{ mode: ",
        "unknown.json5": '{ mode: "router", no_such_key: 1 }',
        "client.json5": '{ mode: "client" }',
    }
    for name, text in bad.items():
        path = tmp_path / name
        if text is not None:
            path.write_text(text)
        with pytest.raises(ConfigError) as exc:
            router_config_from_file(str(path), users_file=str(users))
        message = str(exc.value)
        assert name in message and "\n" not in message and ".rs:" not in message, message
    with pytest.raises(ConfigError, match=r"users file .* does not exist"):
        router_config_from_file(str(DEPLOY_CONFIG))  # /run/secrets/zenoh_users: only in the container
    with pytest.raises(ConfigError, match="not valid"):
        router_config_from_file(str(DEPLOY_CONFIG), listen=["udp/nowhere"], users_file=str(users))


# ---- the router's failures reach the user as one line naming the cause, in seconds ----

A_FEW_SECONDS = 20.0  # s: generous on a shared 2-core machine (measured ~5-7 s including start-up)


def _node_against(
    endpoint: str, env: dict[str, str], config: Path
) -> tuple[subprocess.CompletedProcess[str], float]:
    start = time.monotonic()
    done = subprocess.run(
        [sys.executable, "-m", "hybridlab.cli", "node", "computational", "--config", str(config),
         "--mode", "client", "--connect", endpoint],
        capture_output=True, text=True, timeout=120, env=_env_without_credentials() | env,
    )  # fmt: skip
    return done, time.monotonic() - start


@pytest.fixture
def run_config(tmp_path: Path) -> Path:
    from hybridlab.config.run import RunConfig

    path = tmp_path / "config.json"
    RunConfig(run_id=f"auth-{os.getpid()}", system="HS1", duration=0.05).save(path)
    return path


@pytest.mark.parametrize(
    ("who", "message"),
    [
        (
            {USER_ENV: LAB[0], PASSWORD_ENV: "not-the-password"},
            "authentication failed or not reachable (user 'lab')",
        ),
        ({}, "authentication failed or not reachable (no user given: set HYBRIDLAB_ZENOH_USER"),
        (
            {USER_ENV: GUEST[0], PASSWORD_ENV: GUEST[1]},
            "user 'guest' may not publish on hybridlab/** at router",
        ),
    ],
)
def test_a_refused_node_says_why_in_one_line(
    router: str, run_config: Path, who: dict[str, str], message: str
) -> None:
    done, seconds = _node_against(router, who, run_config)
    assert done.returncode == 2, done.stderr
    assert message in done.stderr and len(done.stderr.strip().splitlines()) == 1, done.stderr
    assert "Traceback" not in done.stderr and seconds < A_FEW_SECONDS, seconds


def test_a_router_that_is_not_there_is_one_line(run_config: Path) -> None:
    from hybridlab.interface.transport import free_tcp_endpoint

    nobody = free_tcp_endpoint()
    done, seconds = _node_against(nobody, {"HYBRIDLAB_CONNECT_TIMEOUT": "1"}, run_config)
    assert done.returncode == 2 and f"router {nobody}: not reachable" in done.stderr, done.stderr
    assert len(done.stderr.strip().splitlines()) == 1 and seconds < A_FEW_SECONDS


def test_router_input_errors_are_one_line(router: str, tmp_path: Path) -> None:
    """A malformed users file, a writer it does not list, and a port already in use (the router of
    the fixture's): each one line, exit status 2."""
    bad = tmp_path / "bad-users"
    bad.write_text("lab-without-password\n")
    good = tmp_path / "users"
    good.write_text(f"{LAB[0]}:{LAB[1]}\n")
    for args, message in (
        (["--users-file", str(bad), "--writers", "lab"], "line 1: expected user:password"),
        (["--users-file", str(good), "--writers", "nosuchuser"], "writer 'nosuchuser' is not a user of"),
        (["--listen", router], f"listen endpoint {router}: address already in use"),
    ):
        done = subprocess.run(
            [sys.executable, "-m", "hybridlab.cli", "router", *args],
            capture_output=True, text=True, timeout=60, env=_env_without_credentials(),
        )  # fmt: skip
        assert done.returncode == 2, (args, done.stderr)
        assert message in done.stderr and len(done.stderr.strip().splitlines()) == 1, (args, done.stderr)
