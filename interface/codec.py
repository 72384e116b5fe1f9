"""The only place where messages become bytes and bytes become messages.

encode(msg) -> bytes and decode(kind, payload) -> message, in the protobuf schema of
hybridlab.interface.schema. Floats travel as IEEE doubles, bit for bit (NaN and inf included: they are
valid on the wire; divergence is judged elsewhere).

encode raises ConfigError for a message with a bad name, shape or value. decode raises CodecError, and only
CodecError, for anything that is not a valid message of the expected kind: undecodable or truncated bytes,
unknown or non-canonical fields (bytes of another kind: every kind has its own body field numbers), or
decoded values that fail the same checks as encode.
"""

from __future__ import annotations

import itertools
import math
import operator
import re
import struct
from collections.abc import Callable
from typing import Any, Protocol

import numpy as np

from hybridlab.errors import CodecError, ConfigError
from hybridlab.interface import messages as m
from hybridlab.interface.keys import NAME_PATTERN
from hybridlab.interface.schema import MESSAGE_NAMES, PACKAGE, message_class

_NAME = re.compile(NAME_PATTERN)
_JOINTS = frozenset(m.JOINTS)
_F64 = np.dtype(np.float64)
_UINT64_MAX = 2**64 - 1
_UINT32_MAX = 2**32 - 1
_INT64_MAX = 2**63 - 1

_PB: dict[str, Any] = {kind: message_class(kind) for kind in MESSAGE_NAMES}
_INF = math.inf


def _joint_rows(n: int) -> frozenset[tuple[str, ...]]:
    """Every valid `joints` of a signal with at most n rows: known joints, none repeated, at least one."""
    out: set[tuple[str, ...]] = set()
    for r in range(1, n + 1):
        out.update(itertools.permutations(m.JOINTS, r))
    return frozenset(out)


#: a signal's valid joint tuples (the fast path of the checks; anything else takes _signal_rows)
_JOINT_ROWS = _joint_rows(len(m.JOINTS))
_FULL_NAME = {kind: f"{PACKAGE}.{name}" for kind, name in MESSAGE_NAMES.items()}


# ---- checks shared by encode (ConfigError) and decode (turned into CodecError) ----


_VALID_NAMES: set[str] = set()  # names already checked (run ids and roles repeat every step)


def _name(what: str, value: object) -> str:
    if type(value) is str and value in _VALID_NAMES:
        return value
    if value == "":
        raise ConfigError(f"empty {what}")
    if type(value) is not str or _NAME.fullmatch(value) is None:
        raise ConfigError(
            f"{what} {value!r} is not a valid name (expected [A-Za-z0-9][A-Za-z0-9_.-]{{0,63}})"
        )
    if len(_VALID_NAMES) > 4096:
        _VALID_NAMES.clear()
    _VALID_NAMES.add(value)
    return value


def _uint(what: str, value: object, top: int) -> int:
    if type(value) is not int:
        try:
            value = operator.index(value)  # type: ignore[arg-type]
        except TypeError:
            raise ConfigError(f"{what} {value!r} is not an integer") from None
    if not 0 <= value <= top:
        raise ConfigError(f"{what} {value} out of range (expected 0 to {top})")
    return value


def _time(what: str, value: object) -> float:
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ConfigError(f"{what} {value!r} is not a number") from None
    if not (v >= 0.0 and v != math.inf):
        raise ConfigError(f"{what} {v!r} [s] is not a finite time >= 0")
    return v


def _header(msg: Any) -> tuple[str, int, float]:
    return (_name("run_id", msg.run_id), _uint("step", msg.step, _UINT64_MAX), _time("t", msg.t))


def _text(what: str, value: object) -> str:
    if type(value) is not str or not value:
        raise ConfigError(f"{what} {value!r} is not a non-empty string")
    return value


def _strings(what: str, value: object) -> tuple[str, ...]:
    if not isinstance(value, tuple | list) or not all(type(s) is str for s in value):
        raise ConfigError(f"{what} {value!r} is not a tuple of strings")
    return tuple(value)


