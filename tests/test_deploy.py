"""The container deployment (docker-compose.yml, Dockerfile, deploy/) checked as files, and the same
router topology run with plain processes on loopback: a zenoh router and every lab role a client of it.
(tests/interface/test_security.py runs the deployment's router config, deploy/zenohd.json5, itself.)"""

from __future__ import annotations

import contextlib
import json
import os
import queue
import signal
import subprocess
import sys
import threading
import time
from importlib.metadata import version
from pathlib import Path
from typing import IO, Any

import pytest
import yaml

from hybridlab.cli import build_parser
from hybridlab.config.plan import plan_of
from hybridlab.config.run import RunConfig
from hybridlab.interface.transport import (
    PASSWORD_ENV,
    PASSWORD_FILE_ENV,
    USER_ENV,
    free_tcp_endpoint,
    zenoh_config,
)

REPO = Path(__file__).resolve().parents[1]
COMPOSE = REPO / "docker-compose.yml"
SECRETS = REPO / "deploy" / "secrets"  # made by deploy/make-secrets.sh; not in the repository
ROUTER_ENDPOINT = "tcp/router:7447"
ROLES = ("coordinator", "computational", "actuator", "physical")
CLI = [sys.executable, "-m", "hybridlab.cli"]
ROUTER_WAIT = 20.0  # s for the router to print that it listens
RUN_TIMEOUT = 120.0  # s for the whole distributed run
RUN_ARGS = ("--system", "HS1", "--duration", "0.2", "--dt", "1e-3", "--dt-out", "0.01")  # 200 steps


def _compose() -> dict[str, Any]:
    data = yaml.safe_load(COMPOSE.read_text())
    assert isinstance(data, dict) and isinstance(data.get("services"), dict), "no services in compose file"
    return data


def _services() -> dict[str, dict[str, Any]]:
    return _compose()["services"]


def _mounts(service: dict[str, Any]) -> dict[Path, tuple[Path, bool]]:
    """Container path -> (host path, read-only) of every bind mount of a service (short syntax)."""
    out: dict[Path, tuple[Path, bool]] = {}
    for volume in service.get("volumes", []):
        assert isinstance(volume, str), f"volume {volume!r}: expected the short SRC:DST[:ro] syntax"
        src, dst, *opts = volume.split(":")
        out[Path(dst)] = ((REPO / src).resolve(), "ro" in opts)
    return out


def _host_path(service: dict[str, Any], container_path: Path) -> Path:
    """The host file a service sees at `container_path`, through its bind mounts."""
    for dst, (src, _) in _mounts(service).items():
        if container_path.is_relative_to(dst):
            return src / container_path.relative_to(dst)
    raise AssertionError(f"{container_path} is not inside any volume of the service")


def test_compose_file_is_the_compose_spec() -> None:
    data = _compose()
    assert "version" not in data, "the compose spec has no version key"
    assert set(_services()) == {"router", "recorder", *ROLES}


def _secrets(service: dict[str, Any]) -> dict[Path, str]:
    """Container path -> secret name of every secret of a service (short or long syntax)."""
    out: dict[Path, str] = {}
    for secret in service.get("secrets", []):
        source, target = (
            (secret, secret) if isinstance(secret, str) else (secret["source"], secret.get("target"))
        )
        out[Path("/run/secrets") / (target or source)] = source
    return out


def _secret_file(name: str) -> Path:
    """The host file of a top-level secret of the compose file."""
    secrets = _compose().get("secrets", {})
    assert name in secrets, f"secret {name} is not declared at the top level"
    return (REPO / secrets[name]["file"]).resolve()


def _zenohd_config(router: dict[str, Any]) -> tuple[Path, Any]:
    """The host file of the router's zenohd config (its -c/--config), and that file loaded by zenoh."""
    import zenoh

    command = router["command"]
    assert isinstance(command, list)
    config = [command[i + 1] for i, a in enumerate(command[:-1]) if a in ("-c", "--config")]
    assert len(config) == 1, f"the router has no zenohd config file: {command}"
    assert not {"-l", "--listen"} & set(command), "the listen endpoint belongs in the config file"
    host = _host_path(router, Path(config[0]))
    assert _mounts(router)[Path(config[0])][1], "the router config is not mounted read-only"
    return host, zenoh.Config.from_file(str(host))


def test_router_service_is_zenohd_listening_on_7447() -> None:
    import zenoh

    router = _services()["router"]
    image, _, tag = str(router["image"]).partition(":")
    assert image == "eclipse/zenoh"
    assert tag.split(".")[:2] == version("eclipse-zenoh").split(".")[:2], "zenohd and the Python zenoh differ"
    host, config = _zenohd_config(router)
    assert host == REPO / "deploy" / "zenohd.json5"
    assert isinstance(config, zenoh.Config)
    assert json.loads(config.get_json("listen/endpoints")) == ["tcp/0.0.0.0:7447"]
    assert json.loads(config.get_json("mode")) == "router"


