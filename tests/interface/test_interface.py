"""The wire contract: exact round trips, decoding that fails only with CodecError, MCAP schemas, the key
namespace, and delivery over real zenoh sessions on loopback."""

from __future__ import annotations

import io
import struct
import threading
import time
from collections.abc import Callable

import numpy as np
import pytest
import zenoh
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from hybridlab.errors import CodecError, ConfigError
from hybridlab.interface import codec, keys, messages, schema, transport
from hybridlab.interface.messages import (
    KINDS,
    PROTOCOL_VERSION,
    Abort,
    Achieved,
    Batch,
    Command,
    Done,
    Hello,
    MeasuredForce,
    NodeState,
    Start,
)

RUN = "run-1"
SNAN = struct.unpack("<d", struct.pack("<Q", 0x7FF4_0000_0000_0001))[0]  # signalling NaN with a payload
ODD = np.array([np.nan, -np.nan, SNAN, np.inf, -np.inf, -0.0, 5e-324, 1.7976931348623157e308, -1.5])


def samples() -> dict[str, messages.Message]:
    """A message of every kind, signals with awkward floats (NaN with payload, inf, -0.0, subnormal)."""
    return {
        "command": Command(RUN, 3, 0.03, ("base", "boom"), np.resize(ODD, (2, 6))),
        "achieved": Achieved(RUN, 2**64 - 1, 1e9, ("boom",), ODD.reshape(1, 9).copy()),
        "measured_force": MeasuredForce(RUN, 0, 0.0, ("base",), np.array([[1.0, -2.0, np.nan]])),
        "state": NodeState(RUN, 7, 0.07, "physical", np.concatenate([ODD, np.arange(20.0)])),
        "hello": Hello(RUN, "actuator", PROTOCOL_VERSION, "ab12", 4242, "1db173cc", ("7667",), ("x", "x_d")),
        "start": Start(RUN, "ab12", ("computational", "actuator", "physical")),
        "abort": Abort(RUN, 99, 0.99, "coordinator", "physical", "liveliness token lost"),
        "done": Done(RUN, 20_000, 200.0, "physical", 12.5, 3),
        "batch": Batch(
            RUN,
            50,
            0.05,
            "actuator",
            (f"hybridlab/{RUN}/sig/actuator/physical/achieved", f"hybridlab/{RUN}/state/actuator"),
            (b"\x00\x01", b""),
            (1_797_000_000_000_000_000, 0),
        ),
    }


def bits(a: np.ndarray) -> bytes:
    return np.ascontiguousarray(a, dtype=np.float64).tobytes()


# ---- messages and codec ----


def test_every_kind_has_a_sample_and_a_schema() -> None:
    assert set(samples()) == set(KINDS) == set(schema.MESSAGE_NAMES)
    assert {cls.KIND: cls for cls in KINDS.values()} == KINDS
    assert Command.COLUMNS == ("x", "y", "delta", "x_d", "y_d", "delta_d")
    assert Achieved.COLUMNS == (*Command.COLUMNS, "x_dd", "y_dd", "delta_dd")
    assert MeasuredForce.COLUMNS == ("F_x", "F_y", "M_z")
    for cls in (Command, Achieved, MeasuredForce):
        assert all(col in messages.UNITS for col in cls.COLUMNS)


def test_joints_are_the_mechanics_joints() -> None:
    from hybridlab.mechanics.splits import JOINTS

    assert messages.JOINTS == JOINTS


@pytest.mark.parametrize("kind", list(KINDS))
def test_round_trip_is_exact(kind: str) -> None:
    msg = samples()[kind]
    back = codec.decode(kind, codec.encode(msg))
    assert type(back) is type(msg)
    assert back == msg
    if hasattr(msg, "values"):
        assert bits(back.values) == bits(msg.values)  # NaN payloads and -0.0 survive
        assert back.values.dtype == np.float64


def test_decode_accepts_bytearray_memoryview_and_zbytes() -> None:
    msg = samples()["command"]
    payload = codec.encode(msg)
    for wrapped in (bytearray(payload), memoryview(payload), zenoh.ZBytes(payload)):
        assert codec.decode("command", wrapped) == msg