def _signal_rows(msg: Any) -> tuple[tuple[str, ...], np.ndarray]:
    joints, values, ncol = msg.joints, msg.values, len(msg.COLUMNS)
    if type(joints) is not tuple:
        joints = _strings("joints", joints)
    if not joints:
        raise ConfigError("no interfaces (expected one row per cut joint: base, boom)")
    for j in joints:
        if type(j) is not str or j not in _JOINTS:
            raise ConfigError(f"interface joint {j!r} unknown (expected base or boom)")
    if len(set(joints)) != len(joints):
        raise ConfigError(f"interface joints {joints!r} repeat a joint")
    if type(values) is not np.ndarray or values.dtype != _F64:
        try:
            values = np.asarray(values, dtype=_F64)
        except (TypeError, ValueError):
            kind = type(msg.values).__name__
            raise ConfigError(f"values of type {kind} are not an array of floats") from None
    if values.shape != (len(joints), ncol):
        raise ConfigError(
            f"values of shape {values.shape} do not match {len(joints)} joint(s) x {ncol} columns "
            f"({', '.join(msg.COLUMNS)})"
        )
    return joints, values


def _vector(what: str, values: object) -> np.ndarray:
    if type(values) is not np.ndarray or values.dtype != _F64:
        try:
            values = np.asarray(values, dtype=_F64)
        except (TypeError, ValueError):
            raise ConfigError(f"{what} of type {type(values).__name__} are not an array of floats") from None
    if values.ndim != 1 or values.size == 0:
        raise ConfigError(
            f"{what} of shape {values.shape} are not a non-empty vector (expected shape (m,), m >= 1)"
        )
    return values


# ---- encoders: message -> protobuf message ----


# one interface row -> its protobuf submessage; explicit keywords are twice as fast as **dict(zip(...))
_ROW: dict[str, Callable[[Any, str, list[float]], Any]] = {
    "command": lambda add, j, r: add(joint=j, x=r[0], y=r[1], delta=r[2], x_d=r[3], y_d=r[4], delta_d=r[5]),
    "achieved": lambda add, j, r: add(
        joint=j,
        x=r[0],
        y=r[1],
        delta=r[2],
        x_d=r[3],
        y_d=r[4],
        delta_d=r[5],
        x_dd=r[6],
        y_dd=r[7],
        delta_dd=r[8],
    ),
    "measured_force": lambda add, j, r: add(joint=j, F_x=r[0], F_y=r[1], M_z=r[2]),
}


def _valid_rows(joints: object, values: object, ncol: int) -> bool:
    """The fast check that _signal_rows would pass `joints` and `values` unchanged."""
    if type(joints) is not tuple or type(values) is not np.ndarray or values.dtype != _F64:
        return False
    try:
        known = joints in _JOINT_ROWS
    except TypeError:  # an unhashable entry
        return False
    return known and values.shape == (len(joints), ncol)


def _fast_header(msg: Any) -> tuple[str, int, float]:
    """_header, with the common case (a known run id, an int step, a float time) checked inline."""
    run_id, step, t = msg.run_id, msg.step, msg.t
    if (
        type(run_id) is str
        and run_id in _VALID_NAMES
        and type(step) is int
        and 0 <= step <= _UINT64_MAX
        and type(t) is float
        and t >= 0.0
        and t != _INF
    ):
        return run_id, step, t
    return _header(msg)


def _checked_signal(msg: Any) -> tuple[str, int, float, tuple[str, ...], list[list[float]]]:
    """A signal's header, joints and rows (lists of floats), checked (ConfigError)."""
    run_id, step, t = _fast_header(msg)
    joints, values = msg.joints, msg.values
    if not _valid_rows(joints, values, len(msg.COLUMNS)):
        joints, values = _signal_rows(msg)
    return run_id, step, t, joints, values.tolist()


def _pb_signal(kind: str, run_id: str, step: int, t: float, joints: tuple[str, ...], rows: list[Any]) -> Any:
    pb = _PB[kind](run_id=run_id, step=step, t=t)
    add, row = pb.interfaces.add, _ROW[kind]
    for joint, r in zip(joints, rows, strict=True):
        row(add, joint, r)
    return pb


