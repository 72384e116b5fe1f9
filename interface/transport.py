"""How messages travel: zenoh 1.10 sessions, publishers and endpoints for a run.

- Congestion control: zenoh's default, DROP, silently loses samples when a subscriber falls behind, so
  every publisher of the lockstep protocol uses BLOCK with reliable delivery (`declare_publisher`): a
  slow subscriber throttles its publisher instead. A BLOCKed link that makes no progress for
  transport/link/tx/queue/congestion_control/block/wait_before_close (5 s by default) is closed by zenoh.
- Liveliness: a killed process's token disappears as soon as its socket closes; a frozen one (SIGSTOP)
  only when its lease expires (transport/link/tx/lease, set here to lease_ms = 3000). A frozen node is
  named sooner by the step deadline (its peers' stall reports); the lease only has to outlast a healthy
  process that a busy machine leaves without CPU for a while, which 1 s did not on 2 loaded cores.
  keep_alive is how many keep-alive messages a node sends per lease.
- Latency: the lockstep's hops are wake-up bound; ZENOH_RUNTIME = LOW_LATENCY_RUNTIME
  (`low_latency_runtime_env`, for child processes: the variable is read when zenoh starts) shortens
  them (benchmarks/README.md, `bench_codec.py --transport`).
- subscriber.recv() has no timeout: wake it with a session-local put on a key it subscribes to
  (`wake_subscriber`). Undeclaring it from another thread while it blocks raises "RuntimeError: Already
  borrowed".
- A router (a Python session in mode "router") carries every message twice: peer to peer is faster.
"""

from __future__ import annotations

import json
import math
import os
import re
import socket
import time
from collections.abc import Sequence
from typing import Any, Literal

import zenoh

from hybridlab.errors import ConfigError

#: ZENOH_RUNTIME that measured ~33 µs loopback round trips (vs ~160 µs by default) on 2 cores
LOW_LATENCY_RUNTIME = (
    "(app: (handover: rx), acc: (handover: rx), tx: (handover: rx), net: (handover: rx), "
    "rx: (worker_threads: 1))"
)
MODES: tuple[str, ...] = ("peer", "client", "router")
#: a Unix socket (zenoh's unixsock-stream link): the launcher's peer mesh on one machine. On the 2-core
#: machine a 3-process ring of zenoh callbacks ran ~10-15% faster than over tcp/127.0.0.1 (no TCP stack).
_UNIX_ENDPOINT = re.compile(r"unixsock-stream/(?P<path>/[^\0#?]+)")
UNIX_PATH_MAX = 108  # bytes in sockaddr_un.sun_path, with its terminating NUL
_ENDPOINT = re.compile(r"tcp/(?P<host>\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9][A-Za-z0-9.-]*):(?P<port>[0-9]{1,5})")

#: publish with express=True (each put goes out at once instead of waiting to be batched). Measured with
#: benchmarks/bench_codec.py --transport (2 processes, encoded Command ping-pong, idle 2-core machine): the
#: median round trip was 0-20% lower with express in 5 of 6 paired runs (e.g. 121 vs 130 µs), never
#: clearly worse; the machine is noisy (the same runs gave 34-42 µs when the CPUs were kept busy).
EXPRESS = True
#: how long a client waits for its router to accept connections [s]: a few seconds by default (a user at a
#: terminal); docker-compose, whose services may start before their router, sets 30
CONNECT_TIMEOUT_ENV = "HYBRIDLAB_CONNECT_TIMEOUT"
DEFAULT_CONNECT_TIMEOUT = 5.0
#: once the router accepts connections, how long zenoh may take to open an authenticated session [ms]
#: (a refused password is retried by zenoh until this timeout)
HANDSHAKE_TIMEOUT_MS = 3_000


def validate_endpoint(endpoint: object) -> str:
    """Return `endpoint` if it looks like tcp/HOST:PORT (HOST a name, IPv4 or [IPv6]) or
    unixsock-stream/ABSOLUTE_PATH (a Unix socket, this machine only); ConfigError if not."""
    if isinstance(endpoint, str):
        unix = _UNIX_ENDPOINT.fullmatch(endpoint)
        if unix is not None and len(os.fsencode(unix["path"])) < UNIX_PATH_MAX:
            return endpoint
    match = _ENDPOINT.fullmatch(endpoint) if isinstance(endpoint, str) else None
    if match is None or not 0 <= int(match["port"]) <= 65535:
        raise ConfigError(
            f"zenoh endpoint {endpoint!r} is not valid (expected tcp/HOST:PORT, e.g. tcp/127.0.0.1:7447, "
            "or unixsock-stream/ABSOLUTE_PATH)"
        )
    return endpoint  # type: ignore[return-value]


