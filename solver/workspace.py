"""The workspace of one solve: its options, the method's constants, every work array and the counters.

One numba StructRef (a mutable record passed by reference) that the compiled functions of the
integration loop share instead of long argument lists.  Its field types do not depend on the problem
size or the method, so it is one numba type, :data:`WORKSPACE_TYPE`, for which the loop is compiled once
and cached on disk (numba's jitclass cannot be cached; a StructRef type registered at module level is
keyed on its fields only).  :func:`new_workspace` allocates the arrays once per solve;
:func:`start_segment` sets up one integration from ``t0`` to ``t_bound`` (a solve with
``max_step_windows`` runs several); :func:`counts` reads the counters back.

With ``NUMBA_DISABLE_JIT=1`` the workspace is a plain Python object with the same fields.
"""

from __future__ import annotations

from types import SimpleNamespace

import numba
import numpy as np
from numba import types
from numba.experimental import structref

from hybridlab.solver.numerics import EPS, SQRT_EPS, jit


@structref.register
class WorkspaceType(types.StructRef):
    """The numba type of a :class:`Workspace` (fields as given, literal types widened)."""

    def preprocess_fields(self, fields):
        return tuple((name, types.unliteral(typ)) for name, typ in fields)


class Workspace(structref.StructRefProxy):
    """The Python handle of a workspace made by :func:`new_workspace` (its fields are read in numba)."""


structref.define_boxing(WorkspaceType, Workspace)

_f8 = types.float64
_i8 = types.int64
_b1 = types.boolean
_vec = types.float64[::1]
_mat = types.float64[:, ::1]
_ivec = types.int64[::1]
_cvec = types.complex128[::1]
_cmat = types.complex128[:, ::1]
_FIELDS = [
    # options of the solve
    ("rtol", _f8),
    ("atol", _vec),  # (n,)
    ("params", _vec),  # passed to fun and jac unchanged
    ("use_jac", _b1),  # analytic Jacobian (else finite differences)
    ("fd_fixed", _b1),  # finite differences with the fixed increments of fd_scale
    ("fd_scale", _vec),  # (n,), zeros unless fd_fixed
    ("min_jac_age", _i8),
    ("newton_hold", _i8),
    # the method (tableau.method_constants)
    ("c", _vec),  # (s,) nodes
    ("t_mat", _mat),  # (s, s) T
    ("ti", _mat),  # (s, s) T^-1
    ("ti_complex", _cmat),  # ((s - 1) / 2, s)
    ("e", _vec),  # (s,) error-estimate weights
    ("pt", _mat),  # (s, s) P^T, dense output
    ("mu_real", _f8),
    ("mu_complex", _cvec),  # ((s - 1) / 2,)
    ("newton_maxiter", _i8),
    ("mean_rate", _b1),
    ("expo", _f8),  # 1 / (s + 1), the step-size exponent (error estimate of order s)
    ("newton_tol", _f8),
    # the segment being integrated
    ("t_bound", _f8),
    ("direction", _f8),  # +1 or -1
    ("first_step", _f8),  # <= 0: automatic
    ("max_step", _f8),
    ("max_steps", _i8),
    ("t_eval", _vec),
    ("y_out", _mat),  # (len(t_eval), n)
    # state vectors (n,)
    ("y", _vec),
    ("f", _vec),  # fun(t, y)
    ("y_new", _vec),
    ("f_new", _vec),
    ("sol_y", _vec),  # y at the start of the last accepted step (dense output)
    ("scale", _vec),  # atol + |y| rtol
    ("jac_factor", _vec),  # scipy's adaptive finite-difference factors
    ("w1", _vec),  # scratch
    ("w2", _vec),
    ("w3", _vec),
    ("f_real", _vec),  # right-hand side of the real Newton system
    ("f_complex", _cvec),  # right-hand side of a complex Newton system
    # stage arrays (s, n): Newton guess Z0, stage increments Z, transformed W, stage derivatives F,
    # Newton increment dW, dense-output coefficients Q
    ("z0", _mat),
    ("z", _mat),
    ("w", _mat),
    ("f_stage", _mat),
    ("dw", _mat),
    ("q", _mat),
    # Jacobian and the factors of the iteration matrices (iteration.factor_iteration_matrix), nr = n - m1
    ("jac_mat", _mat),  # (n, n)
    ("lu_r", _mat),  # (nr, nr)
    ("piv_r", _ivec),  # (nr,)
    ("coupling_r", _mat),  # (nr, m1)
    ("scale_r", _vec),  # (1,)
    ("lu_c", types.complex128[:, :, ::1]),  # (pairs, nr, nr)
    ("piv_c", types.int64[:, ::1]),  # (pairs, nr)
    ("coupling_c", types.complex128[:, :, ::1]),  # (pairs, nr, m1)
    ("scale_c", _cmat),  # (pairs, 1)
    # flags: Jacobian evaluated at the current step start; LU factors valid for the current step size
    ("current_jac", _b1),
    ("lu_valid", _b1),
    # integration state
    ("t", _f8),
    ("h_abs", _f8),  # the next step to try
    ("h_abs_old", _f8),
    ("error_norm_old", _f8),
    ("has_old", _b1),  # a previous accepted step (the predictive controller's memory)
    ("has_sol", _b1),  # a dense output of a previous step (the Newton starting guess)
    ("sol_t_old", _f8),
    ("sol_h", _f8),
    # the attempt that passed the error test (core.attempt_step), for core.finish_step
    ("t_new", _f8),
    ("h_try", _f8),
    ("n_iter", _i8),
    ("rate", _f8),
    ("error_norm", _f8),
    ("safety", _f8),
    ("use_old", _b1),
    # counters
    ("nfev", _i8),
    ("njev", _i8),
    ("nlu", _i8),
    ("nsteps", _i8),  # accepted steps
    ("nrejected", _i8),
    ("status", _i8),
    ("n_out", _i8),  # t_eval points written to y_out
    ("jac_age", _i8),  # accepted steps since the last Jacobian evaluation
    ("hold", _i8),  # accepted steps left during which the step may not grow (after a Newton failure)
]
WORKSPACE_TYPE = WorkspaceType(_FIELDS)
METHOD_TYPE = types.Tuple((_vec, _mat, _mat, _cmat, _vec, _mat, _f8, _cvec, _i8, _b1))