def test_messages_compare_bit_for_bit() -> None:
    a = Command(RUN, 1, 0.01, ("base",), np.array([[np.nan, 0.0, 1, 2, 3, 4]]))
    assert a == Command(RUN, 1, 0.01, ("base",), a.values.copy())
    assert a != Command(RUN, 1, 0.01, ("base",), np.array([[np.nan, -0.0, 1, 2, 3, 4]]))
    assert a != Command(RUN, 2, 0.01, ("base",), a.values)


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(kind=st.sampled_from(list(KINDS)), payload=st.binary(max_size=400))
def test_arbitrary_bytes_give_a_message_or_codec_error(kind: str, payload: bytes) -> None:
    try:
        msg = codec.decode(kind, payload)
    except CodecError as exc:
        assert "\n" not in str(exc)
    else:
        assert msg.KIND == kind
        assert codec.decode(kind, codec.encode(msg)) == msg


@settings(max_examples=300, deadline=None)
@given(
    kind=st.sampled_from(list(KINDS)),
    edits=st.lists(st.tuples(st.integers(0, 10_000), st.integers(0, 255)), min_size=1, max_size=4),
)
def test_corrupted_messages_give_a_message_or_codec_error(kind: str, edits: list[tuple[int, int]]) -> None:
    payload = bytearray(codec.encode(samples()[kind]))
    for where, byte in edits:
        payload[where % len(payload)] = byte
    try:
        msg = codec.decode(kind, bytes(payload))
    except CodecError as exc:
        assert "\n" not in str(exc)
    else:
        assert msg.KIND == kind


@settings(max_examples=200, deadline=None)
@given(
    run_id=st.text(max_size=70),
    step=st.integers(0, 2**64 - 1),
    t=st.floats(),
    rows=st.lists(st.tuples(st.text(max_size=6), st.lists(st.floats(), min_size=6, max_size=6)), max_size=3),
)
def test_well_formed_protobuf_with_any_values_gives_a_message_or_codec_error(
    run_id: str, step: int, t: float, rows: list[tuple[str, list[float]]]
) -> None:
    pb = schema.message_class("command")(run_id=run_id, step=step, t=t)
    for joint, row in rows:
        pb.interfaces.add(joint=joint, **dict(zip(Command.COLUMNS, row, strict=True)))
    try:
        msg = codec.decode("command", pb.SerializeToString())
    except CodecError as exc:
        assert "\n" not in str(exc)
    else:
        assert isinstance(msg, Command)
        assert bits(msg.values) == bits(np.array([row for _, row in rows]))


@settings(max_examples=200, deadline=None)
@given(values=st.lists(st.floats(width=64), min_size=9, max_size=9), step=st.integers(0, 2**64 - 1))
def test_any_floats_round_trip_bit_for_bit(values: list[float], step: int) -> None:
    msg = Achieved(RUN, step, 1.0, ("boom",), np.array([values]))
    back = codec.decode("achieved", codec.encode(msg))
    assert back == msg and back.step == step


SIGNAL_CLASSES = {"command": Command, "achieved": Achieved, "measured_force": MeasuredForce}


def _via_protobuf(kind: str, payload: bytes) -> messages.Message | CodecError:
    """What the protobuf path of decode makes of `payload` (the message or its CodecError)."""
    try:
        return codec._decode_pb(kind, codec._DECODERS[kind], payload)
    except CodecError as exc:
        return exc


def _signal(kind: str, step: int, t: float, joints: tuple[str, ...], values: list[float]) -> messages.Message:
    cls = SIGNAL_CLASSES[kind]
    rows = np.resize(np.array(values, dtype=float), (len(joints), len(cls.COLUMNS)))
    return cls(RUN, step, t, joints, rows)


_SIGNAL_ARGS = {
    "kind": st.sampled_from(list(SIGNAL_CLASSES)),
    "step": st.one_of(st.integers(0, 2**64 - 1), st.sampled_from([0, 1, 127, 128, 16_383, 16_384])),
    "t": st.one_of(st.floats(0.0, 1e300), st.sampled_from([0.0, -0.0, 5e-324])),
    "joints": st.sampled_from([("base",), ("boom",), ("base", "boom"), ("boom", "base")]),
    "values": st.lists(
        st.one_of(st.floats(width=64), st.sampled_from([0.0, -0.0, SNAN])), min_size=1, max_size=18
    ),
}


@settings(max_examples=400, deadline=None)
@given(**_SIGNAL_ARGS)
def test_signals_written_with_struct_are_the_protobuf_runtimes_bytes(
    kind: str, step: int, t: float, joints: tuple[str, ...], values: list[float]
) -> None:
    """encode writes signals with every field present without the protobuf runtime: the same bytes, and
    decode reads them back (by the same fast path) to the message the protobuf path gives."""
    msg = _signal(kind, step, t, joints, values)
    payload = codec.encode(msg)
    assert payload == codec._enc_signal(msg).SerializeToString()
    back = codec.decode(kind, payload)
    assert back == msg == _via_protobuf(kind, payload)
    assert back.values.flags.writeable and back.values.flags.c_contiguous
    every_field = step > 0 and t > 0 and 0.0 not in msg.values.tolist()[0] + msg.values.tolist()[-1]
    assert (codec._LAYOUTS[kind].decode(payload) is not None) == every_field  # the struct path took it


