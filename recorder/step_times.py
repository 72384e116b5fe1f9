"""The wall time of each step of a recorded run: the intervals between the publish times of the first
stage's messages of consecutive steps (`hybridlab.analysis.step_times` makes the distribution), as a
live run's coordinator gathers them (`hybridlab.nodes.runtime.signals`)."""

from __future__ import annotations

import numpy as np

from hybridlab.analysis.step_times import StepTimes, step_intervals
from hybridlab.config.run import RunConfig
from hybridlab.nodes.runtime.signals import first_signal_key
from hybridlab.recorder.reader import Recording


def _step_times(steps: list[int], publish_ns: list[int]) -> StepTimes | None:
    intervals = step_intervals(np.array(steps, dtype=np.int64), np.array(publish_ns, dtype=np.int64))
    return StepTimes.of(intervals) if intervals.size else None


def recorded_step_times(rec: Recording, config: RunConfig) -> StepTimes | None:
    """The step-time distribution of a recorded run (`hybridlab.analysis.step_times`): the intervals
    between the publish times of the first stage's messages of consecutive steps (None if the run has
    no lockstep signal or too few steps)."""
    key = first_signal_key(config)
    recorded = rec.on(key) if key is not None else []
    return _step_times([m.step for m in recorded], [m.publish_time for m in recorded])
