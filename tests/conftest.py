"""Shared fixtures: the paper's parameters and solver options for the physics checks."""

from __future__ import annotations

import pytest

from hybridlab.analysis.monolithic import SolverOptions
from hybridlab.mechanics.parameters import CraneParameters


@pytest.fixture(scope="session")
def paper() -> CraneParameters:
    return CraneParameters()


@pytest.fixture(scope="session")
def tight() -> SolverOptions:
    return SolverOptions(rtol=1e-10, atol=1e-12, dt_out=0.01)