def test_router_service_authenticates_with_the_users_secret() -> None:
    """The zenohd config's users file is the router's Docker secret zenoh_users, declared in the compose
    file as a file under deploy/secrets/ (made by deploy/make-secrets.sh, never committed)."""
    router = _services()["router"]
    _, config = _zenohd_config(router)
    dictionary = Path(json.loads(config.get_json("transport/auth/usrpwd/dictionary_file")))
    acl = json.loads(config.get_json("access_control"))
    assert acl["enabled"] and acl["default_permission"] == "deny"
    secrets = _secrets(router)
    assert dictionary in secrets, f"{dictionary} is not a secret of the router: {secrets}"
    assert _secret_file(secrets[dictionary]).parent == SECRETS


def _writers() -> list[str]:
    _, config = _zenohd_config(_services()["router"])
    acl = json.loads(config.get_json("access_control"))
    return next(subject["usernames"] for subject in acl["subjects"] if subject["id"] == "writers")


@pytest.mark.parametrize("name", [*ROLES, "recorder"])
def test_service_is_a_writer_with_its_password_in_a_secret(name: str) -> None:
    """Each service logs in as the zenoh user of its own name, a writer of deploy/zenohd.json5, with its
    password from its own Docker secret (HYBRIDLAB_ZENOH_PASSWORD_FILE), never from the repository."""
    service = _services()[name]
    env = service.get("environment", {})
    assert isinstance(env, dict), "environment: expected the mapping syntax"
    assert env.get(USER_ENV) == name and name in _writers()
    assert PASSWORD_ENV not in env, "a password in the compose file"
    secrets = _secrets(service)
    password_file = Path(env[PASSWORD_FILE_ENV])
    assert password_file in secrets, f"{password_file} is not a secret of {name}"
    assert secrets[password_file] == f"{name}_password"
    assert _secret_file(secrets[password_file]) == SECRETS / f"{name}.password"


def test_secrets_are_made_by_make_secrets_and_kept_out_of_git_images_and_containers(tmp_path: Path) -> None:
    made = tmp_path / "secrets"
    done = subprocess.run(
        ["sh", str(REPO / "deploy" / "make-secrets.sh"), str(made)],
        capture_output=True,
        text=True,
        timeout=30,
    )
    assert done.returncode == 0, done.stderr
    for name in _compose()["secrets"]:
        file = _secret_file(name)
        assert file.parent == SECRETS and (made / file.name).is_file(), (
            f"make-secrets.sh does not make {name}"
        )
    assert "deploy/secrets/" in (REPO / ".gitignore").read_text().splitlines()
    assert "deploy/secrets" in (REPO / ".dockerignore").read_text().splitlines()
    for name, service in _services().items():
        for dst, (src, _) in _mounts(service).items():
            assert not SECRETS.is_relative_to(src) and not src.is_relative_to(SECRETS), (
                f"{name} mounts {src} at {dst}: it would see every secret"
            )


def test_every_role_of_the_configured_system_has_a_service() -> None:
    services = _services()
    coordinator = services["coordinator"]
    args = build_parser().parse_args(coordinator["command"])
    config = RunConfig.load(_host_path(coordinator, args.config))
    for role in (*plan_of(config.system).roles, "coordinator"):
        assert role in services, f"no service for role {role}"


@pytest.mark.parametrize("role", ROLES)
def test_role_service_runs_that_node_as_a_client_of_the_router(role: str) -> None:
    service = _services()[role]
    assert service["build"] == "."
    assert "router" in service["depends_on"]
    command = service["command"]
    assert isinstance(command, list) and all(isinstance(a, str) for a in command)
    args = build_parser().parse_args(command)
    assert args.command == "node" and args.role == role
    assert args.mode == "client" and args.connect == [ROUTER_ENDPOINT] and args.listen == []
    mounts = _mounts(service)
    assert mounts.get(args.config) == (REPO / "deploy" / "config.json", True), "config not mounted read-only"
    config_file = _host_path(service, args.config)
    assert config_file.is_relative_to(REPO / "deploy") and config_file.is_file()
    config = RunConfig.load(config_file)
    assert role == "coordinator" or role in plan_of(config.system).roles


def test_recorder_service_records_the_configured_run_and_the_coordinator_waits_for_it() -> None:
    services = _services()
    rec = services["recorder"]
    assert rec["build"] == "." and "router" in rec["depends_on"]
    args = build_parser().parse_args(rec["command"])
    assert args.command == "record" and args.mode == "client" and args.connect == [ROUTER_ENDPOINT]
    config = RunConfig.load(_host_path(rec, args.config))
    assert args.run_id == config.run_id
    mounts = _mounts(rec)
    assert Path("/runs") in mounts and not mounts[Path("/runs")][1], "./runs not mounted writable at /runs"
    assert Path(args.out).parent == Path("/runs")
    coordinator = build_parser().parse_args(services["coordinator"]["command"])
    assert coordinator.with_recorder


