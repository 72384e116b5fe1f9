"""The protobuf schema of every message, built at run time from a FileDescriptorProto (no protoc).

File "hybridlab/interface/v1.proto", package "hybridlab.v1", proto3. Every field is a named scalar (or a
repeated message of named scalars) so that Foxglove and Rerun decode recordings field by field.

Field numbers: 1-3 are the header shared by every message (run_id, step, t). The body fields of each
message have numbers used by no other message (Command 4, Achieved 5, MeasuredForce 6, NodeState 7-8,
Hello 10-17, Start 20-21, Abort 30-32, Done 40-43), so bytes of one kind never parse as another kind
without unknown fields, and the codec rejects them.
"""

from __future__ import annotations

from functools import cache
from typing import Any

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

from hybridlab.errors import ConfigError

FILE_NAME = "hybridlab/interface/v1.proto"
PACKAGE = "hybridlab.v1"

_F = descriptor_pb2.FieldDescriptorProto
_BYTES = _F.TYPE_BYTES
_STRING, _UINT64, _UINT32, _INT64, _DOUBLE, _MESSAGE = (
    _F.TYPE_STRING,
    _F.TYPE_UINT64,
    _F.TYPE_UINT32,
    _F.TYPE_INT64,
    _F.TYPE_DOUBLE,
    _F.TYPE_MESSAGE,
)
_HEADER = (("run_id", 1, _STRING, False), ("step", 2, _UINT64, False), ("t", 3, _DOUBLE, False))
_POSE = (("x", 2), ("y", 3), ("delta", 4), ("x_d", 5), ("y_d", 6), ("delta_d", 7))
_RATES2 = (("x_dd", 8), ("y_dd", 9), ("delta_dd", 10))

# message name -> fields (name, number, type, repeated) or (name, number, message type name, repeated)
_MESSAGES: dict[str, tuple[tuple[str, int, Any, bool], ...]] = {
    "InterfacePose": (("joint", 1, _STRING, False), *((n, i, _DOUBLE, False) for n, i in _POSE)),
    "InterfaceMotion": (
        ("joint", 1, _STRING, False),
        *((n, i, _DOUBLE, False) for n, i in _POSE + _RATES2),
    ),
    "InterfaceForce": (
        ("joint", 1, _STRING, False),
        ("F_x", 2, _DOUBLE, False),
        ("F_y", 3, _DOUBLE, False),
        ("M_z", 4, _DOUBLE, False),
    ),
    "Command": (*_HEADER, ("interfaces", 4, "InterfacePose", True)),
    "Achieved": (*_HEADER, ("interfaces", 5, "InterfaceMotion", True)),
    "MeasuredForce": (*_HEADER, ("interfaces", 6, "InterfaceForce", True)),
    "NodeState": (*_HEADER, ("role", 7, _STRING, False), ("values", 8, _DOUBLE, True)),
    "Hello": (
        *_HEADER,
        ("role", 10, _STRING, False),
        ("protocol_version", 11, _UINT32, False),
        ("config_hash", 12, _STRING, False),
        ("pid", 13, _INT64, False),
        ("zid", 14, _STRING, False),
        ("peers", 15, _STRING, True),
        ("state_names", 16, _STRING, True),
    ),
    "Start": (*_HEADER, ("config_hash", 20, _STRING, False), ("roles", 21, _STRING, True)),
    "Abort": (
        *_HEADER,
        ("reporter", 30, _STRING, False),
        ("node", 31, _STRING, False),
        ("reason", 32, _STRING, False),
    ),
    "Done": (
        *_HEADER,
        ("role", 40, _STRING, False),
        ("wall_time", 41, _DOUBLE, False),
        ("overruns", 42, _UINT64, False),
    ),
    "LogEntry": (
        ("key", 1, _STRING, False),
        ("payload", 2, _BYTES, False),
        ("publish_time", 3, _UINT64, False),
    ),
    "Batch": (*_HEADER, ("role", 50, _STRING, False), ("entries", 51, "LogEntry", True)),
}

#: message kind (the KIND of hybridlab.interface.messages) -> protobuf message name
MESSAGE_NAMES: dict[str, str] = {
    "command": "Command",
    "achieved": "Achieved",
    "measured_force": "MeasuredForce",
    "state": "NodeState",
    "hello": "Hello",
    "start": "Start",
    "abort": "Abort",
    "done": "Done",
    "batch": "Batch",
}


def file_descriptor_proto() -> descriptor_pb2.FileDescriptorProto:
    """The whole schema as a FileDescriptorProto (a new copy each call)."""
    fdp = descriptor_pb2.FileDescriptorProto(name=FILE_NAME, package=PACKAGE, syntax="proto3")
    for name, fields in _MESSAGES.items():
        msg = fdp.message_type.add(name=name)
        for field_name, number, ftype, repeated in fields:
            field = msg.field.add(
                name=field_name,
                number=number,
                label=_F.LABEL_REPEATED if repeated else _F.LABEL_OPTIONAL,
            )
            if isinstance(ftype, str):
                field.type = _MESSAGE
                field.type_name = f".{PACKAGE}.{ftype}"
            else:
                field.type = ftype
    return fdp


@cache
def _pool() -> descriptor_pool.DescriptorPool:
    # A private pool: the schema never collides with (or leaks into) protobuf's default pool.
    pool = descriptor_pool.DescriptorPool()
    pool.Add(file_descriptor_proto())
    return pool


@cache
def _file_descriptor_set() -> bytes:
    fds = descriptor_pb2.FileDescriptorSet()
    fds.file.append(file_descriptor_proto())
    return fds.SerializeToString(deterministic=True)


def _name(kind: str) -> str:
    try:
        return MESSAGE_NAMES[kind]
    except KeyError:
        raise ConfigError(
            f"unknown message kind {kind!r} (expected one of {', '.join(MESSAGE_NAMES)})"
        ) from None


@cache
def message_class(kind: str) -> Any:
    """The generated protobuf message class of a kind ("command", ..., "done"). ConfigError if unknown."""
    desc = _pool().FindMessageTypeByName(f"{PACKAGE}.{_name(kind)}")
    return message_factory.GetMessageClass(desc)


def schema(kind: str) -> tuple[str, bytes]:
    """(full message name, serialized FileDescriptorSet) of a kind: an MCAP schema record.

    This is what MCAP's "protobuf" schema encoding expects (as mcap-protobuf-support writes it): the
    schema name is the fully qualified message name ("hybridlab.v1.Command") and the data is a binary
    google.protobuf.FileDescriptorSet holding the file that defines it (it has no dependencies).
    """
    return f"{PACKAGE}.{_name(kind)}", _file_descriptor_set()