USER_ENV, PASSWORD_ENV = "HYBRIDLAB_ZENOH_USER", "HYBRIDLAB_ZENOH_PASSWORD"
#: the same credentials read from a file (a Docker secret such as /run/secrets/zenoh_password)
USER_FILE_ENV, PASSWORD_FILE_ENV = f"{USER_ENV}_FILE", f"{PASSWORD_ENV}_FILE"
# every message kind zenoh's access control knows; the run's own nodes may use them all
ACL_MESSAGES = (
    "put",
    "delete",
    "declare_subscriber",
    "query",
    "declare_queryable",
    "reply",
    "liveliness_token",
    "declare_liveliness_subscriber",
    "liveliness_query",
)
# what a reader sends the router (it subscribes) and what the router may send it (what it subscribed to)
READER_DECLARES = ("declare_subscriber", "declare_liveliness_subscriber", "liveliness_query")
READER_RECEIVES = ("put", "delete", "liveliness_token", "reply")
ACL_KEYS = ("hybridlab/**",)


def access_control(writers: Sequence[str], readers: Sequence[str]) -> dict[str, Any]:
    """Zenoh's access_control block of a hybridlab router: default deny; `writers` may send and receive
    every message on hybridlab/**, `readers` only declare subscribers (ingress) and receive what they
    subscribed to (egress). deploy/zenohd.json5 holds the same block (tests/interface/test_security.py
    checks it)."""
    rules: list[dict[str, Any]] = []
    subjects: list[dict[str, Any]] = []
    policies: list[dict[str, Any]] = []
    writer_grants = [("", ["ingress", "egress"], ACL_MESSAGES)]
    reader_grants = [("-declare", ["ingress"], READER_DECLARES), ("-receive", ["egress"], READER_RECEIVES)]
    for name, users, grants in (("writers", writers, writer_grants), ("readers", readers, reader_grants)):
        if not users:
            continue
        for suffix, flows, messages in grants:
            rules.append(
                {
                    "id": name + suffix,
                    "permission": "allow",
                    "flows": flows,
                    "messages": list(messages),
                    "key_exprs": list(ACL_KEYS),
                }
            )
        subjects.append({"id": name, "usernames": list(users)})
        policies.append({"id": name, "rules": [name + suffix for suffix, _, _ in grants], "subjects": [name]})
    return {
        "enabled": True,
        "default_permission": "deny",
        "rules": rules,
        "subjects": subjects,
        "policies": policies,
    }