def test_deploy_config_is_the_compose_run_of_hs1() -> None:
    config = RunConfig.load(REPO / "deploy" / "config.json")
    assert config == RunConfig(run_id="compose-HS1", system="HS1", duration=20.0)


def test_dockerfile_installs_the_repo_with_hybridlab_as_entrypoint() -> None:
    lines = [ln.strip() for ln in (REPO / "Dockerfile").read_text().splitlines()]
    assert lines[[ln.startswith("FROM ") for ln in lines].index(True)] == "FROM python:3.11-slim"
    assert any(ln.startswith("RUN pip install .") for ln in lines)
    assert 'ENTRYPOINT ["hybridlab"]' in lines
    # the image compiles the compose run's equations at build time: a fresh container only loads them
    assert "RUN hybridlab compile --config /opt/hybridlab/config.json" in lines
    assert any("cp deploy/config.json /opt/hybridlab/config.json" in ln for ln in lines)
    ignored = (REPO / ".dockerignore").read_text().splitlines()
    assert ".venv" in ignored and ".git" in ignored


def _lines(stream: IO[str], out: queue.Queue[str]) -> None:
    for line in stream:
        out.put(line)


def _end_group(proc: subprocess.Popen[str]) -> None:
    """SIGTERM the process group of `proc`, then SIGKILL it if it has not exited within 10 s."""
    with contextlib.suppress(ProcessLookupError):
        os.killpg(proc.pid, signal.SIGTERM)
    try:
        proc.wait(10)
    except subprocess.TimeoutExpired:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(10)


def test_distributed_run_through_a_router_process(tmp_path: Path) -> None:
    """`hybridlab router` and `hybridlab run --connect`: every node (coordinator included) is a zenoh
    client whose only endpoint is the router, so every message goes through it. A client session of
    this test, also connected only to the router, sees every role's Hello, step-0 state and Done.

    It subscribes to control and state keys only: a subscriber matching the signal keys would make the
    nodes' publishers "matching" before their consumers subscribe, and so defeat the readiness wait.
    """
    import zenoh

    endpoint = free_tcp_endpoint()
    run_id = f"deploy-{os.getpid()}"
    router = subprocess.Popen(
        [*CLI, "router", "--listen", endpoint],
        stdin=subprocess.DEVNULL,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
    )
    try:
        assert router.stdout is not None
        output: queue.Queue[str] = queue.Queue()
        threading.Thread(target=_lines, args=(router.stdout, output), daemon=True).start()
        deadline, seen = time.monotonic() + ROUTER_WAIT, list[str]()
        while not any(ln.startswith("router ") and f"listening on {endpoint}" in ln for ln in seen):
            try:
                seen.append(output.get(timeout=max(0.01, deadline - time.monotonic())))
            except queue.Empty:
                pytest.fail(f"router did not listen within {ROUTER_WAIT:g} s: {''.join(seen)!r}")
        assert router.poll() is None

        keys_seen: set[str] = set()
        lock = threading.Lock()

        def on_sample(sample: zenoh.Sample) -> None:
            with lock:
                keys_seen.add(str(sample.key_expr))

        with zenoh.open(zenoh_config(mode="client", connect=[endpoint])) as session:
            subs = [
                session.declare_subscriber(f"hybridlab/{run_id}/{what}", on_sample)
                for what in ("ctl/**", "state/*")
            ]
            run = subprocess.Popen(
                [*CLI, "run", *RUN_ARGS, "--run-id", run_id, "--connect", endpoint, "--out", str(tmp_path)],
                stdin=subprocess.DEVNULL,
                stdout=subprocess.PIPE,
                stderr=subprocess.PIPE,
                text=True,
                start_new_session=True,
            )
            try:
                stdout, stderr = run.communicate(timeout=RUN_TIMEOUT)
            except subprocess.TimeoutExpired:
                _end_group(run)
                pytest.fail(f"hybridlab run did not finish within {RUN_TIMEOUT:g} s")
            time.sleep(0.2)  # the last samples the router forwards
            for sub in subs:
                sub.undeclare()
        assert run.returncode == 0, stderr + stdout
        assert "steps            200" in stdout
        assert router.poll() is None, "the router exited during the run"

        expected = {
            f"hybridlab/{run_id}/{what}/{role}"
            for what in ("ctl/hello", "state", "ctl/done")
            for role in plan_of("HS1").roles
        }
        with lock:
            missing = expected - keys_seen
        assert not missing, f"never seen through the router: {sorted(missing)}"
    finally:
        _end_group(router)
    assert router.returncode == 0, "the router did not exit cleanly on SIGTERM"
