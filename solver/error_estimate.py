"""The embedded error estimate of order s and its stiff filter (Hairer & Wanner II, Sec. IV.8).

``err = (mu_real/h I - J)^-1 (f(t, y) + Z^T e / h)`` with the method's weights ``e`` (scipy's ``E``,
Hairer's ``DD1..DDs``); after a rejected step whose estimate exceeds 1 it is improved once by
``(mu_real/h I - J)^-1 (f(t, y + err) + Z^T e / h)``, which damps the estimate of stiff components.
"""

from __future__ import annotations

from hybridlab.solver.iteration import solve_real
from hybridlab.solver.numerics import jit, scaled_rms


@jit
def error_weights(z, h, e, ze):
    """``ze = Z^T e / h`` (n,), the combination of stage increments ``z`` (s, n) in the estimate."""
    n = z.shape[1]
    for j in range(n):
        ze[j] = 0.0
    for i in range(z.shape[0]):
        for j in range(n):
            ze[j] += z[i, j] * e[i]
    for j in range(n):
        ze[j] /= h


@jit
def error_norm(ws, f, ze, y, y_new, err, scale):
    """``err = (mu_real/h I - J)^-1 (f + ze)`` with the real factors of ``ws``; returns its RMS norm
    scaled by ``scale = atol + max(|y|, |y_new|) rtol`` (written too)."""
    rtol = ws.rtol
    atol = ws.atol
    for j in range(y.shape[0]):
        err[j] = f[j] + ze[j]
        scale[j] = atol[j] + max(abs(y[j]), abs(y_new[j])) * rtol
    solve_real(ws, err)
    return scaled_rms(err, scale)


@jit
def stiff_error_norm(fun, ws, t, y, ze, err, scale, ftmp):
    """The improved estimate ``err = (mu_real/h I - J)^-1 (f(t, y + err) + ze)`` after a rejection;
    returns its scaled RMS norm.  One evaluation of ``fun`` (``ftmp``: scratch)."""
    for j in range(y.shape[0]):
        err[j] = y[j] + err[j]
    fun(t, err, ws.params, ftmp)
    ws.nfev += 1
    for j in range(y.shape[0]):
        err[j] = ftmp[j] + ze[j]
    solve_real(ws, err)
    return scaled_rms(err, scale)
