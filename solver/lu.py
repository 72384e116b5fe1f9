"""Dense LU factorisation with partial pivoting and the solve from its factors (numba, real or complex).

Written out rather than LAPACK's ``getrf``/``getrs``: numba's ``np.linalg`` copies its arguments and
calls LAPACK, which for the solver's systems (n up to a few hundred, factored once and solved many times)
costs more than the arithmetic.  No allocation: the factors overwrite the matrix, the solution the
right-hand side.
"""

from __future__ import annotations

from hybridlab.solver.numerics import jit


@jit
def lu_factor(a, piv):
    """In-place LU factorisation of ``a`` (n, n) with partial pivoting (LAPACK getrf convention).

    ``piv`` (n,) int64 receives the row interchanges.  A zero pivot is left in place (the later solve
    then yields inf/nan, as scipy's lu_solve would).
    """
    n = a.shape[0]
    for k in range(n):
        p = k
        amax = abs(a[k, k])
        for i in range(k + 1, n):
            v = abs(a[i, k])
            if v > amax:
                amax = v
                p = i
        piv[k] = p
        if p != k:
            for j in range(n):
                tmp = a[k, j]
                a[k, j] = a[p, j]
                a[p, j] = tmp
        if amax == 0.0:
            continue
        inv = 1.0 / a[k, k]
        for i in range(k + 1, n):
            lik = a[i, k] * inv
            a[i, k] = lik
            if lik != 0.0:
                for j in range(k + 1, n):
                    a[i, j] -= lik * a[k, j]


@jit
def lu_solve(lu, piv, b):
    """Solve ``A x = b`` in place (``b`` (n,) becomes ``x``) from the factors of :func:`lu_factor`."""
    n = lu.shape[0]
    for k in range(n):
        p = piv[k]
        if p != k:
            tmp = b[k]
            b[k] = b[p]
            b[p] = tmp
    for i in range(n):
        s = b[i]
        for j in range(i):
            s -= lu[i, j] * b[j]
        b[i] = s
    for i in range(n - 1, -1, -1):
        s = b[i]
        for j in range(i + 1, n):
            s -= lu[i, j] * b[j]
        b[i] = s / lu[i, i]
