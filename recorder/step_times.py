"""The wall time of each step of a recorded run: the intervals between the publish times of the first
stage's messages of consecutive steps (`hybridlab.analysis.step_times` makes the distribution)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from mcap.exceptions import McapError
from mcap.reader import make_reader

from hybridlab.analysis.step_times import StepTimes, step_intervals
from hybridlab.config.plan import plan_of
from hybridlab.config.run import RunConfig
from hybridlab.interface import keys
from hybridlab.recorder.reader import Recording


def _first_signal_key(config: RunConfig) -> str | None:
    """The key of the first stage's message, published as each step starts (None: no lockstep)."""
    signals = plan_of(config.system).signals
    if not signals:
        return None
    first = signals[0]  # (sorted by producer stage: stage 0's output)
    return keys.signal(config.run_id, first.producer, first.consumer, first.kind)


def _step_times(steps: list[int], publish_ns: list[int]) -> StepTimes | None:
    intervals = step_intervals(np.array(steps, dtype=np.int64), np.array(publish_ns, dtype=np.int64))
    return StepTimes.of(intervals) if intervals.size else None


def recorded_step_times(rec: Recording, config: RunConfig) -> StepTimes | None:
    """The step-time distribution of a recorded run (`hybridlab.analysis.step_times`): the intervals
    between the publish times of the first stage's messages of consecutive steps (None if the run has
    no lockstep signal or too few steps)."""
    key = _first_signal_key(config)
    recorded = rec.on(key) if key is not None else []
    return _step_times([m.step for m in recorded], [m.publish_time for m in recorded])


def file_step_times(mcap: Path, config: RunConfig) -> StepTimes | None:
    """`recorded_step_times` of a finished run's MCAP file, reading only that one channel's records
    (their sequence is the step, undecoded). None without a file, or if it cannot be read so."""
    key = _first_signal_key(config)
    if key is None or not mcap.exists():
        return None
    steps, times = [], []
    try:
        with open(mcap, "rb") as f:
            for _schema, _channel, m in make_reader(f).iter_messages(topics=[key], log_time_order=False):
                steps.append(m.sequence)
                times.append(m.publish_time)
    except (McapError, OSError):
        return None
    return _step_times(steps, times)
