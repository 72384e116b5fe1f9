"""`analysis/monolithic.py`'s tolerance floor: the commands refuse a tolerance the solver cannot honour
(paper-notes N18), and at the floor the solution still converges."""

from __future__ import annotations

import numpy as np
import pytest

from hybridlab.analysis.monolithic import TOLERANCE_FLOOR, SolverOptions, simulate, tolerance_problems
from hybridlab.cli import main
from hybridlab.mechanics.parameters import CraneParameters


@pytest.mark.parametrize(
    "argv",
    [
        ["simulate", "--system", "HS1", "--duration", "1", "--rtol", "1e-13"],
        ["simulate", "--system", "HS1", "--duration", "1", "--rtol", "1e-12", "--atol", "1e-16"],
        ["sweep", "--quick", "--rtol", "1e-13", "--out", "never-written"],
    ],
)
def test_a_tolerance_below_the_floor_is_refused_with_why(
    argv: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert "the tightest this solver can honour" in err and "rounding error" in err, err
    assert "Traceback" not in err


def test_at_the_floor_the_solution_still_converges() -> None:
    assert tolerance_problems(TOLERANCE_FLOOR["rtol"], TOLERANCE_FLOOR["atol"]) == []
    params = CraneParameters()
    floor = simulate("HS1", params, duration=20.0, options=SolverOptions(rtol=1e-12, atol=1e-14))
    above = simulate("HS1", params, duration=20.0, options=SolverOptions(rtol=1e-11, atol=1e-13))
    a, b = floor.state_vector(), above.state_vector()
    assert np.sqrt(np.sum((a - b) ** 2) / np.sum(b**2)) < 1e-9
    assert floor.stats["nsteps"] < 3 * above.stats["nsteps"]
