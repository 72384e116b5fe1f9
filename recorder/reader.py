"""Reading a recording back: every message decoded with the codec, the run's metadata and attachments,
and salvage of a file without summary (a recorder that was killed).

    read_run(path) -> Recording
    recover(path, out) -> RecoverStats          (hybridlab recover FILE [--out FIXED.mcap])

A complete file is read through its summary (mcap's make_reader). A file without summary is read
linearly (mcap's StreamReader, what NonSeekingReader.iter_messages uses, but also keeping the metadata
and attachments) up to its first incomplete or corrupt record: every complete chunk is salvaged (chunk
CRCs are checked), the torn tail is dropped, and `Recording.recovered` is True.

ConfigError naming the file for a file that is not MCAP, that holds no complete chunk (truncated before
its first chunk), or whose messages do not decode.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mcap.reader import make_reader
from mcap.records import Attachment, Channel, Chunk, Footer, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk

from hybridlab.config.run import RunConfig
from hybridlab.errors import CodecError, ConfigError, RunError
from hybridlab.interface import codec, keys
from hybridlab.interface import messages as msg
from hybridlab.recorder.mcap_writer import ATTACHMENT_NAME, REJECTED_PREFIX, copy_records

MAGIC = b"\x89MCAP0\r\n"


@dataclass(frozen=True)
class RecordedMessage:
    """One recorded message: where and when, the payload as it travelled, and its decoded form.

    log_time [ns] is its simulation time t_k (`mcap_writer.log_time_of`); publish_time [ns, Unix epoch]
    the wall clock when its node sent it (for a control message, when the recorder took it);
    sequence is its step k (mod 2**32). `message` is None on "/rejected/..." channels.
    """

    topic: str
    kind: str
    log_time: int
    publish_time: int
    sequence: int
    data: bytes
    message: msg.Message | None

    @property
    def step(self) -> int:
        return self.message.step if self.message is not None else self.sequence


@dataclass(frozen=True)
class ChannelInfo:
    topic: str
    message_encoding: str
    schema_name: str
    schema_encoding: str
    metadata: dict[str, str]


@dataclass
class Recording:
    """A whole recording. messages[topic] is in recording order; `order` is every message in file order."""

    path: Path
    recovered: bool
    channels: dict[str, ChannelInfo] = field(default_factory=dict)
    messages: dict[str, list[RecordedMessage]] = field(default_factory=dict)
    order: list[RecordedMessage] = field(default_factory=list)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    attachments: dict[str, bytes] = field(default_factory=dict)
    chunks: int = 0
    dropped_bytes: int = 0  # the torn tail a salvage left out

    @property
    def count(self) -> int:
        return len(self.order)

    @property
    def run_id(self) -> str:
        run = self.metadata.get("run", {}).get("run_id")
        if run:
            return run
        for topic in self.messages:
            if not topic.startswith(REJECTED_PREFIX):
                return keys.parse(topic).run_id
        raise ConfigError(f"{self.path}: recording names no run")

    def config_json(self) -> str:
        """The run's config JSON (attachment "config.json", else metadata "run"). ConfigError if none."""
        if ATTACHMENT_NAME in self.attachments:
            return self.attachments[ATTACHMENT_NAME].decode()
        text = self.metadata.get("run", {}).get("config_json", "")
        if not text:
            raise ConfigError(
                f"{self.path}: the recording holds no run configuration (recorded without --config)"
            )
        return text

    def config(self) -> Any:
        """The run's RunConfig, from the recording alone. ConfigError if missing or invalid."""
        try:
            return RunConfig.from_dict(json.loads(self.config_json()))
        except json.JSONDecodeError as e:
            raise ConfigError(f"{self.path}: recorded configuration is not valid JSON ({e.msg})") from None
        except ConfigError as e:
            raise ConfigError([f"{self.path}: recorded configuration: {p}" for p in e.problems]) from None

    def on(self, key: str) -> list[RecordedMessage]:
        """The messages recorded on one zenoh key (empty if none)."""
        return self.messages.get(key, [])

    def rejected(self) -> list[RecordedMessage]:
        return [m for t, ms in self.messages.items() if t.startswith(REJECTED_PREFIX) for m in ms]

    def in_step_order(self) -> list[RecordedMessage]:
        """Every valid message by step, then log time, then file order (each key keeps its order)."""
        indexed = [(m.step, m.log_time, i, m) for i, m in enumerate(self.order) if m.message is not None]
        indexed.sort(key=lambda x: x[:3])
        return [x[3] for x in indexed]


