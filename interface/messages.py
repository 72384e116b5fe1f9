"""The typed messages that cross a split, with their units (wire protocol version 1).

Every message carries the run id, the step k >= 0 and the simulated time t = k * dt [s], computed by the
sender from k (control messages carry step 0 and t = 0.0 unless stated). Interface signal messages hold one
row per cut interface, named by its joint: "base" is the cabin base pose (x_s, y_s, delta) and "boom" the
boom pivot pose (x_a, y_a, delta).

Constructors do no checking (they run ~10,000 times a second); the codec validates names and shapes.
Equality compares arrays bit for bit (NaN equals the same NaN), so a decoded message equals what was sent.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Any, ClassVar, cast

import numpy as np

PROTOCOL_VERSION = 1

#: the cut joints an interface row may name (same as hybridlab.mechanics.splits.JOINTS)
JOINTS: tuple[str, ...] = ("base", "boom")

POSE_COLUMNS: tuple[str, ...] = ("x", "y", "delta", "x_d", "y_d", "delta_d")
MOTION_COLUMNS: tuple[str, ...] = (*POSE_COLUMNS, "x_dd", "y_dd", "delta_dd")
FORCE_COLUMNS: tuple[str, ...] = ("F_x", "F_y", "M_z")

#: field or column name -> SI unit
UNITS: dict[str, str] = {
    "t": "s",
    "step": "1",
    "x": "m",
    "y": "m",
    "delta": "rad",
    "x_d": "m/s",
    "y_d": "m/s",
    "delta_d": "rad/s",
    "x_dd": "m/s^2",
    "y_dd": "m/s^2",
    "delta_dd": "rad/s^2",
    "F_x": "N",
    "F_y": "N",
    "M_z": "N m",
    "wall_time": "s",
    "overruns": "1",
}


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        a, b = np.asarray(a), np.asarray(b)
        return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (a != a and b != b)
    return bool(a == b)


def _eq(a: Any, b: object) -> bool:
    """Field-by-field equality; arrays compare bit for bit, NaN floats equal each other."""
    if b.__class__ is not a.__class__:
        return NotImplemented
    return all(_same(getattr(a, f.name), getattr(b, f.name)) for f in fields(cast(Any, a)))


@dataclass(frozen=True, slots=True, eq=False)
class Command:
    """The commanding side's pose and rate at each cut joint, one row per joint.

    values[i] = (x [m], y [m], delta [rad], x_d [m/s], y_d [m/s], delta_d [rad/s]) of joints[i].
    """

    KIND: ClassVar[str] = "command"
    COLUMNS: ClassVar[tuple[str, ...]] = POSE_COLUMNS

    run_id: str
    step: int
    t: float
    joints: tuple[str, ...]
    values: np.ndarray

    __eq__ = _eq


@dataclass(frozen=True, slots=True, eq=False)
class Achieved:
    """The actuator's achieved motion u_p at each cut joint, one row per joint.

    values[i] = (x [m], y [m], delta [rad], x_d [m/s], y_d [m/s], delta_d [rad/s],
    x_dd [m/s^2], y_dd [m/s^2], delta_dd [rad/s^2]) of joints[i].
    """

    KIND: ClassVar[str] = "achieved"
    COLUMNS: ClassVar[tuple[str, ...]] = MOTION_COLUMNS

    run_id: str
    step: int
    t: float
    joints: tuple[str, ...]
    values: np.ndarray

    __eq__ = _eq


@dataclass(frozen=True, slots=True, eq=False)
class MeasuredForce:
    """The load-cell reaction on the following side at each cut joint (the commanding side gets -values).

    values[i] = (F_x [N], F_y [N], M_z [N m]) of joints[i].
    """

    KIND: ClassVar[str] = "measured_force"
    COLUMNS: ClassVar[tuple[str, ...]] = FORCE_COLUMNS

    run_id: str
    step: int
    t: float
    joints: tuple[str, ...]
    values: np.ndarray

    __eq__ = _eq


@dataclass(frozen=True, slots=True, eq=False)
class NodeState:
    """A node's full state vector at t, shape (m,); its names (and units) are declared in its Hello."""

    KIND: ClassVar[str] = "state"

    run_id: str
    step: int
    t: float
    role: str
    values: np.ndarray

    __eq__ = _eq


@dataclass(frozen=True, slots=True, eq=False)
class Hello:
    """A node announcing itself: its role, protocol version, configuration hash, process id, zenoh id,
    the zenoh ids of the peers it is connected to, and the names of its NodeState entries.

    The codec decodes any protocol_version; the receiver compares it with PROTOCOL_VERSION.
    """

    KIND: ClassVar[str] = "hello"

    run_id: str
    role: str
    protocol_version: int
    config_hash: str
    pid: int
    zid: str
    peers: tuple[str, ...]
    state_names: tuple[str, ...]
    step: int = 0
    t: float = 0.0

    __eq__ = _eq


@dataclass(frozen=True, slots=True, eq=False)
class Start:
    """The coordinator starting the run: every role listed has said Hello with this configuration hash."""

    KIND: ClassVar[str] = "start"

    run_id: str
    config_hash: str
    roles: tuple[str, ...]
    step: int = 0
    t: float = 0.0

    __eq__ = _eq


@dataclass(frozen=True, slots=True, eq=False)
class Abort:
    """`reporter` noticed that `node` failed at `step` (t [s]), for `reason` (one line)."""

    KIND: ClassVar[str] = "abort"

    run_id: str
    step: int
    t: float
    reporter: str
    node: str
    reason: str

    __eq__ = _eq


@dataclass(frozen=True, slots=True, eq=False)
class Done:
    """A node finished its last step at t [s], after wall_time [s] of wall clock and `overruns` late steps."""

    KIND: ClassVar[str] = "done"

    run_id: str
    step: int
    t: float
    role: str
    wall_time: float
    overruns: int

    __eq__ = _eq


@dataclass(frozen=True, slots=True, eq=False)
class Batch:
    """What one node published over its last steps, sent to the recorder off the critical path.

    keys[i] and payloads[i] are the key and the bytes of a message exactly as sent (signals and states),
    publish_times[i] the sender's wall clock when it sent it [ns since the Unix epoch]; step and t are
    those of the last step covered. One put per batch instead of a second subscriber on
    every key keeps the recorder from slowing the lockstep (each subscriber adds a delivery to every hop).
    """

    KIND: ClassVar[str] = "batch"

    run_id: str
    step: int
    t: float
    role: str
    keys: tuple[str, ...]
    payloads: tuple[bytes, ...]
    publish_times: tuple[int, ...]

    __eq__ = _eq


Message = Command | Achieved | MeasuredForce | NodeState | Hello | Start | Abort | Done | Batch
SIGNALS: tuple[type[Command] | type[Achieved] | type[MeasuredForce], ...] = (Command, Achieved, MeasuredForce)

#: kind -> message class
KINDS: dict[str, type[Message]] = {
    cls.KIND: cls for cls in (Command, Achieved, MeasuredForce, NodeState, Hello, Start, Abort, Done, Batch)
}
