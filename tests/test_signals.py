"""The per-step interface signals a run gathers from the nodes' batches are the recording's, bit for bit,
and a run without a recorder has them too (its summary's J1-J3 and TI are not n/a)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from hybridlab.analysis.summary import summarise
from hybridlab.cli.summary_text import summary_text
from hybridlab.config.run import RunConfig
from hybridlab.nodes.runtime.launcher import launch
from hybridlab.recorder.process import command as recorder_command
from hybridlab.recorder.reader import read_run
from hybridlab.recorder.replay import step_signals


def test_gathered_signals_equal_the_recordings_and_need_no_recorder(tmp_path: Path) -> None:
    cfg = RunConfig(run_id=f"sig-{os.getpid()}", system="HS3", duration=0.1, dt_out=0.01)
    res = launch(cfg, tmp_path, recorder=recorder_command)
    recorded = step_signals(read_run(res.run_dir / "run.mcap"))
    gathered = res.trajectory.signals
    assert set(gathered) == set(recorded) == {"base", "boom"}
    for joint, (cmd, ach) in recorded.items():
        assert len(cmd) == cfg.steps + 1
        assert np.array_equal(gathered[joint][0], cmd) and np.array_equal(gathered[joint][1], ach), joint

    bare = RunConfig(run_id=f"sig-bare-{os.getpid()}", system="HS1", duration=0.1, dt_out=0.01)
    res = launch(bare, tmp_path)
    assert not (res.run_dir / "run.mcap").exists()
    assert len(res.trajectory.signals["base"][0]) == bare.steps + 1
    text = summary_of(bare, res.trajectory, res.trajectory.signals)
    row = next(line for line in text.splitlines() if line.startswith("base.x"))
    assert "n/a" not in row, row


def summary_of(*args: Any) -> str:
    """The text `hybridlab run` prints for a run (`summarise`, then `summary_text`)."""
    return summary_text(summarise(*args))
