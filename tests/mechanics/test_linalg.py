"""The small dense solvers of the generated equations, against numpy's LAPACK solve."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from hybridlab.mechanics.linalg import solve_in_place, solve_kkt


def kkt_matrix(bounds: tuple[int, ...], m: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """A random KKT system of the generated form: SPD mass blocks, interface columns and rows."""
    rng = np.random.default_rng(seed)
    nq = bounds[-1]
    K = np.zeros((nq + m, nq + m))
    for a, b in itertools.pairwise(bounds):
        X = rng.normal(size=(b - a, b - a))
        K[a:b, a:b] = X @ X.T + (b - a) * np.eye(b - a)
    K[:nq, nq:] = rng.normal(size=(nq, m))
    K[nq:, :nq] = rng.normal(size=(m, nq))
    return K, rng.normal(size=nq + m)


@pytest.mark.parametrize(
    ("bounds", "m"), [((0, 8, 15), 3), ((0, 8, 11, 18), 6), ((0, 12), 0), ((0, 3, 10), 3)]
)
def test_block_kkt_solve_matches_lapack(bounds: tuple[int, ...], m: int) -> None:
    for seed in range(5):
        K, r = kkt_matrix(bounds, m, seed)
        x = r.copy()
        solve_kkt(K.copy(), x, bounds)
        assert np.allclose(x, np.linalg.solve(K, r), rtol=1e-11, atol=1e-12)


def test_a_mass_block_that_is_not_positive_definite_gives_nan() -> None:
    K, r = kkt_matrix((0, 4, 8), 3, 0)
    K[4:8, 4:8] = -np.eye(4)
    solve_kkt(K, r, (0, 4, 8))
    assert np.isnan(r).any()


def test_pivoted_solve_still_solves() -> None:
    K, r = kkt_matrix((0, 5), 2, 1)
    x = r.copy()
    solve_in_place(K.copy(), x)
    assert np.allclose(x, np.linalg.solve(K, r))
