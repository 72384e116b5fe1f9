"""`hybridlab compile`: the cache filled ahead of a first run, and bad input as one line, exit 2."""

from __future__ import annotations

from pathlib import Path

import pytest

from hybridlab.cli import main
from hybridlab.config.run import RunConfig
from hybridlab.nodes.runtime import warmup


def test_compile_for_a_config_stamps_it_and_reports_both_parts(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))  # where the stamps go (numba's own is fixed)
    config = RunConfig(run_id="c", system="HS1", duration=1.0)
    config.save(tmp_path / "config.json")
    assert main(["compile", "--config", str(tmp_path / "config.json")]) == 0
    out = capsys.readouterr().out
    assert out.startswith("HS1: lab roles ") and "monolithic solver" in out
    assert warmup.is_compiled(config)


def test_unknown_systems_are_one_line_exit_2(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["compile", "--systems", "HS1,HS9"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "HS9" not in err[0].split("expected")[1] and "--systems" in err[0]
