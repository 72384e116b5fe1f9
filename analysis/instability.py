"""The instability monitor: the frozen-time eigenvalues of the linearised system along a solution.

For a solution y(t) of y' = f(t, y) (a monolithic solve or a distributed run's states, both in the
generated system's layout (q, qd, actuator states), N_STATE = n), the Jacobian J(t) = df/dy (n, n) at
y(t) has eigenvalues lambda_k(t) [1/s]. A *growth window* is an interval where a mode fast enough for a
frozen-time eigenvalue to be a growth rate (|lambda| >= `min_frequency`, rad/s, far above the
excitation's Omega and the crane's slow motion, so J(t) changes little over one period) has
Re lambda > 0. Over a window the linearised amplitude of that mode grows by exp(integral of Re lambda dt),
the window's `growth_integral`; a solver whose step h has h |lambda| >> 1 cannot follow it (an L-stable
method damps it as if it decayed; paper-notes N19).

Cost: J by forward differences (n + 1 calls of the generated right-hand side) and numpy's eigenvalues,
~0.1-0.3 ms per sample for HS1 (n = 39). The solution is sampled every `coarse_step` seconds and an
interval is bisected down to the solution's own output step wherever the largest fast real part g(t)
could cross zero inside it: where max(g_a, g_b) + L (t_b - t_a) / 2 > 0, with L twice the largest slope
of g over the interval and its neighbours (a Lipschitz estimate). A window narrower than the coarse
step whose neighbours all lie far below zero with small slopes would be missed; on the crane g changes
by ~500 /s per second, so 0.5 s with the factor 2 keeps a margin.

Whether RS has the mode too (`compare_with_reference`): the structure's own instability if RS, monitored
along its own solution, has a window that overlaps in time at a frequency within a factor FREQUENCY_MATCH,
else the loop's (the actuator/PI control acting through the cut).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np
from numba import njit, types

from hybridlab.errors import ConfigError
from hybridlab.mechanics.parameters import CraneParameters
from hybridlab.mechanics.systems import System, load_system
from hybridlab.solver import FUN_SIGNATURE

MIN_FREQUENCY = 100.0  # rad/s: slower modes are the crane's large motion, not frozen-time growth rates
COARSE_STEP = 0.5  # s between the first samples
LIPSCHITZ_SAFETY = 2.0  # factor on the slope estimate in the bisection test
RECOVERY_HORIZON = 5.0  # s after a window searched for the return of the growth integral to zero
RECOVERY_CHUNK = 16  # output steps sampled at a time while following a window to its recovery
FREQUENCY_MATCH = 1.5  # an RS window of a frequency within this factor is the same mode
SUMMARY_WINDOWS = 6  # windows a summary lists (those of the largest growth integral)
FD_SCALE = 1e-3  # the magnitude below which a state's difference increment stops shrinking
_FD_STEP = float(np.finfo(float).eps) ** 0.5  # forward differences: relative error ~ sqrt(eps)


@njit(
    types.void(
        types.FunctionType(FUN_SIGNATURE),
        types.float64[::1],
        types.float64[:, ::1],
        types.float64[::1],
        types.float64,
        types.float64[:, :, ::1],
    ),
    cache=True,
)
def _jacobians(fun, t, y, p, scale, out):
    """out[k] = df/dy at (t[k], y[k]) by forward differences with h_j = sqrt(eps) max(|y_j|, scale)."""
    n = y.shape[1]
    yy = np.empty(n)
    f0 = np.empty(n)
    fp = np.empty(n)
    for k in range(t.shape[0]):
        for j in range(n):
            yy[j] = y[k, j]
        fun(t[k], yy, p, f0)
        for j in range(n):
            h = (y[k, j] + _FD_STEP * max(abs(y[k, j]), scale)) - y[k, j]
            yy[j] = y[k, j] + h
            fun(t[k], yy, p, fp)
            yy[j] = y[k, j]
            for i in range(n):
                out[k, i, j] = (fp[i] - f0[i]) / h


@dataclass(frozen=True)
class GrowthWindow:
    """One interval [start, end] (s) where a fast mode has Re lambda > 0.

    growth_rate: the largest Re lambda in it [1/s], at peak_time [s], of a mode of frequency |Im lambda|
    [rad/s]; growth_integral: the integral of the largest fast Re lambda over the window (dimensionless,
    the log of the linearised amplification); recovery: the first time after the window [s] where the
    integral from `start` returns to zero (the mode back at its starting amplitude), None if not within
    RECOVERY_HORIZON or the solution; origin: "structure" (RS has it too), "loop" (only the hybrid
    system) or None (not compared).
    """

    start: float
    end: float
    peak_time: float
    growth_rate: float
    frequency: float
    growth_integral: float
    recovery: float | None = None
    origin: str | None = None

    @property
    def amplification(self) -> float:
        return float(np.exp(min(self.growth_integral, 700.0)))

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)

    def describe(self) -> str:
        """One line: where, how fast, how much, whose."""
        whose = {"structure": ", RS's too", "loop": ", the loop's (not in RS)"}.get(self.origin or "", "")
        return (
            f"t = {self.start:.2f}..{self.end:.2f} s: {self.frequency:,.0f} rad/s, Re up to"
            f" {self.growth_rate:+.3g} /s (t = {self.peak_time:.2f}), integral {self.growth_integral:.3g}"
            f" (x{self.amplification:.3g}){whose}"
        )


@dataclass(frozen=True)
class InstabilityReport:
    """The growth windows of one solution of `system`; `samples`: Jacobians evaluated."""

    system: str
    windows: tuple[GrowthWindow, ...]
    samples: int
    min_frequency: float
    coarse_step: float

    @property
    def max_growth_rate(self) -> float | None:
        return max((w.growth_rate for w in self.windows), default=None)

    def as_dict(self) -> dict[str, Any]:
        return {
            "system": self.system,
            "windows": [w.as_dict() for w in self.windows],
            "samples": self.samples,
            "min_frequency": self.min_frequency,
            "coarse_step": self.coarse_step,
        }

    @staticmethod
    def from_dict(d: dict[str, Any]) -> InstabilityReport:
        return InstabilityReport(
            d["system"],
            tuple(GrowthWindow(**w) for w in d["windows"]),
            int(d["samples"]),
            float(d["min_frequency"]),
            float(d["coarse_step"]),
        )

    def summary_lines(self, label: str | None = None, *, most: int = SUMMARY_WINDOWS) -> list[str]:
        """The report as lines for a command's summary: the `most` windows of the largest growth
        integral, in time order, and how many more there are."""
        name = label or self.system
        if not self.windows:
            return [
                f"growing modes ({name}): none (fast modes >= {self.min_frequency:g} rad/s,"
                f" {self.samples} linearisations)"
            ]
        lines = [f"growing modes ({name}): {len(self.windows)} window(s), {self.samples} linearisations"]
        shown = sorted(self.windows, key=lambda w: w.growth_integral, reverse=True)[:most]
        lines += [f"  {w.describe()}" for w in sorted(shown, key=lambda w: w.start)]
        if len(self.windows) > most:
            lines.append(f"  ... and {len(self.windows) - most} with a smaller growth integral")
        return lines


def eigenvalues(
    sys_: System, p: np.ndarray, t: np.ndarray, y: np.ndarray, *, ideal: bool = False
) -> np.ndarray:
    """(m, n) complex: the eigenvalues [1/s] of the Jacobian df/dy of `sys_` at each (t[k], y[k])."""
    t = np.ascontiguousarray(t, dtype=float)
    y = np.ascontiguousarray(y, dtype=float)
    jac = np.empty((t.size, y.shape[1], y.shape[1]))
    _jacobians(sys_.module.rhs_ideal if ideal else sys_.module.rhs, t, y, p, FD_SCALE, jac)
    return np.linalg.eigvals(jac)


def fast_growth(
    sys_: System, p: np.ndarray, t: np.ndarray, y: np.ndarray, *, ideal: bool = False,
    min_frequency: float = MIN_FREQUENCY,
) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """(g, omega), both (m,): the largest Re lambda of the modes with |lambda| >= min_frequency of the
    Jacobian at each (t[k], y[k]) (y: (m, n)) [1/s], and that mode's |Im lambda| [rad/s]."""
    lam = eigenvalues(sys_, p, t, y, ideal=ideal)
    re = np.where(np.abs(lam) >= min_frequency, lam.real, -np.inf)
    k = np.argmax(re, axis=1)
    rows = np.arange(t.size)
    return re[rows, k], np.abs(lam[rows, k].imag)


