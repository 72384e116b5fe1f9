"""Adaptive Radau IIA integrator (implicit Runge-Kutta: 3 stages, order 5, or 5 stages, order 9) in numba.

The default method is the three-stage Radau IIA collocation scheme of order 5 (stage order 3, L-stable) in the
implementation of Hairer & Wanner, *Solving Ordinary Differential Equations II: Stiff and
Differential-Algebraic Problems*, Sec. IV.8 (code RADAU5).  The algorithm is a line-by-line port of
SciPy's ``scipy/integrate/_ivp/radau.py`` (SciPy 1.17), with the same constants:

* simplified Newton iteration on the collocation system, transformed with the eigen-decomposition of the
  Butcher matrix into one real system ``(MU_REAL/h I - J)`` and one complex system
  ``(MU_COMPLEX/h I - J)``; at most ``NEWTON_MAXITER = 6`` iterations, stopped early when the predicted
  contraction fails;
* the LU factors are kept from step to step while the step size is unchanged (``factor < 1.2``) and the
  Jacobian is only re-evaluated after slow Newton convergence (``n_iter > 2 and rate > 1e-3``) or a
  convergence failure with an outdated Jacobian;
* the third-order embedded error estimate ``(MU_REAL/h I - J)^-1 (f + Z E / h)`` with the extra solve
  ``(MU_REAL/h I - J)^-1 (f(t, y + err) + Z E / h)`` after a rejected step (stiff error filter);
* the predictive (Gustafsson) step-size controller with safety factor ``0.9 (2 N + 1) / (2 N + n_iter)``
  and factor limits ``MIN_FACTOR = 0.2``, ``MAX_FACTOR = 10``;
* the initial step of ``select_initial_step`` and the finite-difference Jacobian of ``num_jac``;
* dense output by the cubic collocation polynomial, used both for the Newton starting guess of the next
  step and for the output at ``t_eval``.

The whole integration loop (step-size control, Newton iterations, Jacobian and LU management, dense
output) runs in nopython code, split into small jitted functions, so a step costs only its arithmetic
(~6 µs for n = 24) instead of the 150-300 µs of Python overhead of ``solve_ivp(method="Radau")``.  The
real and complex iteration matrices are factored by a small partial-pivoting LU written here (dense, for
n up to a few hundred); the factors are reused for many solves.  Memory is O(n^2 + len(t_eval) n): the
solution is only stored at ``t_eval``, evaluated from the collocation polynomial of the step covering it.

The five-stage method (``stages=5``: order 9, stage order 5, L-stable; RADAU's ``NS = 5``, Hairer &
Wanner II, Sec. IV.8, and Hairer & Wanner, J. Comput. Appl. Math. 111 (1999) 93-111) runs through the same
core, which takes the method's constants as an argument (``_METHODS``; for s = 5 computed in numpy at
import by :mod:`hybridlab.analysis.radau_tableau`, which reproduces the 3-stage constants above and
Hairer's ``COERCV``/``COERTV`` values, see the tests).  Per Newton iteration it evaluates ``fun`` at the 5
nodes and solves one real ``(mu_real/h I - J)`` and two complex ``((alpha_k - i beta_k)/h I - J)`` systems
(3 LU factorisations counted in ``nlu``; ``second_order`` reduces all three).  As in RADAU for ``NS = 5``:
the embedded error estimate of order 5, ``(mu_real/h I - J)^-1 (f + Z E / h)`` with Hairer's ``DD1..DD5``
as ``E`` (and the same stiff filter after a rejection), step-size exponent ``1/6`` in the Gustafsson
controller (and the initial step), Newton tolerance ``max(10 eps / rtol, min(0.03, rtol^(2/3)))``
(``FNEWT``, exponent ``(s - 1) / (s + 1)``), five Newton iterations more than the 3-stage method (``NIT +
5``: 11), and, from the third iteration on, the contraction estimated by the geometric mean of the last
two increment ratios (RADAU's ``THETA``; scipy's 3-stage code takes the last ratio alone; on the crane the
5-stage contraction alternates between fast and slow iterations, and the mean halves its Jacobians and
LUs).  The Newton guess is the extrapolated degree-5 collocation polynomial.  Unlike RADAU, ``rtol`` is not
transformed (RADAU holds the estimate to ``0.1 rtol^((s+1)/(2s))``): the order-5 estimate is held to
``rtol`` itself, as scipy holds the order-3 estimate of the 3-stage method, so at the same ``rtol`` the
5-stage solution is much more accurate (HS1 to t = 1000: L2 error ~2e-5 at rtol 1e-7, where the 3-stage
method needs rtol 1e-8 for 6e-5); compare the methods at equal accuracy
(``benchmarks/bench_radau_stages.py``).

Callbacks (both must be numba ``@njit`` functions; they write into the last argument, no allocation)::

    fun(t: float, y: float64[::1], params: float64[::1], out: float64[::1]) -> None     # out = dy/dt
    jac(t: float, y: float64[::1], params: float64[::1], out: float64[:, ::1]) -> None  # out = df/dy

``out[i, j] = d f_i / d y_j`` for ``jac``.  ``params`` is passed through unchanged.  An exception raised
in a callback propagates out of :func:`solve_radau`; note that numba's default error model raises
``ZeroDivisionError`` on ``x / 0.0`` (use ``@njit(error_model="numpy")`` to get inf/nan instead, which the
solver then treats as a non-finite derivative).  With ``NUMBA_DISABLE_JIT=1`` everything, callbacks
included, runs as plain Python (slow; for debugging only).

Compilation: the jitted core is compiled once, with ``cache=True``, for the first-class function types
of these two signatures, so every ``fun``/``jac`` pair reuses the same machine code (called through a
function pointer) and only the small user callbacks are compiled per problem.  The first compilation takes
~10 s; later processes load it from numba's cache in ~0.02 s.  (Passing the dispatchers as plain numba
arguments instead specialises the whole core for every ``fun``, and in numba 0.68 such specialisations
never hit the on-disk cache - the dispatcher type is keyed on the function object of the process.)

Differences from SciPy: ``nfev`` also counts the evaluations made by the finite-difference Jacobian
(SciPy does not), ``nrejected`` counts both error-test rejections and step reductions after Newton
failures, ``nlu`` counts the real and the complex factorisation (as SciPy does), and the integration stops
with status -3 as soon as the state, its derivative or the error estimate is not finite.  A solution that
grows without bound but stays finite (``y' = y**2`` through its pole) ends, as in SciPy, with status -1
(step size too small) once the step falls below 10 ulp of ``t``.

Caveat for stiff mechanical models, and the options that cure it: scipy's finite-difference Jacobian
(``num_jac``) adapts each column's increment to the row with the largest change, which in a system with
a very stiff spring is the stiff row; the factor then collapses to ~1e3 eps and a column of a state near
zero is differenced with steps ~1e-18, so the rounding noise of every other row (of size eps times the
O(1) terms of the state: an offset of the free base of a substructure, an actuator position) divided by
that step swamps those columns.  Newton then converges slowly or fails even with a fresh Jacobian,
which triggers many Jacobian re-evaluations and step reductions (oscillator pair of the tests, 7300 and
1.8 rad/s, to t = 50: 3,660 Jacobians and 29,048 LUs; HS1 of the crane to t = 200: 7,627 and 24,368);
SciPy's Radau behaves the same way.  Shifting the state by its initial value does not help (the noise is
in ``fun``, not in the increments).  Pass ``fd_scale`` (fixed increments ``sqrt(eps) max(|y_j|,
fd_scale_j)``, e.g. ``atol / rtol``): 33 Jacobians and 3,154 LUs for the pair, 3,051 and 9,076 for HS1,
at the same accuracy; or pass an analytic ``jac``.  Two further options help mechanical models:
``min_jac_age`` (a single slow Newton step right after a Jacobian evaluation is nonlinearity within the
step, not an outdated Jacobian) and ``second_order`` (Newton systems of n - m unknowns when
``y[:m]' = y[m:2m]``, Hairer & Wanner's ``M1 = M2`` option); and ``newton_hold`` (no step growth for a
few steps after a Newton failure).  All of them are off by default, which keeps the algorithm step for
step identical to SciPy's.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from itertools import pairwise

import numba
import numpy as np
from numba import njit, types
from numba.core.dispatcher import Dispatcher

from hybridlab.analysis.radau_tableau import radau_iia

__all__ = ["RadauResult", "solve_radau"]

# --- method constants (SciPy's radau.py) -------------------------------------------------------------
S6 = 6**0.5
C = np.array([(4 - S6) / 10, (4 + S6) / 10, 1.0])
E = np.array([-13 - 7 * S6, -13 + 7 * S6, -1.0]) / 3
MU_REAL = 3 + 3 ** (2 / 3) - 3 ** (1 / 3)
MU_COMPLEX = 3 + 0.5 * (3 ** (1 / 3) - 3 ** (2 / 3)) - 0.5j * (3 ** (5 / 6) + 3 ** (7 / 6))
T = np.array(
    [
        [0.09443876248897524, -0.14125529502095421, 0.03002919410514742],
        [0.25021312296533332, 0.20412935229379994, -0.38294211275726192],
        [1.0, 1.0, 0.0],
    ]
)
TI = np.array(
    [
        [4.17871859155190428, 0.32768282076106237, 0.52337644549944951],
        [-4.17871859155190428, -0.32768282076106237, 0.47662355450055044],
        [0.50287263494578682, -2.57192694985560522, 0.59603920482822492],
    ]
)
P = np.array(
    [
        [13 / 3 + 7 * S6 / 3, -23 / 3 - 22 * S6 / 3, 10 / 3 + 5 * S6],
        [13 / 3 - 7 * S6 / 3, -23 / 3 + 22 * S6 / 3, 10 / 3 - 5 * S6],
        [1 / 3, -8 / 3, 10 / 3],
    ]
)
NEWTON_MAXITER = 6
MIN_FACTOR = 0.2
MAX_FACTOR = 10.0
# radau.f allows NS = 5 five Newton iterations more than NS = 3 (NIT + 5; 12 with its default NIT = 7)
NEWTON_MAXITER_5 = NEWTON_MAXITER + 5


def _method(
    c: np.ndarray,
    t: np.ndarray,
    ti: np.ndarray,
    e: np.ndarray,
    p: np.ndarray,
    mu_real: float,
    mu_complex: np.ndarray,
    newton_maxiter: int,
    mean_rate: bool,
) -> tuple:
    """The constants of an s-stage method as the core takes them (``_METHOD_TYPE``).

    ``(c, T, TI, TI_complex, E, P^T, mu_real, mu_complex, newton_maxiter, mean_rate)`` with ``TI_complex[k]
    = TI[2k+1] + i TI[2k+2]``, the rows of ``TI`` that give the unknown of complex pair ``k``, and
    ``mean_rate`` the choice of Newton contraction estimate (:func:`_solve_collocation`).
    """
    ti_complex = ti[1::2] + 1j * ti[2::2]
    arrays = (c, t, ti, ti_complex, e, p.T)
    c_, t_, ti_, tic_, e_, p_ = (np.ascontiguousarray(a) for a in arrays)
    mu_c = np.ascontiguousarray(mu_complex, dtype=np.complex128)
    return (c_, t_, ti_, tic_, e_, p_, float(mu_real), mu_c, int(newton_maxiter), bool(mean_rate))


_TABLEAU_5 = radau_iia(5)
_METHODS = {
    3: _method(C, T, TI, E, P, MU_REAL, np.array([MU_COMPLEX]), NEWTON_MAXITER, False),
    5: _method(
        _TABLEAU_5.c,
        _TABLEAU_5.t,
        _TABLEAU_5.ti,
        _TABLEAU_5.e,
        _TABLEAU_5.p,
        _TABLEAU_5.mu_real,
        _TABLEAU_5.mu_complex,
        NEWTON_MAXITER_5,
        True,
    ),
}

# --- finite-difference Jacobian constants (SciPy's common.py) ----------------------------------------
EPS = float(np.finfo(float).eps)
NUM_JAC_DIFF_REJECT = EPS**0.875
NUM_JAC_DIFF_SMALL = EPS**0.75
NUM_JAC_DIFF_BIG = EPS**0.25
NUM_JAC_MIN_FACTOR = 1e3 * EPS
NUM_JAC_FACTOR_INCREASE = 10.0
NUM_JAC_FACTOR_DECREASE = 0.1
SQRT_EPS = EPS**0.5

# --- status codes and counters -----------------------------------------------------------------------
STATUS_RUNNING = 1
STATUS_SUCCESS = 0
STATUS_TOO_SMALL_STEP = -1
STATUS_MAX_STEPS = -2
STATUS_NOT_FINITE = -3
_MESSAGES = {
    STATUS_SUCCESS: "The solver successfully reached the end of the integration interval.",
    STATUS_TOO_SMALL_STEP: "Required step size is less than spacing between numbers.",
    STATUS_MAX_STEPS: "Maximum number of steps reached.",
    STATUS_NOT_FINITE: "Non-finite state, derivative or error estimate.",
}
# indices into the int64 counter array filled by the core
K_NFEV, K_NJEV, K_NLU, K_NSTEPS, K_NREJ, K_STATUS, K_NOUT = 0, 1, 2, 3, 4, 5, 6
K_JAC_AGE = 7  # internal: accepted steps since the last Jacobian evaluation
K_HOLD = 8  # internal: accepted steps left during which the step may not grow (after a Newton failure)
K_NEWTON_HOLD = 9  # input: the ``newton_hold`` option, the value K_HOLD takes at a Newton failure
N_COUNTERS = 10

# --- numba signatures ---------------------------------------------------------------------------------
_f8 = types.float64
_vec = types.float64[::1]
_mat = types.float64[:, ::1]
FUN_SIGNATURE = types.void(_f8, _vec, _vec, _vec)
JAC_SIGNATURE = types.void(_f8, _vec, _vec, _mat)
_METHOD_TYPE = types.Tuple(
    (
        _vec,
        _mat,
        _mat,
        types.complex128[:, ::1],
        _vec,
        _mat,
        _f8,
        types.complex128[::1],
        types.int64,
        types.boolean,
    )
)
_CORE_SIGNATURE = types.float64(
    types.FunctionType(FUN_SIGNATURE),  # fun
    types.FunctionType(JAC_SIGNATURE),  # jac
    types.boolean,  # use_jac
    _f8,  # t0
    _f8,  # t_bound
    _vec,  # y0
    _vec,  # t_eval
    _f8,  # rtol
    _vec,  # atol
    _vec,  # params
    _f8,  # first_step (<= 0: automatic)
    _f8,  # max_step
    types.int64,  # max_steps
    _vec,  # fd_scale (empty: scipy's adaptive finite differences)
    types.int64,  # min_jac_age
    types.int64,  # m1 (second-order structure; 0: none)
    _METHOD_TYPE,  # method constants (_METHODS[stages])
    _mat,  # y_out
    types.int64[::1],  # counters
)


# numpy error model: x / 0 gives inf/nan (as in scipy) instead of raising ZeroDivisionError
_jit = njit(cache=True, error_model="numpy")
# small helpers of the step's inner loops, inlined by numba into their callers
_jit_inline = njit(cache=True, error_model="numpy", inline="always")


@dataclass(frozen=True)
class RadauResult:
    """Result of :func:`solve_radau`.

    ``t``/``y`` hold the ``t_eval`` points reached (all of them when ``status == 0``), ``y[k]`` being the
    state at ``t[k]`` from the dense output.  ``nsteps`` counts accepted steps.
    """

    t: np.ndarray
    y: np.ndarray
    status: int
    message: str
    nfev: int
    njev: int
    nlu: int
    nsteps: int
    nrejected: int

    @property
    def success(self) -> bool:
        return self.status == STATUS_SUCCESS


# =====================================================================================================
# dense linear algebra
# =====================================================================================================
@_jit
def _lu_factor(a, piv):
    """In-place LU factorisation with partial pivoting (LAPACK getrf convention, real or complex).

    A zero pivot is left in place (the later solve then yields inf/nan, as scipy's lu_solve would).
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


@_jit
def _lu_solve(lu, piv, b):
    """Solve ``A x = b`` in place from the factors of :func:`_lu_factor`."""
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


@_jit
def _factorize_one(jac_mat, m_over_h, lu, piv, coupling, scale):
    """Factor ``m/h I - J`` (``m`` = ``MU_REAL`` or ``MU_COMPLEX``), reduced by the ``m1`` leading rows.

    ``m1 = coupling.shape[1]``: when ``y[:m1]' = y[m1:2 m1]`` (first-order form of a second-order
    system) the first ``m1`` rows of ``J`` are ``[0 I 0]`` and the unknowns ``x[:m1]`` are eliminated
    (Hairer & Wanner's ``M1 = M2`` option of RADAU5): with ``c = h/m`` and ``J21 = J[m1:, :m1]``,
    ``lu`` factors the ``(n - m1)``-matrix ``m/h I - J[m1:, m1:] - c J21 E`` (``E`` picks the rates
    ``x[m1:2 m1]``), ``coupling = c J21`` and ``scale[0] = c``.  ``m1 = 0`` is the full matrix.
    """
    m1 = coupling.shape[1]
    nr = lu.shape[0]
    c = 1.0 / m_over_h
    scale[0] = c
    for i in range(nr):
        for j in range(nr):
            lu[i, j] = -jac_mat[m1 + i, m1 + j]
        for j in range(m1):
            coupling[i, j] = c * jac_mat[m1 + i, j]
            lu[i, j] -= coupling[i, j]
        lu[i, i] += m_over_h
    _lu_factor(lu, piv)


@_jit_inline
def _pair(it_c, k):
    """The factors ``(lu, piv, coupling, scale)`` of complex pair ``k`` from the stacked arrays ``it_c``."""
    return it_c[0][k], it_c[1][k], it_c[2][k], it_c[3][k]


@_jit
def _factorize(jac_mat, h, mu_real, mu_complex, it_r, it_c):
    """Factor the real ``mu_real/h I - J`` and the complex ``mu_complex[k]/h I - J`` iteration matrices.

    ``it_r`` is the tuple ``(lu, piv, coupling, scale)`` of :func:`_factorize_one`; ``it_c`` the same
    arrays stacked over the complex pairs (a leading axis of length ``(s - 1) / 2``).
    """
    _factorize_one(jac_mat, mu_real / h, it_r[0], it_r[1], it_r[2], it_r[3])
    for k in range(mu_complex.shape[0]):
        lu, piv, coupling, scale = _pair(it_c, k)
        _factorize_one(jac_mat, mu_complex[k] / h, lu, piv, coupling, scale)


@_jit
def _solve_iteration(it, b):
    """Solve ``(m/h I - J) x = b`` in place with the factors ``it`` of :func:`_factorize_one`."""
    lu, piv, coupling, scale = it
    m1 = coupling.shape[1]
    if m1 == 0:
        _lu_solve(lu, piv, b)
        return
    for i in range(lu.shape[0]):
        s = b[m1 + i]
        for j in range(m1):
            s += coupling[i, j] * b[j]
        b[m1 + i] = s
    _lu_solve(lu, piv, b[m1:])
    c = scale[0]
    for j in range(m1):
        b[j] = c * (b[j] + b[m1 + j])


# =====================================================================================================
# small helpers
# =====================================================================================================
@_jit
def _all_finite(x):
    s = 0.0
    for v in x.flat:
        s += v * 0.0  # nan for inf or nan entries, 0 otherwise
    return s == 0.0


@_jit
def _copy(src, dst):
    """``dst[:] = src`` for 1-D arrays (explicit loop: much cheaper to compile than slice assignment)."""
    for j in range(src.shape[0]):
        dst[j] = src[j]


@_jit
def _scaled_rms(x, scale):
    """RMS norm of ``x / scale`` (scipy's ``norm``)."""
    s = 0.0
    for j in range(x.shape[0]):
        v = x[j] / scale[j]
        s += v * v
    return np.sqrt(s / x.shape[0])


@_jit_inline
def _step_exponent(method):
    """``1 / (s + 1)``, the step-size exponent of the s-stage method (error estimate of order s)."""
    return 1.0 / (method[0].shape[0] + 1)


@_jit
def _predict_factor(h_abs, h_abs_old, error_norm, error_norm_old, use_old, expo):
    """Gustafsson's predictive step-size factor (scipy's ``predict_factor``); ``expo = 1 / (s + 1)``."""
    if not use_old or error_norm == 0.0:
        multiplier = 1.0
    else:
        multiplier = h_abs / h_abs_old * (error_norm_old / error_norm) ** expo
    if error_norm == 0.0:
        return np.inf
    return min(1.0, multiplier) * error_norm**-expo


@_jit
def _select_initial_step(fun, t0, y0, t_bound, max_step, f0, direction, rtol, atol, params, y1, f1, expo):
    """Empirical initial step (Hairer, Norsett & Wanner I, Sec. II.4) for error order s, expo = 1/(s+1)."""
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


# =====================================================================================================
# Jacobian
# =====================================================================================================
@_jit
def _argmax_abs_diff(a, b):
    imax = 0
    vmax = -1.0
    for i in range(a.shape[0]):
        v = abs(a[i] - b[i])
        if v > vmax:
            vmax = v
            imax = i
    return imax, vmax


@_jit
def _num_jac(fun, t, y, f, threshold, factor, params, jac_mat, ytmp, f_new, f_new2):
    """Forward-difference Jacobian with scipy's adaptive per-column step factor (``num_jac``).

    ``factor`` is updated in place for the next call.  Returns the number of ``fun`` evaluations.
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
        _copy(y, ytmp)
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
                _copy(f_new2, f_new)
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


@_jit
def _num_jac_fixed(fun, t, y, f, fd_scale, params, jac_mat, ytmp, f_new):
    """Forward differences with fixed increments ``h_j = sqrt(eps) max(|y_j|, fd_scale_j)``.

    ``fd_scale_j`` is the magnitude on which component ``j`` is "typical", so the increment is neither
    made tiny by a component that happens to be near zero nor adapted to the row with the largest
    change (the stiff one) at the expense of the others (see the module docstring).
    Returns the number of ``fun`` evaluations.
    """
    n = y.shape[0]
    _copy(y, ytmp)
    for j in range(n):
        hj = (y[j] + SQRT_EPS * max(fd_scale[j], abs(y[j]))) - y[j]
        ytmp[j] = y[j] + hj
        fun(t, ytmp, params, f_new)
        ytmp[j] = y[j]
        for i in range(n):
            jac_mat[i, j] = (f_new[i] - f[i]) / hj
    return n


@_jit
def _eval_jac(fun, jac, use_jac, t, y, f, params, atol, flags, vec, jac_mat, counters):
    """Evaluate the Jacobian analytically or by finite differences; update the counters."""
    counters[K_NJEV] += 1
    counters[K_JAC_AGE] = 0
    if use_jac:
        jac(t, y, params, jac_mat)
    elif flags[F_FD_FIXED]:
        fd_scale = vec[V_FDSCALE]
        counters[K_NFEV] += _num_jac_fixed(fun, t, y, f, fd_scale, params, jac_mat, vec[V_W1], vec[V_W2])
    else:
        counters[K_NFEV] += _num_jac(
            fun, t, y, f, atol, vec[V_JFAC], params, jac_mat, vec[V_W1], vec[V_W2], vec[V_W3]
        )


# =====================================================================================================
# one step
# =====================================================================================================
@_jit_inline
def _collocation_polynomial(x, sol_y_old, q, out):
    """``out = y_old + sum_k Q[k] x^(k+1)``, the collocation polynomial of the last step at ``x``.

    Powers outside, components inside: the inner loops are vectorised (a loop over the powers per
    component is a serial chain of multiplications, and made the 3-stage steps ~6% slower).
    """
    n = sol_y_old.shape[0]
    for j in range(n):
        out[j] = sol_y_old[j]
    xp = x
    for k in range(q.shape[0]):
        for j in range(n):
            out[j] += q[k, j] * xp
        xp *= x


@_jit
def _starting_guess(z0, t, h, y, sol_t_old, sol_h, sol_y_old, q, has_sol, c):
    """Newton starting guess ``Z0 = sol(t + h c) - y`` from the previous dense output (zero at start)."""
    n = y.shape[0]
    s = c.shape[0]
    if not has_sol:
        for i in range(s):
            for j in range(n):
                z0[i, j] = 0.0
        return
    for i in range(s):
        x = (t + h * c[i] - sol_t_old) / sol_h
        _collocation_polynomial(x, sol_y_old, q, z0[i])
        for j in range(n):
            z0[i, j] -= y[j]


@_jit
def _newton_increment(f_st, w, h, ti, ti_complex, mu_real, mu_complex, it_r, it_c, dw, f_real, f_complex):
    """Solve the transformed linear systems for the Newton increment ``dW`` (s, n).

    Row 0 of ``W`` goes with the real eigenvalue, rows ``2k+1`` and ``2k+2`` are the real and imaginary
    parts of the unknown of complex pair ``k``.
    """
    n = w.shape[1]
    s = w.shape[0]
    m_real = mu_real / h
    # sums over the stages in the outer loop: contiguous (vectorised) inner loops over the n components
    for j in range(n):
        f_real[j] = 0.0
    for i in range(s):
        for j in range(n):
            f_real[j] += ti[0, i] * f_st[i, j]
    for j in range(n):
        f_real[j] -= m_real * w[0, j]
    _solve_iteration(it_r, f_real)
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
        _solve_iteration(_pair(it_c, k), f_complex)
        for j in range(n):
            dw[2 * k + 1, j] = f_complex[j].real
            dw[2 * k + 2, j] = f_complex[j].imag


@_jit_inline
def _transform(mat, x, out):
    """``out = mat @ x`` for ``mat`` (s, s) and ``x``, ``out`` (s, n)."""
    s = x.shape[0]
    n = x.shape[1]
    for i in range(s):
        for j in range(n):
            out[i, j] = 0.0
        for k in range(s):
            for j in range(n):
                out[i, j] += mat[i, k] * x[k, j]


@_jit
def _solve_collocation(
    fun,
    t,
    y,
    h,
    z0,
    scale,
    tol,
    method,
    it_r,
    it_c,
    params,
    z,
    w,
    f_st,
    dw,
    ytmp,
    f_real,
    f_complex,
    counters,
):
    """Simplified Newton iteration for the collocation system (scipy's ``solve_collocation_system``).

    The contraction ``rate`` is the ratio of the last two increment norms (scipy), or with ``mean_rate``
    from the third iteration on the geometric mean of the last two ratios (RADAU's ``THETA``).  On return
    ``z`` (s, n) holds the stage increments ``Y_i - y``.  Returns (converged, n_iter, rate); ``rate`` is
    nan when fewer than two iterations were made.
    """
    c, t_mat, ti, ti_complex, _, _, mu_real, mu_complex, maxiter, mean_rate = method
    n = y.shape[0]
    s = c.shape[0]
    _transform(ti, z0, w)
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
        counters[K_NFEV] += s
        if not _all_finite(f_st):
            break
        _newton_increment(f_st, w, h, ti, ti_complex, mu_real, mu_complex, it_r, it_c, dw, f_real, f_complex)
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
        _transform(t_mat, w, z)
        if dw_norm == 0 or (has_old and rate / (1 - rate) * dw_norm < tol):
            converged = True
            break
        dw_norm_old = dw_norm
        has_old = True
    return converged, k + 1, rate


@_jit
def _error_weights(z, h, e, ze):
    """``ZE = Z^T e / h``, the combination of stage increments in the embedded error estimate."""
    n = z.shape[1]
    for j in range(n):
        ze[j] = 0.0
    for i in range(z.shape[0]):
        for j in range(n):
            ze[j] += z[i, j] * e[i]
    for j in range(n):
        ze[j] /= h


@_jit
def _error_norm(it_r, f, ze, y, y_new, rtol, atol, err, scale):
    """Embedded error ``err = (mu_real/h I - J)^-1 (f + ZE)``; returns its scaled RMS norm."""
    for j in range(y.shape[0]):
        err[j] = f[j] + ze[j]
        scale[j] = atol[j] + max(abs(y[j]), abs(y_new[j])) * rtol
    _solve_iteration(it_r, err)
    return _scaled_rms(err, scale)


@_jit
def _stiff_error_norm(fun, t, y, ze, it_r, params, err, scale, ftmp, counters):
    """Improved estimate after a rejection: ``err = (mu_real/h I - J)^-1 (f(t, y + err) + ZE)``."""
    for j in range(y.shape[0]):
        err[j] = y[j] + err[j]
    fun(t, err, params, ftmp)
    counters[K_NFEV] += 1
    for j in range(y.shape[0]):
        err[j] = ftmp[j] + ze[j]
    _solve_iteration(it_r, err)
    return _scaled_rms(err, scale)


@_jit
def _write_dense(t_eval, direction, t_new, sol_t_old, sol_h, sol_y_old, q, y_out, counters):
    """Evaluate the collocation polynomial at the ``t_eval`` points up to ``t_new`` (index in counters)."""
    i_eval = counters[K_NOUT]
    m = t_eval.shape[0]
    while i_eval < m and direction * (t_eval[i_eval] - t_new) <= 0:
        x = (t_eval[i_eval] - sol_t_old) / sol_h
        _collocation_polynomial(x, sol_y_old, q, y_out[i_eval])
        i_eval += 1
    counters[K_NOUT] = i_eval


# =====================================================================================================
# the integration loop
# =====================================================================================================
# Work arrays are stacked to keep the argument lists short: rows of ``vec`` (N_VEC, n) ...
V_Y, V_F, V_YNEW, V_FNEW, V_W1, V_W2, V_W3, V_SCALE, V_FREAL, V_JFAC, V_SOLY, V_FDSCALE = range(12)
N_VEC = 12
# ... and of ``stage`` (N_STAGE, 3, n): Newton guess Z0, stage increments Z, transformed W, stage
# derivatives F and the Newton increment dW.
S_Z0, S_Z, S_W, S_F, S_DW = range(5)
N_STAGE = 5
# Solver flags kept in a boolean array (mutated in place): Jacobian evaluated at the current step start,
# LU factors valid for the current step size; and one fixed option: finite differences with fixed
# increments (``fd_scale`` given).
F_CURRENT_JAC, F_LU_VALID, F_FD_FIXED = range(3)
N_FLAGS = 3


@_jit
def _newton_with_jac_update(
    fun,
    jac,
    use_jac,
    t,
    h,
    params,
    rtol,
    atol,
    newton_tol,
    method,
    flags,
    vec,
    stage,
    fc,
    jac_mat,
    it_r,
    it_c,
    counters,
):
    """Newton solve of one step; on failure with an outdated Jacobian, re-evaluate it and retry once.

    Returns (converged, n_iter, rate).
    """
    y = vec[V_Y]
    scale = vec[V_SCALE]
    for j in range(y.shape[0]):
        scale[j] = atol[j] + abs(y[j]) * rtol
    converged = False
    n_iter = 0
    rate = np.nan
    while not converged:
        if not flags[F_LU_VALID]:
            mu_real, mu_complex = method[6], method[7]
            _factorize(jac_mat, h, mu_real, mu_complex, it_r, it_c)
            counters[K_NLU] += 1 + mu_complex.shape[0]
            flags[F_LU_VALID] = True
        converged, n_iter, rate = _solve_collocation(
            fun,
            t,
            y,
            h,
            stage[S_Z0],
            scale,
            newton_tol,
            method,
            it_r,
            it_c,
            params,
            stage[S_Z],
            stage[S_W],
            stage[S_F],
            stage[S_DW],
            vec[V_W1],
            vec[V_FREAL],
            fc,
            counters,
        )
        if not converged:
            if flags[F_CURRENT_JAC]:
                break
            _eval_jac(
                fun,
                jac,
                use_jac,
                t,
                y,
                vec[V_F],
                params,
                atol,
                flags,
                vec,
                jac_mat,
                counters,
            )
            flags[F_CURRENT_JAC] = True
            flags[F_LU_VALID] = False
    return converged, n_iter, rate


@_jit
def _attempt_step(
    fun,
    jac,
    use_jac,
    t,
    t_bound,
    direction,
    h_abs,
    h_abs_old,
    error_norm_old,
    has_old,
    max_step,
    flags,
    has_sol,
    sol_t_old,
    sol_h,
    rtol,
    atol,
    params,
    newton_tol,
    method,
    vec,
    stage,
    fc,
    q,
    jac_mat,
    it_r,
    it_c,
    counters,
):
    """Try steps from ``t`` until one passes the error test (the first part of scipy's ``_step_impl``).

    On success ``vec[V_YNEW]`` and ``stage[S_Z]`` hold the new state and stage increments.  Returns
    (status, t_new, h_abs_used, n_iter, rate, error_norm, safety, use_old).
    """
    c, _, _, _, e, _, _, _, maxiter, _ = method
    s = c.shape[0]
    expo = _step_exponent(method)
    y = vec[V_Y]
    y_new = vec[V_YNEW]
    z = stage[S_Z]
    min_step = 10 * abs(np.nextafter(t, direction * np.inf) - t)
    use_old = has_old
    h_try = h_abs
    if h_try > max_step:
        h_try = max_step
        use_old = False
    elif h_try < min_step:
        h_try = min_step
        use_old = False
    rejected = False
    t_new = t
    n_iter = 0
    rate = np.nan
    error_norm = np.nan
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
        _starting_guess(stage[S_Z0], t, h, y, sol_t_old, sol_h, vec[V_SOLY], q, has_sol, c)
        converged, n_iter, rate = _newton_with_jac_update(
            fun,
            jac,
            use_jac,
            t,
            h,
            params,
            rtol,
            atol,
            newton_tol,
            method,
            flags,
            vec,
            stage,
            fc,
            jac_mat,
            it_r,
            it_c,
            counters,
        )
        if not converged:
            h_try *= 0.5
            flags[F_LU_VALID] = False
            counters[K_NREJ] += 1
            counters[K_HOLD] = counters[K_NEWTON_HOLD]
            continue
        for j in range(y.shape[0]):
            y_new[j] = y[j] + z[s - 1, j]
        ze, err, scale = vec[V_W1], vec[V_W2], vec[V_SCALE]
        _error_weights(z, h, e, ze)
        error_norm = _error_norm(it_r, vec[V_F], ze, y, y_new, rtol, atol, err, scale)
        if rejected and error_norm > 1:
            error_norm = _stiff_error_norm(fun, t, y, ze, it_r, params, err, scale, vec[V_W3], counters)
        safety = 0.9 * (2 * maxiter + 1) / (2 * maxiter + n_iter)
        if np.isnan(error_norm):
            status = STATUS_NOT_FINITE
            break
        if error_norm <= 1:
            break
        factor = _predict_factor(h_try, h_abs_old, error_norm, error_norm_old, use_old, expo)
        h_try *= max(MIN_FACTOR, safety * factor)
        flags[F_LU_VALID] = False
        rejected = True
        counters[K_NREJ] += 1
    return status, t_new, h_try, n_iter, rate, error_norm, safety, use_old


@_jit
def _finish_step(
    fun,
    jac,
    use_jac,
    t_new,
    h_try,
    h_abs_old,
    n_iter,
    rate,
    error_norm,
    error_norm_old,
    use_old,
    safety,
    flags,
    params,
    atol,
    method,
    vec,
    stage,
    q,
    jac_mat,
    min_jac_age,
    counters,
):
    """After acceptance: next step factor, Jacobian update, dense-output coefficients, state update.

    Slow convergence (``n_iter > 2 and rate > 1e-3``) asks for a new Jacobian only once it is more than
    ``min_jac_age`` accepted steps old (scipy: 0).  Returns (status, factor).
    """
    counters[K_JAC_AGE] += 1
    recompute_jac = n_iter > 2 and rate > 1e-3 and counters[K_JAC_AGE] > min_jac_age
    pt = method[5]
    factor = _predict_factor(h_try, h_abs_old, error_norm, error_norm_old, use_old, _step_exponent(method))
    factor = min(MAX_FACTOR, safety * factor)
    if counters[K_HOLD] > 0:  # the step that made Newton fail is not approached again at once
        factor = min(factor, 1.0)
        counters[K_HOLD] -= 1
    if not recompute_jac and factor < 1.2:
        factor = 1.0
    else:
        flags[F_LU_VALID] = False
    y_new = vec[V_YNEW]
    f_new = vec[V_FNEW]
    fun(t_new, y_new, params, f_new)
    counters[K_NFEV] += 1
    if not (_all_finite(y_new) and _all_finite(f_new)):
        return STATUS_NOT_FINITE, factor
    flags[F_CURRENT_JAC] = recompute_jac
    if recompute_jac:
        _eval_jac(
            fun,
            jac,
            use_jac,
            t_new,
            y_new,
            f_new,
            params,
            atol,
            flags,
            vec,
            jac_mat,
            counters,
        )
    _transform(pt, stage[S_Z], q)  # Q = P^T Z (s, n): the collocation polynomial y_old + sum_k Q[k] x^(k+1)
    _copy(vec[V_Y], vec[V_SOLY])
    _copy(y_new, vec[V_Y])
    _copy(f_new, vec[V_F])
    counters[K_NSTEPS] += 1
    return STATUS_RUNNING, factor


@_jit
def _radau_core(
    fun,
    jac,
    use_jac,
    t0,
    t_bound,
    y0,
    t_eval,
    rtol,
    atol,
    params,
    first_step,
    max_step,
    max_steps,
    fd_scale,
    min_jac_age,
    m1,
    method,
    y_out,
    counters,
):
    """Integrate from ``t0`` to ``t_bound`` (``!= t0``); fill ``y_out`` at ``t_eval`` and ``counters``.

    ``fd_scale``: empty for scipy's adaptive finite differences, else shape (n,) (fixed increments);
    ``m1``: number of leading components with ``y[:m1]' = y[m1:2 m1]`` (0: none); ``method``: the
    constants of the s-stage method (``_METHODS``).  Returns the last time reached.
    """
    n = y0.shape[0]
    nr = n - m1
    s = method[0].shape[0]
    n_pairs = method[7].shape[0]
    expo = _step_exponent(method)
    direction = 1.0 if t_bound > t0 else -1.0
    vec = np.empty((N_VEC, n))
    stage = np.empty((N_STAGE, s, n))
    fc = np.empty(n, dtype=np.complex128)
    jac_mat = np.empty((n, n))
    it_r = (np.empty((nr, nr)), np.empty(nr, dtype=np.int64), np.empty((nr, m1)), np.empty(1))
    it_c = (
        np.empty((n_pairs, nr, nr), dtype=np.complex128),
        np.empty((n_pairs, nr), dtype=np.int64),
        np.empty((n_pairs, nr, m1), dtype=np.complex128),
        np.empty((n_pairs, 1), dtype=np.complex128),
    )
    q = np.zeros((s, n))
    y = vec[V_Y]
    f = vec[V_F]
    _copy(y0, y)
    flags = np.zeros(N_FLAGS, dtype=np.bool_)
    flags[F_FD_FIXED] = fd_scale.shape[0] == n
    for j in range(n):
        vec[V_JFAC, j] = np.sqrt(EPS)
        vec[V_FDSCALE, j] = fd_scale[j] if flags[F_FD_FIXED] else 0.0
    t = t0
    fun(t, y, params, f)
    counters[K_NFEV] += 1
    if not (_all_finite(y) and _all_finite(f)):
        counters[K_STATUS] = STATUS_NOT_FINITE
        return t
    if first_step > 0:
        h_abs = first_step
    else:
        h_abs = _select_initial_step(
            fun, t, y, t_bound, max_step, f, direction, rtol, atol, params, vec[V_W1], vec[V_W2], expo
        )
        counters[K_NFEV] += 1
    # Hairer's FNEWT = max(10 uround / rtol, min(0.03, rtol^((s - 1) / (s + 1)))) (scipy: rtol^0.5, s = 3)
    newton_tol = max(10 * EPS / rtol, min(0.03, rtol ** ((s - 1) / (s + 1))))
    _eval_jac(
        fun,
        jac,
        use_jac,
        t,
        y,
        f,
        params,
        atol,
        flags,
        vec,
        jac_mat,
        counters,
    )
    flags[F_CURRENT_JAC] = True
    h_abs_old = 0.0
    error_norm_old = 0.0
    has_old = False
    has_sol = False
    sol_t_old = t0
    sol_h = 1.0
    status = STATUS_RUNNING
    while status == STATUS_RUNNING:
        if counters[K_NSTEPS] >= max_steps:
            status = STATUS_MAX_STEPS
            break
        status, t_new, h_try, n_iter, rate, error_norm, safety, use_old = _attempt_step(
            fun,
            jac,
            use_jac,
            t,
            t_bound,
            direction,
            h_abs,
            h_abs_old,
            error_norm_old,
            has_old,
            max_step,
            flags,
            has_sol,
            sol_t_old,
            sol_h,
            rtol,
            atol,
            params,
            newton_tol,
            method,
            vec,
            stage,
            fc,
            q,
            jac_mat,
            it_r,
            it_c,
            counters,
        )
        if status != STATUS_RUNNING:
            break
        status, factor = _finish_step(
            fun,
            jac,
            use_jac,
            t_new,
            h_try,
            h_abs_old,
            n_iter,
            rate,
            error_norm,
            error_norm_old,
            use_old,
            safety,
            flags,
            params,
            atol,
            method,
            vec,
            stage,
            q,
            jac_mat,
            min_jac_age,
            counters,
        )
        if status != STATUS_RUNNING:
            break
        h_abs_old = h_abs
        error_norm_old = error_norm
        has_old = True
        h_abs = h_try * factor
        sol_t_old = t
        sol_h = t_new - t
        has_sol = True
        t = t_new
        _write_dense(t_eval, direction, t, sol_t_old, sol_h, vec[V_SOLY], q, y_out, counters)
        if direction * (t - t_bound) >= 0:
            status = STATUS_SUCCESS
    counters[K_STATUS] = status
    return t


@njit(JAC_SIGNATURE, cache=True, error_model="numpy")
def _no_jac(t, y, params, out):
    """Placeholder passed as ``jac`` when the Jacobian is computed by finite differences."""
    out[:, :] = 0.0


# =====================================================================================================
# Python front end
# =====================================================================================================
def _check_callback(func: object, name: str) -> None:
    if numba.config.DISABLE_JIT:  # type: ignore[attr-defined]  # debugging in plain Python: any callable of the same signature
        if not callable(func):
            raise TypeError(f"`{name}` must be callable")
        return
    if not isinstance(func, Dispatcher):
        raise TypeError(f"`{name}` must be a numba @njit function, got {type(func).__name__}")


def _as_tolerances(rtol: float, atol: float | np.ndarray, n: int) -> tuple[float, np.ndarray]:
    """Validate the tolerances as scipy does (rtol raised to 100 eps, atol broadcast to shape (n,))."""
    rtol = max(float(rtol), 100 * EPS)
    atol_arr = np.ascontiguousarray(np.broadcast_to(np.asarray(atol, dtype=float), (n,)), dtype=float)
    if np.any(atol_arr < 0):
        raise ValueError("`atol` must be non-negative")
    return rtol, atol_arr.copy()


def _as_t_eval(t_eval: np.ndarray, t0: float, t_bound: float) -> np.ndarray:
    t_eval = np.ascontiguousarray(np.asarray(t_eval, dtype=float).ravel())
    lo, hi = min(t0, t_bound), max(t0, t_bound)
    if np.any(t_eval < lo) or np.any(t_eval > hi):
        raise ValueError("Values in `t_eval` are not within `t_span`.")
    d = np.diff(t_eval)
    if (t_bound >= t0 and np.any(d <= 0)) or (t_bound < t0 and np.any(d >= 0)):
        raise ValueError("Values in `t_eval` are not properly sorted.")
    return t_eval


def _as_fd_scale(fd_scale: float | np.ndarray | None, n: int) -> np.ndarray:
    """``fd_scale`` as the core wants it: empty (scipy's adaptive increments) or positive, shape (n,)."""
    if fd_scale is None:
        return np.zeros(0)
    arr = np.ascontiguousarray(np.broadcast_to(np.asarray(fd_scale, dtype=float), (n,)), dtype=float)
    if not np.all(np.isfinite(arr) & (arr > 0)):
        raise ValueError("`fd_scale` must be positive and finite.")
    return arr.copy()


def _check_second_order(fun: Dispatcher, t0: float, y0: np.ndarray, params: np.ndarray, m: int) -> None:
    """Reject ``second_order = m`` unless ``0 <= 2 m <= n`` and ``fun`` gives ``y[:m]' = y[m:2m]`` at t0."""
    if not (isinstance(m, int | np.integer) and 0 <= 2 * m <= y0.shape[0]):
        raise ValueError("`second_order` must be an integer with 0 <= 2 * second_order <= len(y0).")
    if m == 0:
        return
    f0 = np.empty_like(y0)
    fun(t0, y0, params, f0)
    if not np.array_equal(f0[:m], y0[m : 2 * m]):
        raise ValueError(f"`second_order = {m}`: fun(t0, y0)[:{m}] is not y0[{m}:{2 * m}].")


def _ensure_core_compiled() -> None:
    """Compile (or load from cache) the single core specialisation and forbid any other."""
    if not isinstance(_radau_core, Dispatcher):  # NUMBA_DISABLE_JIT=1: plain Python (debugging)
        return
    if not _radau_core.signatures:
        _radau_core.compile(_CORE_SIGNATURE.args)
    _radau_core.disable_compile()


def _segments(
    t0: float, t_bound: float, max_step: float, windows: Sequence[tuple[float, float, float]]
) -> list[tuple[float, float, float]]:
    """[(a, b, max step)] covering [t0, t_bound] in order: ``max_step`` outside the windows, the
    smallest of ``max_step`` and the windows' ``h`` inside (overlapping windows merge)."""
    edges = {t0, t_bound}
    for w in windows:
        if len(w) != 3:
            raise ValueError("`max_step_windows`: expected (t_a, t_b, h) triples.")
        a, b, h = (float(v) for v in w)
        if not (np.isfinite(a) and np.isfinite(b) and a < b and h > 0):
            raise ValueError(f"`max_step_windows`: ({a!r}, {b!r}, {h!r}) needs t_a < t_b and h > 0.")
        if windows and not t_bound > t0:
            raise ValueError("`max_step_windows` needs t_span[1] > t_span[0].")
        edges |= {min(max(a, t0), t_bound), min(max(b, t0), t_bound)}
    cuts = sorted(edges)
    out: list[tuple[float, float, float]] = []
    for a, b in pairwise(cuts):
        h = max_step
        for w in windows:
            if float(w[0]) <= a and b <= float(w[1]):
                h = min(h, float(w[2]))
        if out and out[-1][2] == h:
            out[-1] = (out[-1][0], b, h)
        else:
            out.append((a, b, h))
    return out or [(t0, t_bound, max_step)]


def _run_segments(run, segments, y0, t_ev, first_h, max_steps):  # type: ignore[no-untyped-def]
    """The core over each segment in turn from the state reached, sampled at the t_eval points of the
    segment (a segment's end is sampled too, for the next one's start); counters summed."""
    n = y0.shape[0]
    y_out = np.full((t_ev.shape[0], n), np.nan)
    total = np.zeros(N_COUNTERS, dtype=np.int64)
    y_a = y0
    t_last = segments[0][0]
    lo = 0
    for k, (a, b, h_max) in enumerate(segments):
        last = k == len(segments) - 1
        hi = t_ev.shape[0] if last else int(np.searchsorted(t_ev, b, side="right"))
        t_seg = t_ev[lo:hi]
        extra = not last and (t_seg.shape[0] == 0 or t_seg[-1] != b)
        if extra:
            t_seg = np.append(t_seg, b)
        t_seg = np.ascontiguousarray(t_seg)
        steps = max_steps - int(total[K_NSTEPS])
        t_last, y_seg, c = run(a, b, y_a, h_max, t_seg, first_h if k == 0 else 0.0, steps)
        got = int(c[K_NOUT]) - (1 if extra and c[K_NOUT] == t_seg.shape[0] else 0)
        y_out[lo : lo + got] = y_seg[:got]
        for i in (K_NFEV, K_NJEV, K_NLU, K_NSTEPS, K_NREJ):
            total[i] += c[i]
        total[K_NOUT] += got
        total[K_STATUS] = c[K_STATUS]
        if c[K_STATUS] != STATUS_SUCCESS:
            break
        y_a = np.ascontiguousarray(y_seg[-1])
        lo = hi
    return t_last, y_out, total


def solve_radau(
    fun: Dispatcher,
    t_span: tuple[float, float],
    y0: np.ndarray,
    t_eval: np.ndarray,
    *,
    rtol: float = 1e-8,
    atol: float | np.ndarray = 1e-10,
    params: np.ndarray | None = None,
    jac: Dispatcher | None = None,
    first_step: float | None = None,
    max_step: float = np.inf,
    max_steps: int = 50_000_000,
    fd_scale: float | np.ndarray | None = None,
    min_jac_age: int = 0,
    second_order: int = 0,
    stages: int = 3,
    newton_hold: int = 0,
    max_step_windows: Sequence[tuple[float, float, float]] = (),
) -> RadauResult:
    """Integrate ``y' = fun(t, y)`` over ``t_span`` with the Radau IIA method; sample at ``t_eval``.

    ``fun(t, y, params, out)`` and ``jac(t, y, params, out2d)`` are numba ``@njit`` functions (see the
    module docstring); ``jac=None`` uses scipy's finite-difference Jacobian.  ``atol`` is a scalar or an
    array of shape (n,).  ``max_steps`` bounds the number of accepted steps (status -2 when reached).

    Options beyond scipy (the defaults reproduce scipy's algorithm):

    * ``fd_scale`` (scalar or (n,), > 0): finite-difference Jacobian with the fixed increments
      ``sqrt(eps) max(|y_j|, fd_scale_j)`` instead of scipy's adaptive ones; ``atol / rtol`` is a
      natural choice (the magnitude below which the error test treats a component as zero);
    * ``min_jac_age``: slow Newton convergence re-evaluates the Jacobian only once it is more than this
      many accepted steps old (a Newton failure still re-evaluates it at once);
    * ``second_order = m``: the first ``m`` equations are ``y[:m]' = y[m:2m]`` exactly (a second-order
      system in first-order form); the Newton systems are then reduced from n to n - m unknowns.
      Checked at ``t0``;
    * ``stages``: 3 (order 5, scipy's method) or 5 (order 9, stage order 5; RADAU's ``NS = 5``);
    * ``newton_hold``: after a Newton failure (which halves the step), the step may not grow for this
      many accepted steps (RADAU5 holds it for one step after any rejection).  Without it the controller,
      which sees only the error estimate, grows the step straight back to where Newton fails: HS2 of
      the crane with 5 stages failed at one attempt in three;
    * ``max_step_windows``: ``(t_a, t_b, h)`` triples, the step at most ``h`` within ``[t_a, t_b]`` (and
      ``max_step`` elsewhere): a fast growing mode is followed there, and the step is free again after
      it (hybridlab.analysis.instability finds such windows).  The integration restarts at every window
      edge (a new initial step and Jacobian) from the state reached; forward integration only.  Empty
      (the default): one integration over ``t_span``, step for step the solve without the option.
    """
    _check_callback(fun, "fun")
    if jac is not None:
        _check_callback(jac, "jac")
    t0, t_bound = float(t_span[0]), float(t_span[1])
    y0_arr = np.array(y0, dtype=float).ravel()
    n = y0_arr.shape[0]
    if n == 0:
        raise ValueError("`y0` must not be empty")
    rtol_v, atol_arr = _as_tolerances(rtol, atol, n)
    t_ev = _as_t_eval(t_eval, t0, t_bound)
    if not max_step > 0:
        raise ValueError("`max_step` must be positive.")
    if first_step is not None and not 0 < first_step <= abs(t_bound - t0):
        raise ValueError("`first_step` must be positive and not exceed the interval.")
    par = np.zeros(0) if params is None else np.ascontiguousarray(params, dtype=float).ravel()
    fd_arr = _as_fd_scale(fd_scale, n)
    for name, value in (("min_jac_age", min_jac_age), ("newton_hold", newton_hold)):
        if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 0:
            raise ValueError(f"`{name}` = {value!r}: expected a non-negative integer.")
    _check_second_order(fun, t0, y0_arr, par, second_order)
    if isinstance(stages, bool) or not isinstance(stages, int | np.integer) or stages not in _METHODS:
        raise ValueError(f"`stages` = {stages!r}: expected 3 or 5.")
    if t0 == t_bound:  # nothing to integrate: every t_eval point equals t0
        return RadauResult(
            t=t_ev.copy(),
            y=np.tile(y0_arr, (t_ev.shape[0], 1)),
            status=STATUS_SUCCESS,
            message=_MESSAGES[STATUS_SUCCESS],
            nfev=0,
            njev=0,
            nlu=0,
            nsteps=0,
            nrejected=0,
        )
    segments = _segments(t0, t_bound, float(max_step), max_step_windows)
    _ensure_core_compiled()

    def run(
        a: float, b: float, y_a: np.ndarray, h_max: float, t_seg: np.ndarray, first: float, steps: int
    ) -> tuple:
        """One integration by the core over [a, b] sampled at t_seg; (t_last, y_out, counters)."""
        y_seg = np.full((t_seg.shape[0], n), np.nan)
        c = np.zeros(N_COUNTERS, dtype=np.int64)
        n_at_a = int(np.count_nonzero(t_seg == a))  # leading points (t_eval is sorted)
        y_seg[:n_at_a] = y_a
        c[K_NOUT] = n_at_a
        c[K_NEWTON_HOLD] = newton_hold
        t_end = _radau_core(
            fun,
            _no_jac if jac is None else jac,
            jac is not None,
            a,
            b,
            y_a,
            t_seg,
            rtol_v,
            atol_arr,
            par,
            first,
            h_max,
            steps,
            fd_arr,
            int(min_jac_age),
            int(second_order),
            _METHODS[int(stages)],
            y_seg,
            c,
        )
        return t_end, y_seg, c

    first_h = 0.0 if first_step is None else float(first_step)
    if len(segments) == 1:
        t_last, y_out, counters = run(t0, t_bound, y0_arr, float(max_step), t_ev, first_h, int(max_steps))
    else:
        t_last, y_out, counters = _run_segments(run, segments, y0_arr, t_ev, first_h, int(max_steps))
    status = int(counters[K_STATUS])
    message = _MESSAGES[status]
    if status != STATUS_SUCCESS:
        message = f"{message} (stopped at t = {t_last!r})"
    n_out = int(counters[K_NOUT])
    if n_out < t_ev.shape[0]:
        t_ev, y_out = t_ev[:n_out].copy(), y_out[:n_out].copy()
    return RadauResult(
        t=t_ev,
        y=y_out,
        status=status,
        message=message,
        nfev=int(counters[K_NFEV]),
        njev=int(counters[K_NJEV]),
        nlu=int(counters[K_NLU]),
        nsteps=int(counters[K_NSTEPS]),
        nrejected=int(counters[K_NREJ]),
    )