def _enc_signal(msg: Any) -> Any:
    return _pb_signal(msg.KIND, *_checked_signal(msg))


def _signal_bytes(msg: Any) -> bytes:
    run_id, step, t, joints, rows = _checked_signal(msg)
    layout = _LAYOUTS[msg.KIND]
    zero = 0.0 in rows[0] if len(rows) == 1 else any(0.0 in r for r in rows)
    if step and t and not zero:  # every field present: struct (see _Layout)
        return layout.encode(run_id, step, t, joints, rows)
    return _pb_signal(msg.KIND, run_id, step, t, joints, rows).SerializeToString()


def _enc_state(msg: m.NodeState) -> Any:
    run_id, step, t = _fast_header(msg)
    pb = _PB["state"](run_id=run_id, step=step, t=t, role=_name("role", msg.role))
    pb.values.extend(_vector("values", msg.values).tolist())
    return pb


def _enc_hello(msg: m.Hello) -> Any:
    run_id, step, t = _header(msg)
    state_names = _strings("state_names", msg.state_names)
    if "" in state_names or len(set(state_names)) != len(state_names):
        raise ConfigError(f"state_names {state_names!r} are empty or repeated")
    return _PB["hello"](
        run_id=run_id,
        step=step,
        t=t,
        role=_name("role", msg.role),
        protocol_version=_uint("protocol_version", msg.protocol_version, _UINT32_MAX),
        config_hash=_text("config_hash", msg.config_hash),
        pid=_uint("pid", msg.pid, _INT64_MAX),
        zid=_text("zid", msg.zid),
        peers=_strings("peers", msg.peers),
        state_names=state_names,
    )


def _enc_start(msg: m.Start) -> Any:
    run_id, step, t = _header(msg)
    roles = _strings("roles", msg.roles)
    if not roles:
        raise ConfigError("no roles (expected the roles that take part in the run)")
    for role in roles:
        _name("role", role)
    return _PB["start"](
        run_id=run_id, step=step, t=t, config_hash=_text("config_hash", msg.config_hash), roles=roles
    )


def _enc_abort(msg: m.Abort) -> Any:
    run_id, step, t = _header(msg)
    return _PB["abort"](
        run_id=run_id,
        step=step,
        t=t,
        reporter=_name("reporter", msg.reporter),
        node=_name("node", msg.node),
        reason=_text("reason", msg.reason),
    )


def _enc_done(msg: m.Done) -> Any:
    run_id, step, t = _header(msg)
    return _PB["done"](
        run_id=run_id,
        step=step,
        t=t,
        role=_name("role", msg.role),
        wall_time=_time("wall_time", msg.wall_time),
        overruns=_uint("overruns", msg.overruns, _UINT64_MAX),
    )


def _enc_batch(msg: m.Batch) -> Any:
    run_id, step, t = _fast_header(msg)
    if len(msg.keys) != len(msg.payloads) or not msg.keys:
        raise ConfigError(
            f"batch of {len(msg.keys)} keys and {len(msg.payloads)} payloads (expected equal, > 0)"
        )
    pb = _PB["batch"](run_id=run_id, step=step, t=t, role=_name("role", msg.role))
    add = pb.entries.add
    prefix = f"hybridlab/{run_id}/"
    for key, payload, when in zip(msg.keys, msg.payloads, msg.publish_times, strict=True):
        if not isinstance(key, str) or not key.startswith(prefix):
            raise ConfigError(f"batch entry key {key!r} is not a key of run {run_id!r}")
        if type(when) is not int or not 0 <= when <= _UINT64_MAX:
            when = _uint("publish_time", when, _UINT64_MAX)
        add(key=key, payload=payload if type(payload) is bytes else bytes(payload), publish_time=when)
    return pb


def _dec_batch(pb: Any) -> m.Batch:
    msg = m.Batch(
        pb.run_id,
        pb.step,
        pb.t,
        pb.role,
        tuple(e.key for e in pb.entries),
        tuple(e.payload for e in pb.entries),
        tuple(e.publish_time for e in pb.entries),
    )
    _enc_batch(msg)  # the same checks
    return msg