def _credential(name: str) -> str | None:
    """The value of environment variable `name`, or the content of the file named by `name`_FILE (one
    trailing newline stripped); None if neither is set. ConfigError if both are, or the file is unreadable."""
    value, path = os.environ.get(name) or None, os.environ.get(f"{name}_FILE") or None
    if path is None:
        return value
    if value is not None:
        raise ConfigError(f"set {name} or {name}_FILE, not both")
    try:
        with open(path, encoding="utf-8") as f:
            text = f.read().removesuffix("\n").removesuffix("\r")
    except (OSError, UnicodeDecodeError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else exc
        raise ConfigError(f"{name}_FILE {path!r} cannot be read ({reason})") from None
    if not text:
        raise ConfigError(f"{name}_FILE {path!r} is empty")
    return text


def users_file_problems(path: str) -> list[str]:
    """What is wrong with zenoh's user:password dictionary file at `path` (empty if nothing): it must
    exist, be UTF-8 and hold one "user:password" per non-empty line, neither part empty."""
    try:
        with open(path, encoding="utf-8") as f:
            lines = f.read().splitlines()
    except FileNotFoundError:
        return [f"users file {path!r} does not exist (expected lines of user:password)"]
    except UnicodeDecodeError:
        return [f"users file {path!r} is not UTF-8 text (expected lines of user:password)"]
    except OSError as exc:
        return [f"users file {path!r} cannot be read ({exc.strerror or exc})"]
    bad = [i for i, ln in enumerate(lines, 1) if ln.strip() and not all(ln.partition(":")[::2])]
    if bad:
        return [f"users file {path!r}, line {bad[0]}: expected user:password"]
    if not any(ln.strip() for ln in lines):
        return [f"users file {path!r} is empty (expected lines of user:password)"]
    return []


def users_in_file(path: str) -> set[str]:
    """The user names of a valid users file (`users_file_problems` empty)."""
    with open(path, encoding="utf-8") as f:
        return {ln.partition(":")[0] for ln in f.read().splitlines() if ln.strip()}


class Security:
    """Zenoh user/password authentication and, on a router, access control for hybridlab's keys.

    A node's credentials come from the environment (HYBRIDLAB_ZENOH_USER, HYBRIDLAB_ZENOH_PASSWORD, or
    HYBRIDLAB_ZENOH_USER_FILE, HYBRIDLAB_ZENOH_PASSWORD_FILE naming files such as Docker secrets), never
    from the repository. A router reads its users from `users_file` (zenoh's dictionary: one
    "user:password" per line) and lets only `writers` publish, subscribe and declare liveliness on
    hybridlab/**, `readers` only subscribe there and receive (`access_control`); everything else is
    denied (denial is silent in zenoh: a refused put simply reaches nobody).
    """

    def __init__(
        self,
        *,
        user: str | None = None,
        password: str | None = None,
        users_file: str | None = None,
        writers: Sequence[str] = (),
        readers: Sequence[str] = (),
    ) -> None:
        problems = []
        if (user is None) != (password is None):
            problems.append(f"zenoh credentials need both a user and a password ({USER_ENV}, {PASSWORD_ENV})")
        if users_file is not None:
            problems += users_file_problems(users_file)
        if (writers or readers) and users_file is None:
            problems.append("access control (writers, readers) needs a users file to authenticate them")
        elif users_file is not None and not problems:
            known = users_in_file(users_file)
            for what, names in (("writer", writers), ("reader", readers)):
                unknown = [u for u in names if u not in known]
                if unknown:
                    problems.append(
                        f"{what} {unknown[0]!r} is not a user of {users_file!r} "
                        f"(its users: {', '.join(sorted(known))})"
                    )
            both = set(writers) & set(readers)
            if both:
                problems.append(f"user {sorted(both)[0]!r} is both a writer and a reader")
        if problems:
            raise ConfigError(problems)
        self.user, self.password, self.users_file = user, password, users_file
        self.writers, self.readers = tuple(writers), tuple(readers)

    @staticmethod
    def from_env() -> Security:
        return Security(user=_credential(USER_ENV), password=_credential(PASSWORD_ENV))

    def settings(self, mode: str) -> dict[str, Any]:
        out: dict[str, Any] = {}
        auth: dict[str, str] = {}
        if self.user is not None and self.password is not None:
            auth |= {"user": self.user, "password": self.password}
        if self.users_file is not None:
            auth["dictionary_file"] = self.users_file
        if auth:
            out["transport/auth/usrpwd"] = auth
        if mode == "router" and (self.writers or self.readers):
            out["access_control"] = access_control(self.writers, self.readers)
        return out


def _zenoh_message(exc: Exception) -> str:
    """A zenoh error as one line, without the source location of zenoh's build."""
    return re.sub(r"\s+at \S+\.rs:\d+\.?$", "", " ".join(str(exc).split()))


def zenoh_config_error(exc: BaseException) -> ConfigError | None:
    """A zenoh error (opening a session: a bad endpoint, a port in use, a router that refuses) as the
    setup error it is, in one line; None for any other exception."""
    if not isinstance(exc, Exception) or type(exc).__module__.split(".")[0] != "zenoh":
        return None
    return ConfigError(zenoh_error_line(exc))


def zenoh_error_line(exc: Exception) -> str:
    """A zenoh error met while opening a session, as one line naming its cause."""
    text = _zenoh_message(exc)
    in_use = re.search(r"bound to (\S+?):? \[.*Address already in use", text)
    if in_use is not None:
        return f"listen endpoint {in_use[1]}: address already in use (another process listens there)"
    return "zenoh: " + re.sub(r" at /\S+\.rs:\d+\.?", "", text)


def router_config_from_file(
    path: str, *, listen: Sequence[str] = (), users_file: str | None = None
) -> zenoh.Config:
    """A router's zenoh configuration from a zenohd config file (JSON5, such as deploy/zenohd.json5, the
    container deployment's router), its listen endpoints and users file (transport/auth/usrpwd/
    dictionary_file) replaced when given: a Python router with the very rules of that deployment.
    ConfigError (one line each) if the file is missing, not a zenoh router configuration, or names a
    users file that does not exist."""
    problems: list[str] = []
    for endpoint in listen:
        try:
            validate_endpoint(endpoint)
        except ConfigError as exc:
            problems.extend(exc.problems)
    if not os.path.isfile(path):
        problems.append(f"zenoh config file {path!r} does not exist")
    if problems:
        raise ConfigError(problems)
    try:
        config = zenoh.Config.from_file(path)
        if listen:
            config.insert_json5("listen/endpoints", json.dumps(list(listen)))
        if users_file is not None:
            config.insert_json5("transport/auth/usrpwd/dictionary_file", json.dumps(users_file))
        mode = json.loads(config.get_json("mode"))
        dictionary = json.loads(config.get_json("transport/auth/usrpwd/dictionary_file"))
    except zenoh.ZError as exc:
        raise ConfigError(f"zenoh config file {path!r} is not valid: {_zenoh_message(exc)}") from None
    if mode != "router":
        problems.append(f'zenoh config file {path!r} has mode {mode!r} (expected "router")')
    if dictionary is not None and not os.path.isfile(dictionary):
        problems.append(f"users file {dictionary!r} does not exist (expected lines of user:password)")
    if problems:
        raise ConfigError(problems)
    return config


def zenoh_config(
    *,
    mode: Literal["peer", "client", "router"] = "peer",
    listen: Sequence[str] = (),
    connect: Sequence[str] = (),
    lease_ms: int = 3000,
    keep_alive: int = 4,
    security: Security | None = None,
) -> zenoh.Config:
    """A zenoh configuration for one node of a run.

    Multicast scouting is off (and gossip too in peer mode): nodes find each other only through the
    explicit `listen` and `connect` endpoints (tcp/HOST:PORT). `lease_ms` [ms] is how long a silent peer is
    kept (transport/link/tx/lease: a frozen peer's liveliness token goes after about that long);
    `keep_alive` keep-alive messages are sent per lease. Mode "router" makes this session a router (there
    is no zenohd on PyPI), for the multi-machine topology. `security`: authentication and (router)
    access control, by default the credentials in the environment (`Security.from_env`). ConfigError on
    a bad value.
    """
    problems: list[str] = []
    if mode not in MODES:
        problems.append(f"zenoh mode {mode!r} unknown (expected one of {', '.join(MODES)})")
    for what, endpoints in (("listen", listen), ("connect", connect)):
        if isinstance(endpoints, str):
            problems.append(f"{what} endpoints {endpoints!r} must be a sequence of strings, not one string")
            continue
        for endpoint in endpoints:
            try:
                validate_endpoint(endpoint)
            except ConfigError as exc:
                problems.extend(exc.problems)
    if type(lease_ms) is not int or not 100 <= lease_ms <= 3_600_000:
        problems.append(f"lease_ms {lease_ms!r} out of range (expected an integer from 100 to 3600000 ms)")
    if type(keep_alive) is not int or not 1 <= keep_alive <= 100:
        problems.append(f"keep_alive {keep_alive!r} out of range (expected an integer from 1 to 100)")
    if problems:
        raise ConfigError(problems)

    config = zenoh.Config()
    settings: dict[str, Any] = {
        "mode": mode,
        "scouting/multicast/enabled": False,
        "transport/link/tx/lease": lease_ms,
        "transport/link/tx/keep_alive": keep_alive,
        "connect/endpoints": list(connect),
    }
    if listen or mode == "peer":
        # a peer with no listen endpoint must not open zenoh's default (tcp/[::]:0 on every interface)
        settings["listen/endpoints"] = list(listen)
    if mode == "peer":
        settings["scouting/gossip/enabled"] = False
    if mode == "client":
        # A client started before its router (docker-compose's depends_on only orders the starts)
        # retries for connect_timeout() instead of failing at once; zenoh.open waits that long.
        settings["connect/timeout_ms"] = round(1000 * connect_timeout())
        settings["connect/retry"] = {
            "period_init_ms": 100,
            "period_max_ms": 1000,
            "period_increase_factor": 2,
        }
    settings |= (security or Security.from_env()).settings(mode)
    for key, value in settings.items():
        config.insert_json5(key, json.dumps(value))
    return config


#: `hybridlab node`, `record` and `replay --publish` started by hand in peer mode with neither --listen nor
#: --connect: each process listens on its own loopback port, PEER_PORT_ENV (7450 by default) plus its
#: index in PEER_PROCESSES, and connects to all the others' (zenoh retries a peer's connects in the
#: background, so the processes may start in any order). One such run at a time per machine and port.
PEER_PORT_ENV = "HYBRIDLAB_PEER_PORT"
DEFAULT_PEER_PORT = 7450
PEER_PROCESSES = ("coordinator", "computational", "actuator", "physical", "recorder", "replay")


def default_peer_endpoints(process: str) -> tuple[list[str], list[str]]:
    """(listen, connect) of `process` (one of PEER_PROCESSES) in the by-hand peer mesh on loopback."""
    text = os.environ.get(PEER_PORT_ENV, "").strip() or str(DEFAULT_PEER_PORT)
    last = 65535 - len(PEER_PROCESSES) + 1
    if not text.isdigit() or not 1024 <= int(text) <= last:
        raise ConfigError(f"{PEER_PORT_ENV}={text!r} must be a port number from 1024 to {last}")
    ports = {p: int(text) + i for i, p in enumerate(PEER_PROCESSES)}
    endpoint = {p: f"tcp/127.0.0.1:{port}" for p, port in ports.items()}
    return [endpoint[process]], [e for p, e in endpoint.items() if p != process]


def connect_timeout() -> float:
    """How long a client waits for its router to accept connections [s] (CONNECT_TIMEOUT_ENV)."""
    text = os.environ.get(CONNECT_TIMEOUT_ENV, "").strip()
    if not text:
        return DEFAULT_CONNECT_TIMEOUT
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and 0 < value <= 3600):
        raise ConfigError(f"{CONNECT_TIMEOUT_ENV}={text!r} must be a number of seconds from 0 to 3600")
    return value


