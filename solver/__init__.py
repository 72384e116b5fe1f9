"""Adaptive Radau IIA integrator (implicit Runge-Kutta: 3 stages, order 5, or 5 stages, order 9) in numba.

The default method is the three-stage Radau IIA collocation scheme of order 5 (stage order 3, L-stable)
in the implementation of Hairer & Wanner, *Solving Ordinary Differential Equations II: Stiff and
Differential-Algebraic Problems*, Sec. IV.8 (code RADAU5), ported line by line from SciPy's
``scipy/integrate/_ivp/radau.py`` (SciPy 1.17), with the same constants (:mod:`.tableau`):

* simplified Newton iteration on the collocation system, transformed with the eigen-decomposition of
  the Butcher matrix into one real system ``(MU_REAL/h I - J)`` and one complex system
  ``(MU_COMPLEX/h I - J)`` (:mod:`.collocation`, :mod:`.iteration`, :mod:`.lu`); at most 6 iterations,
  stopped early when the predicted contraction fails;
* the LU factors are kept from step to step while the step size is unchanged (``factor < 1.2``) and the
  Jacobian is only re-evaluated after slow Newton convergence (``n_iter > 2 and rate > 1e-3``) or a
  convergence failure with an outdated Jacobian (:mod:`.core`);
* the embedded error estimate ``(MU_REAL/h I - J)^-1 (f + Z E / h)`` with the extra solve
  ``(MU_REAL/h I - J)^-1 (f(t, y + err) + Z E / h)`` after a rejected step (stiff error filter,
  :mod:`.error_estimate`);
* the predictive (Gustafsson) step-size controller with safety factor ``0.9 (2 N + 1) / (2 N + n_iter)``
  and factor limits 0.2 and 10, and the initial step of ``select_initial_step`` (:mod:`.step_size`);
* the finite-difference Jacobian of ``num_jac`` (:mod:`.jacobian`);
* dense output by the collocation polynomial, both for the Newton starting guess of the next step and
  for the output at ``t_eval`` (:mod:`.dense_output`).

The whole integration loop runs in nopython code, so a step costs only its arithmetic, not the Python
overhead of ``solve_ivp(method="Radau")``.  The compiled functions share one workspace
(:mod:`.workspace`: the options, the method's constants, the preallocated arrays and the counters in a
numba StructRef), built once per solve by :func:`solve_radau` (:mod:`.api`).  Memory is
O(n^2 + len(t_eval) n): the solution is only stored at ``t_eval``, evaluated from the collocation
polynomial of the step covering it.

The five-stage method (``stages=5``: order 9, stage order 5, L-stable; RADAU's ``NS = 5``, Hairer &
Wanner II, Sec. IV.8, and Hairer & Wanner, J. Comput. Appl. Math. 111 (1999) 93-111) runs through the
same loop with the constants of ``tableau.radau_iia(5)``.  Per Newton iteration it evaluates ``fun`` at
the 5 nodes and solves one real ``(mu_real/h I - J)`` and two complex ``((alpha_k - i beta_k)/h I - J)``
systems (3 LU factorisations counted in ``nlu``; ``second_order`` reduces all three).  As in RADAU for
``NS = 5``: the embedded error estimate of order 5 with Hairer's ``DD1..DD5`` as ``E`` (and the same
stiff filter after a rejection), step-size exponent ``1/6`` in the controller and the initial step,
Newton tolerance ``max(10 eps / rtol, min(0.03, rtol^(2/3)))`` (``FNEWT``, exponent
``(s - 1) / (s + 1)``), 11 Newton iterations (``NIT + 5``), and, from the third iteration on, the
contraction estimated by the geometric mean of the last two increment ratios (RADAU's ``THETA``;
scipy's 3-stage code takes the last ratio alone; on the crane the 5-stage contraction alternates between
fast and slow iterations, which the mean smooths).  The Newton guess is the extrapolated degree-5
collocation polynomial.  Unlike RADAU, ``rtol`` is not transformed (RADAU holds the estimate to
``0.1 rtol^((s+1)/(2s))``): the order-5 estimate is held to ``rtol`` itself, as scipy holds the order-3
estimate of the 3-stage method, so at the same ``rtol`` the 5-stage solution is much more accurate;
compare the methods at equal accuracy (``benchmarks/bench_radau_stages.py``).

Callbacks (both must be numba ``@njit`` functions; they write into the last argument, no allocation;
:mod:`.callbacks`)::

    fun(t: float, y: float64[::1], params: float64[::1], out: float64[::1]) -> None     # out = dy/dt
    jac(t: float, y: float64[::1], params: float64[::1], out: float64[:, ::1]) -> None  # out = df/dy

``out[i, j] = d f_i / d y_j`` for ``jac``.  ``params`` is passed through unchanged.  An exception raised
in a callback propagates out of :func:`solve_radau`; numba's default error model raises
``ZeroDivisionError`` on ``x / 0.0`` (use ``@njit(error_model="numpy")`` to get inf/nan instead, which the
solver then treats as a non-finite derivative).  With ``NUMBA_DISABLE_JIT=1`` everything, callbacks
included, runs as plain Python (slow; for debugging only).

Compilation: the loop is compiled once, with ``cache=True``, for the first-class function types of these
two signatures and the workspace's type, so every ``fun``/``jac`` pair reuses the same machine code
(called through a function pointer), later processes load it from numba's on-disk cache, and only the
small user callbacks are compiled per problem.  (Passing the dispatchers as plain numba arguments would
specialise the whole loop for every ``fun``, and such specialisations never hit the on-disk cache: the
dispatcher type is keyed on the function object of the process.)

Differences from SciPy: ``nfev`` also counts the evaluations made by the finite-difference Jacobian
(SciPy does not), ``nrejected`` counts both error-test rejections and step reductions after Newton
failures, ``nlu`` counts the real and the complex factorisations (as SciPy does), and the integration
stops with status -3 as soon as the state, its derivative or the error estimate is not finite.  A
solution that grows without bound but stays finite (``y' = y**2`` through its pole) ends, as in SciPy,
with status -1 (step size too small) once the step falls below 10 ulp of ``t``.

Stiff mechanical models: scipy's adaptive finite differences lose the non-stiff columns to rounding
noise (:mod:`.jacobian`), so Newton converges slowly or fails even with a fresh Jacobian, which triggers
many Jacobian re-evaluations and step reductions; SciPy's Radau behaves the same way.  Pass ``fd_scale``
(fixed increments ``sqrt(eps) max(|y_j|, fd_scale_j)``, e.g. ``atol / rtol``) or an analytic ``jac``.
Further options for mechanical models: ``min_jac_age`` (a single slow Newton step right after a
Jacobian evaluation is nonlinearity within the step, not an outdated Jacobian), ``second_order``
(Newton systems of n - m unknowns when ``y[:m]' = y[m:2m]``, Hairer & Wanner's ``M1 = M2`` option) and
``newton_hold`` (no step growth for a few steps after a Newton failure).  All of them are off by
default, which keeps the algorithm step for step identical to SciPy's.
"""

from hybridlab.solver.api import RadauResult, solve_radau
from hybridlab.solver.callbacks import FUN_SIGNATURE, JAC_SIGNATURE
from hybridlab.solver.status import (
    MESSAGES,
    STATUS_MAX_STEPS,
    STATUS_NOT_FINITE,
    STATUS_SUCCESS,
    STATUS_TOO_SMALL_STEP,
)

__all__ = [
    "FUN_SIGNATURE",
    "JAC_SIGNATURE",
    "MESSAGES",
    "STATUS_MAX_STEPS",
    "STATUS_NOT_FINITE",
    "STATUS_SUCCESS",
    "STATUS_TOO_SMALL_STEP",
    "RadauResult",
    "solve_radau",
]
