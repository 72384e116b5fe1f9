"""The step-time distribution (hybridlab.analysis.step_times) and the scheduler slice a node asks for."""

from __future__ import annotations

import ctypes
import os
import struct
import threading

import numpy as np
import pytest

from hybridlab.analysis.step_times import StepTimes, step_intervals
from hybridlab.errors import ConfigError
from hybridlab.nodes.runtime.shell import request_slice


def test_intervals_pair_only_consecutive_steps_and_skip_the_start() -> None:
    steps = np.array([3, 0, 1, 2, 5, 6, 4])  # any order; 0 -> 1 (the start barrier) is left out
    ns = np.array([30, 0, 10, 21, 52, 70, 41]) * 1_000_000
    got = step_intervals(steps, ns)
    np.testing.assert_allclose(got, [0.011, 0.009, 0.011, 0.011, 0.018])


def test_intervals_skip_a_gap() -> None:
    got = step_intervals(np.array([1, 2, 4, 5]), np.array([0, 1_000, 5_000, 7_000]))
    np.testing.assert_allclose(got, [1e-6, 2e-6])


def test_distribution_and_its_line() -> None:
    x = np.full(1000, 0.001)
    x[-1] = 0.05  # one long step: max and p99.9 see it, p50 and p99 do not
    st = StepTimes.of(x)
    assert st.count == 1000 and st.p50 == 0.001 and st.p99 == pytest.approx(0.001)
    assert 0.001 < st.p999 < 0.05 and st.max == 0.05
    assert st.line().startswith("p50 1,000  p99 1,000  p99.9 ") and st.line().endswith("max 50,000 us")
    with pytest.raises(ValueError):
        StepTimes.of(np.array([]))


def _slice_ns() -> int:
    buf = ctypes.create_string_buffer(56)
    assert ctypes.CDLL(None).syscall(315, 0, buf, 56, 0) == 0  # sched_getattr (x86_64)
    return int(struct.unpack("IIQiIQQQII", buf.raw)[5])


def test_slice_is_inherited_by_threads_started_after() -> None:
    if os.uname().machine != "x86_64":
        pytest.skip("the check reads sched_attr with x86_64's syscall number")
    seen: list[int] = []

    def in_thread() -> None:
        before = _slice_ns()
        if request_slice("150"):  # (in a thread of its own: the test process keeps its slice)
            t = threading.Thread(target=lambda: seen.append(_slice_ns()))
            t.start()
            t.join()
        seen.insert(0, before)

    t = threading.Thread(target=in_thread)
    t.start()
    t.join()
    if len(seen) == 1:
        pytest.skip("this kernel grants no slice of one's own (Linux < 6.12)")
    assert seen[1] == 150_000 != seen[0]


def test_slice_off_and_bad_values() -> None:
    assert request_slice("off") is False and request_slice("") is False
    with pytest.raises(ConfigError, match="HYBRIDLAB_NODE_SLICE_US"):
        request_slice("fast")