def _accepts(endpoint: str, timeout: float) -> bool:
    """Whether something accepts a stream connection at `endpoint` (tcp/HOST:PORT or a Unix socket)."""
    unix = _UNIX_ENDPOINT.fullmatch(endpoint)
    try:
        if unix is not None:
            with socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) as sock:
                sock.settimeout(timeout)
                sock.connect(unix["path"])
            return True
        match = _ENDPOINT.fullmatch(endpoint)
        if match is None:
            return False
        host = match["host"].strip("[]")
        with socket.create_connection((host, int(match["port"])), timeout=timeout):
            return True
    except OSError:
        return False


def check_router(
    connect: Sequence[str],
    *,
    publishes: bool,
    security: Security | None = None,
    timeout: float | None = None,
) -> None:
    """Fail early, in one line, where a client of the router(s) at `connect` would not work: nothing
    accepts connections there within `timeout` [s] (default `connect_timeout()`); the router refuses the
    credentials (`security`, by default the environment's); or, if this process `publishes`, its user may
    not publish on hybridlab/** (zenoh's access control denies silently: a liveliness token declared here
    is looked for at the router, which answers for the tokens it accepted). ConfigError naming the cause."""
    if not connect:
        raise ConfigError("zenoh client mode needs --connect tcp/HOST:PORT (the router to use)")
    for endpoint in connect:
        validate_endpoint(endpoint)
    security = security or Security.from_env()
    wait = connect_timeout() if timeout is None else timeout
    where = ", ".join(connect)
    deadline = time.monotonic() + wait
    while not any(_accepts(e, min(1.0, wait)) for e in connect):
        if time.monotonic() >= deadline:
            raise ConfigError(
                f"router {where}: not reachable (nothing accepted a connection within {wait:g} s; "
                f"{CONNECT_TIMEOUT_ENV} sets how long to wait)"
            )
        time.sleep(0.1)
    who = f"user {security.user!r}" if security.user else f"no user given: set {USER_ENV}, {PASSWORD_ENV}"
    conf = zenoh_config(mode="client", connect=connect, security=security)
    conf.insert_json5("connect/timeout_ms", json.dumps(HANDSHAKE_TIMEOUT_MS))
    try:
        session = zenoh.open(conf)
    except zenoh.ZError:
        raise ConfigError(f"router {where}: authentication failed or not reachable ({who})") from None
    try:
        if publishes and not _router_accepts_token(session):
            raise ConfigError(
                f"{who} may not publish on {ACL_KEYS[0]} at router {where}: "
                "it is a reader, or not one of the router's writers"
            )
    finally:
        session.close()