def _fill(ws, n, m1, method, rtol, atol, params, fd_scale, use_jac, min_jac_age, newton_hold):
    """Set the options and the method's constants of ``ws`` and allocate its arrays."""
    c, t_mat, ti, ti_complex, e, pt, mu_real, mu_complex, newton_maxiter, mean_rate = method
    s = c.shape[0]
    nr = n - m1
    n_pairs = mu_complex.shape[0]
    ws.rtol = rtol
    ws.atol = atol
    ws.params = params
    ws.use_jac = use_jac
    ws.fd_fixed = fd_scale.shape[0] == n
    ws.fd_scale = np.zeros(n)
    if ws.fd_fixed:
        for j in range(n):
            ws.fd_scale[j] = fd_scale[j]
    ws.min_jac_age = min_jac_age
    ws.newton_hold = newton_hold
    ws.c = c
    ws.t_mat = t_mat
    ws.ti = ti
    ws.ti_complex = ti_complex
    ws.e = e
    ws.pt = pt
    ws.mu_real = mu_real
    ws.mu_complex = mu_complex
    ws.newton_maxiter = newton_maxiter
    ws.mean_rate = mean_rate
    ws.expo = 1.0 / (s + 1)
    # Hairer's FNEWT = max(10 uround / rtol, min(0.03, rtol^((s - 1) / (s + 1)))) (scipy: rtol^0.5, s = 3)
    ws.newton_tol = max(10 * EPS / rtol, min(0.03, rtol ** ((s - 1) / (s + 1))))
    ws.t_eval = np.empty(0)
    ws.y_out = np.empty((0, n))
    ws.y = np.empty(n)
    ws.f = np.empty(n)
    ws.y_new = np.empty(n)
    ws.f_new = np.empty(n)
    ws.sol_y = np.empty(n)
    ws.scale = np.empty(n)
    ws.jac_factor = np.empty(n)
    ws.w1 = np.empty(n)
    ws.w2 = np.empty(n)
    ws.w3 = np.empty(n)
    ws.f_real = np.empty(n)
    ws.f_complex = np.empty(n, dtype=np.complex128)
    ws.z0 = np.empty((s, n))
    ws.z = np.empty((s, n))
    ws.w = np.empty((s, n))
    ws.f_stage = np.empty((s, n))
    ws.dw = np.empty((s, n))
    ws.q = np.zeros((s, n))
    ws.jac_mat = np.empty((n, n))
    ws.lu_r = np.empty((nr, nr))
    ws.piv_r = np.empty(nr, dtype=np.int64)
    ws.coupling_r = np.empty((nr, m1))
    ws.scale_r = np.empty(1)
    ws.lu_c = np.empty((n_pairs, nr, nr), dtype=np.complex128)
    ws.piv_c = np.empty((n_pairs, nr), dtype=np.int64)
    ws.coupling_c = np.empty((n_pairs, nr, m1), dtype=np.complex128)
    ws.scale_c = np.empty((n_pairs, 1), dtype=np.complex128)


