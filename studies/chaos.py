"""Where the L2 norms mean nothing: the sensitivity of the reference crane to its initial state.

The norms of Eqs. (163)-(165) compare a hybrid run with the reference run RS point by point in time. If
RS itself is chaotic at a forcing frequency Omega (the payload swings out towards the pole of its
spherical coordinates, paper-notes N10), a change of the start far below any hybrid error grows to order
one, and a large E_s^WS then says nothing about the hybrid split.

`reference_with_twin` measures this for one Omega. It solves RS together with a twin RS' started from the
Table A.5 state with phi moved by `perturbation` (1e-9 by default) and follows the distance of the two
state vectors of Eq. (B.2),

    d(t) = || a_s(t) - a_s'(t) ||,

sampled every `sample_dt`. From it:

* the amplification G = max_t d(t) / d(0);
* a finite-time Lyapunov-style exponent lambda_T = ln(d(t_b) / d(0)) / t_b, where t_b is the first time
  d reaches 1 % of the size of the motion (the rms of ||a_s||), or the end of the run if it never does;
* the floor E_s^WS(RS, RS'), Eq. (163) between the two reference runs: the smallest E_s^WS that
  any comparison with RS can resolve at this Omega;
* the regime: "chaotic" if G >= 1e6 (the 1e-9 change has grown to 1e-3 or more within the run),
  "sensitive" if G >= 1e3, else "regular".

The two runs must see the same discretisation, or d(t) measures the solver instead of the crane: solved
apart, their step sequences part after a while and d(t) jumps to the size of the local errors (at rtol 1e-5
that made 173 of 199 Omega of the full sweep "sensitive"). `reference_with_twin` therefore solves RS and
its twin RS' as one ODE of twice the size (`rhs_pair`): one error test, one step sequence, one Newton
iteration count and one Jacobian schedule for both. The numerical flow is then a smooth map of the
initial state, d(t) is its derivative applied to the 1e-9 change (plus O(1e-18)), and that derivative
approximates the crane's own to the tolerance. G then hardly depends on the tolerance: over t = 1000 at
rtol 1e-5, 1e-6 and 1e-8 it is 1.68 at all three for Omega = 3.0 and 117, 114, 114 for Omega = 1.75,
where the twins solved apart gave 1.1e3, 131, 1.8 and 1.5e6, 4.1e3, 113.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass
from typing import Literal

import numpy as np
from numba import njit

from hybridlab.analysis.monolithic import (
    Solution,
    SolverOptions,
    integrate,
    observed_solution,
    output_times,
    state_vector,
)
from hybridlab.analysis.norms import whole_system
from hybridlab.errors import ConfigError, RunError
from hybridlab.mechanics.generated import system_RS as _rs
from hybridlab.mechanics.parameters import CraneParameters
from hybridlab.mechanics.systems import load_system
from hybridlab.solver import FUN_SIGNATURE

Regime = Literal["regular", "sensitive", "chaotic"]
SENSITIVE_GROWTH = 1e3
CHAOTIC_GROWTH = 1e6
SATURATION = 0.01  # fraction of the rms size of a_s at which d(t) counts as saturated
PERTURBED_COORDINATE = "phi"
# A run whose payload came this close to the pole of its spherical coordinates (min |sin phi|, paper-notes
# N10) is taken as being in a chaotic swing of its own: in the full sweep at rtol 1e-5 every RS run below
# 0.2 is chaotic (six, all below 0.011), and every regular one stays above 0.62. The sweep has no twin for
# the hybrid runs, so for them this is the flag.
NEAR_POLE = 0.05
_NQ = _rs.NQ  # RS: 12 coordinates, and its state (q, qd) has no actuator part
assert _rs.N_STATE == 2 * _NQ


@dataclass(frozen=True)
class Sensitivity:
    """The sensitivity of one RS run to a tiny change of its initial state (module docstring)."""

    perturbation: float
    growth: float  # G = max d(t) / d(0)
    lyapunov: float  # lambda_T, 1 / time unit
    saturation_time: float  # t_b (the end of the run if d never saturates)
    final_separation: float  # d(T)
    floor_E_s: float  # E_s^WS(RS, RS'), Eq. (163)
    regime: Regime

    @property
    def chaotic(self) -> bool:
        return self.regime == "chaotic"

    def as_dict(self) -> dict[str, float | str]:
        return asdict(self)


def near_pole(min_abs_sin_phi: float | None) -> bool:
    """Whether a run's min |sin phi| is below NEAR_POLE (None or nan, not recorded: False)."""
    return min_abs_sin_phi is not None and bool(min_abs_sin_phi < NEAR_POLE)


