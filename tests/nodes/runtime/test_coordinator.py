"""The coordinator's abort reporting (`nodes/runtime/coordinator.py`, with the shell's naming of a
failed step):
one role named once, at the step it could not compute, on a real distributed run."""

from __future__ import annotations

import os
import re
from pathlib import Path

import numpy as np
import pytest

from hybridlab.config.lab import ChannelLab, Lab
from hybridlab.config.run import RunConfig
from hybridlab.errors import AbortError, RunError
from hybridlab.nodes.runtime.inprocess import run_inprocess
from hybridlab.nodes.runtime.launcher import launch
from hybridlab.recorder.process import command as recorder_command
from hybridlab.recorder.reader import read_run
from hybridlab.recorder.replay import trajectory_from_recording


def test_a_non_finite_state_names_its_role_once_at_the_step_it_could_not_compute(tmp_path: Path) -> None:
    """HS1 with 2 ms of delay and no load-cell filter diverges within 0.1 s (paper-notes N16)."""
    config = RunConfig(
        run_id=f"nonfinite-{os.getpid()}",
        system="HS1",
        duration=0.5,
        lab=Lab(default=ChannelLab(delay=0.002)),
    )
    with pytest.raises(RunError) as inproc:
        run_inprocess(config)
    m = re.fullmatch(r"physical at step (\d+): the state became non-finite", str(inproc.value))
    assert m, str(inproc.value)
    step = int(m.group(1))
    with pytest.raises(AbortError) as e:
        launch(config, tmp_path, recorder=recorder_command)
    assert (e.value.node, e.value.step, e.value.reason) == ("physical", step, "the state became non-finite")
    # the recording holds the states before it, all finite
    traj = trajectory_from_recording(read_run(tmp_path / config.run_id / "run.mcap"))
    assert traj.steps < step and all(np.isfinite(s).all() for s in traj.states.values())
