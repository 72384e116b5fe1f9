"""Tests of the instability monitor (hybridlab.analysis.instability) and of the solve that resolves it
(monolithic.resolve_growth): a linear burst with a closed form, and the eigenvalue table of the burst
(RS never, HS1 at t = 527.5, Omega = 1.75) from one solve of each to t = 530."""

from __future__ import annotations

from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest
from numba import njit

from hybridlab.analysis.instability import (
    GrowthWindow,
    InstabilityReport,
    compare_with_reference,
    eigenvalues,
    fast_growth,
    monitor,
    monitor_states,
)
from hybridlab.analysis.monolithic import SolverOptions, observed_solution, resolve_growth, simulate
from hybridlab.errors import ConfigError
from hybridlab.mechanics.parameters import CraneParameters
from hybridlab.solver import FUN_SIGNATURE

BURST = np.array([60.0, 1.0, 1.3, -60.0, 2000.0])  # Re lambda +60 /s on [1, 1.3], -60 elsewhere


@njit(FUN_SIGNATURE)
def burst_rhs(t, y, p, out):
    """z' = (sigma(t) + i omega) z in (y0, y1); y2' = cos t (an eigenvalue 0, slower than any window)."""
    sigma = p[0] if p[1] <= t <= p[2] else p[3]
    out[0] = sigma * y[0] - p[4] * y[1]
    out[1] = p[4] * y[0] + sigma * y[1]
    out[2] = np.cos(t)


BURST_SYSTEM = SimpleNamespace(
    name="burst", n_state=3, module=SimpleNamespace(rhs=burst_rhs, rhs_ideal=burst_rhs)
)


def test_a_burst_with_a_closed_form() -> None:
    t = np.linspace(0.0, 10.0, 1001)
    y = np.column_stack([np.ones_like(t), np.zeros_like(t), np.sin(t)])  # linear: J is y-independent
    rep = monitor_states(BURST_SYSTEM, BURST, t, y)
    (w,) = rep.windows
    assert w.start == pytest.approx(1.0, abs=0.01) and w.end == pytest.approx(1.3, abs=0.01)
    assert w.growth_rate == pytest.approx(60.0, rel=1e-4) and w.frequency == pytest.approx(2000.0, rel=1e-6)
    assert w.growth_integral == pytest.approx(18.0, rel=0.05)  # 60 /s over 0.3 s, edges to the grid
    assert w.recovery == pytest.approx(1.6, abs=0.05)  # back after 0.3 s more at -60 /s (observed 1.64)
    assert rep.samples < 0.3 * t.size  # bisection: far from every output sampled
    g, omega = fast_growth(BURST_SYSTEM, BURST, t[:3], y[:3])
    assert np.allclose(g, -60.0, rtol=1e-4) and np.allclose(omega, 2000.0, rtol=1e-6)
    assert not monitor_states(BURST_SYSTEM, BURST, t, y, min_frequency=3000.0).windows


def test_bad_input_raises_config_error() -> None:
    t = np.linspace(0.0, 1.0, 11)
    with pytest.raises(ConfigError, match="coarse_step"):
        monitor_states(BURST_SYSTEM, BURST, t, np.zeros((11, 3)), coarse_step=0.0)
    with pytest.raises(ConfigError, match="expected"):
        monitor_states(BURST_SYSTEM, BURST, t, np.zeros((10, 3)))


def test_origin_is_the_structure_only_where_rs_has_the_mode_at_the_same_time() -> None:
    w = GrowthWindow(
        start=1.0, end=2.0, peak_time=1.5, growth_rate=10.0, frequency=8000.0, growth_integral=5.0
    )
    hyb = InstabilityReport("HS1", (w, replace(w, start=5.0, end=6.0)), 10, 100.0, 0.5)
    rs = InstabilityReport("RS", (replace(w, start=1.8, end=3.0, frequency=7000.0),), 10, 100.0, 0.5)
    got = compare_with_reference(hyb, rs)
    assert [x.origin for x in got.windows] == ["structure", "loop"]
    far = replace(rs, windows=(replace(rs.windows[0], frequency=2000.0),))
    assert [x.origin for x in compare_with_reference(hyb, far).windows] == ["loop", "loop"]
    assert InstabilityReport.from_dict(got.as_dict()) == got
    with pytest.raises(ConfigError, match="RS"):
        compare_with_reference(hyb, hyb)


def test_hs1_has_no_window_in_its_first_seconds() -> None:
    params = CraneParameters().with_excitation(Omega=1.75)
    sol = simulate("HS1", params, duration=5.0, options=SolverOptions(rtol=1e-7, atol=1e-9), forces=False)
    rep = monitor(sol)
    assert rep.windows == () and rep.samples >= 11
    assert "none" in rep.summary_lines()[0]


