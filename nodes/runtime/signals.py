"""The command and achieved pose of every cut joint at every step, gathered from the nodes' own batches.

The benchmark criteria J1-J3 and the tracking indicator (`hybridlab.analysis.criteria`) need the
per-step interface motion, which the state samples (every dt_out) do not hold. Every node already sends
each message it puts, batched every 50 steps off the critical path (`hybridlab.nodes.runtime.shell._Log`); the
coordinator decodes the Command and Achieved messages of those batches into an `InterfaceSignals`, so a
run's summary has them whether or not it is recorded. The publish times of the first stage's messages
give the wall time of every step (`hybridlab.analysis.step_times`), as a recording's would.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any

import numpy as np

from hybridlab.analysis.step_times import StepTimes, step_intervals
from hybridlab.config.plan import plan_of
from hybridlab.config.run import RunConfig
from hybridlab.errors import CodecError
from hybridlab.interface import codec, keys
from hybridlab.interface import messages as msg

KINDS = ("command", "achieved")
POSE = 3  # x [m], y [m], delta [rad]: the columns the criteria use


def batch_messages(
    batch: msg.Batch, kind_of: Callable[[str], str | None]
) -> Iterator[tuple[str, str, Any, int]]:
    """(key, kind, message, publish time [ns]) of every message of `batch` whose key `kind_of` names a
    kind for, decoded; a payload that does not decode is skipped (the recorder keeps it as rejected)."""
    for key, payload, sent in zip(batch.keys, batch.payloads, batch.publish_times, strict=True):
        kind = kind_of(key)
        if kind is None:
            continue
        try:
            m = codec.decode(kind, payload)
        except CodecError:
            continue
        yield key, kind, m, sent


def first_signal_key(config: RunConfig) -> str | None:
    """The key of the first stage's message, put as each step starts (None: a run without lockstep
    signals); `plan.signals` is sorted by producer stage."""
    signals = plan_of(config.system).signals
    if not signals:
        return None
    first = signals[0]
    return keys.signal(config.run_id, first.producer, first.consumer, first.kind)


class InterfaceSignals:
    """Per (kind, joint), the pose at steps 0..steps, (steps + 1, 3), NaN where none arrived."""

    def __init__(self, config: RunConfig) -> None:
        plan = plan_of(config.system)
        self.kind_of = {
            keys.signal(config.run_id, s.producer, s.consumer, s.kind): s.kind
            for s in plan.signals
            if s.kind in KINDS
        }
        joints = sorted({j for s in plan.signals if s.kind in KINDS for j in s.joints})
        n = config.steps + 1
        self.first_key = first_signal_key(config) or ""
        if self.first_key:
            self.kind_of.setdefault(self.first_key, keys.parse(self.first_key).kind or "")
        self.published_ns = np.zeros(n, dtype=np.int64)
        self.published = np.zeros(n, dtype=bool)
        self.rows = {(k, j): np.full((n, POSE), np.nan) for k in KINDS for j in joints}
        self.seen = {key: np.zeros(n, dtype=bool) for key in self.rows}

    def add_batch(self, batch: msg.Batch) -> None:
        """Take the Command and Achieved messages of one node's Batch (others are skipped)."""
        for key, kind, m, sent in batch_messages(batch, self.kind_of.get):
            if key == self.first_key and 0 <= m.step < len(self.published):
                self.published_ns[m.step], self.published[m.step] = sent, True
            values = np.asarray(m.values)
            for i, joint in enumerate(m.joints):
                rows = self.rows.get((kind, joint))
                if rows is not None and 0 <= m.step < len(rows):
                    rows[m.step] = values[i, :POSE]
                    self.seen[kind, joint][m.step] = True

    def step_times(self) -> StepTimes | None:
        """The distribution of the wall time of a step; None with fewer than two steps after the first."""
        steps = np.flatnonzero(self.published)
        intervals = step_intervals(steps, self.published_ns[steps])
        return StepTimes.of(intervals) if intervals.size else None

    def complete(self) -> bool:
        """True once every step of every signal has arrived."""
        return all(bool(seen.all()) for seen in self.seen.values())

    def joint_signals(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Per cut joint: (command, achieved) (n, 3) at steps 0..n-1, n the steps from 0 that both hold
        (all of them for a complete run); a joint with neither is left out (`JointSignals`)."""
        out = {}
        for (kind, joint), cmd in self.rows.items():
            if kind != "command":
                continue
            ach = self.rows[("achieved", joint)]
            held = self.seen["command", joint] & self.seen["achieved", joint]
            n = int(np.argmin(held)) if not held.all() else len(held)
            if n > 0:
                out[joint] = (cmd[:n].copy(), ach[:n].copy())
        return out
