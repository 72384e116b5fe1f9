"""Appendix A as typed frozen config objects, and their validation (one error listing every problem)."""

from __future__ import annotations

import dataclasses
import math

import pytest

from hybridlab.errors import ConfigError
from hybridlab.mechanics.parameters import CraneParameters, Inertias, Stiffness
from hybridlab.mechanics.splits import get_split


def test_defaults_are_the_papers_values(paper: CraneParameters) -> None:
    v = paper.symbol_values()
    assert (v["M_1"], v["M_2"], v["m_r"], v["m_b"], v["m_m"]) == (9.36, 18.72, 19.5, 3.9, 0.78)  # Table A.2
    assert (v["K_11"], v["K_12"], v["K_22"], v["k_b"], v["k_m"]) == (2023.3, -2201.5, 4562.5, 2.6e6, 4.19e7)
    assert (v["c_b"], v["c_m"]) == (191.21, 342.96)  # Table A.3
    assert (v["m_a"], v["c_a"], v["k_a"], v["k_p"], v["k_i"]) == (1, 156.5, 245.25, 10, 55)  # Table A.4
    ic = paper.initial
    assert (ic.R, ic.phi, ic.theta, ic.alpha, ic.beta, ic.u_gx) == (3, 1.47, 1.47, 0.25, 0.5, 1)  # Table A.5
    assert (paper.excitation.A, paper.g) == (0.1, 9.8)
    assert paper.lengths.l_q == paper.lengths.l_s  # paper-notes N3


def test_frozen(paper: CraneParameters) -> None:
    with pytest.raises(dataclasses.FrozenInstanceError):
        paper.g = 1.0


def test_every_problem_is_listed_at_once() -> None:
    with pytest.raises(ConfigError) as e:
        CraneParameters(inertias=Inertias(m_m=-0.78, m_b=0.0), g=math.nan)
    msg = str(e.value)
    assert "inertias.m_m = -0.78 must be > 0" in msg
    assert "inertias.m_b = 0.0 must be > 0" in msg
    assert "g = nan must be finite" in msg
    assert len(e.value.problems) == 3
    assert "\n" not in msg


def test_stiffness_matrix_must_be_positive_definite() -> None:
    with pytest.raises(ConfigError, match=r"stiffness.K = \(1.0, 2.0, 1.0\) must be positive definite"):
        CraneParameters(stiffness=Stiffness(K=(1.0, 2.0, 1.0)))


def test_unknown_system_names_the_value() -> None:
    with pytest.raises(ConfigError, match=r"unknown system 'HS4' \(expected one of RS, HS1, HS2, HS3\)"):
        get_split("HS4")


def test_negative_frequency_rejected(paper: CraneParameters) -> None:
    with pytest.raises(ConfigError, match=r"excitation\.Omega = -1\.0 must be >= 0"):
        paper.with_excitation(Omega=-1.0)
