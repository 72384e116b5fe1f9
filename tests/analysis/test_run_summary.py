"""`hybridlab run`'s summary and exit status (`cli/run_command.py`): a diverged run says so and
exits 3, the kinetic-energy guard's default, the monolithic column's label, the footnote on E^HI_x
against J4, and the linear structure's Omega and settling."""

from __future__ import annotations

import argparse
import math
import re
from pathlib import Path

import pytest

from hybridlab.analysis.summary import divergence, summarise
from hybridlab.cli import build_parser, main
from hybridlab.cli.run_command import config_from_args
from hybridlab.cli.summary_text import summary_text
from hybridlab.config.lab import ChannelLab, Lab
from hybridlab.config.run import Limits, RunConfig, default_max_kinetic_energy, kinetic_energy_scale
from hybridlab.mechanics.parameters import CraneParameters
from hybridlab.nodes.runtime.inprocess import run_inprocess


def _run_args(*argv: str) -> argparse.Namespace:
    return build_parser().parse_args(["run", *argv])


def test_the_kinetic_energy_guard_defaults_to_twice_the_cranes_energy_scale() -> None:
    params = CraneParameters()
    m = params.inertias
    upper = m.m_r + m.m_b + m.m_m
    expected = upper * 9.8 * 3.0 + 0.5 * (4 * (m.M_top + m.M_bottom) + upper) * (0.1 * 1.75) ** 2
    assert kinetic_energy_scale(params) == pytest.approx(expected) and 700 < expected < 720
    assert config_from_args(_run_args()).limits.kinetic_energy_J == pytest.approx(2 * expected)
    fast = config_from_args(_run_args("--omega", "10", "--amplitude", "1"))
    assert fast.limits.kinetic_energy_J == default_max_kinetic_energy(fast.params) > 2 * expected + 1e4
    assert config_from_args(_run_args("--max-kinetic-energy", "5")).limits.kinetic_energy_J == 5
    assert config_from_args(_run_args("--system", "linear")).limits.kinetic_energy_J is None


@pytest.mark.parametrize("system", ["HS1", "HS2", "HS3"])
def test_normal_runs_stay_under_the_default_guard(system: str) -> None:
    """The README's runs at Omega = 1.75 over t = 20 with the default guard: nothing trips."""
    params = CraneParameters()
    limits = Limits(kinetic_energy_J=default_max_kinetic_energy(params))
    traj = run_inprocess(RunConfig(run_id="guard", system=system, duration=20.0, limits=limits))
    assert traj.t[-1] == pytest.approx(20.0)


def test_an_unlimited_ats_trips_the_default_guard_and_exits_3(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """`--ats-drift none` on HS1 (paper-notes N17) used to exit 0 with E^HI_delta = 90.5."""
    argv = ["run", "--system", "HS1", "--duration", "5", "--compensation", "ats", "--force-filter", "20"]
    assert main([*argv, "--ats-drift", "none", "--out", str(tmp_path), "--no-record"]) == 3
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert re.search(r"run aborted at step \d+: \w+: interlock: kinetic energy of the", err), err
    assert "beyond the limit 1425.96 J" in err, err


def test_a_completed_run_with_a_norm_above_one_under_a_lab_is_diverged() -> None:
    lab = RunConfig(run_id="d", system="HS1", lab=Lab(default=ChannelLab(compensation="ats")))
    ideal = RunConfig(run_id="d", system="HS1")
    norms = {"E_s^WS": 0.4, "E^HI_delta[base]": 90.5}
    mono = {"E_s^WS": 0.004, "E^HI_delta[base]": 0.11}
    why = divergence(lab, norms, mono, 0.3)
    assert why.startswith("E^HI_delta[base] = 90.5 (monolithic 0.11)") and "lab's imperfections" in why
    assert divergence(ideal, norms, mono, 0.3) == ""  # the ideal lab: the paper's own norm, not a divergence
    assert divergence(lab, norms, {**mono, "E^HI_delta[base]": 1.3}, 0.3) == ""
    assert "not finite" in divergence(ideal, {**norms, "E_s^WS": math.nan}, mono, 0.3)


def test_the_summary_labels_the_monolithic_column_and_explains_x() -> None:
    lab = Lab(default=ChannelLab(actuator="servo-hydraulic"))
    config = RunConfig(run_id="servo", system="HS1", duration=0.5, lab=lab)
    result = summarise(config, run_inprocess(config))
    text = summary_text(result)
    assert "monolithic: the paper's best case, its PI + spring-mass-damper actuator" in text
    assert "the run's actuator is servo-hydraulic" in text and not result.diverged
    line = next(ln for ln in text.splitlines() if "are relative to the pose x" in ln)
    level, motion = (float(x) for x in re.findall(r"RMS (\S+) m", line))
    assert 0.99 < level < 1.01 and motion < 1e-2 and "times apart" in line
    ideal = RunConfig(run_id="ideal", system="HS1", duration=0.5)
    assert "monolithic: the paper's best case" not in summary_text(summarise(ideal, run_inprocess(ideal)))


def test_a_linear_run_uses_omega_and_says_when_it_has_not_settled(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    args = ["run", "--system", "linear", "--no-record", "--out", str(tmp_path)]
    assert main([*args, "--omega", "5", "--duration", "3"]) == 0
    out = capsys.readouterr().out
    assert re.search(r"^run \S+: linear, Omega = 5 rad/s", out, re.M), out
    assert "linear structure, Omega = 5 rad/s" in out and "Omega = 10" not in out
    assert "not settled: the slowest mode decays as exp(-1 t)" in out
    assert main([*args, "--duration", "12"]) == 0
    out = capsys.readouterr().out
    assert "Omega = 10 rad/s" in out and "not settled" not in out