_ENCODERS: dict[type, Callable[[Any], Any]] = {
    m.Batch: _enc_batch,
    m.Command: _enc_signal,
    m.Achieved: _enc_signal,
    m.MeasuredForce: _enc_signal,
    m.NodeState: _enc_state,
    m.Hello: _enc_hello,
    m.Start: _enc_start,
    m.Abort: _enc_abort,
    m.Done: _enc_done,
}


# ---- the lockstep's signals without the protobuf runtime ----
#
# Command, Achieved and MeasuredForce cross the lockstep on every step. When every field is present
# (step > 0, t > 0, no value exactly 0.0) their protobuf encoding has one fixed layout, written and read
# here with struct, byte for byte what the protobuf runtime writes (fields in number order, a double
# whenever its bits are not all zero). decode reads a payload this way only if it is exactly that layout
# (a known run id and joints, minimal varints, the tags in place, nothing after), so what it accepts is
# the canonical encoding of what it returns; anything else takes the protobuf path and its checks.
# (tests/interface/test_interface.py compares both paths on random and on corrupted messages.)

_TAGGED_DOUBLE = struct.Struct("<Bd")
_TAG_STEP, _TAG_T = (2 << 3) | 0, (3 << 3) | 1  # varint, fixed64
_STEP_TAG = bytes((_TAG_STEP,))
_RUN_HEAD: dict[str, bytes] = {}  # checked run id -> its field 1 (tag, length, bytes)
_RUN_OF: dict[bytes, str] = {}  # and back


def _run_head(run_id: str) -> bytes:
    """The encoded field 1 of a run id that passed _name (at most 64 ASCII bytes: a one-byte length)."""
    head = _RUN_HEAD.get(run_id)
    if head is None:
        raw = run_id.encode()
        head = bytes((0x0A, len(raw))) + raw
        if len(_RUN_HEAD) > 4096:
            _RUN_HEAD.clear()
            _RUN_OF.clear()
        _RUN_HEAD[run_id], _RUN_OF[head] = head, run_id
    return head


def _varint(n: int) -> bytes:
    if n < 0x4000:  # (steps below 16,384: one or two bytes)
        return bytes((n,)) if n < 0x80 else bytes(((n & 0x7F) | 0x80, n >> 7))
    out = bytearray()
    while n > 0x7F:
        out.append((n & 0x7F) | 0x80)
        n >>= 7
    out.append(n)
    return bytes(out)


