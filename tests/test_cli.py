"""The `hybridlab` command end to end, as a user runs it (real subprocesses)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

CLI = [sys.executable, "-m", "hybridlab.cli"]


def run(*args: str, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*CLI, *args], capture_output=True, text=True, timeout=timeout, check=False)


def test_simulate_prints_the_norm_table() -> None:
    r = run("simulate", "--system", "HS1", "--omega", "1.75", "--duration", "5")
    assert r.returncode == 0, r.stderr
    assert "HS1 against RS, Omega = 1.75" in r.stdout
    for name in ("E_s^WS", "E_E^WS", "E^HI_delta[base]", "E^HS_y[base]"):
        assert name in r.stdout


def test_simulate_json_and_time_series(tmp_path: Path) -> None:
    out = tmp_path / "hs3.npz"
    r = run("simulate", "--system", "HS3", "--omega", "1.0", "--duration", "2", "--json", "--out", str(out))
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["system"] == "HS3" and "E^HS_x[boom]" in d["norms"]
    data = np.load(out)
    names = list(data["names"])
    assert data["table"].shape == (201, len(names))
    assert "base.downstream.x" in names and "T" in names


def test_modes_lists_modes_and_peaks() -> None:
    r = run("modes", "--system", "RS", "--duration", "100", "--peaks", "8")
    assert r.returncode == 0, r.stderr
    assert "linear modes" in r.stdout and "largest peaks" in r.stdout


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["simulate", "--system", "HS9"], "unknown system 'HS9' (expected one of RS, HS1, HS2, HS3)"),
        (["simulate", "--duration", "-5"], "--duration = '-5' must be a positive finite number"),
        (["simulate", "--omega", "nan"], "--omega = 'nan' must be a finite number >= 0"),
        (["simulate", "--rtol", "abc"], "--rtol = 'abc' is not a number"),
        (["simulate", "--duration", "1", "--out", "x.txt"], "expected a .npz or .csv file name"),
        (["modes", "--peaks", "0"], "--peaks = 0 must be >= 1"),
        (["simulate", "--stages", "4"], "argument --stages: invalid choice: 4 (choose from 3, 5)"),
        (["sweep", "--quick", "--stages", "x"], "argument --stages: invalid int value: 'x'"),
    ],
)
def test_bad_input_is_one_line(args: list[str], message: str) -> None:
    r = run(*args)
    assert r.returncode == 2
    assert message in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert "Traceback" not in r.stderr