@pytest.fixture(scope="module")
def to_530() -> dict[str, object]:
    """RS and HS1 at Omega = 1.75 to t = 530, rtol 1e-7 (a few seconds each alone; the rtol 1e-10 solve
    of the issue gives the same windows to the digits below)."""
    params = CraneParameters().with_excitation(Omega=1.75)
    opts = SolverOptions(rtol=1e-7, atol=1e-9)
    return {
        name: simulate(name, params, duration=530.0, options=opts, forces=False) for name in ("RS", "HS1")
    }


@pytest.mark.slow
def test_issue_21_table_rs_never_hs1_at_527_5(to_530: dict) -> None:
    rs, hs1 = to_530["RS"], to_530["HS1"]
    rs_rep = monitor(rs)
    assert rs_rep.windows == ()  # RS: always damped
    lam = eigenvalues(rs.system, rs.system.parameter_vector(rs.params), rs.t[::50], rs.y[::50])  # every 0.5 s
    cable = lam[np.arange(lam.shape[0]), np.argmax(np.abs(lam.imag), axis=1)]  # the fastest oscillatory mode
    assert np.all(np.abs(cable.imag) > 7000)  # observed 7,570-9,270 rad/s
    assert np.all((cable.real > -370) & (cable.real < -220))  # observed -359 to -225 (issue: -225 to -320)
    assert np.median(cable.real) == pytest.approx(-323, abs=5)  # issue: median -323 /s
    rep = compare_with_reference(monitor(hs1), rs_rep)
    (w,) = [x for x in rep.windows if x.start <= 527.5 <= x.end]
    assert w.peak_time == pytest.approx(527.5, abs=0.03)
    assert w.growth_rate == pytest.approx(67.0, abs=2.0)  # issue: up to +67 /s at t = 527.5
    assert 7500 < w.frequency < 9500  # the cable's axial mode
    assert 0.5 < w.end - w.start < 0.7  # issue: positive over about 0.6 s
    assert w.origin == "loop"
    inside = sum(min(x.end, 530) - max(x.start, 526) for x in rep.windows if x.end > 526)
    assert 0.12 < inside / 4.0 < 0.2  # issue: 18 % of the samples in 526..530
    assert 0.003 < sum(x.end - x.start for x in rep.windows) / 530 < 0.02  # issue: 1 % of the whole run


@pytest.mark.slow
def test_resolve_growth_follows_the_burst_the_free_solve_hides(to_530: dict) -> None:
    hs1 = to_530["HS1"]
    i0 = int(np.searchsorted(hs1.t, 526.0))
    sys_ = hs1.system
    p = sys_.parameter_vector(hs1.params)
    piece = observed_solution(
        sys_,
        hs1.params,
        p,
        hs1.t[i0:],
        hs1.y[i0:],
        ideal=False,
        forces=False,
        wall=0.0,
        stats=dict(hs1.stats),
    )
    res = resolve_growth(piece, SolverOptions(rtol=1e-7, atol=1e-9), forces=False)
    assert res.stats["resolved_windows"] >= 1 and res.stats["unresolved_windows"] == 0
    col = sys_.nq + sys_.coordinates.index("dR")
    before = res.t < 527.1
    assert np.allclose(res.y[before], piece.y[before], rtol=0, atol=1e-12)  # the free solve up to the limit
    burst = (res.t > 527.2) & (res.t < 528.2)
    free_peak, resolved_peak = np.abs(piece.y[burst, col]).max(), np.abs(res.y[burst, col]).max()
    assert resolved_peak > 1e3 * free_peak, (resolved_peak, free_peak)  # the burst the free solve hides


def test_sweep_columns_and_report_lines_of_stored_windows() -> None:
    from hybridlab.studies.report import _growth_lines
    from hybridlab.studies.sweep import RunSettings, growth_columns

    w = GrowthWindow(
        start=1.0, end=2.0, peak_time=1.5, growth_rate=67.0, frequency=7830.0, growth_integral=27.9
    )
    rep = InstabilityReport(
        "HS1", (replace(w, origin="loop"), replace(w, growth_rate=5.0, origin="structure")), 9, 100.0, 0.5
    )
    cols = growth_columns(rep.as_dict())
    assert cols == {
        "growth_windows": 2,
        "loop_windows": 1,
        "growth_max_rate": 67.0,
        "growth_max_integral": 27.9,
    }
    assert growth_columns(None) == {}  # a run stored before the monitor
    rows = [
        {"Omega": 1.75, "system": "HS1", "status": "ok", "rs_growth_windows": 0} | cols,
        {
            "Omega": 2.0,
            "system": "HS1",
            "status": "ok",
            "rs_growth_windows": 1,
            "growth_windows": 0,
            "loop_windows": 0,
        },
    ]
    text = "\n".join(_growth_lines(rows, RunSettings()))
    assert "| HS1 | 1 of 2 | 1 | 67 (Omega = 1.75) | 27.9 | 1.75 |" in text
    assert "RS has windows of its own at 1 Omega (2)." in text
