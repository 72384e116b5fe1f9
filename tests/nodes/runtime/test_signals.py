"""The per-step interface signals and step times a run gathers from the nodes' batches are the
recording's, bit for bit, and a run without a recorder has them too (its summary's J1-J3 and TI are not
n/a, and it has a step-time line)."""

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
from hybridlab.recorder.step_times import recorded_step_times


def test_gathered_signals_equal_the_recordings_and_need_no_recorder(tmp_path: Path) -> None:
    cfg = RunConfig(run_id=f"sig-{os.getpid()}", system="HS3", duration=0.1, dt_out=0.01)
    res = launch(cfg, tmp_path, recorder=recorder_command)
    rec = read_run(res.run_dir / "run.mcap")
    assert res.trajectory.step_times is not None
    assert res.trajectory.step_times == recorded_step_times(rec, cfg)
    recorded = step_signals(rec)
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
    assert "step time" in text


def summary_of(*args: Any) -> str:
    """The text `hybridlab run` prints for a run (`summarise`, then `summary_text`)."""
    return summary_text(summarise(*args))