def _start(ws, t0, t_bound, y0, t_eval, y_out, n_out, first_step, max_step, max_steps):
    """Set ``ws`` up for one integration from ``(t0, y0)`` to ``t_bound``; zero the counters."""
    ws.t_bound = t_bound
    ws.direction = 1.0 if t_bound > t0 else -1.0
    ws.first_step = first_step
    ws.max_step = max_step
    ws.max_steps = max_steps
    ws.t_eval = t_eval
    ws.y_out = y_out
    ws.t = t0
    for j in range(y0.shape[0]):
        ws.y[j] = y0[j]
        ws.jac_factor[j] = SQRT_EPS
    ws.q[:, :] = 0.0
    ws.current_jac = False
    ws.lu_valid = False
    ws.nfev = 0
    ws.njev = 0
    ws.nlu = 0
    ws.nsteps = 0
    ws.nrejected = 0
    ws.status = 0
    ws.n_out = n_out
    ws.jac_age = 0
    ws.hold = 0


def _counts(ws):
    """``(t, status, n_out, nfev, njev, nlu, nsteps, nrejected)`` of the last integration."""
    return ws.t, ws.status, ws.n_out, ws.nfev, ws.njev, ws.nlu, ws.nsteps, ws.nrejected


@jit
def _new_compiled(n, m1, method, rtol, atol, params, fd_scale, use_jac, min_jac_age, newton_hold):
    ws = structref.new(WORKSPACE_TYPE)
    _fill_compiled(ws, n, m1, method, rtol, atol, params, fd_scale, use_jac, min_jac_age, newton_hold)
    return ws


_fill_compiled = jit(_fill)
_start_compiled = jit(_start)
_counts_compiled = jit(_counts)
_SIGNATURES = (
    (
        _new_compiled,
        (_i8, _i8, METHOD_TYPE, _f8, _vec, _vec, _vec, _b1, _i8, _i8),
    ),
    (_start_compiled, (WORKSPACE_TYPE, _f8, _f8, _vec, _vec, _mat, _i8, _f8, _f8, _i8)),
    (_counts_compiled, (WORKSPACE_TYPE,)),
)


def compile_workspace() -> None:
    """Compile (or load from numba's cache) the workspace's functions for their one signature each."""
    if numba.config.DISABLE_JIT:  # type: ignore[attr-defined]
        return
    for dispatcher, signature in _SIGNATURES:
        if not dispatcher.signatures:
            dispatcher.compile(signature)
        dispatcher.disable_compile()


def new_workspace(
    n: int,
    m1: int,
    method: tuple,
    rtol: float,
    atol: np.ndarray,
    params: np.ndarray,
    fd_scale: np.ndarray,
    use_jac: bool,
    min_jac_age: int,
    newton_hold: int,
) -> Workspace:
    """The workspace of a solve of ``n`` equations whose first ``m1`` are ``y[:m1]' = y[m1:2 m1]``.

    ``method``: ``tableau.method_constants(stages)``; ``atol``, ``fd_scale``: shape (n,), ``fd_scale``
    empty for scipy's adaptive finite differences.
    """
    args = (n, m1, method, rtol, atol, params, fd_scale, use_jac, min_jac_age, newton_hold)
    if numba.config.DISABLE_JIT:  # type: ignore[attr-defined]
        ws = SimpleNamespace()
        _fill(ws, *args)
        return ws  # type: ignore[return-value]
    return _new_compiled(*args)


def start_segment(
    ws: Workspace,
    t0: float,
    t_bound: float,
    y0: np.ndarray,
    t_eval: np.ndarray,
    y_out: np.ndarray,
    n_out: int,
    first_step: float,
    max_step: float,
    max_steps: int,
) -> None:
    """Set ``ws`` up to integrate from ``(t0, y0)`` to ``t_bound``, writing ``y_out`` at ``t_eval`` from
    index ``n_out`` on; ``first_step <= 0``: automatic."""
    _start_compiled(ws, t0, t_bound, y0, t_eval, y_out, n_out, first_step, max_step, max_steps)


def counts(ws: Workspace) -> tuple[float, int, int, int, int, int, int, int]:
    """``(t, status, n_out, nfev, njev, nlu, nsteps, nrejected)`` of the last integration of ``ws``."""
    return _counts_compiled(ws)
