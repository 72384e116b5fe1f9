"""Finite-difference Jacobians (scipy's ``num_jac`` and fixed increments) and the Jacobian update.

scipy's ``num_jac`` adapts each column's increment to the row with the largest change, which in a
system with a very stiff spring is the stiff row: the factor then collapses to ~1e3 eps, and a column of
a state near zero is differenced with increments ~1e-18, so the rounding noise of every other row (eps
times the O(1) terms of the state: an offset of a substructure's free base, an actuator position)
divided by that increment swamps those columns, and Newton converges slowly or fails even with a fresh
Jacobian.  Shifting the state by its initial value does not help (the noise is in ``fun``, not in the
increments).  The fixed increments ``sqrt(eps) max(|y_j|, fd_scale_j)`` (``fd_scale`` e.g.
``atol / rtol``) avoid this, as does an analytic ``jac``.
"""

from __future__ import annotations

from hybridlab.solver.numerics import EPS, SQRT_EPS, copy, jit

# scipy's common.py
NUM_JAC_DIFF_REJECT = EPS**0.875
NUM_JAC_DIFF_SMALL = EPS**0.75
NUM_JAC_DIFF_BIG = EPS**0.25
NUM_JAC_MIN_FACTOR = 1e3 * EPS
NUM_JAC_FACTOR_INCREASE = 10.0
NUM_JAC_FACTOR_DECREASE = 0.1


@jit
def _argmax_abs_diff(a, b):
    """``(i, |a_i - b_i|)`` for the largest ``|a_i - b_i|`` (the first one on a tie)."""
    imax = 0
    vmax = -1.0
    for i in range(a.shape[0]):
        v = abs(a[i] - b[i])
        if v > vmax:
            vmax = v
            imax = i
    return imax, vmax


@jit
def num_jac(fun, t, y, f, threshold, factor, params, jac_mat, ytmp, f_new, f_new2):
    """Forward-difference Jacobian ``jac_mat`` (n, n) of ``fun`` at ``(t, y)``, ``f = fun(t, y)``, with
    scipy's adaptive per-column step ``factor`` (n,), updated in place for the next call.

    ``threshold`` (n,): the magnitude below which ``|y_j|`` does not scale the increment (scipy passes
    ``atol``).  ``ytmp``, ``f_new``, ``f_new2``: scratch (n,).  Returns the number of ``fun`` evaluations.
    """
    n = y.shape[0]
    nfev = 0
    for j in range(n):
        f_sign = 1.0 if f[j] >= 0 else -1.0
        y_scale = f_sign * max(threshold[j], abs(y[j]))
        hj = (y[j] + factor[j] * y_scale) - y[j]
        while hj == 0.0:
            factor[j] *= 10
            hj = (y[j] + factor[j] * y_scale) - y[j]
        copy(y, ytmp)
        ytmp[j] = y[j] + hj
        fun(t, ytmp, params, f_new)
        nfev += 1
        imax, max_diff = _argmax_abs_diff(f_new, f)
        scale = max(abs(f[imax]), abs(f_new[imax]))
        if max_diff < NUM_JAC_DIFF_REJECT * scale:
            new_factor = NUM_JAC_FACTOR_INCREASE * factor[j]
            h_new = (y[j] + new_factor * y_scale) - y[j]
            ytmp[j] = y[j] + h_new
            fun(t, ytmp, params, f_new2)
            nfev += 1
            imax_new, max_diff_new = _argmax_abs_diff(f_new2, f)
            scale_new = max(abs(f[imax_new]), abs(f_new2[imax_new]))
            if max_diff * scale_new < max_diff_new * scale:
                factor[j] = new_factor
                hj = h_new
                copy(f_new2, f_new)
                scale = scale_new
                max_diff = max_diff_new
        for i in range(n):
            jac_mat[i, j] = (f_new[i] - f[i]) / hj
        if max_diff < NUM_JAC_DIFF_SMALL * scale:
            factor[j] *= NUM_JAC_FACTOR_INCREASE
        elif max_diff > NUM_JAC_DIFF_BIG * scale:
            factor[j] *= NUM_JAC_FACTOR_DECREASE
        factor[j] = max(factor[j], NUM_JAC_MIN_FACTOR)
    return nfev


@jit
def num_jac_fixed(fun, t, y, f, fd_scale, params, jac_mat, ytmp, f_new):
    """Forward differences with the fixed increments ``h_j = sqrt(eps) max(|y_j|, fd_scale_j)``.

    ``fd_scale_j`` is the magnitude on which component ``j`` is "typical", so the increment is neither
    made tiny by a component that happens to be near zero nor adapted to the row with the largest
    change (the stiff one) at the expense of the others.  Returns the number of ``fun`` evaluations.
    """
    n = y.shape[0]
    copy(y, ytmp)
    for j in range(n):
        hj = (y[j] + SQRT_EPS * max(fd_scale[j], abs(y[j]))) - y[j]
        ytmp[j] = y[j] + hj
        fun(t, ytmp, params, f_new)
        ytmp[j] = y[j]
        for i in range(n):
            jac_mat[i, j] = (f_new[i] - f[i]) / hj
    return n


@jit
def evaluate_jacobian(fun, jac, ws, t, y, f):
    """``ws.jac_mat`` at ``(t, y)``, ``f = fun(t, y)``: analytic or by finite differences; counts it."""
    ws.njev += 1
    ws.jac_age = 0
    if ws.use_jac:
        jac(t, y, ws.params, ws.jac_mat)
    elif ws.fd_fixed:
        ws.nfev += num_jac_fixed(fun, t, y, f, ws.fd_scale, ws.params, ws.jac_mat, ws.w1, ws.w2)
    else:
        ws.nfev += num_jac(fun, t, y, f, ws.atol, ws.jac_factor, ws.params, ws.jac_mat, ws.w1, ws.w2, ws.w3)
