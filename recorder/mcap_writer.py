"""Writing a run's messages to MCAP: one channel per zenoh key, protobuf schemas, small zstd chunks.

The layout of a hybridlab recording (profile "", library "hybridlab/VERSION mcap-python/VERSION"):

- one protobuf **schema** per message kind, from `hybridlab.interface.schema.schema(kind)` (the fully
  qualified message name and a FileDescriptorSet, as Foxglove and Rerun expect);
- one **channel** per zenoh key, topic = the key itself ("hybridlab/RUN/sig/computational/actuator/command"),
  message encoding "protobuf", channel metadata {"kind": KIND};
- every **message** holds the payload exactly as it travelled (the codec's bytes, never re-encoded), with
  - log_time: the message's simulation time t_k [ns], `log_time_of(t)`, on the epoch t = 0 (the start of
    the run; MCAP's timestamps count from "a user-understood epoch"). Foxglove and Rerun play and plot by
    log time by default, so each step plays at its own time, dt apart; the recorder takes the nodes'
    messages in Batches of 50 steps, and the wall clock of that would give 50 steps one instant,
  - publish_time: wall clock [ns since the Unix epoch] when the node put it on the wire (carried in the
    node's Batch for the recorder; for a control message, which comes as sent, the recorder's wall clock
    when it took it). The step k is the sequence and t_k is also the message's field t,
  - sequence: the step index k (MCAP sequences are 32 bits: k mod 2**32);
- samples that are not valid messages of their key go to a channel "/rejected/KEY" (no schema, message
  encoding "", the raw bytes as received, sequence = how many were rejected before on that key, log time
  that of the last valid message written, publish time the recorder's wall clock);
- metadata "run" (run id, configuration JSON and hash, software versions), the configuration as an
  attachment "config.json", metadata "abort" if the run aborted, and metadata "end" (counts).

Durability: chunks of CHUNK_SIZE bytes (uncompressed), each written to the OS as soon as it is complete
(no user-space buffer). A recorder killed with SIGKILL loses only the chunk it was filling, at most a few
hundred messages; `hybridlab recover` salvages the rest.
"""

from __future__ import annotations

import importlib.metadata
import platform
import time
from pathlib import Path
from typing import Any

from mcap.writer import LIBRARY_IDENTIFIER, CompressionType, Writer

from hybridlab.errors import RunError
from hybridlab.interface.schema import schema

#: uncompressed chunk size [bytes]: ~250-290 messages of a lockstep run per chunk
CHUNK_SIZE = 32 * 1024
REJECTED_PREFIX = "/rejected/"
MESSAGE_ENCODING = "protobuf"
SCHEMA_ENCODING = "protobuf"
ATTACHMENT_NAME = "config.json"
_SEQUENCE_MASK = 0xFFFFFFFF
#: metadata "run": how to read log_time (a reader that wants it knows it without this module)
LOG_TIME = "simulation time t_k in ns from the start of the run (t = 0); publish_time is the wall clock"


def log_time_of(t: float) -> int:
    """A message's MCAP log time [ns]: its simulation time t [s] on the run's epoch t = 0."""
    return round(t * 1e9)


def versions() -> dict[str, str]:
    """The software versions recorded with every run (hybridlab, zenoh, numpy, python, mcap, protobuf)."""

    def dist(name: str) -> str:
        try:
            return importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            return "unknown"

    return {
        "hybridlab": dist("hybridlab"),
        "zenoh": dist("eclipse-zenoh"),
        "numpy": dist("numpy"),
        "python": platform.python_version(),
        "mcap": dist("mcap"),
        "protobuf": dist("protobuf"),
    }


class _UnbufferedSink:
    """A write-through binary file for mcap's Writer: every record reaches the OS when it is written.

    (mcap wraps a raw file in a BufferedWriter, which would hold back up to 8 KiB; this class is not a
    RawIOBase, so it is used as is.) Writes happen only per chunk, metadata or attachment.
    """

    def __init__(self, path: Path) -> None:
        self._file = open(path, "wb", buffering=0)  # noqa: SIM115 - closed by close()
        self._position = 0

    def write(self, data: bytes | bytearray | memoryview) -> int:
        view = memoryview(data)
        total = len(view)
        while view:
            n = self._file.write(view)
            if n is None:  # pragma: no cover - only for non-blocking files
                n = 0
            view = view[n:]
        self._position += total
        return total

    def tell(self) -> int:
        return self._position

    def flush(self) -> None:
        """Nothing is buffered."""

    def close(self) -> None:
        self._file.close()


