"""Tests of the iteration matrices m/h I - J (hybridlab.solver.iteration): the solve from the factors,
with and without the second-order reduction, against numpy's solve of the full matrix."""

from __future__ import annotations

import numpy as np
import pytest

from hybridlab.solver.iteration import factor_iteration_matrix, solve_iteration_matrix


def second_order_jacobian(n: int, m1: int, seed: int) -> np.ndarray:
    """A random J whose first m1 rows are [0 I 0] (y[:m1]' = y[m1:2 m1])."""
    jac = np.random.default_rng(seed).standard_normal((n, n)) * 10.0
    jac[:m1] = 0.0
    jac[np.arange(m1), m1 + np.arange(m1)] = 1.0
    return jac


@pytest.mark.parametrize("m", [3.6378342527444957, 2.681082873627752 - 3.050430199247411j])
@pytest.mark.parametrize(("n", "m1"), [(6, 0), (6, 2), (6, 3), (9, 4)])
def test_reduced_solve_equals_the_full_solve(n: int, m1: int, m: complex) -> None:
    jac = second_order_jacobian(n, m1, seed=n + m1)
    h = 0.01
    dtype = np.complex128 if isinstance(m, complex) else np.float64
    nr = n - m1
    lu = np.empty((nr, nr), dtype=dtype)
    piv = np.empty(nr, dtype=np.int64)
    coupling = np.empty((nr, m1), dtype=dtype)
    scale = np.empty(1, dtype=dtype)
    factor_iteration_matrix(jac, m / h, lu, piv, coupling, scale)
    assert scale[0] == 1.0 / (m / h)
    rng = np.random.default_rng(1)
    b = rng.standard_normal(n).astype(dtype)
    if dtype is np.complex128:
        b = b + 1j * rng.standard_normal(n)
    x = b.copy()
    solve_iteration_matrix(lu, piv, coupling, scale, x)
    want = np.linalg.solve(m / h * np.eye(n) - jac, b)
    np.testing.assert_allclose(x, want, rtol=1e-10, atol=1e-12)