@settings(max_examples=400, deadline=None)
@given(
    **_SIGNAL_ARGS,
    other=st.sampled_from(list(SIGNAL_CLASSES)),
    edits=st.lists(
        st.tuples(st.sampled_from(["set", "cut", "insert"]), st.integers(0, 10_000), st.integers(0, 255)),
        min_size=1,
        max_size=3,
    ),
)
def test_decode_of_corrupted_signals_agrees_with_the_protobuf_path(
    kind: str,
    step: int,
    t: float,
    joints: tuple[str, ...],
    values: list[float],
    other: str,
    edits: list[tuple[str, int, int]],
) -> None:
    """Whatever the bytes, decode's struct path gives what the protobuf path gives: the same message, or
    CodecError (it only takes payloads that are exactly a canonical encoding)."""
    payload = bytearray(codec.encode(_signal(kind, step, t, joints, values)))
    for op, where, byte in edits:
        i = where % (len(payload) + 1)
        if op == "set" and i < len(payload):
            payload[i] = byte
        elif op == "cut":
            del payload[i:]
        else:
            payload.insert(i, byte)
    try:
        got: messages.Message | CodecError = codec.decode(other, bytes(payload))
    except CodecError as exc:
        got = exc
    want = _via_protobuf(other, bytes(payload))
    assert type(got) is type(want)
    if not isinstance(want, CodecError):
        assert got == want


@pytest.mark.parametrize("kind", ["command", "achieved", "measured_force", "state"])
def test_truncated_signals_are_rejected(kind: str) -> None:
    msg = samples()[kind]
    if kind == "command":  # one interface: the length-delimited interfaces field is last and required
        msg = Command(RUN, 3, 0.03, ("base",), np.ones((1, 6)))
    payload = codec.encode(msg)
    for n in range(len(payload)):
        with pytest.raises(CodecError):
            codec.decode(kind, payload[:n])


@pytest.mark.parametrize("sent", list(KINDS))
def test_wrong_kind_fails_cleanly(sent: str) -> None:
    payload = codec.encode(samples()[sent])
    for kind in KINDS:
        if kind != sent:
            with pytest.raises(CodecError, match=r"^not a valid hybridlab\.v1\.\w+: "):
                codec.decode(kind, payload)


def test_decode_errors_are_one_line_and_name_the_problem() -> None:
    with pytest.raises(
        CodecError, match=r"^unknown kind 'x' \(expected one of command, achieved, .*done, batch\)$"
    ):
        codec.decode("x", b"")
    with pytest.raises(CodecError, match=r"payload is a str \(expected bytes\)"):
        codec.decode("command", "abc")
    with pytest.raises(CodecError, match=r"^not a valid hybridlab\.v1\.Command: .*"):
        codec.decode("command", b"\xff\xff\xff")

    pb = schema.message_class("command")(run_id=RUN, step=1, t=0.01)
    pb.interfaces.add(joint="foo", x=1.0)
    with pytest.raises(CodecError, match=r"interface joint 'foo' unknown \(expected base or boom\)$"):
        codec.decode("command", pb.SerializeToString())
    pb.interfaces[0].joint = "base"
    pb.run_id = ""
    with pytest.raises(CodecError, match=r"empty run_id$"):
        codec.decode("command", pb.SerializeToString())
    pb.run_id = "a/b"
    with pytest.raises(CodecError, match=r"run_id 'a/b' is not a valid name"):
        codec.decode("command", pb.SerializeToString())
    pb.run_id, pb.t = RUN, float("nan")
    with pytest.raises(CodecError, match=r"t nan \[s\] is not a finite time >= 0"):
        codec.decode("command", pb.SerializeToString())


