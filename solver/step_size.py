"""Step-size selection: the initial step and the predictive (Gustafsson) controller.

For an s-stage method the error estimate is of order s, so a step's error scales as ``h^(s+1)`` and
the factors below take the exponent ``expo = 1 / (s + 1)`` (scipy's 3-stage code: 1/4).
"""

from __future__ import annotations

import numpy as np

from hybridlab.solver.numerics import jit

MIN_FACTOR = 0.2  # smallest step reduction after a rejected step (scipy)
MAX_FACTOR = 10.0  # largest step growth after an accepted one (scipy)


@jit
def predict_factor(h_abs, h_abs_old, error_norm, error_norm_old, use_old, expo):
    """Gustafsson's predictive step-size factor (scipy's ``predict_factor``), without the safety factor.

    ``error_norm``: the scaled RMS error of the step of size ``h_abs``; with ``use_old`` the last accepted
    step ``(h_abs_old, error_norm_old)`` enters too.
    """
    if not use_old or error_norm == 0.0:
        multiplier = 1.0
    else:
        multiplier = h_abs / h_abs_old * (error_norm_old / error_norm) ** expo
    if error_norm == 0.0:
        return np.inf
    return min(1.0, multiplier) * error_norm**-expo


@jit
def select_initial_step(fun, t0, y0, t_bound, max_step, f0, direction, rtol, atol, params, y1, f1, expo):
    """Empirical initial step (Hairer, Norsett & Wanner I, Sec. II.4; scipy's ``select_initial_step``).

    ``f0 = fun(t0, y0)``; ``y1``, ``f1``: scratch (n,).  One evaluation of ``fun``.
    """
    n = y0.shape[0]
    interval_length = abs(t_bound - t0)
    if interval_length == 0.0:
        return 0.0
    d0 = 0.0
    d1 = 0.0
    for j in range(n):
        sc = atol[j] + abs(y0[j]) * rtol
        d0 += (y0[j] / sc) ** 2
        d1 += (f0[j] / sc) ** 2
    d0 = np.sqrt(d0 / n)
    d1 = np.sqrt(d1 / n)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    h0 = min(h0, interval_length)
    for j in range(n):
        y1[j] = y0[j] + h0 * direction * f0[j]
    fun(t0 + h0 * direction, y1, params, f1)
    d2 = 0.0
    for j in range(n):
        sc = atol[j] + abs(y0[j]) * rtol
        d2 += ((f1[j] - f0[j]) / sc) ** 2
    d2 = np.sqrt(d2 / n) / h0
    h1 = max(1e-6, h0 * 1e-3) if (d1 <= 1e-15 and d2 <= 1e-15) else (0.01 / max(d1, d2)) ** expo
    return min(100 * h0, h1, interval_length, max_step)
