"""Tests of the step-size selection (hybridlab.solver.step_size) against scipy's and the controller's
formula."""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit
from scipy.integrate._ivp.common import select_initial_step as scipy_initial_step

from hybridlab.solver.step_size import predict_factor, select_initial_step


@njit
def vdp(t, y, p, out):
    out[0] = y[1]
    out[1] = p[0] * (1.0 - y[0] * y[0]) * y[1] - y[0]


@pytest.mark.parametrize("order", [3, 5])
@pytest.mark.parametrize("y0", [[2.0, 0.0], [0.0, 0.0], [1e-3, 5.0]])
def test_initial_step_is_scipys(order: int, y0: list[float]) -> None:
    """select_initial_step with expo = 1 / (order + 1), as scipy's for an error estimate of that order."""
    p = np.array([10.0])
    y = np.array(y0)
    f0 = np.empty(2)
    vdp(0.0, y, p, f0)
    atol = np.full(2, 1e-8)

    def f(t: float, yy: np.ndarray) -> np.ndarray:
        out = np.empty(2)
        vdp(t, yy, p, out)
        return out

    want = scipy_initial_step(f, 0.0, y, 5.0, np.inf, f0, 1.0, order, 1e-6, atol)
    got = select_initial_step(
        vdp, 0.0, y, 5.0, np.inf, f0, 1.0, 1e-6, atol, p, np.empty(2), np.empty(2), 1.0 / (order + 1)
    )
    assert got == pytest.approx(want, rel=1e-14)


def test_predict_factor() -> None:
    expo = 0.25
    assert predict_factor(0.1, 0.0, 0.5, 0.0, False, expo) == 0.5**-expo
    assert predict_factor(0.1, 0.1, 0.0, 0.3, True, expo) == np.inf
    # Gustafsson: the last step's error enters, and the multiplier is at most 1
    assert predict_factor(0.1, 0.2, 0.5, 0.1, True, expo) == pytest.approx(0.5 * (0.2) ** expo * 0.5**-expo)
    assert predict_factor(0.2, 0.1, 0.5, 0.9, True, expo) == 0.5**-expo
