"""Small dense linear algebra for the generated equations (numba, no allocation, no LAPACK call).

numba's np.linalg.solve copies its arguments and calls LAPACK, which costs more than the whole rest of
an 18x18 right-hand side evaluation; the interface (KKT) systems here are small and dense.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def solve_in_place(A: np.ndarray, b: np.ndarray) -> None:
    """Solve A x = b by Gaussian elimination with partial pivoting; A is destroyed, b becomes x.

    A: (n, n) float64, b: (n,) float64. A singular matrix gives inf/nan in b (caught by the solver).
    """
    n = b.shape[0]
    for k in range(n):
        p = k
        big = abs(A[k, k])
        for i in range(k + 1, n):
            if abs(A[i, k]) > big:
                big = abs(A[i, k])
                p = i
        if p != k:
            for j in range(k, n):
                A[k, j], A[p, j] = A[p, j], A[k, j]
            b[k], b[p] = b[p], b[k]
        inv = 1.0 / A[k, k]
        for i in range(k + 1, n):
            f = A[i, k] * inv
            if f != 0.0:
                for j in range(k + 1, n):
                    A[i, j] -= f * A[k, j]
                b[i] -= f * b[k]
    for k in range(n - 1, -1, -1):
        s = b[k]
        for j in range(k + 1, n):
            s -= A[k, j] * b[j]
        b[k] = s / A[k, k]
