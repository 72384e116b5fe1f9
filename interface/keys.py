"""Zenoh key expressions: one namespace per run, "hybridlab/{run_id}/...".

    hybridlab/{run}/sig/{producer}/{consumer}/{kind}   interface signals, one key per edge and kind
    hybridlab/{run}/state/{role}                       a node's NodeState
    hybridlab/{run}/ctl/{verb}[/{role}]                control: hello, start, abort, done
    hybridlab/{run}/alive/{role}                       a node's liveliness token

A node subscribes to inputs_of(run, itself); a recorder subscribes to everything(run) and uses parse() to
know what each sample is.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from hybridlab.errors import ConfigError

ROOT = "hybridlab"
NAME_PATTERN = r"[A-Za-z0-9][A-Za-z0-9_.-]{0,63}"
_NAME = re.compile(NAME_PATTERN)
SIGNAL_KINDS: tuple[str, ...] = ("command", "achieved", "measured_force")
VERBS: tuple[str, ...] = ("hello", "start", "abort", "done")
CATEGORIES: tuple[str, ...] = ("sig", "state", "ctl", "alive")


def validate_name(what: str, value: object) -> str:
    """Return `value` if it is a valid run id or role: 1-64 of [A-Za-z0-9_.-], starting alphanumeric.

    Such names are safe as one zenoh key chunk (no '/', '*', '$', '?', '#'). ConfigError otherwise.
    """
    if not isinstance(value, str) or _NAME.fullmatch(value) is None:
        raise ConfigError(
            f"{what} {value!r} is not a valid name (expected 1-64 characters of A-Z a-z 0-9 _ . -, "
            "starting with a letter or digit)"
        )
    return value


def _choice(what: str, value: str, allowed: tuple[str, ...]) -> str:
    if value not in allowed:
        raise ConfigError(f"{what} {value!r} unknown (expected one of {', '.join(allowed)})")
    return value


def signal(run_id: str, producer: str, consumer: str, kind: str) -> str:
    """The key of the `kind` signal ("command", "achieved", "measured_force") from producer to consumer."""
    validate_name("run id", run_id)
    validate_name("producer role", producer)
    validate_name("consumer role", consumer)
    _choice("signal kind", kind, SIGNAL_KINDS)
    return f"{ROOT}/{run_id}/sig/{producer}/{consumer}/{kind}"


def inputs_of(run_id: str, consumer: str) -> str:
    """Every signal sent to `consumer` (what one node subscribes to)."""
    validate_name("run id", run_id)
    validate_name("consumer role", consumer)
    return f"{ROOT}/{run_id}/sig/*/{consumer}/*"


def state(run_id: str, role: str) -> str:
    """The key of a node's NodeState."""
    validate_name("run id", run_id)
    validate_name("role", role)
    return f"{ROOT}/{run_id}/state/{role}"


def control(run_id: str, verb: str, role: str | None = None) -> str:
    """The key of a control verb (hello, start, abort, done), optionally per role."""
    validate_name("run id", run_id)
    _choice("control verb", verb, VERBS)
    if role is None:
        return f"{ROOT}/{run_id}/ctl/{verb}"
    validate_name("role", role)
    return f"{ROOT}/{run_id}/ctl/{verb}/{role}"


def control_all(run_id: str) -> str:
    """Every control key of a run."""
    validate_name("run id", run_id)
    return f"{ROOT}/{run_id}/ctl/**"


def log(run_id: str, role: str) -> str:
    """Where `role` sends its Batch of recent messages for the recorder."""
    validate_name("run id", run_id)
    validate_name("role", role)
    return f"{ROOT}/{run_id}/log/{role}"


def log_all(run_id: str) -> str:
    validate_name("run id", run_id)
    return f"{ROOT}/{run_id}/log/*"


def alive(run_id: str, role: str) -> str:
    """The liveliness token key of a role."""
    validate_name("run id", run_id)
    validate_name("role", role)
    return f"{ROOT}/{run_id}/alive/{role}"


def alive_all(run_id: str) -> str:
    """Every liveliness token of a run (for a liveliness subscriber)."""
    validate_name("run id", run_id)
    return f"{ROOT}/{run_id}/alive/*"


def everything(run_id: str) -> str:
    """Every key of a run (what a recorder subscribes to)."""
    validate_name("run id", run_id)
    return f"{ROOT}/{run_id}/**"


@dataclass(frozen=True, slots=True)
class ParsedKey:
    """What a key of the namespace names.

    category is "sig", "state", "ctl" or "alive". kind is the message kind carried on the key ("command",
    "achieved", "measured_force", "state", "hello", "start", "abort", "done"), None for "alive" (liveliness
    tokens carry no payload). producer and consumer are set for signals; role for state, alive and ctl
    keys that name one.
    """

    run_id: str
    category: str
    kind: str | None
    producer: str | None = None
    consumer: str | None = None
    role: str | None = None


def parse(key: str) -> ParsedKey:
    """Parse a concrete key of the namespace (no wildcards). ConfigError naming the key otherwise."""
    parts = str(key).split("/")
    try:
        if len(parts) < 3 or parts[0] != ROOT:
            raise ConfigError(f"not under {ROOT}/")
        run_id = validate_name("run id", parts[1])
        category, rest = parts[2], parts[3:]
        if category == "sig" and len(rest) == 3:
            producer = validate_name("producer role", rest[0])
            consumer = validate_name("consumer role", rest[1])
            kind = _choice("signal kind", rest[2], SIGNAL_KINDS)
            return ParsedKey(run_id, "sig", kind, producer=producer, consumer=consumer)
        if category == "state" and len(rest) == 1:
            return ParsedKey(run_id, "state", "state", role=validate_name("role", rest[0]))
        if category == "ctl" and len(rest) in (1, 2):
            verb = _choice("control verb", rest[0], VERBS)
            role = validate_name("role", rest[1]) if len(rest) == 2 else None
            return ParsedKey(run_id, "ctl", verb, role=role)
        if category == "log" and len(rest) == 1:
            return ParsedKey(run_id, "log", "batch", role=validate_name("role", rest[0]))
        if category == "alive" and len(rest) == 1:
            return ParsedKey(run_id, "alive", None, role=validate_name("role", rest[0]))
        raise ConfigError(
            f"unknown layout {'/'.join(parts[2:])!r} (expected sig/PRODUCER/CONSUMER/KIND, state/ROLE, "
            "ctl/VERB[/ROLE], log/ROLE or alive/ROLE)"
        )
    except ConfigError as exc:
        raise ConfigError(f"key {key!r} is not a hybridlab key: {exc}") from None
