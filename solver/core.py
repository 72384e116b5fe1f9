"""The integration loop (nopython): steps from ``t0`` to ``t_bound`` with error control, the Jacobian and
LU reuse of scipy's ``Radau._step_impl``, and dense output at ``t_eval``.

A step is tried (:func:`attempt_step`) until its Newton iteration converges and its error estimate is
at most 1, halving it after a Newton failure and shrinking it by the controller after an error-test
failure; then (:func:`finish_step`) the next step size is predicted, the Jacobian renewed after slow
convergence, and the state and dense output advanced.  The LU factors are kept while the step size
is unchanged (a predicted factor below 1.2 with no new Jacobian keeps the step).  :func:`integrate` is
compiled once for :data:`CORE_ARGS` and cached on disk, so every ``fun``/``jac`` pair reuses it.
"""

from __future__ import annotations

import numpy as np
from numba import types

from hybridlab.solver.callbacks import FUN_TYPE, JAC_TYPE
from hybridlab.solver.collocation import solve_with_jacobian_update, transform
from hybridlab.solver.dense_output import starting_guess, write_dense
from hybridlab.solver.error_estimate import error_norm, error_weights, stiff_error_norm
from hybridlab.solver.jacobian import evaluate_jacobian
from hybridlab.solver.numerics import all_finite, copy, jit
from hybridlab.solver.status import (
    STATUS_MAX_STEPS,
    STATUS_NOT_FINITE,
    STATUS_RUNNING,
    STATUS_SUCCESS,
    STATUS_TOO_SMALL_STEP,
)
from hybridlab.solver.step_size import MAX_FACTOR, MIN_FACTOR, predict_factor, select_initial_step
from hybridlab.solver.workspace import WORKSPACE_TYPE

#: the one specialisation of :func:`integrate`
CORE_ARGS = (FUN_TYPE, JAC_TYPE, WORKSPACE_TYPE)
CORE_SIGNATURE = types.void(*CORE_ARGS)


@jit
def attempt_step(fun, jac, ws):
    """Try steps from ``ws.t`` until one passes the error test (the first part of scipy's ``_step_impl``).

    On success ``ws.y_new`` and ``ws.z`` hold the new state and stage increments, and ``ws.t_new``,
    ``h_try``, ``n_iter``, ``rate``, ``error_norm``, ``safety``, ``use_old`` describe the step.  Returns
    the status (``STATUS_RUNNING`` unless the step became too small or not finite).
    """
    t = ws.t
    direction = ws.direction
    t_bound = ws.t_bound
    maxiter = ws.newton_maxiter
    y = ws.y
    y_new = ws.y_new
    z = ws.z
    s = z.shape[0]
    min_step = 10 * abs(np.nextafter(t, direction * np.inf) - t)
    use_old = ws.has_old
    h_try = ws.h_abs
    if h_try > ws.max_step:
        h_try = ws.max_step
        use_old = False
    elif h_try < min_step:
        h_try = min_step
        use_old = False
    rejected = False
    t_new = t
    n_iter = 0
    rate = np.nan
    err_norm = np.nan
    safety = 0.0
    status = STATUS_RUNNING
    while True:
        if np.isnan(h_try):
            status = STATUS_NOT_FINITE
            break
        if h_try < min_step:
            status = STATUS_TOO_SMALL_STEP
            break
        t_new = t + h_try * direction
        if direction * (t_new - t_bound) > 0:
            t_new = t_bound
        h = t_new - t
        h_try = abs(h)
        starting_guess(ws, t, h)
        converged, n_iter, rate = solve_with_jacobian_update(fun, jac, ws, t, h)
        if not converged:
            h_try *= 0.5
            ws.lu_valid = False
            ws.nrejected += 1
            ws.hold = ws.newton_hold
            continue
        for j in range(y.shape[0]):
            y_new[j] = y[j] + z[s - 1, j]
        ze, err, scale = ws.w1, ws.w2, ws.scale
        error_weights(z, h, ws.e, ze)
        err_norm = error_norm(ws, ws.f, ze, y, y_new, err, scale)
        if rejected and err_norm > 1:
            err_norm = stiff_error_norm(fun, ws, t, y, ze, err, scale, ws.w3)
        safety = 0.9 * (2 * maxiter + 1) / (2 * maxiter + n_iter)
        if np.isnan(err_norm):
            status = STATUS_NOT_FINITE
            break
        if err_norm <= 1:
            break
        factor = predict_factor(h_try, ws.h_abs_old, err_norm, ws.error_norm_old, use_old, ws.expo)
        h_try *= max(MIN_FACTOR, safety * factor)
        ws.lu_valid = False
        rejected = True
        ws.nrejected += 1
    ws.t_new = t_new
    ws.h_try = h_try
    ws.n_iter = n_iter
    ws.rate = rate
    ws.error_norm = err_norm
    ws.safety = safety
    ws.use_old = use_old
    return status


