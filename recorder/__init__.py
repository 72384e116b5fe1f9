"""MCAP recording of a distributed run, its reader (with salvage of a killed recorder's file) and replay.

- `recorder.record(conf, run_id, path, ...)`: every message of one run into one MCAP file
  (`hybridlab record`); the file layout is described in `recorder.mcap_writer`.
- `reader.read_run(path)`: the recording decoded, with metadata and attachments; `reader.recover`
  rewrites a file without summary into a complete one (`hybridlab recover`).
- `replay.trajectory_from_recording`, `replay.publish`, `replay.substitute` (`hybridlab replay`).

- `rerun_view` / `rerun_geometry`: the Rerun view of a recording (`hybridlab view`): the crane in 3D,
  interface signals C against P, command against achieved, forces, running error norms, a blueprint.
"""

from __future__ import annotations

from hybridlab.recorder.reader import RecordedMessage, Recording, read_run, recover
from hybridlab.recorder.recorder import RecordStats, record

__all__ = ["RecordStats", "RecordedMessage", "Recording", "read_run", "record", "recover"]