BAD_MESSAGES: list[tuple[Callable[[], object], str]] = [
    (lambda: Command(RUN, 0, 0.0, ("foo",), np.ones((1, 6))), r"interface joint 'foo' unknown"),
    (lambda: Command(RUN, 0, 0.0, ("base",), np.ones((1, 9))), r"shape \(1, 9\) do not match 1 joint"),
    (lambda: Command(RUN, 0, 0.0, ("base", "base"), np.ones((2, 6))), r"repeat a joint"),
    (lambda: Command(RUN, 0, 0.0, (), np.ones((0, 6))), r"no interfaces"),
    (lambda: Achieved(RUN, -1, 0.0, ("base",), np.ones((1, 9))), r"step -1 out of range"),
    (lambda: MeasuredForce("", 0, 0.0, ("base",), np.ones((1, 3))), r"empty run_id"),
    (lambda: MeasuredForce(RUN, 0, -1.0, ("base",), np.ones((1, 3))), r"t -1.0 \[s\] is not a finite time"),
    (lambda: NodeState(RUN, 0, 0.0, "a*b", np.ones(3)), r"role 'a\*b' is not a valid name"),
    (lambda: NodeState(RUN, 0, 0.0, "p", np.ones((2, 2))), r"shape \(2, 2\) are not a non-empty vector"),
    (lambda: Start(RUN, "h", ()), r"no roles"),
    (lambda: Abort(RUN, 0, 0.0, "c", "p", ""), r"reason '' is not a non-empty string"),
    (lambda: Done(RUN, 0, 0.0, "p", 1.0, 1.5), r"overruns 1.5 is not an integer"),
    (lambda: "not a message", r"cannot encode a str"),
]


@pytest.mark.parametrize(("make", "match"), BAD_MESSAGES)
def test_encode_rejects_bad_messages_with_config_error(make: Callable[[], object], match: str) -> None:
    with pytest.raises(ConfigError, match=match) as info:
        codec.encode(make())
    assert "\n" not in str(info.value)


def test_encode_accepts_lists_and_other_float_arrays() -> None:
    msg = Command(RUN, np.int64(5), 0.05, ["base"], [[1, 2, 3, 4, 5, 6]])
    back = codec.decode("command", codec.encode(msg))
    assert back.step == 5 and back.joints == ("base",)
    np.testing.assert_array_equal(back.values, [[1, 2, 3, 4, 5, 6]])


# ---- schema ----


@pytest.mark.parametrize("kind", list(KINDS))
def test_schema_is_a_file_descriptor_set_that_decodes_the_message(kind: str) -> None:
    name, data = schema.schema(kind)
    assert name == f"hybridlab.v1.{schema.MESSAGE_NAMES[kind]}"
    fds = descriptor_pb2.FileDescriptorSet.FromString(data)
    assert [f.name for f in fds.file] == ["hybridlab/interface/v1.proto"]
    assert fds.file[0].package == "hybridlab.v1"
    pool = descriptor_pool.DescriptorPool()
    for f in fds.file:
        pool.Add(f)
    cls = message_factory.GetMessageClass(pool.FindMessageTypeByName(name))
    decoded = cls.FromString(codec.encode(samples()[kind]))
    assert decoded.run_id == RUN


def test_signal_fields_are_named_scalars() -> None:
    pose = schema.message_class("command").DESCRIPTOR.fields_by_name["interfaces"].message_type
    assert [f.name for f in pose.fields] == ["joint", *Command.COLUMNS]
    motion = schema.message_class("achieved").DESCRIPTOR.fields_by_name["interfaces"].message_type
    assert [f.name for f in motion.fields] == ["joint", *Achieved.COLUMNS]
    force = schema.message_class("measured_force").DESCRIPTOR.fields_by_name["interfaces"].message_type
    assert [f.name for f in force.fields] == ["joint", *MeasuredForce.COLUMNS]


def test_schema_records_work_in_mcap() -> None:
    from mcap.reader import make_reader
    from mcap.writer import Writer
    from mcap_protobuf.decoder import DecoderFactory

    buf = io.BytesIO()
    writer = Writer(buf)
    writer.start()
    sent = samples()
    for i, (kind, msg) in enumerate(sent.items()):
        name, data = schema.schema(kind)
        schema_id = writer.register_schema(name=name, encoding="protobuf", data=data)
        channel_id = writer.register_channel(f"/{kind}", message_encoding="protobuf", schema_id=schema_id)
        writer.add_message(channel_id, log_time=i, publish_time=i, data=codec.encode(msg))
    writer.finish()
    buf.seek(0)
    got = {
        channel.topic[1:]: proto
        for _, channel, _, proto in make_reader(
            buf, decoder_factories=[DecoderFactory()]
        ).iter_decoded_messages()
    }
    assert set(got) == set(sent)
    assert got["command"].interfaces[1].joint == "boom"
    assert got["done"].overruns == 3
    assert struct.pack("<d", got["measured_force"].interfaces[0].F_y) == struct.pack("<d", -2.0)