def _router_accepts_token(session: zenoh.Session, timeout: float = 2.0) -> bool:
    """Whether a liveliness token declared by `session` reaches its router: a liveliness query for it is
    answered twice, by this session and by the router (zenoh 1.10's replies carry no replier id); once
    if the router denied the token."""
    me = str(session.info.zid())
    key = f"{ACL_KEYS[0].removesuffix('/**')}/_access_check/{me}"
    token = session.liveliness().declare_token(key)
    try:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            replies = session.liveliness().get(key, timeout=max(0.1, deadline - time.monotonic()))
            if sum(r.ok is not None for r in replies) >= 2:
                return True
            time.sleep(0.05)
        return False
    finally:
        token.undeclare()


def declare_publisher(session: zenoh.Session, key: str, *, express: bool = EXPRESS) -> zenoh.Publisher:
    """A publisher for the lockstep protocol: CongestionControl.BLOCK, reliable, express by default.

    BLOCK never drops a sample (DROP, zenoh's default, loses them under load); a full queue blocks put().
    """
    return session.declare_publisher(
        key,
        congestion_control=zenoh.CongestionControl.BLOCK,
        reliability=zenoh.Reliability.RELIABLE,
        express=express,
    )


def put_options(*, express: bool = EXPRESS) -> dict[str, Any]:
    """Keyword arguments for session.put with the same delivery as declare_publisher (except reliability,
    which is a property of publishers only: session.put uses the default, reliable)."""
    return {"congestion_control": zenoh.CongestionControl.BLOCK, "express": express}


