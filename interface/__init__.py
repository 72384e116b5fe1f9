"""The wire contract between nodes: typed messages with units, their protobuf schema, the codec (the only
place bytes are made), the zenoh key namespace of a run, and how messages travel (zenoh 1.10).

    hybridlab.interface.messages   Command, Achieved, MeasuredForce, NodeState, Hello, Start, Abort, Done
    hybridlab.interface.schema     message_class(kind), schema(kind) (MCAP "protobuf" schema records)
    hybridlab.interface.codec      encode(msg) -> bytes, decode(kind, payload) -> message
    hybridlab.interface.keys       key expressions of a run, parse(key)
    hybridlab.interface.transport  zenoh_config, declare_publisher, free_tcp_endpoint, ... (imports zenoh)

Importing this package does not import zenoh: offline readers of recordings need only the codec. The
schema functions stay in hybridlab.interface.schema (a re-exported schema() would shadow that module).
"""

from __future__ import annotations

from hybridlab.interface.codec import decode, encode
from hybridlab.interface.messages import (
    JOINTS,
    KINDS,
    PROTOCOL_VERSION,
    UNITS,
    Abort,
    Achieved,
    Command,
    Done,
    Hello,
    MeasuredForce,
    Message,
    NodeState,
    Start,
)

__all__ = [
    "JOINTS",
    "KINDS",
    "PROTOCOL_VERSION",
    "UNITS",
    "Abort",
    "Achieved",
    "Command",
    "Done",
    "Hello",
    "MeasuredForce",
    "Message",
    "NodeState",
    "Start",
    "decode",
    "encode",
]