class _Layout:
    """The fixed layout of one signal kind with every field present."""

    def __init__(self, cls: Any) -> None:
        field = _PB[cls.KIND].DESCRIPTOR.fields_by_name["interfaces"]
        row = field.message_type
        numbers = [row.fields_by_name[c].number for c in cls.COLUMNS]
        # one-byte tags, the joint first, the columns in field order: what the layout assumes
        assert row.fields_by_name["joint"].number == 1 and field.number < 16
        assert numbers == sorted(numbers) and numbers[0] > 1 and numbers[-1] < 16
        self.cls, self.ncol = cls, len(numbers)
        self.tags = bytes((n << 3) | 1 for n in numbers)
        self.row_tag = (field.number << 3) | 2
        self.packer = struct.Struct("<" + "Bd" * self.ncol)
        self.unpack = struct.Struct("<" + "xd" * self.ncol).unpack_from  # (skips the tags)
        self.template = [x for tag in self.tags for x in (tag, 0.0)]  # pack's arguments, values to fill
        self.joint_of = {j.encode(): j for j in m.JOINTS}
        self.head: dict[str, bytes] = {}  # joint -> the row's tag, length and joint field
        for j in m.JOINTS:
            size = 2 + len(j) + 9 * self.ncol
            assert size < 0x80 and len(j) < 0x80
            self.head[j] = bytes((self.row_tag, size, 0x0A, len(j))) + j.encode()

    def encode(self, run_id: str, step: int, t: float, joints: tuple[str, ...], rows: list[Any]) -> bytes:
        """The bytes of a checked signal with step > 0, t > 0 and no value 0.0."""
        parts = [_run_head(run_id), _STEP_TAG, _varint(step), _TAGGED_DOUBLE.pack(_TAG_T, t)]
        pack, template, head = self.packer.pack, self.template, self.head
        for joint, r in zip(joints, rows, strict=True):
            args = template.copy()
            args[1::2] = r
            parts += (head[joint], pack(*args))
        return b"".join(parts)

    def decode(self, payload: bytes) -> Any:
        """The message, if `payload` is exactly the layout; None for the protobuf path to judge."""
        try:
            return self._decode(payload)
        except (IndexError, struct.error):  # (truncated)
            return None

    def _decode(self, p: bytes) -> Any:
        pos = 2 + p[1]
        run_id = _RUN_OF.get(p[:pos])
        if run_id is None or p[pos] != _TAG_STEP:
            return None
        step, shift, pos = 0, 0, pos + 1
        while True:
            b = p[pos]
            pos += 1
            step |= (b & 0x7F) << shift
            if b < 0x80:
                break
            shift += 7
            if shift > 63:
                return None
        if b == 0 or step > _UINT64_MAX or p[pos] != _TAG_T:  # (b == 0: step 0 or a padded varint)
            return None
        t = _TAGGED_DOUBLE.unpack_from(p, pos)[1]
        if not (t > 0.0 and t != _INF):
            return None
        pos += 9
        joints, rows, end, size = [], [], len(p), 9 * self.ncol
        while pos < end:
            n = p[pos + 3]
            joint = self.joint_of.get(p[pos + 4 : pos + 4 + n])
            start, stop = pos + 4 + n, pos + 2 + p[pos + 1]
            if joint is None or p[pos : pos + 4] != self.head[joint][:4] or stop - start != size:
                return None
            if p[start:stop:9] != self.tags:
                return None
            r = self.unpack(p, start)
            if 0.0 in r:
                return None
            joints.append(joint)
            rows.append(r)
            pos = stop
        key = tuple(joints)
        if pos != end or key not in _JOINT_ROWS:
            return None
        return self.cls(run_id, step, t, key, np.array(rows, dtype=_F64))


_LAYOUTS = {cls.KIND: _Layout(cls) for cls in m.SIGNALS}


def encode(msg: m.Message) -> bytes:
    """The wire bytes of a message (protobuf, schema hybridlab.v1). ConfigError if the message is invalid."""
    cls = type(msg)
    if cls in _SIGNAL_CLASSES:
        return _signal_bytes(msg)
    try:
        encoder = _ENCODERS[cls]
    except KeyError:
        expected = ", ".join(c.__name__ for c in _ENCODERS)
        raise ConfigError(f"cannot encode a {type(msg).__name__} (expected one of {expected})") from None
    return encoder(msg).SerializeToString()


_SIGNAL_CLASSES = frozenset(m.SIGNALS)


# ---- decoders: protobuf message -> message (checked by re-running the encoder's checks) ----


def _dec_signal(cls: Any) -> Callable[[Any], Any]:
    row = operator.attrgetter(*cls.COLUMNS)

    def dec(pb: Any) -> Any:
        # The parse guarantees the types (str, uint64, double) and the shape (every row has ncol
        # doubles); what is left to check is the run id, the time and the joints.
        ifs = pb.interfaces
        if len(ifs) == 1:  # (one interface: HS1, HS2; iterating a repeated field costs more)
            p = ifs[0]
            joints: tuple[str, ...] = (p.joint,)
            values = np.array((row(p),), dtype=_F64)
        else:
            joints = tuple([p.joint for p in ifs])
            values = np.array([row(p) for p in ifs], dtype=_F64)
        run_id, t = pb.run_id, pb.t
        msg = cls(run_id, pb.step, t, joints, values)
        if run_id not in _VALID_NAMES or not (t >= 0.0 and t != _INF) or joints not in _JOINT_ROWS:
            _header(msg)
            _signal_rows(msg)
        _run_head(run_id)  # (a checked run id: the struct path knows it from now on)
        return msg

    return dec