def wait_matching(publisher: zenoh.Publisher, timeout: float) -> bool:
    """Wait up to `timeout` [s] until some subscriber matches the publisher; True if one does.

    Publish only after this: zenoh delivers a put only to subscribers already known to the publisher.
    """
    deadline = time.monotonic() + timeout
    while not is_matching(publisher):
        if time.monotonic() >= deadline:
            return False
        time.sleep(0.001)
    return True


def is_matching(publisher: zenoh.Publisher) -> bool:
    """Whether some subscriber matches the publisher now.

    zenoh 1.10's publisher.matching_status is a MatchingStatus object (always truthy), not the bool its
    type stub says: the answer is its .matching.
    """
    status: Any = publisher.matching_status
    return bool(status.matching) if hasattr(status, "matching") else bool(status)


def wake_subscriber(session: zenoh.Session, key: str, payload: bytes = b"") -> None:
    """Wake a subscriber of this session blocked in recv() on `key` (which must match its key expression).

    The put stays in the session (Locality.SESSION_LOCAL): the subscriber gets a sample with this payload,
    nobody else does. subscriber.recv() has no timeout, so this is how another thread stops a wait.
    """
    session.put(key, payload, allowed_destination=zenoh.Locality.SESSION_LOCAL)


def unix_endpoint(directory: str, name: str) -> str:
    """The Unix-socket endpoint `name`.sock in `directory` (which should be private to the run and short:
    the whole path must stay under UNIX_PATH_MAX bytes)."""
    return validate_endpoint(f"unixsock-stream/{os.path.abspath(directory)}/{name}.sock")


def free_tcp_endpoint() -> str:
    """A currently free loopback endpoint "tcp/127.0.0.1:PORT" (port chosen by the OS, then released)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    return f"tcp/127.0.0.1:{port}"


def low_latency_runtime_env() -> dict[str, str]:
    """Environment for a child process whose zenoh runtime gives ~33 µs loopback round trips.

    Merge it into the child's environment (os.environ | low_latency_runtime_env()). To get the default
    runtime, remove ZENOH_RUNTIME from the environment: an empty value makes zenoh.open crash.
    """
    return {"ZENOH_RUNTIME": LOW_LATENCY_RUNTIME}
