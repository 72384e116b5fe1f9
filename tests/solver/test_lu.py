"""Tests of the dense LU of hybridlab.solver.lu: its factors (P A = L U, LAPACK's for real matrices) and
solves against numpy."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import lu_factor as lapack_lu_factor

from hybridlab.solver.lu import lu_factor, lu_solve


@pytest.mark.parametrize("dtype", [np.float64, np.complex128])
@pytest.mark.parametrize("n", [1, 2, 5, 12, 30])
def test_factor_and_solve_match_lapack(n: int, dtype: type) -> None:
    rng = np.random.default_rng(n)
    a = rng.standard_normal((n, n))
    b = rng.standard_normal(n)
    if dtype is np.complex128:
        a = a + 1j * rng.standard_normal((n, n))
        b = b + 1j * rng.standard_normal(n)
    lu: np.ndarray = a.astype(dtype)  # a copy: the factors overwrite it
    piv = np.empty(n, dtype=np.int64)
    lu_factor(lu, piv)
    if dtype is np.float64:  # the same row interchanges as getrf (its complex pivot is |Re| + |Im|)
        want_lu, want_piv = lapack_lu_factor(a)
        np.testing.assert_array_equal(piv, want_piv)
        np.testing.assert_allclose(lu, want_lu, rtol=1e-10, atol=1e-12)
    # P A = L U with the interchanges applied in order
    pa: np.ndarray = a.astype(dtype)
    for k, p in enumerate(piv.tolist()):
        pa[[k, p]] = pa[[p, k]]
    lower = np.tril(lu, -1) + np.eye(n)
    np.testing.assert_allclose(lower @ np.triu(lu), pa, rtol=1e-10, atol=1e-12)
    x: np.ndarray = b.astype(dtype)
    lu_solve(lu, piv, x)
    np.testing.assert_allclose(x, np.linalg.solve(a, b), rtol=1e-9, atol=1e-12)


def test_factors_are_reused_for_many_right_hand_sides() -> None:
    rng = np.random.default_rng(7)
    a = rng.standard_normal((8, 8))
    lu = a.copy()
    piv = np.empty(8, dtype=np.int64)
    lu_factor(lu, piv)
    for _ in range(3):
        b = rng.standard_normal(8)
        x = b.copy()
        lu_solve(lu, piv, x)
        np.testing.assert_allclose(a @ x, b, rtol=1e-10, atol=1e-12)


def test_singular_matrix_gives_non_finite_solution_without_raising() -> None:
    a = np.array([[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [0.0, 0.0, 0.0]])
    piv = np.empty(3, dtype=np.int64)
    lu_factor(a, piv)
    x = np.array([1.0, 1.0, 1.0])
    lu_solve(a, piv, x)
    assert not np.all(np.isfinite(x))
