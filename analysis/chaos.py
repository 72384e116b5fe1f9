"""Where the L2 norms mean nothing: the sensitivity of the reference crane to its initial state.

The norms of Eqs. (163)-(165) compare a hybrid run with the reference run RS point by point in time. If
RS itself is chaotic at a forcing frequency Omega (the payload swings out towards the pole of its
spherical coordinates, paper-notes N10), a change of the start far below any hybrid error grows to order
one, and a large E_s^WS then says nothing about the hybrid split.

`sensitivity` measures this for one Omega. It solves RS a second time from the Table A.5 state with phi
moved by `perturbation` (1e-9 by default) and follows the distance of the two state vectors of Eq. (B.2),

    d(t) = || a_s(t) - a_s'(t) ||,

sampled every `sample_dt`. From it:

* the amplification G = max_t d(t) / d(0);
* a finite-time Lyapunov-style exponent lambda_T = ln(d(t_b) / d(0)) / t_b, where t_b is the first time
  d reaches 1 % of the size of the motion (the rms of ||a_s||), or the end of the run if it never does;
* the floor E_s^WS(RS, RS'), Eq. (163) between the two reference runs: the smallest E_s^WS that
  any comparison with RS can resolve at this Omega;
* the regime: "chaotic" if G >= 1e6 (the 1e-9 change has grown to 1e-3 or more within the run),
  "sensitive" if G >= 1e3, else "regular".

At rtol = 1e-8 the solver's own differences between the two runs are ~1e-9 as well, so a regular run shows
G of a few to ~10 (solver noise that does not grow); the thresholds sit two and five decades above it.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace
from typing import Literal

import numpy as np

from hybridlab.analysis.monolithic import Solution, SolverOptions, simulate
from hybridlab.analysis.norms import whole_system
from hybridlab.errors import ConfigError

Regime = Literal["regular", "sensitive", "chaotic"]
SENSITIVE_GROWTH = 1e3
CHAOTIC_GROWTH = 1e6
SATURATION = 0.01  # fraction of the rms size of a_s at which d(t) counts as saturated
PERTURBED_COORDINATE = "phi"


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


def sensitivity(
    reference: Solution,
    options: SolverOptions | None = None,
    *,
    perturbation: float = 1e-9,
    sample_dt: float = 0.1,
) -> Sensitivity:
    """Re-solve `reference` (an RS run) from its start with phi moved by `perturbation`; see module doc.

    The perturbed run uses the tolerances of `options` (give the reference's own). It is sampled every
    `sample_dt` (rounded to a multiple of the reference's output step) to save the observation cost.
    """
    if reference.system.name != "RS":
        raise ConfigError(f"sensitivity is measured on RS, not {reference.system.name!r}")
    if not (math.isfinite(perturbation) and perturbation > 0):
        raise ConfigError(f"perturbation = {perturbation!r} must be a positive finite number")
    sys_ = reference.system
    duration = float(reference.t[-1])
    dt_ref = float(reference.t[1] - reference.t[0])
    every = max(1, round(sample_dt / dt_ref))
    t_ref = reference.t[::every]
    if not math.isclose(t_ref[-1], duration, rel_tol=1e-12):
        every, t_ref = 1, reference.t
    y0 = reference.y[0].copy()
    y0[sys_.coordinates.index(PERTURBED_COORDINATE)] += perturbation
    options = options or SolverOptions()
    opts = replace(options, dt_out=dt_ref * every)
    perturbed = simulate("RS", reference.params, duration=duration, options=opts, y0=y0)
    a, b = reference.state_vector()[::every], perturbed.state_vector()
    n = min(a.shape[0], b.shape[0], t_ref.size)
    return separation_measures(t_ref[:n], a[:n], b[:n], perturbation)