def classify(growth: float) -> Regime:
    """The regime of an amplification G (thresholds in the module docstring)."""
    if not math.isfinite(growth) or growth >= CHAOTIC_GROWTH:
        return "chaotic"
    return "sensitive" if growth >= SENSITIVE_GROWTH else "regular"


def separation_measures(t: np.ndarray, a: np.ndarray, b: np.ndarray, perturbation: float) -> Sensitivity:
    """G, lambda_T, t_b, d(T), the floor and the regime from two state histories a, b of shape (m, k)."""
    d = np.linalg.norm(a - b, axis=1)
    d0 = d[0] if d[0] > 0 else perturbation
    size = float(np.sqrt(np.mean(np.sum(a * a, axis=1))))
    growth = float(np.max(d) / d0)
    hit = np.nonzero(d >= SATURATION * size)[0]
    i_b = int(hit[0]) if hit.size else t.size - 1
    t_b = float(t[i_b] - t[0])
    lyap = float(math.log(max(d[i_b], 1e-300) / d0) / t_b) if t_b > 0 else 0.0
    floor = float(whole_system(t, a, b)[-1])
    return Sensitivity(perturbation, growth, lyap, t_b, float(d[-1]), floor, classify(growth))


@njit(FUN_SIGNATURE, cache=True)
def rhs_pair(t, y, p, out):
    """RS and its twin RS' as one ODE, fun(t, y, p, out) with y = [q, q', qd, qd'] (4 x 12, each in the
    order of system_RS.COORDINATES), so that the first 24 rows are positions whose rates are the next 24
    (the solver's second-order reduction, solve_radau's ``second_order = 24``)."""
    n = _NQ
    a = np.empty(2 * n)
    b = np.empty(2 * n)
    fa = np.empty(2 * n)
    fb = np.empty(2 * n)
    for i in range(n):
        a[i] = y[i]
        b[i] = y[n + i]
        a[n + i] = y[2 * n + i]
        b[n + i] = y[3 * n + i]
    _rs.rhs(t, a, p, fa)
    _rs.rhs(t, b, p, fb)
    for i in range(n):
        out[i] = fa[i]
        out[n + i] = fb[i]
        out[2 * n + i] = fa[n + i]
        out[3 * n + i] = fb[n + i]


def _half(y: np.ndarray, twin: int) -> np.ndarray:
    """The (m, 24) solver states of RS (twin 0) or of RS' (twin 1) from the (m, 48) states of `rhs_pair`."""
    return y.reshape(y.shape[0], 4, _NQ)[:, twin::2].reshape(y.shape[0], 2 * _NQ)


def reference_with_twin(
    params: CraneParameters,
    *,
    duration: float,
    options: SolverOptions | None = None,
    perturbation: float = 1e-9,
    sample_dt: float = 0.1,
) -> tuple[Solution, Sensitivity]:
    """RS over [0, duration] from Table A.5 and its sensitivity, from one paired solve (module docstring).

    The RS solution is the pair's first half, with every output and observable of `simulate`; the step
    sequence is the pair's, so it matches a lone `simulate("RS")` to the tolerance, not bit for bit.
    d(t) is sampled every `sample_dt` (rounded to a multiple of ``options.dt_out``). Method "radau" only.
    """
    options = options or SolverOptions()
    if not (isinstance(perturbation, int | float) and math.isfinite(perturbation) and perturbation > 0):
        raise ConfigError(f"perturbation = {perturbation!r} must be a positive finite number")
    if not (isinstance(duration, int | float) and math.isfinite(duration) and duration > 0):
        raise ConfigError(f"duration = {duration!r} must be a positive finite number")
    if options.method != "radau":
        raise ConfigError(f"method = {options.method!r}: the paired twin needs our solver, 'radau'")
    sys_ = load_system("RS")
    p = sys_.parameter_vector(params)
    y0 = sys_.initial_state(params)
    y0_twin = y0.copy()
    y0_twin[sys_.coordinates.index(PERTURBED_COORDINATE)] += perturbation
    n = _NQ
    y0_pair = np.concatenate([y0[:n], y0_twin[:n], y0[n:], y0_twin[n:]])
    t = output_times(duration, options.dt_out)
    start = time.perf_counter()
    y_pair, stats = integrate(rhs_pair, p, y0_pair, t, options, nq=2 * n, name="RS with its twin")
    wall = time.perf_counter() - start
    if not np.all(np.isfinite(y_pair)):
        raise RunError("RS with its twin: the state became non-finite")
    y = _half(y_pair, 0)
    rs = observed_solution(sys_, params, p, t, y, ideal=False, forces=True, wall=wall, stats=stats)
    every = max(1, round(sample_dt / options.dt_out))
    a = state_vector(sys_, params, y[::every])
    b = state_vector(sys_, params, _half(y_pair[::every], 1))
    return rs, separation_measures(t[::every], a, b, perturbation)
