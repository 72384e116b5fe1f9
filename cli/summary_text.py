"""A run's summary (`hybridlab.analysis.summary.RunSummary`) as the text `hybridlab run` and
`hybridlab replay` print: a column of rates, the norm table, the criteria table, the monitor's windows."""

from __future__ import annotations

import numpy as np

from hybridlab.analysis.summary import ChannelCriteria, LinearSummary, RunSummary


def summary_text(s: RunSummary) -> str:
    """The summary as lines of text, ending with "DIVERGED: ..." for a run that diverged."""
    lines = [
        f"steps            {s.steps}" + ("" if s.steps == s.total_steps else f" of {s.total_steps}"),
        f"wall time        {s.wall_time:.3f} s ({s.rate:,.0f} steps/s)",
        f"real-time factor {s.realtime_factor:.2f}x",
    ]
    if s.realtime:
        lines.append(f"overruns         {s.overruns} of {s.steps} steps missed the wall clock")
    if s.step_times is not None:
        lines.append(f"step time        {s.step_times.line()}")
    if s.linear is not None:
        return "\n".join(lines + linear_lines(s.linear))
    if s.state_difference is None:
        lines.append("no norms: the trajectory holds only the state at t = 0")
        return "\n".join(lines)
    lines.append(f"emulator vs monolithic {s.system}: relative L2 state difference {s.state_difference:.3e}")
    if s.norms:
        lines.append(f"{'error norm':<22}{'distributed':>14}{'monolithic':>14}")
        for k, v in s.norms.items():
            lines.append(f"{k:<22}{v:>14.6g}{s.monolithic_norms[k]:>14.6g}")
        if not s.ideal_lab:
            lines.append(
                "  monolithic: the paper's best case, its PI + spring-mass-damper actuator and no lab"
                " imperfections" + ("; the run's actuator is servo-hydraulic" if s.servo_hydraulic else "")
            )
        for p in s.pose_scales:
            lines.append(
                f"  E^HI_x, E^HS_x[{p.joint}] are relative to the pose x (RMS {p.level:.3g} m, Eqs. 164-165),"
                f" J4, J5 of {p.joint}.x to its motion from t = 0 (RMS {p.motion:.2g} m): "
                f"{p.level / p.motion:.2g} times apart"
            )
        lines += criteria_lines(s.criteria, s.has_signals)
        for label, report in s.growth:
            lines += report.summary_lines(label)
    if s.diverged:
        lines.append(f"DIVERGED: {s.diverged}")
    return "\n".join(lines)


def criteria_lines(criteria: tuple[ChannelCriteria, ...], has_signals: bool) -> list[str]:
    """The criteria table: one row per actuator channel, "n/a" where a criterion is not known."""

    def row(name: str, values: list[float]) -> str:
        specs = (".4g",) * 5 + (".3e",)
        cells = [format(v, f) if np.isfinite(v) else "n/a" for v, f in zip(values, specs, strict=True)]
        return f"{name:<18}" + "".join(f"{c:>10}" for c in cells[:5]) + f"{cells[5]:>11}"

    head = ("J1 [ms]", "J2 [%]", "J3 [%]", "J4 [%]", "J5 [%]")
    lines = [f"{'criteria':<18}" + "".join(f"{h:>10}" for h in head) + f"{'TI':>11}"]
    for c in criteria:
        lines.append(row(f"{c.joint}.{c.channel} [{c.unit}]", [c.J1, c.J2, c.J3, c.J4, c.J5, c.TI]))
    return [
        *lines,
        "  J1: delay of achieved behind command; J2, J3: RMS, peak tracking error, from the pose at t = 0"
        + ("" if has_signals else " (J1-J3, TI need the per-step messages: n/a here)"),
        "  J4, J5: RMS, peak error of the P-side pose vs RS; TI: tracking indicator [unit^2] (> 0: lag)",
    ]


def linear_lines(lin: LinearSummary) -> list[str]:
    """A linear structure's run against its closed form, and whether its transient had settled."""
    c = lin.comparison
    lines = [
        f"linear structure, Omega = {lin.omega:g} rad/s, steady state over the last {lin.window:g} s:",
        f"  {'':<34}{'amplitude':>12}{'phase [rad]':>13}",
        f"  {'run':<34}{c.amplitude:>12.6g}{c.phase:>13.6f}",
        f"  {'closed form, its actuator and delay':<34}{c.amplitude_closed:>12.6g}{c.phase_closed:>13.6f}",
        f"  {'closed form, ideal actuator':<34}{c.amplitude_exact:>12.6g}{c.phase_exact:>13.6f}",
        f"  run vs closed form: amplitude {c.amplitude_error:+.3e} relative, phase {c.phase_error:+.3e} rad",
    ]
    if not lin.settled:
        lines.append(
            f"  not settled: the slowest mode decays as exp(-{lin.decay:.3g} t), so "
            f"{100 * lin.transient_left:.2g} % of the start-up transient is left when the fit window opens"
            f" at t = {lin.duration - lin.window:g} s; the comparison holds from a duration of "
            f"{lin.settled_from:.3g} s"
        )
    lines.append(
        f"  critical delay of the actuator loop: {1e3 * c.tau_cr:.3f} ms "
        f"(c_eff = 0 estimate {1e3 * c.tau_cr_approx:.3f} ms)"
    )
    return lines
