"""The solver's Python front end: :func:`solve_radau` checks its arguments, builds the workspace and runs
the compiled integration loop over ``t_span`` (or over each segment of ``max_step_windows``).

See the package docstring (:mod:`hybridlab.solver`) for the method, the callbacks and the options.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from itertools import pairwise

import numba
import numpy as np
from numba.core.dispatcher import Dispatcher

from hybridlab.solver.callbacks import no_jac
from hybridlab.solver.core import CORE_ARGS, integrate
from hybridlab.solver.numerics import EPS
from hybridlab.solver.status import MESSAGES, STATUS_SUCCESS
from hybridlab.solver.tableau import STAGES, method_constants
from hybridlab.solver.workspace import Workspace, compile_workspace, counts, new_workspace, start_segment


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


@dataclass
class _Counts:
    """The counters of one or more integrations (summed over segments)."""

    nfev: int = 0
    njev: int = 0
    nlu: int = 0
    nsteps: int = 0
    nrejected: int = 0
    status: int = STATUS_SUCCESS
    n_out: int = 0

    def add(self, other: _Counts) -> None:
        self.nfev += other.nfev
        self.njev += other.njev
        self.nlu += other.nlu
        self.nsteps += other.nsteps
        self.nrejected += other.nrejected
        self.status = other.status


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


def _ensure_compiled() -> None:
    """Compile (or load from numba's cache) the loop's single specialisation and forbid any other."""
    compile_workspace()
    if not isinstance(integrate, Dispatcher):  # NUMBA_DISABLE_JIT=1: plain Python (debugging)
        return
    if not integrate.signatures:
        integrate.compile(CORE_ARGS)
    integrate.disable_compile()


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


def _run_segments(run, segments, y0, t_ev, first_h, max_steps):
    """The loop over each segment in turn from the state reached, sampled at the t_eval points of the
    segment (a segment's end is sampled too, for the next one's start); counters summed."""
    n = y0.shape[0]
    y_out = np.full((t_ev.shape[0], n), np.nan)
    total = _Counts()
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
        t_last, y_seg, c = run(a, b, y_a, h_max, t_seg, first_h if k == 0 else 0.0, max_steps - total.nsteps)
        got = c.n_out - (1 if extra and c.n_out == t_seg.shape[0] else 0)
        y_out[lo : lo + got] = y_seg[:got]
        total.add(c)
        total.n_out += got
        if c.status != STATUS_SUCCESS:
            break
        y_a = np.ascontiguousarray(y_seg[-1])
        lo = hi
    return t_last, y_out, total


def _run_once(
    ws: Workspace,
    fun: Dispatcher,
    jac: Dispatcher | None,
    a: float,
    b: float,
    y_a: np.ndarray,
    h_max: float,
    t_seg: np.ndarray,
    first: float,
    steps: int,
) -> tuple[float, np.ndarray, _Counts]:
    """One integration of ``ws`` over [a, b] from ``y_a``, sampled at ``t_seg``; (t_last, y, counters)."""
    n = y_a.shape[0]
    y_seg = np.full((t_seg.shape[0], n), np.nan)
    n_at_a = int(np.count_nonzero(t_seg == a))  # leading points (t_eval is sorted)
    y_seg[:n_at_a] = y_a
    start_segment(ws, a, b, y_a, t_seg, y_seg, n_at_a, first, h_max, steps)
    integrate(fun, no_jac if jac is None else jac, ws)
    t_end, status, n_out, nfev, njev, nlu, nsteps, nrejected = counts(ws)
    return t_end, y_seg, _Counts(nfev, njev, nlu, nsteps, nrejected, status, n_out)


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

    ``fun(t, y, params, out)`` and ``jac(t, y, params, out2d)`` are numba ``@njit`` functions (see
    :mod:`hybridlab.solver`); ``jac=None`` uses scipy's finite-difference Jacobian.  ``atol`` is a
    scalar or an array of shape (n,).  ``max_steps`` bounds the number of accepted steps (status -2
    when reached).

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
      which sees only the error estimate, grows the step straight back to where Newton fails (HS2 of
      the crane with 5 stages);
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
    if isinstance(stages, bool) or not isinstance(stages, int | np.integer) or stages not in STAGES:
        raise ValueError(f"`stages` = {stages!r}: expected 3 or 5.")
    if t0 == t_bound:  # nothing to integrate: every t_eval point equals t0
        return RadauResult(
            t=t_ev.copy(),
            y=np.tile(y0_arr, (t_ev.shape[0], 1)),
            status=STATUS_SUCCESS,
            message=MESSAGES[STATUS_SUCCESS],
            nfev=0,
            njev=0,
            nlu=0,
            nsteps=0,
            nrejected=0,
        )
    segments = _segments(t0, t_bound, float(max_step), max_step_windows)
    _ensure_compiled()
    ws = new_workspace(
        n,
        int(second_order),
        method_constants(int(stages)),
        rtol_v,
        atol_arr,
        par,
        fd_arr,
        jac is not None,
        int(min_jac_age),
        int(newton_hold),
    )

    def run(
        a: float, b: float, y_a: np.ndarray, h_max: float, t_seg: np.ndarray, first: float, steps: int
    ) -> tuple[float, np.ndarray, _Counts]:
        """One integration by the loop over [a, b] sampled at t_seg; (t_last, y_out, counters)."""
        return _run_once(ws, fun, jac, a, b, y_a, h_max, t_seg, first, steps)

    first_h = 0.0 if first_step is None else float(first_step)
    if len(segments) == 1:
        t_last, y_out, total = run(t0, t_bound, y0_arr, float(max_step), t_ev, first_h, int(max_steps))
    else:
        t_last, y_out, total = _run_segments(run, segments, y0_arr, t_ev, first_h, int(max_steps))
    status = total.status
    message = MESSAGES[status]
    if status != STATUS_SUCCESS:
        message = f"{message} (stopped at t = {t_last!r})"
    n_out = total.n_out
    if n_out < t_ev.shape[0]:
        t_ev, y_out = t_ev[:n_out].copy(), y_out[:n_out].copy()
    return RadauResult(
        t=t_ev,
        y=y_out,
        status=status,
        message=message,
        nfev=total.nfev,
        njev=total.njev,
        nlu=total.nlu,
        nsteps=total.nsteps,
        nrejected=total.nrejected,
    )
