"""The simplified Newton iteration on the collocation system of one step (scipy's
``solve_collocation_system``), and its restart with a fresh Jacobian.

For the step from ``(t, y)`` of size ``h`` the unknowns are the stage increments ``Z`` (s, n),
``Z_i = Y_i - y``, with ``Z = h (A kron I) F(Z)``.  The iteration works on ``W = T^-1 Z``: row 0 goes
with the real eigenvalue ``mu_real`` of ``A^-1``, rows ``2k+1`` and ``2k+2`` with the real and imaginary
parts of the unknown of complex pair ``k`` (``mu_complex[k]``), so each iteration solves one real and
``(s - 1) / 2`` complex n-systems with the factors of ``iteration``.  It stops when the predicted
contraction fails: ``rate >= 1`` or ``rate^(maxiter - k) / (1 - rate) ||dW|| > tol``.
"""

from __future__ import annotations

import numpy as np

from hybridlab.solver.iteration import factor_all, solve_complex, solve_real
from hybridlab.solver.jacobian import evaluate_jacobian
from hybridlab.solver.numerics import all_finite, jit, jit_inline


@jit_inline
def transform(mat, x, out):
    """``out = mat @ x`` for ``mat`` (s, s) and ``x``, ``out`` (s, n)."""
    s = x.shape[0]
    n = x.shape[1]
    for i in range(s):
        for j in range(n):
            out[i, j] = 0.0
        for k in range(s):
            for j in range(n):
                out[i, j] += mat[i, k] * x[k, j]


@jit
def newton_increment(ws, h):
    """Solve the transformed linear systems for the Newton increment ``ws.dw`` (s, n) from the stage
    derivatives ``ws.f_stage`` and the current ``ws.w``."""
    f_st = ws.f_stage
    w = ws.w
    dw = ws.dw
    ti = ws.ti
    ti_complex = ws.ti_complex
    mu_complex = ws.mu_complex
    f_real = ws.f_real
    f_complex = ws.f_complex
    n = w.shape[1]
    s = w.shape[0]
    m_real = ws.mu_real / h
    # sums over the stages in the outer loop: contiguous (vectorised) inner loops over the n components
    for j in range(n):
        f_real[j] = 0.0
    for i in range(s):
        for j in range(n):
            f_real[j] += ti[0, i] * f_st[i, j]
    for j in range(n):
        f_real[j] -= m_real * w[0, j]
    solve_real(ws, f_real)
    for j in range(n):
        dw[0, j] = f_real[j]
    for k in range(mu_complex.shape[0]):
        m_complex = mu_complex[k] / h
        for j in range(n):
            f_complex[j] = 0j
        for i in range(s):
            for j in range(n):
                f_complex[j] += ti_complex[k, i] * f_st[i, j]
        for j in range(n):
            f_complex[j] -= m_complex * (w[2 * k + 1, j] + 1j * w[2 * k + 2, j])
        solve_complex(ws, k, f_complex)
        for j in range(n):
            dw[2 * k + 1, j] = f_complex[j].real
            dw[2 * k + 2, j] = f_complex[j].imag


@jit
def solve_collocation(fun, ws, t, h):
    """Newton iteration from the guess ``ws.z0`` for the step from ``(t, ws.y)`` of size ``h``, with the
    current factors; increments measured in ``ws.scale``.

    The contraction ``rate`` is the ratio of the last two increment norms (scipy), or with
    ``ws.mean_rate`` from the third iteration on the geometric mean of the last two ratios (RADAU's
    ``THETA``).  On return ``ws.z`` (s, n) holds the stage increments.  Returns (converged, n_iter,
    rate); ``rate`` is nan when fewer than two iterations were made.
    """
    c = ws.c
    t_mat = ws.t_mat
    y = ws.y
    z0 = ws.z0
    z = ws.z
    w = ws.w
    f_st = ws.f_stage
    dw = ws.dw
    ytmp = ws.w1
    scale = ws.scale
    params = ws.params
    tol = ws.newton_tol
    maxiter = ws.newton_maxiter
    mean_rate = ws.mean_rate
    n = y.shape[0]
    s = c.shape[0]
    transform(ws.ti, z0, w)
    for i in range(s):
        for j in range(n):
            z[i, j] = z0[i, j]
    dw_norm_old = 0.0
    ratio_old = 0.0
    has_old = False
    converged = False
    rate = np.nan
    k = 0
    for k in range(maxiter):
        for i in range(s):
            for j in range(n):
                ytmp[j] = y[j] + z[i, j]
            fun(t + h * c[i], ytmp, params, f_st[i])
        ws.nfev += s
        if not all_finite(f_st):
            break
        newton_increment(ws, h)
        dw_norm = 0.0
        for i in range(s):
            for j in range(n):
                dw_norm += (dw[i, j] / scale[j]) ** 2
        dw_norm = np.sqrt(dw_norm / (s * n))
        if has_old:
            ratio = dw_norm / dw_norm_old
            rate = np.sqrt(ratio * ratio_old) if (mean_rate and k >= 2) else ratio
            ratio_old = ratio
            if rate >= 1 or rate ** (maxiter - k) / (1 - rate) * dw_norm > tol:
                break
        for i in range(s):
            for j in range(n):
                w[i, j] += dw[i, j]
        transform(t_mat, w, z)
        if dw_norm == 0 or (has_old and rate / (1 - rate) * dw_norm < tol):
            converged = True
            break
        dw_norm_old = dw_norm
        has_old = True
    return converged, k + 1, rate


@jit
def solve_with_jacobian_update(fun, jac, ws, t, h):
    """Newton solve of the step from ``(t, ws.y)`` of size ``h``, factoring the iteration matrices first
    if they are not valid; on failure with a Jacobian older than the step's start, re-evaluate it and
    retry once.  Returns (converged, n_iter, rate)."""
    y = ws.y
    scale = ws.scale
    atol = ws.atol
    rtol = ws.rtol
    for j in range(y.shape[0]):
        scale[j] = atol[j] + abs(y[j]) * rtol
    converged = False
    n_iter = 0
    rate = np.nan
    while not converged:
        if not ws.lu_valid:
            factor_all(ws, h)
            ws.lu_valid = True
        converged, n_iter, rate = solve_collocation(fun, ws, t, h)
        if not converged:
            if ws.current_jac:
                break
            evaluate_jacobian(fun, jac, ws, t, y, ws.f)
            ws.current_jac = True
            ws.lu_valid = False
    return converged, n_iter, rate
