"""Tests of the finite-difference Jacobians of hybridlab.solver.jacobian against the analytic one."""

from __future__ import annotations

import numpy as np
from numba import njit

from hybridlab.solver.jacobian import NUM_JAC_MIN_FACTOR, num_jac, num_jac_fixed
from hybridlab.solver.numerics import SQRT_EPS


@njit
def fun(t, y, p, out):
    """A stiff linear row beside nonlinear ones, on state components of very different sizes."""
    out[0] = -p[0] * y[0] + y[1]
    out[1] = np.sin(y[0]) * y[2]
    out[2] = y[1] * y[1] - t * y[2]


def exact_jacobian(t: float, y: np.ndarray, p: np.ndarray) -> np.ndarray:
    return np.array(
        [
            [-p[0], 1.0, 0.0],
            [np.cos(y[0]) * y[2], 0.0, np.sin(y[0])],
            [0.0, 2.0 * y[1], -t],
        ]
    )


Y = np.array([0.3, 2.0, -1.5])
P = np.array([1e4])
T = 0.7


def f_at(y: np.ndarray) -> np.ndarray:
    f = np.empty(3)
    fun(T, y, P, f)
    return f


def test_adaptive_differences_match_the_analytic_jacobian_and_keep_their_factors() -> None:
    jac = np.empty((3, 3))
    factor = np.full(3, SQRT_EPS)
    w = [np.empty(3) for _ in range(3)]
    nfev = num_jac(fun, T, Y, f_at(Y), np.full(3, 1e-10), factor, P, jac, *w)
    assert 3 <= nfev <= 6  # one evaluation per column, a second where the first change was too small
    np.testing.assert_allclose(jac, exact_jacobian(T, Y, P), rtol=1e-6, atol=1e-6)
    assert np.all(factor >= NUM_JAC_MIN_FACTOR)


def test_fixed_increments_match_the_analytic_jacobian_and_leave_y() -> None:
    jac = np.empty((3, 3))
    y = Y.copy()
    nfev = num_jac_fixed(fun, T, y, f_at(Y), np.full(3, 1e-2), P, jac, np.empty(3), np.empty(3))
    assert nfev == 3
    np.testing.assert_allclose(jac, exact_jacobian(T, Y, P), rtol=1e-6, atol=1e-6)
    np.testing.assert_array_equal(y, Y)