class _Sampler:
    """g and omega on the solution's output grid, evaluated on demand and kept."""

    def __init__(self, sys_: System, p: np.ndarray, t: np.ndarray, y: np.ndarray, ideal: bool,
                 min_frequency: float) -> None:  # fmt: skip
        self.sys_, self.p, self.t, self.y, self.ideal = sys_, p, t, y, ideal
        self.min_frequency = min_frequency
        self.g = np.full(t.size, np.nan)
        self.omega = np.full(t.size, np.nan)

    def need(self, idx: np.ndarray) -> None:
        idx = np.unique(idx[np.isnan(self.g[idx])])
        if idx.size:
            g, w = fast_growth(self.sys_, self.p, self.t[idx], self.y[idx], ideal=self.ideal,
                               min_frequency=self.min_frequency)  # fmt: skip
            self.g[idx], self.omega[idx] = g, w

    @property
    def samples(self) -> int:
        return int(np.count_nonzero(~np.isnan(self.g)))


def _bisect(s: _Sampler, coarse: np.ndarray) -> None:
    """Sample every interval between the `coarse` indices down to adjacent outputs where g may cross 0."""
    s.need(coarse)
    t, g = s.t, s.g
    slope = np.abs(np.diff(np.maximum(g[coarse], -1e6))) / np.diff(t[coarse])  # -inf: no fast mode
    padded = np.concatenate([[0.0], slope, [0.0]])
    local = LIPSCHITZ_SAFETY * np.maximum(np.maximum(padded[:-2], padded[1:-1]), padded[2:])
    stack = [(int(a), int(b), float(lip)) for a, b, lip in zip(coarse[:-1], coarse[1:], local, strict=True)]
    while stack:
        a, b, lip = stack.pop()
        if b - a <= 1 or max(g[a], g[b]) + lip * (t[b] - t[a]) / 2 <= 0:
            continue
        m = (a + b) // 2
        s.need(np.array([m]))
        for lo, hi in ((a, m), (m, b)):
            rise = abs(max(g[hi], -1e6) - max(g[lo], -1e6))
            stack.append((lo, hi, max(lip, LIPSCHITZ_SAFETY * rise / (t[hi] - t[lo]))))


