"""The monolithic solver: RS or a hybrid system with its actuators, all in one stiff ODE (the paper's
"theoretical" best case, Sec. 1 and 2.2): both substructures, the actuator/PI loops of Eqs. (73)-(74)
and the interface forces of Eqs. (70), (112), (155)-(156) integrated together.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from typing import Any, Literal

import numpy as np

from hybridlab.analysis.instability import GrowthWindow, InstabilityReport, monitor, monitor_states
from hybridlab.errors import ConfigError, RunError
from hybridlab.interface.messages import POSE_COLUMNS
from hybridlab.mechanics.parameters import CraneParameters
from hybridlab.mechanics.systems import Side, System, load_system

# The reference system's coordinates in the order of Appendix B, Eq. (B.1).
STATE_COORDINATES = ("R", "phi", "theta", "gamma", "u1", "u2", "u3", "u4", "u5", "u6", "u7", "u8")
Method = Literal["radau", "scipy-radau"]
# Accepted steps without growth after a Newton failure (solve_radau's newton_hold). HS2 with 5
# stages, Omega = 3.4, rtol 1e-6, t = 300: rejections 1,602 -> 325, LUs 16,866 -> 6,369, 17 % faster;
# HS1, HS3 and RS have no Newton failures there and are unchanged.
NEWTON_HOLD = 20
STAGES = (3, 5)  # the Radau IIA methods of hybridlab.solver


def stages_problems(stages: object) -> list[str]:
    """[] or the one problem with a number of Radau IIA stages (SolverOptions and RunSettings check it)."""
    if isinstance(stages, bool) or stages not in STAGES:
        return [f"stages = {stages!r} (expected {' or '.join(map(str, STAGES))})"]
    return []


#: The tightest tolerances the monolithic solver honours (paper-notes N18, measured by
#: `benchmarks/bench_tolerance_floor.py`): below them the error estimate meets the rounding error of
#: the stage equations, the steps multiply and the solution drifts away instead of closer.
TOLERANCE_FLOOR = {"rtol": 1e-12, "atol": 1e-14}


def tolerance_problems(rtol: float, atol: float) -> list[str]:
    """A line for each tolerance below TOLERANCE_FLOOR (the commands refuse those, exit status 2); the
    library itself solves at any tolerance, as scipy does, to measure the floor."""
    return [
        f"--{name} {v:g} is below {TOLERANCE_FLOOR[name]:g}, the tightest this solver can honour: below it"
        " the error estimate meets the rounding error of the stage equations, the steps multiply and the"
        " solution drifts away instead of closer (HS1 to t = 1000 at rtol 1e-13: 1.2e-4 from its rtol"
        " 1e-11 and 1e-12 solutions; docs/paper-notes.md N18)"
        for name, v in (("rtol", rtol), ("atol", atol))
        if v < TOLERANCE_FLOOR[name]
    ]


@dataclass(frozen=True)
class SolverOptions:
    """Accuracy and output of a monolithic solve. rtol/atol as in scipy.integrate.solve_ivp.

    stages: of our Radau IIA (method "radau"): 5 (order 9, stage order 5; the default: on the crane
    it reaches a given accuracy with 5-10x fewer steps than 3) or 3 (order 5, scipy's method). scipy's
    Radau (method "scipy-radau", the benchmark's baseline) is always the 3-stage method.
    resolve_growth: solve again, with a step limit, over every window where the instability monitor
    finds a fast mode growing that the free steps do not follow (`resolve_growth`; paper-notes N19).
    """

    rtol: float = 1e-8
    atol: float = 1e-10
    dt_out: float = 0.01  # output (and error-norm quadrature) step
    method: Method = "radau"
    stages: int = 5
    resolve_growth: bool = False  # follow every fast growing mode with a step limit (resolve_growth)

    def __post_init__(self) -> None:
        problems = []
        for name in ("rtol", "atol", "dt_out"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and np.isfinite(v) and v > 0):
                problems.append(f"{name} = {v!r} must be a positive finite number")
        if self.method not in ("radau", "scipy-radau"):
            problems.append(f"method = {self.method!r} (expected 'radau' or 'scipy-radau')")
        problems += stages_problems(self.stages)
        if not isinstance(self.resolve_growth, bool):
            problems.append(f"resolve_growth = {self.resolve_growth!r} (expected True or False)")
        elif self.resolve_growth and self.method != "radau":
            problems.append("resolve_growth needs method 'radau' (a step limit over a window)")
        if problems:
            raise ConfigError(problems)


@dataclass(frozen=True)
class Solution:
    """A solved run: every state and the observables of the generated `observe` at each output time.

    t: (m,); y: (m, N_STATE) = (q, qd, actuator states); observed: (m, len(observables)).
    """

    system: System
    params: CraneParameters
    t: np.ndarray
    y: np.ndarray
    observed: np.ndarray
    ideal: bool
    wall_time: float
    stats: dict[str, float] = field(default_factory=dict)
    growth: InstabilityReport | None = None  # the instability monitor's windows, if it ran

    def coordinate(self, name: str) -> np.ndarray:
        if name == "R":
            return self.params.lengths.R_0 + self.y[:, self.system.coordinates.index("dR")]
        return self.y[:, self.system.coordinates.index(name)]

    def rate(self, name: str) -> np.ndarray:
        name = "dR" if name == "R" else name
        return self.y[:, self.system.nq + self.system.coordinates.index(name)]

    def state_vector(self) -> np.ndarray:
        """a_s = [a_d, a_v] of Eq. (B.2): (m, 24), the 12 reference coordinates and their rates."""
        return state_vector(self.system, self.params, self.y)

    def observable(self, name: str) -> np.ndarray:
        return self.observed[:, self.system.observables.index(name)]

    def energy(self) -> np.ndarray:
        """E = T + U of all substructures (Eq. B.3), (m,)."""
        return self.observable("T") + self.observable("U")

    def interface(self, joint: str, side: Side) -> np.ndarray:
        """(m, 6): pose (x, y, delta) and its rates at `joint` on side C or P (Eqs. B.4-B.6)."""
        s = self.system.sides(joint)[side]
        return self.observed[:, [self.system.observables.index(f"{joint}.{s}.{c}") for c in POSE_COLUMNS]]

    def interface_force(self, joint: str) -> np.ndarray:
        """(m, 3): (F_x, F_y, M_z) the actuator applies to the following side of a cut joint."""
        f = self.observed[:, [self.system.observables.index(f"{joint}.{c}") for c in ("F_x", "F_y", "M_z")]]
        if np.isnan(f[0, 0]):
            raise ConfigError(f"{self.system.name}: the interface forces were not observed (forces=False)")
        return f


def state_vector(system: System, params: CraneParameters, y: np.ndarray) -> np.ndarray:
    """a_s = [a_d, a_v] of Eq. (B.2), (m, 24), from the solver states y (m, N_STATE) of `system`."""
    names = ["dR" if c == "R" else c for c in STATE_COORDINATES]
    cols = [system.coordinates.index(c) for c in names]
    a = y[:, cols + [system.nq + c for c in cols]]
    a[:, 0] += params.lengths.R_0  # the solver's coordinate is the stretch dR = R - R_0
    return a


def output_times(duration: float, dt_out: float) -> np.ndarray:
    """The output (and norm quadrature) times 0, dt_out, 2 dt_out, ..., with `duration` last."""
    n_out = round(duration / dt_out)
    t = np.linspace(0.0, n_out * dt_out, n_out + 1)
    return np.append(t, duration) if t[-1] < duration - 1e-12 else t


def simulate(
    system: str,
    params: CraneParameters | None = None,
    *,
    duration: float,
    options: SolverOptions | None = None,
    ideal: bool = False,
    y0: np.ndarray | None = None,
    forces: bool = True,
) -> Solution:
    """Solve `system` ("RS", "HS1", "HS2", "HS3") from Table A.5 (or `y0`) over [0, duration].

    forces = False does not observe the interface forces (Solution.interface_force then raises): they
    need the equations of motion at every output, half of the observation's cost, and the error norms
    of Eqs. (163)-(165) do not use them.
    """
    params = params or CraneParameters()
    options = options or SolverOptions()
    if not (isinstance(duration, int | float) and np.isfinite(duration) and duration > 0):
        raise ConfigError(f"duration = {duration!r} must be a positive finite number")
    sys_ = load_system(system)
    p = sys_.parameter_vector(params)
    y_start = sys_.initial_state(params) if y0 is None else np.asarray(y0, dtype=float)
    t_eval = output_times(duration, options.dt_out)
    fun = sys_.module.rhs_ideal if ideal else sys_.module.rhs
    start = time.perf_counter()
    y, stats = integrate(fun, p, y_start, t_eval, options, nq=sys_.nq, name=system)
    wall = time.perf_counter() - start
    sol = observed_solution(sys_, params, p, t_eval, y, ideal=ideal, forces=forces, wall=wall, stats=stats)
    return resolve_growth(sol, options, forces=forces) if options.resolve_growth else sol


# A step limit of this fraction of a growing mode's period: the 5-stage method then follows the mode to
# rtol (HS1, Omega = 1.75, t = 527.5: the burst's peak stretch rate within 1e-3 of period / 20's).
RESOLVE_PERIOD_FRACTION = 0.1
RESOLVE_LEAD = 0.05  # s: the step limit starts this long before a window (the mode's amplitude there)
RESOLVE_PASSES = 4  # re-solves looking for windows the burst itself moved or made


def resolve_growth(
    sol: Solution,
    options: SolverOptions,
    *,
    forces: bool = True,
    period_fraction: float = RESOLVE_PERIOD_FRACTION,
) -> Solution:
    """`sol` solved again from the first growing window on with the step at most `period_fraction`
    of the mode's period over every window (from RESOLVE_LEAD before it to its
    recovery: the mode back at its starting amplitude), then free again; repeated while the new solution
    has windows no limit covered, at most RESOLVE_PASSES times. `sol` may start at any t[0] (a slice of
    a longer solve: the excitation is a function of t).

    The result's `growth` is the monitor's report of the final solution; stats gain "growth_windows"
    (windows found), "resolved_windows" (covered by a step limit) and "unresolved_windows" (neither
    covered nor followed by the free steps: the solution there is not to be trusted).
    """
    sys_, p = sol.system, sol.system.parameter_vector(sol.params)
    fun = sys_.module.rhs_ideal if sol.ideal else sys_.module.rhs
    limits: list[tuple[float, float, float]] = []
    t, y, stats, wall = sol.t, sol.y, dict(sol.stats), sol.wall_time
    report = monitor(sol)
    h_mean = float(t[-1] - t[0]) / max(stats.get("nsteps", 0), 1)  # the free solve's mean step

    def pending(windows: tuple[GrowthWindow, ...]) -> list[GrowthWindow]:
        """The windows neither a step limit covers nor the free steps follow."""
        return [
            w for w in windows
            if not _covered(w, limits, period_fraction) and h_mean > period_fraction * 2 * np.pi / w.frequency
        ]  # fmt: skip

    for _ in range(RESOLVE_PASSES):
        new = pending(report.windows)
        if not new:
            break
        limits += [_limit(w, float(t[-1]), period_fraction) for w in new]
        first = min(a for a, _, _ in limits)
        i0 = max(int(np.searchsorted(t, first, side="right")) - 1, 0)
        start = time.perf_counter()
        y_tail, tail_stats = integrate(
            fun, p, y[i0], t[i0:], options, nq=sys_.nq, name=sys_.name, max_step_windows=limits
        )
        wall += time.perf_counter() - start
        y = np.concatenate([y[:i0], y_tail])
        for k in ("nsteps", "nfev", "njev", "nlu"):
            stats[k] = stats.get(k, 0) + tail_stats[k]
        report = monitor_states(sys_, p, t, y, ideal=sol.ideal)
    stats |= {
        "growth_windows": len(report.windows),
        "resolved_windows": sum(_covered(w, limits, period_fraction) for w in report.windows),
        "unresolved_windows": len(pending(report.windows)),
    }
    out = observed_solution(sys_, sol.params, p, t, y, ideal=sol.ideal, forces=forces, wall=wall, stats=stats)
    return replace(out, growth=report)


def _limit(w: GrowthWindow, t_end: float, fraction: float) -> tuple[float, float, float]:
    """(t_a, t_b, h) of the step limit over window `w`."""
    end = w.recovery if w.recovery is not None else min(w.end + 1.0, t_end)
    return (w.start - RESOLVE_LEAD, end, fraction * 2 * np.pi / w.frequency)


def _covered(w: GrowthWindow, limits: list[tuple[float, float, float]], fraction: float) -> bool:
    """Whether a step limit of at most `fraction` of w's period (to 50 %: the frequency drifts as the
    trajectory does) spans the window."""
    h_need = fraction * 2 * np.pi / w.frequency * 1.5
    return any(a <= w.start and w.end <= b and h <= h_need for a, b, h in limits)


def observed_solution(
    sys_: System,
    params: CraneParameters,
    p: np.ndarray,
    t: np.ndarray,
    y: np.ndarray,
    *,
    ideal: bool,
    forces: bool,
    wall: float,
    stats: dict[str, float],
) -> Solution:
    """The Solution of solver states y (m, N_STATE) at t (m,): checked finite (RunError), with the
    payload's closest approach to the pole in `stats` and every observable (forces as in `simulate`)."""
    if not np.all(np.isfinite(y)):
        raise RunError(f"{sys_.name}: the state became non-finite")
    # How close the payload came to the pole of its spherical coordinates (paper-notes N10).
    stats["min_abs_sin_phi"] = float(np.min(np.abs(np.sin(y[:, sys_.coordinates.index("phi")]))))
    observed = np.empty((t.size, len(sys_.observables)))
    sys_.module.observe_series(t, np.ascontiguousarray(y), p, ideal, forces, observed)
    return Solution(sys_, params, t, y, observed, ideal, wall, stats)


