"""The distribution of a distributed run's step time: how steady the lockstep is.

A real lab samples at a fixed rate and a step that comes late is a failed step, so the mean rate alone
says little: the tail (p99, p99.9, the longest step) says whether a rate can be held. The step time of
step k is the wall time between the first stage's messages of steps k and k + 1 (the instant the
lockstep's first node publishes each step); a recording holds every one of them as its publish time.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class StepTimes:
    """Step times [s] of `count` steps: mean, median, 99th and 99.9th percentile, longest."""

    count: int
    mean: float
    p50: float
    p99: float
    p999: float
    max: float

    @staticmethod
    def of(intervals: np.ndarray) -> StepTimes:
        """The distribution of `intervals` [s] (n,); ValueError if there are none."""
        x = np.asarray(intervals, dtype=float)
        if x.size == 0:
            raise ValueError("no step times")
        p50, p99, p999 = np.percentile(x, (50.0, 99.0, 99.9))
        return StepTimes(int(x.size), float(x.mean()), float(p50), float(p99), float(p999), float(x.max()))

    def line(self) -> str:
        """'p50 612  p99 1,304  p99.9 4,210  max 12,022 us' (the figures in microseconds)."""
        cells = (("p50", self.p50), ("p99", self.p99), ("p99.9", self.p999), ("max", self.max))
        return "  ".join(f"{name} {v * 1e6:,.0f}" for name, v in cells) + " us"


def step_intervals(steps: np.ndarray, publish_ns: np.ndarray) -> np.ndarray:
    """Wall time [s] between consecutive steps, from each step's publish time [ns] (any order, gaps
    and repeats allowed: only pairs k, k + 1 that are both present count). Steps 0 -> 1 is left out: it
    includes the start barrier."""
    steps = np.asarray(steps, dtype=np.int64)
    t = np.asarray(publish_ns, dtype=np.int64)
    order = np.argsort(steps, kind="stable")
    steps, t = steps[order], t[order]
    pair = (np.diff(steps) == 1) & (steps[:-1] >= 1)
    return np.diff(t)[pair] * 1e-9
