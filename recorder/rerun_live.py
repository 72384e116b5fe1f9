"""`hybridlab run --rerun`: the crane and its interface signals streamed to Rerun while the run goes.

The coordinator already receives every node's sampled state (NodeState, every dt_out); each time a
batch of samples is complete for every role it is turned into the crane's geometry and the interface
poses (the same code as `hybridlab view`, `recorder.rerun_view`) and sent with send_columns. Off the
critical path: it runs in the launching process, on the coordinator's thread between its checks.
"""

from __future__ import annotations

import socket
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import urlsplit

import numpy as np
import rerun as rr

from hybridlab.analysis.monolithic import Solution
from hybridlab.nodes.config import RunConfig
from hybridlab.nodes.trajectory import Trajectory
from hybridlab.recorder.rerun_geometry import CraneGeometry, crane_geometry
from hybridlab.recorder.rerun_view import (
    APP_ID,
    DEFAULT_SCALE,
    _log_interface,
    _log_world,
    _Sender,
    blueprint,
)


@dataclass(frozen=True)
class _Chunk:
    """The part of `ViewData` that the world and interface logging read."""

    solution: Solution
    sample_steps: np.ndarray
    geometry: CraneGeometry
    joints: tuple[str, ...]
    scale: float = DEFAULT_SCALE
    norms: None = None  # the running norms need the whole run: `hybridlab view` shows them


@dataclass(frozen=True)
class _Layout:
    """What the blueprint of `hybridlab view` reads, for a live stream (no norms: they need the end)."""

    joints: tuple[str, ...]
    scale: float
    norms: None = None


class LiveView:
    """A Rerun recording stream fed with the run's state samples as they complete.

    target: "spawn" (start a viewer), a running viewer's URL ("rerun+http://HOST:PORT/proxy"), or a path
    ending in .rrd (stream into a file, e.g. for a headless machine). The view never ends a run: a viewer
    that cannot be reached, or goes away, or a file that cannot be written, sets `lost` (why, one line)
    and the samples after it are dropped."""

    def __init__(self, config: RunConfig, target: str, scale: float = DEFAULT_SCALE) -> None:
        self.config, self.scale, self.target = config, scale, target
        self.lost: str | None = None
        self.stream = rr.RecordingStream(APP_ID, recording_id=config.run_id, send_properties=False)
        self.joints = tuple(c.joint for c in _split(config).cuts)
        layout = blueprint(_Layout(self.joints, scale))  # type: ignore[arg-type]
        try:
            if target == "spawn":
                self.stream.spawn(default_blueprint=layout)
            elif target.endswith(".rrd"):
                Path(target).parent.mkdir(parents=True, exist_ok=True)
                self.stream.save(target, default_blueprint=layout)
            elif not _accepts(target):
                self.lost = f"no viewer accepts connections at {target}"
            else:
                self.stream.connect_grpc(target, default_blueprint=layout)
        except (RuntimeError, OSError) as e:
            self.lost = f"{target}: {' '.join(str(e).split())}"
        self.send = _Sender(self.stream)
        self.sent = 0

    def feed(self, steps: list[int], states: dict[str, list[np.ndarray]]) -> None:
        """`push`, unless the view is lost; a failure to send loses it instead of ending the run."""
        if self.lost is not None:
            return
        try:
            self.push(steps, states)
        except (RuntimeError, OSError) as e:
            self.lost = f"{self.target}: {' '.join(str(e).split())}"

    def push(self, steps: list[int], states: dict[str, list[np.ndarray]]) -> None:
        """Log the samples at `steps` (states[role][i] is role's state at steps[i])."""
        if not steps:
            return
        t = np.asarray(steps, dtype=float) * self.config.dt
        traj = Trajectory(self.config, t, {r: np.asarray(v) for r, v in states.items()})
        sol = traj.solution()
        chunk = _Chunk(sol, np.asarray(steps, dtype=np.int64), crane_geometry(sol, self.scale), self.joints)
        _log_world(self.send, chunk)  # type: ignore[arg-type]
        _log_interface(self.send, chunk)  # type: ignore[arg-type]
        self.sent += len(steps)

    def close(self) -> None:
        """Send what is left (waiting at most FLUSH_TIMEOUT) and let the stream go."""
        try:
            if self.lost is None:
                self.stream.flush(timeout_sec=FLUSH_TIMEOUT)
        except (RuntimeError, OSError) as e:
            self.lost = f"{self.target}: {' '.join(str(e).split())}"
        finally:
            self.stream.disconnect()


#: how long closing the live view waits for its last samples to reach the viewer or file [s]
FLUSH_TIMEOUT = 5.0


def _accepts(url: str, timeout: float = 1.0) -> bool:
    """Whether something accepts TCP connections at the host and port of a viewer's `url`."""
    parsed = urlsplit(url)
    try:
        with socket.create_connection((parsed.hostname or "", parsed.port or 9876), timeout=timeout):
            return True
    except (OSError, ValueError):
        return False


def _split(config: RunConfig):  # type: ignore[no-untyped-def]
    from hybridlab.mechanics.splits import get_split

    return get_split(config.system)