def _dec_state(pb: Any) -> m.NodeState:
    msg = m.NodeState(pb.run_id, pb.step, pb.t, pb.role, np.fromiter(pb.values, _F64, len(pb.values)))
    _fast_header(msg)
    _name("role", msg.role)
    _vector("values", msg.values)
    return msg


def _checked(encoder: Callable[[Any], Any], msg: Any) -> Any:
    encoder(msg)
    return msg


_DECODERS: dict[str, Callable[[Any], Any]] = {
    "command": _dec_signal(m.Command),
    "achieved": _dec_signal(m.Achieved),
    "measured_force": _dec_signal(m.MeasuredForce),
    "state": _dec_state,
    "hello": lambda pb: _checked(
        _enc_hello,
        m.Hello(
            pb.run_id,
            pb.role,
            pb.protocol_version,
            pb.config_hash,
            pb.pid,
            pb.zid,
            tuple(pb.peers),
            tuple(pb.state_names),
            pb.step,
            pb.t,
        ),
    ),
    "start": lambda pb: _checked(
        _enc_start, m.Start(pb.run_id, pb.config_hash, tuple(pb.roles), pb.step, pb.t)
    ),
    "abort": lambda pb: _checked(
        _enc_abort, m.Abort(pb.run_id, pb.step, pb.t, pb.reporter, pb.node, pb.reason)
    ),
    "done": lambda pb: _checked(
        _enc_done, m.Done(pb.run_id, pb.step, pb.t, pb.role, pb.wall_time, pb.overruns)
    ),
    "batch": _dec_batch,
}


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


class SupportsToBytes(Protocol):
    """Anything with to_bytes() -> bytes, such as a zenoh.ZBytes sample payload."""

    def to_bytes(self) -> bytes: ...


def _as_bytes(kind: str, payload: object) -> bytes:
    try:
        if isinstance(payload, bytearray | memoryview):
            payload = bytes(payload)
        else:
            to_bytes = getattr(payload, "to_bytes", None)
            payload = to_bytes() if callable(to_bytes) else payload
    except Exception as exc:
        raise CodecError(
            f"{kind} payload of type {type(payload).__name__} unreadable: {_one_line(exc)}"
        ) from exc
    if type(payload) is not bytes:
        raise CodecError(f"{kind} payload is a {type(payload).__name__} (expected bytes)")
    return payload


def decode(kind: str, payload: bytes | bytearray | memoryview | SupportsToBytes) -> m.Message:
    """The message of `kind` ("command", ..., "done") encoded in `payload`.

    Also accepts any object with a to_bytes() method (a zenoh.ZBytes). Raises CodecError, and nothing
    else, if the kind is unknown or the bytes are not a valid, canonically encoded message of that kind.
    """
    decoder = _DECODERS.get(kind) if type(kind) is str else None
    if decoder is None:
        raise CodecError(f"unknown kind {kind!r} (expected one of {', '.join(_DECODERS)})")
    if type(payload) is not bytes:
        payload = _as_bytes(kind, payload)
    layout = _LAYOUTS.get(kind)
    if layout is not None:
        msg = layout.decode(payload)
        if msg is not None:
            return msg
    return _decode_pb(kind, decoder, payload)


def _decode_pb(kind: str, decoder: Callable[[Any], Any], payload: bytes) -> m.Message:
    """decode through the protobuf runtime (every message that is not a signal in _Layout's layout)."""
    try:
        pb = _PB[kind]()
        pb.ParseFromString(payload)
        pb.DiscardUnknownFields()
        if pb.ByteSize() != len(payload):
            raise CodecError(
                f"its {len(payload)} bytes re-encode to {pb.ByteSize()}: unknown fields or a non-canonical "
                "encoding (bytes of another kind?)"
            )
        return decoder(pb)
    except Exception as exc:  # arbitrary bytes must only ever give CodecError
        raise CodecError(f"not a valid {_FULL_NAME[kind]}: {_one_line(exc)}") from exc