def _windows(s: _Sampler) -> list[GrowthWindow]:
    """The windows of the sampled g: runs of consecutive output samples with g > 0, edges at the linear
    zero crossings, the integral by the trapezoidal rule; each followed to its recovery."""
    t, g = s.t, s.g
    pos = np.nonzero(g > 0)[0]
    if pos.size == 0:
        return []
    runs = np.split(pos, np.nonzero(np.diff(pos) > 1)[0] + 1)
    out = []
    for run in runs:
        a, b = int(run[0]), int(run[-1])
        start = _crossing(t, g, a - 1, a) if a > 0 and np.isfinite(g[a - 1]) else float(t[a])
        end = _crossing(t, g, b, b + 1) if b + 1 < t.size and np.isfinite(g[b + 1]) else float(t[b])
        tt = np.concatenate([[start], t[a : b + 1], [end]])
        gg = np.concatenate([[0.0], g[a : b + 1], [0.0]])
        integral = float(np.trapezoid(gg, tt))
        k = a + int(np.argmax(g[a : b + 1]))
        out.append(
            GrowthWindow(
                start=start,
                end=end,
                peak_time=float(t[k]),
                growth_rate=float(g[k]),
                frequency=float(s.omega[k]),
                growth_integral=integral,
                recovery=_recovery(s, b, integral),
            )
        )
    return out


def _crossing(t: np.ndarray, g: np.ndarray, i: int, j: int) -> float:
    """The zero of the line through (t_i, g_i) and (t_j, g_j), g_i and g_j of opposite signs."""
    return float(t[i] + (t[j] - t[i]) * g[i] / (g[i] - g[j]))