def integrate(
    fun: Any,
    p: np.ndarray,
    y_start: np.ndarray,
    t_eval: np.ndarray,
    options: SolverOptions,
    *,
    nq: int,
    name: str,
    max_step_windows: list[tuple[float, float, float]] | None = None,
) -> tuple[np.ndarray, dict[str, float]]:
    """Integrate ``y' = fun(t, y, p, out)`` from ``y_start`` at ``t_eval[0]`` to ``t_eval[-1]`` with
    `options` (and hybridlab.solver.solve_radau's `max_step_windows`, method "radau" only).

    The one place that turns SolverOptions into a solver call (simulate, and chaos's paired reference).
    ``fun`` is a generated right-hand side of FUN_SIGNATURE (hybridlab.solver) whose first
    ``nq`` rows are q' = qd. Returns y at ``t_eval``, shape (len(t_eval), len(y_start)), and the solver's
    counters; raises RunError (naming `name`) if the solver stops early.
    """
    if options.method == "radau":
        # lazy: the solver loads its compiled Jacobian placeholder from numba's cache; scipy's method
        # does not need it
        from hybridlab.solver import solve_radau

        # Beyond scipy's algorithm (see hybridlab.solver): finite-difference increments on the
        # scale of the error test (scipy's adaptive ones collapse on the stiff rows and let the rounding
        # of the O(1) interface offsets swamp the other rows), Jacobians not renewed for a single slow
        # Newton step right after the last one, Newton systems reduced by q' = qd, and no step growth
        # for a while after a Newton failure.
        res = solve_radau(
            fun,
            (float(t_eval[0]), float(t_eval[-1])),
            y_start,
            t_eval,
            rtol=options.rtol,
            atol=options.atol,
            params=p,
            fd_scale=options.atol / options.rtol,
            min_jac_age=10,
            second_order=nq,
            stages=options.stages,
            newton_hold=NEWTON_HOLD,
            max_step_windows=max_step_windows or (),
        )
        if res.status != 0:
            raise RunError(f"{name} solver stopped at t <= {t_eval[-1]}: {res.message}")
        y = res.y
        stats = {
            "nsteps": res.nsteps,
            "nfev": res.nfev,
            "njev": res.njev,
            "nlu": res.nlu,
            "stages": options.stages,
        }
    else:
        if max_step_windows:
            raise ConfigError("max_step_windows needs method 'radau'")
        from scipy.integrate import Radau, solve_ivp

        counts = {"nsteps": 0, "nfev": 0}  # nfev: every call (scipy's own omits the finite differences)

        def f(t: float, yy: np.ndarray) -> np.ndarray:
            counts["nfev"] += 1
            out = np.empty_like(yy)
            fun(t, yy, p, out)
            return out

        class CountingRadau(Radau):
            """scipy's Radau, counting accepted steps (solve_ivp reports only the t_eval points)."""

            def _step_impl(self) -> tuple[bool, str | None]:
                success, message = super()._step_impl()
                counts["nsteps"] += int(success)
                return success, message

        sol = solve_ivp(
            f,
            (float(t_eval[0]), float(t_eval[-1])),
            y_start,
            method=CountingRadau,
            t_eval=t_eval,
            rtol=options.rtol,
            atol=options.atol,
        )
        if sol.status != 0:
            raise RunError(f"{name} solver failed: {sol.message}")
        y = sol.y.T
        stats = {**counts, "njev": int(sol.njev), "nlu": int(sol.nlu), "stages": 3}
    return y, stats