@dataclass(frozen=True)
class RecoverStats:
    path: Path
    out: Path
    was_complete: bool
    messages: int
    channels: int
    chunks: int
    dropped_bytes: int


def _not_mcap(path: Path, why: str) -> ConfigError:
    return ConfigError(f"{path}: {why}")


def _check_magic(path: Path) -> int:
    try:
        size = os.path.getsize(path)
        with open(path, "rb") as f:
            head = f.read(len(MAGIC))
    except OSError as e:
        raise ConfigError(f"{path}: cannot read ({e.strerror or e})") from None
    if head != MAGIC:
        if len(head) < len(MAGIC) and MAGIC.startswith(head) and head:
            raise _not_mcap(path, f"truncated MCAP file ({size} bytes, not even its magic)")
        raise _not_mcap(path, "not an MCAP file (no MCAP magic at its start)")
    return size


@dataclass
class _Raw:
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    messages: list[Message] = field(default_factory=list)
    metadata: list[Metadata] = field(default_factory=list)
    attachments: list[Attachment] = field(default_factory=list)
    chunks: int = 0
    complete: bool = False
    good_bytes: int = 0


class _Counting:
    """A read-only file wrapper that counts the bytes consumed (to report the dropped tail)."""

    def __init__(self, f: Any) -> None:
        self._f, self.position = f, 0

    def read(self, n: int = -1) -> bytes:
        data = self._f.read(n)
        self.position += len(data)
        return bytes(data)

    def seekable(self) -> bool:
        return False


def _read_complete(path: Path) -> _Raw | None:
    """Through the summary; None if the file has none or it does not read (then it is salvaged)."""
    try:
        with open(path, "rb") as f:
            reader = make_reader(f, validate_crcs=True)
            summary = reader.get_summary()
            if summary is None:
                return None
            raw = _Raw(schemas=dict(summary.schemas), channels=dict(summary.channels), complete=True)
            raw.chunks = len(summary.chunk_indexes)
            if summary.chunk_indexes:  # (without chunks mcap would fall back to a linear read)
                for _, _, message in reader.iter_messages(log_time_order=False):
                    raw.messages.append(message)
            raw.metadata = list(reader.iter_metadata())
            raw.attachments = list(reader.iter_attachments())
            raw.good_bytes = os.path.getsize(path)
            return raw
    except Exception:  # a probe: any failure (a torn footer, a bad index, a corrupt chunk) means salvage
        return None


def _salvage(path: Path) -> _Raw:
    """Linearly, every whole record up to the first incomplete or corrupt one (chunk CRCs checked)."""
    raw = _Raw()
    with open(path, "rb") as f:
        counting = _Counting(f)
        reader = StreamReader(counting, skip_magic=False, emit_chunks=True, validate_crcs=True)  # type: ignore[arg-type]
        try:
            for record in reader.records:
                inner = breakup_chunk(record, validate_crc=True) if isinstance(record, Chunk) else [record]
                messages: list[Message] = []
                for r in inner:
                    if isinstance(r, Schema):
                        raw.schemas[r.id] = r
                    elif isinstance(r, Channel):
                        raw.channels[r.id] = r
                    elif isinstance(r, Message):
                        messages.append(r)
                    elif isinstance(r, Metadata):
                        raw.metadata.append(r)
                    elif isinstance(r, Attachment):
                        raw.attachments.append(r)
                    elif isinstance(r, Footer):
                        raw.complete = True
                if isinstance(record, Chunk):
                    raw.chunks += 1
                raw.messages += messages
                raw.good_bytes = counting.position
        except Exception:  # a torn or corrupt tail ends the salvage: what came before is kept
            pass
    return raw