def _recovery(s: _Sampler, b: int, integral: float) -> float | None:
    """The first output time after index b where the growth integral from the window's start is back to 0."""
    t = s.t
    stop = int(np.searchsorted(t, t[b] + RECOVERY_HORIZON, side="right"))
    running = integral
    for first in range(b, stop - 1, RECOVERY_CHUNK):
        # every other output (the integral need not be finer), a chunk at a time until it is back
        idx = np.arange(first, min(first + RECOVERY_CHUNK, stop - 1) + 1, 2)
        s.need(idx)
        g = np.maximum(s.g[idx], -1e6)  # a sample without fast modes (-inf) decays as fast as one likes
        cum = running + np.cumsum(0.5 * (g[1:] + g[:-1]) * np.diff(t[idx]))
        back = np.nonzero(cum <= 0)[0]
        if back.size:
            return float(t[idx[back[0] + 1]])
        running = float(cum[-1]) if cum.size else running
    return None


def monitor_states(
    sys_: System,
    p: np.ndarray,
    t: np.ndarray,
    y: np.ndarray,
    *,
    ideal: bool = False,
    coarse_step: float = COARSE_STEP,
    min_frequency: float = MIN_FREQUENCY,
) -> InstabilityReport:
    """The growth windows of `sys_` along the states y (m, n) at the times t (m,) (sorted)."""
    for name, v in (("coarse_step", coarse_step), ("min_frequency", min_frequency)):
        if not (isinstance(v, int | float) and np.isfinite(v) and v > 0):
            raise ConfigError(f"{name} = {v!r} must be a positive finite number")
    t = np.ascontiguousarray(t, dtype=float)
    y = np.ascontiguousarray(y, dtype=float)
    if y.ndim != 2 or y.shape != (t.size, sys_.n_state):
        raise ConfigError(f"{sys_.name}: states of shape {y.shape}, expected ({t.size}, {sys_.n_state})")
    s = _Sampler(sys_, p, t, y, ideal, min_frequency)
    if t.size == 0:
        return InstabilityReport(sys_.name, (), 0, min_frequency, coarse_step)
    dt = float(np.median(np.diff(t))) if t.size > 1 else coarse_step
    every = max(1, round(coarse_step / dt))
    coarse = np.unique(np.append(np.arange(0, t.size, every), t.size - 1))
    _bisect(s, coarse)
    windows = _windows(s)
    return InstabilityReport(sys_.name, tuple(windows), s.samples, min_frequency, coarse_step)


def monitor(solution: Any, **kwargs: Any) -> InstabilityReport:
    """The growth windows along a monolithic.Solution (a simulate result or a distributed run's
    Trajectory.solution()); keyword arguments as monitor_states."""
    sys_ = solution.system
    params: CraneParameters = solution.params
    p = sys_.parameter_vector(params)
    return monitor_states(sys_, p, solution.t, solution.y, ideal=solution.ideal, **kwargs)


def compare_with_reference(hybrid: InstabilityReport, reference: InstabilityReport) -> InstabilityReport:
    """`hybrid` with every window's origin: "structure" if a window of `reference` (RS) overlaps it in
    time at a frequency within FREQUENCY_MATCH, else "loop"."""
    if reference.system != "RS":
        raise ConfigError(f"the reference of the instability comparison is RS, not {reference.system}")

    def origin(w: GrowthWindow) -> str:
        for r in reference.windows:
            ratio = max(r.frequency, w.frequency) / max(min(r.frequency, w.frequency), 1e-300)
            if r.start <= w.end and w.start <= r.end and ratio <= FREQUENCY_MATCH:
                return "structure"
        return "loop"

    return replace(hybrid, windows=tuple(replace(w, origin=origin(w)) for w in hybrid.windows))


def system_report(name: str, params: CraneParameters, t: np.ndarray, y: np.ndarray,
                  **kwargs: Any) -> InstabilityReport:  # fmt: skip
    """monitor_states for the system called `name` (the sweep's stored runs)."""
    sys_ = load_system(name)
    return monitor_states(sys_, sys_.parameter_vector(params), t, y, **kwargs)
