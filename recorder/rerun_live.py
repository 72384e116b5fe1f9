"""`hybridlab run --rerun`: the crane and its interface signals streamed to Rerun while the run goes.

The coordinator already receives every node's sampled state (NodeState, every dt_out); each time a
batch of samples is complete for every role it is turned into the crane's geometry and the interface
poses (the same code as `hybridlab view`, `recorder.rerun_view`) and sent with send_columns. Off the
critical path: it runs in the launching process, on the coordinator's thread between its checks.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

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

    target: "spawn" (start a viewer), "grpc://..." / "rerun+http://..." (a running viewer), or a path
    ending in .rrd (stream into a file, e.g. for a headless machine)."""

    def __init__(self, config: RunConfig, target: str, scale: float = DEFAULT_SCALE) -> None:
        self.config, self.scale = config, scale
        self.stream = rr.RecordingStream(APP_ID, recording_id=config.run_id, send_properties=False)
        self.joints = tuple(c.joint for c in _split(config).cuts)
        layout = blueprint(_Layout(self.joints, scale))  # type: ignore[arg-type]
        if target == "spawn":
            self.stream.spawn(default_blueprint=layout)
        elif target.endswith(".rrd"):
            Path(target).parent.mkdir(parents=True, exist_ok=True)
            self.stream.save(target, default_blueprint=layout)
        else:
            self.stream.connect_grpc(target, default_blueprint=layout)
        self.send = _Sender(self.stream)
        self.sent = 0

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
        self.stream.flush()
        self.stream.disconnect()


def _split(config: RunConfig):  # type: ignore[no-untyped-def]
    from hybridlab.mechanics.splits import get_split

    return get_split(config.system)