# ---- keys ----


def test_keys_build_and_parse() -> None:
    cases = {
        keys.signal(RUN, "computational", "physical", "command"): keys.ParsedKey(
            RUN, "sig", "command", producer="computational", consumer="physical"
        ),
        keys.state(RUN, "actuator"): keys.ParsedKey(RUN, "state", "state", role="actuator"),
        keys.control(RUN, "start"): keys.ParsedKey(RUN, "ctl", "start"),
        keys.control(RUN, "hello", "physical"): keys.ParsedKey(RUN, "ctl", "hello", role="physical"),
        keys.alive(RUN, "coordinator"): keys.ParsedKey(RUN, "alive", None, role="coordinator"),
    }
    for key, parsed in cases.items():
        assert keys.parse(key) == parsed
        zenoh.KeyExpr(key)  # a valid concrete zenoh key
    assert keys.signal(RUN, "a", "b", "achieved") == "hybridlab/run-1/sig/a/b/achieved"
    assert keys.inputs_of(RUN, "b") == "hybridlab/run-1/sig/*/b/*"
    assert keys.control_all(RUN) == "hybridlab/run-1/ctl/**"
    assert keys.alive_all(RUN) == "hybridlab/run-1/alive/*"
    assert keys.everything(RUN) == "hybridlab/run-1/**"


def test_key_patterns_match_what_they_should() -> None:
    def includes(pattern: str, key: str) -> bool:
        return zenoh.KeyExpr(pattern).includes(zenoh.KeyExpr(key))

    to_b = keys.signal(RUN, "a", "b", "command")
    assert includes(keys.inputs_of(RUN, "b"), to_b)
    assert not includes(keys.inputs_of(RUN, "a"), to_b)
    assert includes(keys.everything(RUN), to_b)
    assert not includes(keys.everything("run-2"), to_b)
    assert includes(keys.control_all(RUN), keys.control(RUN, "abort", "b"))
    assert includes(keys.control_all(RUN), keys.control(RUN, "abort"))
    assert includes(keys.alive_all(RUN), keys.alive(RUN, "b"))


@pytest.mark.parametrize(
    "bad", ["", "a/b", "*", "a*", "$x", "a?b", "#1", "-lead", "_lead", "x" * 65, "é", "a b"]
)
def test_bad_names_are_rejected_naming_the_value(bad: str) -> None:
    with pytest.raises(ConfigError) as info:
        keys.validate_name("run id", bad)
    message = str(info.value)
    assert repr(bad) in message and "\n" not in message
    with pytest.raises(ConfigError, match="role"):
        keys.state(RUN, bad)
    assert keys.validate_name("role", "x" * 64) == "x" * 64


@pytest.mark.parametrize(
    "key",
    [
        "other/run-1/state/a",
        "hybridlab/run-1",
        "hybridlab/run-1/sig/a/b",
        "hybridlab/run-1/sig/a/b/bogus",
        "hybridlab/run-1/sig/*/b/*",
        "hybridlab/run-1/ctl/jump",
        "hybridlab/run-1/ctl/**",
        "hybridlab/run-1/state/a/b",
        "hybridlab/run-1/foo/a",
        "hybridlab/r$1/state/a",
    ],
)
def test_parse_rejects_keys_outside_the_namespace(key: str) -> None:
    with pytest.raises(ConfigError, match=r"^key '.*' is not a hybridlab key: ") as info:
        keys.parse(key)
    assert "\n" not in str(info.value)


def test_key_builders_reject_unknown_kinds_and_verbs() -> None:
    with pytest.raises(ConfigError, match=r"signal kind 'hello' unknown \(expected one of command"):
        keys.signal(RUN, "a", "b", "hello")
    with pytest.raises(ConfigError, match=r"control verb 'jump' unknown"):
        keys.control(RUN, "jump")


# ---- transport ----