def _load(path: Path) -> tuple[_Raw, int]:
    size = _check_magic(path)
    raw = _read_complete(path)
    if raw is None:
        raw = _salvage(path)
        if not raw.messages and not raw.complete:
            raise _not_mcap(
                path,
                f"truncated MCAP file ({size} bytes): no complete chunk of messages to salvage",
            )
    return raw, size


def _records(raw: _Raw) -> Iterator[tuple[Channel, Schema | None, Message]]:
    for m in raw.messages:
        channel = raw.channels.get(m.channel_id)
        if channel is None:
            raise KeyError(m.channel_id)
        yield channel, raw.schemas.get(channel.schema_id), m


def read_run(path: Path) -> Recording:
    """Read (or salvage) a recording and decode every message with the codec."""
    path = Path(path)
    raw, size = _load(path)
    rec = Recording(path=path, recovered=not raw.complete, chunks=raw.chunks)
    rec.dropped_bytes = 0 if raw.complete else max(0, size - raw.good_bytes)
    for channel in raw.channels.values():
        schema = raw.schemas.get(channel.schema_id)
        rec.channels[channel.topic] = ChannelInfo(
            channel.topic,
            channel.message_encoding,
            schema.name if schema else "",
            schema.encoding if schema else "",
            dict(channel.metadata),
        )
    for md in raw.metadata:
        rec.metadata[md.name] = dict(md.metadata)
    for a in raw.attachments:
        rec.attachments[a.name] = bytes(a.data)
    kinds: dict[str, str] = {}
    try:
        for channel, _, m in _records(raw):
            topic = channel.topic
            if topic.startswith(REJECTED_PREFIX):
                item = RecordedMessage(
                    topic, "rejected", m.log_time, m.publish_time, m.sequence, bytes(m.data), None
                )
            else:
                kind = kinds.get(topic)
                if kind is None:
                    kind = keys.parse(topic).kind or ""
                    kinds[topic] = kind
                decoded = codec.decode(kind, bytes(m.data))
                item = RecordedMessage(
                    topic, kind, m.log_time, m.publish_time, m.sequence, bytes(m.data), decoded
                )
            rec.messages.setdefault(topic, []).append(item)
            rec.order.append(item)
    except KeyError as e:
        raise ConfigError(
            f"{path}: a message names channel {e.args[0]}, which the file never defines"
        ) from None
    except (CodecError, ConfigError) as e:
        raise ConfigError(f"{path}: message {len(rec.order)} does not decode: {e}") from None
    return rec


def recover(path: Path, out: Path | None = None) -> RecoverStats:
    """Rewrite a recording into a complete MCAP file `out` (default: `path` itself, replaced atomically).

    Every complete chunk of a file without summary is kept; metadata and attachments too. A complete
    file is only rewritten when `out` is another file. ConfigError if `path` is not MCAP or holds
    nothing to salvage.
    """
    path = Path(path)
    raw, size = _load(path)
    target = Path(out) if out is not None else path
    dropped = 0 if raw.complete else max(0, size - raw.good_bytes)
    stats = RecoverStats(
        path, target, raw.complete, len(raw.messages), len(raw.channels), raw.chunks, dropped
    )
    if raw.complete and target.resolve() == path.resolve():
        return stats
    tmp = target.with_name(target.name + ".partial")
    copy_records(
        tmp,
        list(raw.schemas.values()),
        list(raw.channels.values()),
        raw.messages,
        raw.metadata,
        raw.attachments,
    )
    try:
        os.replace(tmp, target)
    except OSError as e:
        raise RunError(f"cannot write {target}: {e.strerror or e}") from None
    return stats