@jit
def finish_step(fun, jac, ws):
    """After acceptance: next step factor, Jacobian update, dense-output coefficients, state update.

    Slow convergence (``n_iter > 2 and rate > 1e-3``) asks for a new Jacobian only once it is more than
    ``ws.min_jac_age`` accepted steps old (scipy: 0).  Returns (status, factor).
    """
    ws.jac_age += 1
    recompute_jac = ws.n_iter > 2 and ws.rate > 1e-3 and ws.jac_age > ws.min_jac_age
    factor = predict_factor(ws.h_try, ws.h_abs_old, ws.error_norm, ws.error_norm_old, ws.use_old, ws.expo)
    factor = min(MAX_FACTOR, ws.safety * factor)
    if ws.hold > 0:  # the step that made Newton fail is not approached again at once
        factor = min(factor, 1.0)
        ws.hold -= 1
    if not recompute_jac and factor < 1.2:
        factor = 1.0
    else:
        ws.lu_valid = False
    t_new = ws.t_new
    y_new = ws.y_new
    f_new = ws.f_new
    fun(t_new, y_new, ws.params, f_new)
    ws.nfev += 1
    if not (all_finite(y_new) and all_finite(f_new)):
        return STATUS_NOT_FINITE, factor
    ws.current_jac = recompute_jac
    if recompute_jac:
        evaluate_jacobian(fun, jac, ws, t_new, y_new, f_new)
    transform(ws.pt, ws.z, ws.q)  # Q = P^T Z (s, n): the collocation polynomial y_old + sum_k Q[k] x^(k+1)
    copy(ws.y, ws.sol_y)
    copy(y_new, ws.y)
    copy(f_new, ws.f)
    ws.nsteps += 1
    return STATUS_RUNNING, factor


@jit
def integrate(fun, jac, ws):
    """Integrate from ``ws.t`` to ``ws.t_bound`` (``!= ws.t``) as set by ``workspace.start_segment``:
    fill ``ws.y_out`` at ``ws.t_eval``, the counters, ``ws.status`` and ``ws.t`` (the last time reached).
    """
    y = ws.y
    f = ws.f
    t = ws.t
    fun(t, y, ws.params, f)
    ws.nfev += 1
    if not (all_finite(y) and all_finite(f)):
        ws.status = STATUS_NOT_FINITE
        return
    if ws.first_step > 0:
        ws.h_abs = ws.first_step
    else:
        t_bound, max_step, direction, expo = ws.t_bound, ws.max_step, ws.direction, ws.expo
        rtol, atol, params = ws.rtol, ws.atol, ws.params
        ws.h_abs = select_initial_step(
            fun, t, y, t_bound, max_step, f, direction, rtol, atol, params, ws.w1, ws.w2, expo
        )
        ws.nfev += 1
    evaluate_jacobian(fun, jac, ws, t, y, f)
    ws.current_jac = True
    ws.h_abs_old = 0.0
    ws.error_norm_old = 0.0
    ws.has_old = False
    ws.has_sol = False
    ws.sol_t_old = t
    ws.sol_h = 1.0
    status = STATUS_RUNNING
    while status == STATUS_RUNNING:
        if ws.nsteps >= ws.max_steps:
            status = STATUS_MAX_STEPS
            break
        status = attempt_step(fun, jac, ws)
        if status != STATUS_RUNNING:
            break
        status, factor = finish_step(fun, jac, ws)
        if status != STATUS_RUNNING:
            break
        ws.h_abs_old = ws.h_abs
        ws.error_norm_old = ws.error_norm
        ws.has_old = True
        ws.h_abs = ws.h_try * factor
        ws.sol_t_old = ws.t
        ws.sol_h = ws.t_new - ws.t
        ws.has_sol = True
        ws.t = ws.t_new
        write_dense(ws)
        if ws.direction * (ws.t - ws.t_bound) >= 0:
            status = STATUS_SUCCESS
    ws.status = status