def test_zenoh_config_sets_what_the_run_needs() -> None:
    ep = transport.free_tcp_endpoint()
    assert ep.startswith("tcp/127.0.0.1:") and 0 < int(ep.rsplit(":", 1)[1]) < 65536
    config = transport.zenoh_config(listen=[ep], lease_ms=1500)
    assert config.get_json("mode") == '"peer"'
    assert config.get_json("listen/endpoints") == f'["{ep}"]'
    assert config.get_json("scouting/multicast/enabled") == "false"
    assert config.get_json("scouting/gossip/enabled") == "false"
    assert config.get_json("transport/link/tx/lease") == "1500"
    assert transport.zenoh_config(mode="client", connect=[ep]).get_json("connect/endpoints") == f'["{ep}"]'
    assert transport.low_latency_runtime_env() == {"ZENOH_RUNTIME": transport.LOW_LATENCY_RUNTIME}


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"listen": ["udp/127.0.0.1:7447"]}, r"endpoint 'udp/127\.0\.0\.1:7447' is not valid"),
        ({"connect": ["tcp/127.0.0.1"]}, r"endpoint 'tcp/127\.0\.0\.1' is not valid"),
        ({"connect": ["127.0.0.1:7447"]}, r"endpoint '127\.0\.0\.1:7447' is not valid"),
        ({"connect": ["tcp/127.0.0.1:70000"]}, r"endpoint 'tcp/127\.0\.0\.1:70000' is not valid"),
        ({"connect": "tcp/127.0.0.1:7447"}, r"must be a sequence of strings"),
        ({"mode": "server"}, r"zenoh mode 'server' unknown"),
        ({"lease_ms": 0}, r"lease_ms 0 out of range"),
    ],
)
def test_zenoh_config_rejects_bad_values(kwargs: dict[str, object], match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        transport.zenoh_config(**kwargs)


def test_block_publisher_delivers_1000_commands_in_order() -> None:
    ep = transport.free_tcp_endpoint()
    with (
        zenoh.open(transport.zenoh_config(listen=[ep])) as sender,
        zenoh.open(transport.zenoh_config(connect=[ep])) as receiver,
    ):
        key = keys.signal(RUN, "computational", "physical", "command")
        sub = receiver.declare_subscriber(keys.inputs_of(RUN, "physical"))
        pub = transport.declare_publisher(sender, key)
        assert pub.congestion_control == zenoh.CongestionControl.BLOCK
        assert transport.wait_matching(pub, timeout=5.0)
        rows = np.random.default_rng(0).normal(size=(1000, 6))
        rows[7, 2] = np.nan
        for k in range(1000):
            pub.put(codec.encode(Command(RUN, k, k * 0.01, ("base",), rows[k : k + 1])))
        got: list[Command] = []
        deadline = time.monotonic() + 10.0
        while len(got) < 1000 and time.monotonic() < deadline:
            sample = sub.try_recv()
            if sample is None:
                time.sleep(0.0005)
                continue
            assert keys.parse(str(sample.key_expr)).kind == "command"
            got.append(codec.decode("command", sample.payload.to_bytes()))
        assert [msg.step for msg in got] == list(range(1000))
        assert bits(np.concatenate([msg.values for msg in got])) == bits(rows)
        assert sender.info.zid() in receiver.info.peers_zid()


def test_wake_subscriber_unblocks_recv() -> None:
    with zenoh.open(transport.zenoh_config()) as session:
        sub = session.declare_subscriber(keys.inputs_of(RUN, "physical"))
        woken = threading.Event()
        got: list[zenoh.Sample] = []

        def wait() -> None:
            got.append(sub.recv())
            woken.set()

        thread = threading.Thread(target=wait, daemon=True)
        thread.start()
        time.sleep(0.05)
        transport.wake_subscriber(session, keys.signal(RUN, "coordinator", "physical", "command"), b"wake")
        assert woken.wait(timeout=5.0)
        thread.join(timeout=5.0)
        assert got[0].payload.to_bytes() == b"wake"


def test_router_mode_routes_between_clients() -> None:
    ep = transport.free_tcp_endpoint()
    with (
        zenoh.open(transport.zenoh_config(mode="router", listen=[ep])),
        zenoh.open(transport.zenoh_config(mode="client", connect=[ep])) as a,
        zenoh.open(transport.zenoh_config(mode="client", connect=[ep])) as b,
    ):
        done = threading.Event()
        got: list[int] = []

        def on_sample(sample: zenoh.Sample) -> None:
            got.append(codec.decode("done", sample.payload.to_bytes()).step)
            if len(got) == 10:
                done.set()

        b.declare_subscriber(keys.control(RUN, "done") + "/*", on_sample)
        pub = transport.declare_publisher(a, keys.control(RUN, "done", "physical"))
        assert transport.wait_matching(pub, timeout=5.0)
        for k in range(10):
            pub.put(codec.encode(Done(RUN, k, k * 0.1, "physical", 1.0, 0)))
        assert done.wait(timeout=5.0)
        assert got == list(range(10))
