"""The paper's L2 error norms, Eqs. (163)-(165), with the vectors of Appendix B.

Integrals are cumulative trapezoid sums on the output grid; every function returns the running norm
E(t) (shape (m,), E(0) = nan) and `final(...)` its value at the end of the run.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hybridlab.analysis.monolithic import Solution
from hybridlab.errors import ConfigError


def _cumulative(t: np.ndarray, f: np.ndarray) -> np.ndarray:
    out = np.zeros_like(t, dtype=float)
    out[1:] = np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(t))
    return out


def _ratio(t: np.ndarray, num: np.ndarray, den: np.ndarray) -> np.ndarray:
    n, d = _cumulative(t, num), _cumulative(t, den)
    with np.errstate(invalid="ignore", divide="ignore"):
        r = np.sqrt(n) / np.sqrt(d)
    r[d <= 0] = np.nan
    return r


def _sq(a: np.ndarray) -> np.ndarray:
    a = np.asarray(a, dtype=float)
    return a * a if a.ndim == 1 else np.einsum("ij,ij->i", a, a)  # einsum: ~7x np.sum(a * a, axis=1)


def whole_system(t: np.ndarray, a: np.ndarray, a_hat: np.ndarray) -> np.ndarray:
    """E^WS(t) = sqrt(int |a - a_hat|^2) / sqrt(int |a|^2), Eq. (163). a, a_hat: (m,) or (m, k)."""
    return _ratio(t, _sq(a - a_hat), _sq(a))


def hybrid_interface(t: np.ndarray, a: np.ndarray, a_c: np.ndarray, a_p: np.ndarray) -> np.ndarray:
    """E^HI(t) = sqrt(int |a - a_c|^2 + |a - a_p|^2) / sqrt(int |a|^2), Eq. (164)."""
    return _ratio(t, _sq(a - a_c) + _sq(a - a_p), _sq(a))


def hybrid_system(t: np.ndarray, a_c: np.ndarray, a_p: np.ndarray) -> np.ndarray:
    """E^HS(t) = sqrt(int |a_c - a_p|^2) / sqrt(int |a_c|^2), Eq. (165)."""
    return _ratio(t, _sq(a_c - a_p), _sq(a_c))


# Appendix B: (name, columns of Solution.interface) for delta, x_s, y_s: pose and rate.
QUANTITIES = {"delta": [2, 5], "x": [0, 3], "y": [1, 4]}


@dataclass(frozen=True)
class ErrorNorms:
    """Running norms of one hybrid run against the reference run, keyed like 'E_s^WS', 'E^HI_x[base]'."""

    system: str
    t: np.ndarray
    running: dict[str, np.ndarray]

    def final(self) -> dict[str, float]:
        return {k: float(v[-1]) for k, v in self.running.items()}


def error_norms(reference: Solution, hybrid: Solution) -> ErrorNorms:
    """Eqs. (163)-(165) of `hybrid` against `reference` (an RS run on the same output grid).

    The interface quantities of Appendix B are taken at every cut joint of the hybrid system: the
    cabin base (x_s, y_s, delta) for HS1 and HS3, the boom pivot (x_a, y_a, delta) for HS2, and also
    the boom pivot for HS3 (paper-notes N8). The reference value is the RS pose at the same joint.
    """
    if reference.system.name != "RS":
        raise ConfigError(f"reference system is {reference.system.name!r}, expected 'RS'")
    if reference.t.shape != hybrid.t.shape or not np.allclose(reference.t, hybrid.t):
        raise ConfigError("reference and hybrid runs must share one output grid (same duration and dt_out)")
    t = hybrid.t
    run: dict[str, np.ndarray] = {
        "E_s^WS": whole_system(t, reference.state_vector(), hybrid.state_vector()),
        "E_E^WS": whole_system(t, reference.energy(), hybrid.energy()),
    }
    for cut in hybrid.system.split.cuts:
        a = reference.interface(cut.joint, "C")
        a_c, a_p = hybrid.interface(cut.joint, "C"), hybrid.interface(cut.joint, "P")
        for q, cols in QUANTITIES.items():
            run[f"E^HI_{q}[{cut.joint}]"] = hybrid_interface(t, a[:, cols], a_c[:, cols], a_p[:, cols])
        for q, cols in QUANTITIES.items():
            run[f"E^HS_{q}[{cut.joint}]"] = hybrid_system(t, a_c[:, cols], a_p[:, cols])
    return ErrorNorms(hybrid.system.name, t, run)