class RunWriter:
    """An MCAP file being written with the hybridlab layout (see the module docstring).

    Not thread-safe: one thread (the recorder's writer thread) calls it. RunError if the file cannot be
    written.
    """

    def __init__(self, path: Path, *, chunk_size: int = CHUNK_SIZE) -> None:
        self.path = Path(path)
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._sink = _UnbufferedSink(self.path)
        except OSError as e:
            raise RunError(f"cannot write {self.path}: {e.strerror or e}") from None
        self._writer = Writer(self._sink, chunk_size=chunk_size, compression=CompressionType.ZSTD)  # type: ignore[arg-type]
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._rejected: dict[str, int] = {}
        self.counts: dict[str, int] = {}
        self.written = 0
        self.rejected = 0
        self.last_log_time = 0  # of the last valid message: a rejected sample's log time
        self._finished = False
        self._guard(
            lambda: self._writer.start(
                profile="", library=f"hybridlab/{versions()['hybridlab']} {LIBRARY_IDENTIFIER}"
            )
        )

    def _guard(self, action: Any) -> Any:
        try:
            return action()
        except OSError as e:
            raise RunError(f"cannot write {self.path}: {e.strerror or e}") from None

    def add_run_metadata(self, run_id: str, config_json: str | None, config_hash: str) -> None:
        """Metadata "run" (run id, config JSON and hash, versions) and the attachment "config.json"."""
        data = {
            "run_id": run_id,
            "config_json": config_json or "",
            "config_hash": config_hash,
            "recorder_started_ns": str(time.time_ns()),
            "log_time": LOG_TIME,
            **versions(),
        }
        self.add_metadata("run", data)
        if config_json:
            now = time.time_ns()
            self._guard(
                lambda: self._writer.add_attachment(
                    create_time=now,
                    log_time=now,
                    name=ATTACHMENT_NAME,
                    media_type="application/json",
                    data=config_json.encode(),
                )
            )

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """A metadata record (string keys and values)."""
        clean = {str(k): str(v) for k, v in data.items()}
        self._guard(lambda: self._writer.add_metadata(name, clean))

    def _channel(self, key: str, kind: str) -> int:
        channel = self._channels.get(key)
        if channel is None:
            schema_id = self._schemas.get(kind)
            if schema_id is None:
                name, data = schema(kind)
                schema_id = self._guard(lambda: self._writer.register_schema(name, SCHEMA_ENCODING, data))
                self._schemas[kind] = schema_id
            channel = self._guard(
                lambda: self._writer.register_channel(key, MESSAGE_ENCODING, schema_id, {"kind": kind})
            )
            self._channels[key] = channel
        return channel

    def write(
        self, key: str, kind: str, data: bytes, log_time: int, publish_time: int, sequence: int
    ) -> None:
        """One valid message of `kind` received on `key` (the payload as it travelled)."""
        channel = self._channels.get(key)
        if channel is None:
            channel = self._channel(key, kind)
        try:
            self._writer.add_message(channel, log_time, data, publish_time, sequence & _SEQUENCE_MASK)
        except OSError as e:
            raise RunError(f"cannot write {self.path}: {e.strerror or e}") from None
        self.counts[key] = self.counts.get(key, 0) + 1
        self.written += 1
        self.last_log_time = log_time

    def reject(self, key: str, data: bytes, received: int) -> None:
        """Bytes received on `key` (wall clock `received` [ns]) that are not a valid message of it: kept raw
        on "/rejected/KEY" at the log time of the last valid message."""
        topic = REJECTED_PREFIX + key
        channel = self._channels.get(topic)
        if channel is None:
            channel = self._guard(lambda: self._writer.register_channel(topic, "", 0, {"kind": "rejected"}))
            self._channels[topic] = channel
        n = self._rejected.get(topic, 0)
        at = self.last_log_time
        self._guard(lambda: self._writer.add_message(channel, at, data, received, n & _SEQUENCE_MASK))
        self._rejected[topic] = n + 1
        self.rejected += 1

    def finish(self) -> None:
        """Write the summary (schemas, channels, statistics, indexes) and close the file. Idempotent."""
        if self._finished:
            return
        self._finished = True
        try:
            self._writer.finish()
        except OSError as e:
            raise RunError(f"cannot write {self.path}: {e.strerror or e}") from None
        finally:
            self._sink.close()


def copy_records(
    out: Path,
    schemas: list[Any],
    channels: list[Any],
    messages: list[Any],
    metadata: list[Any],
    attachments: list[Any],
    *,
    chunk_size: int = CHUNK_SIZE,
) -> int:
    """Write mcap records (Schema, Channel, Message, Metadata, Attachment) into a complete file `out`.

    Schema and channel ids are renumbered consistently; messages keep their order and times. Returns the
    number of messages written. RunError if `out` cannot be written.
    """
    out = Path(out)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        stream = open(out, "wb")  # noqa: SIM115 - closed in finally
    except OSError as e:
        raise RunError(f"cannot write {out}: {e.strerror or e}") from None
    try:
        writer = Writer(stream, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        writer.start(profile="", library=f"hybridlab/{versions()['hybridlab']} {LIBRARY_IDENTIFIER}")
        for m in metadata:
            writer.add_metadata(m.name, dict(m.metadata))
        for a in attachments:
            writer.add_attachment(a.create_time, a.log_time, a.name, a.media_type, a.data)
        schema_ids = {s.id: writer.register_schema(s.name, s.encoding, s.data) for s in schemas}
        channel_ids = {
            c.id: writer.register_channel(
                c.topic, c.message_encoding, schema_ids.get(c.schema_id, 0), dict(c.metadata)
            )
            for c in channels
        }
        n = 0
        for msg in messages:
            writer.add_message(
                channel_ids[msg.channel_id], msg.log_time, msg.data, msg.publish_time, msg.sequence
            )
            n += 1
        writer.finish()
    except OSError as e:
        raise RunError(f"cannot write {out}: {e.strerror or e}") from None
    finally:
        stream.close()
    return n
