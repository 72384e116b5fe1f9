"""Pure physics of the monolithic solver, each against an exact statement: energy, ideal actuator = RS,
pendulum frequency, the unforced spectrum of Sec. 4.3."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from hybridlab.analysis.modes import (
    clamped,
    free_vibration_spectrum,
    linear_modes,
    relax_stiff,
    spectrum_peaks,
)
from hybridlab.analysis.monolithic import SolverOptions, simulate
from hybridlab.errors import ConfigError
from hybridlab.mechanics.parameters import CraneParameters
from hybridlab.mechanics.systems import load_system


def _unforced(p: CraneParameters, *, damped: bool) -> CraneParameters:
    s = p.stiffness if damped else p.stiffness.undamped()
    return dataclasses.replace(p, stiffness=s).with_excitation(A=0.0)


def _relaxed_start(p: CraneParameters) -> np.ndarray:
    """Table A.5 with the cable and boom at their quasi-static deflection: without damping a start at
    dR = gamma = 0 rings the 8,900 rad/s cable mode forever, which an accurate solver must then resolve."""
    sys_ = load_system("RS")
    return relax_stiff(sys_, p, sys_.initial_state(p))


def test_energy_conserved_without_damping(paper: CraneParameters, tight: SolverOptions) -> None:
    p = _unforced(paper, damped=False)
    sol = simulate("RS", p, duration=100.0, options=tight, y0=_relaxed_start(p))
    E = sol.energy()
    T = sol.observable("T")
    assert (E.max() - E.min()) / abs(E[0]) < 1e-6
    assert (E.max() - E.min()) / T.max() < 1e-6  # also small against the motion's own energy


def test_energy_never_increases_with_damping(paper: CraneParameters, tight: SolverOptions) -> None:
    p = _unforced(paper, damped=True)
    sol = simulate("RS", p, duration=50.0, options=tight, y0=_relaxed_start(p))
    E = sol.energy()
    assert np.all(np.diff(E) <= 1e-9 * abs(E[0]))
    assert E[-1] < E[0] - 1e-3 * sol.observable("T").max()  # and it does dissipate


@pytest.mark.parametrize("system", ["RS", "HS1"])
def test_three_and_five_stage_radau_agree(system: str, paper: CraneParameters, tight: SolverOptions) -> None:
    """Two methods of different order (5 and 9) and different step sequences give one solution."""
    five = simulate(system, paper, duration=10.0, options=tight)
    three = simulate(system, paper, duration=10.0, options=dataclasses.replace(tight, stages=3))
    assert five.stats["stages"] == 5 and three.stats["stages"] == 3
    assert five.stats["nsteps"] < three.stats["nsteps"] / 3  # the point of the higher order
    a, b = five.state_vector(), three.state_vector()
    assert np.sqrt(np.sum((a - b) ** 2) / np.sum(a**2)) < 1e-8
    np.testing.assert_allclose(five.energy(), three.energy(), rtol=1e-9)


def test_solver_options_reject_bad_values() -> None:
    with pytest.raises(ConfigError) as e:
        SolverOptions(rtol=-1.0, stages=4)
    assert e.value.problems == [
        "rtol = -1.0 must be a positive finite number",
        "stages = 4 (expected 3 or 5)",
    ]


@pytest.mark.parametrize("system", ["HS1", "HS2", "HS3"])
def test_ideal_actuator_reproduces_rs(system: str, paper: CraneParameters, tight: SolverOptions) -> None:
    ref = simulate("RS", paper, duration=20.0, options=tight)
    hyb = simulate(system, paper, duration=20.0, options=tight, ideal=True)
    a, b = ref.state_vector(), hyb.state_vector()
    assert np.sqrt(np.sum((a - b) ** 2) / np.sum(a**2)) < 1e-6
    for cut in hyb.system.split.cuts:  # both sides of every cut carry the reference pose
        np.testing.assert_allclose(hyb.interface(cut.joint, "C"), hyb.interface(cut.joint, "P"), atol=1e-8)
        np.testing.assert_allclose(hyb.interface(cut.joint, "P"), ref.interface(cut.joint, "C"), atol=1e-6)


@pytest.mark.parametrize("system", ["HS1", "HS2", "HS3"])
def test_actuator_starts_without_transient(system: str, paper: CraneParameters) -> None:
    """Every actuator starts at rest on its command (paper-notes N5): its state has zero rate at t = 0,
    and the interface gap then only grows with the structure's own motion. A PI integrator started at
    zero instead pulls the x channel from u_gx = 1 towards 0."""
    sys_ = load_system(system)
    y0 = sys_.initial_state(paper)
    dy = np.empty_like(y0)
    p = sys_.parameter_vector(paper)
    sys_.module.rhs(0.0, y0, p, dy)
    np.testing.assert_allclose(dy[2 * sys_.nq :], 0.0, atol=1e-12)
    careless = y0.copy()
    careless[2 * sys_.nq + 6 :: 9][: len(sys_.split.cuts)] = 0.0  # z of channel x of each interface
    gaps = []
    for start in (y0, careless):
        sol = simulate(system, paper, duration=0.2, options=SolverOptions(dt_out=0.01), y0=start)
        cut = sol.system.split.cuts[0]
        gaps.append(
            np.max(np.abs(sol.interface(cut.joint, "C")[:, :3] - sol.interface(cut.joint, "P")[:, :3]))
        )
    assert gaps[0] < 1e-3
    assert gaps[1] > 10 * gaps[0]


@pytest.mark.parametrize(("name", "offset"), [("theta", (0.0, -0.02)), ("phi", (-0.02, 0.0))])
def test_clamped_pendulum_frequency(name: str, offset: tuple[float, float], paper: CraneParameters) -> None:
    """With the support clamped, a small payload swing has the pendulum frequency sqrt(g/R)."""
    p = clamped(paper).with_excitation(A=0.0)
    sys_ = load_system("RS")
    y0 = sys_.initial_state(p)
    y0[sys_.coordinates.index("phi")] = np.pi / 2 + offset[0]
    y0[sys_.coordinates.index("theta")] = np.pi / 2 + offset[1]
    sol = simulate("RS", p, duration=40.0, options=SolverOptions(dt_out=0.002), y0=y0)
    x = sol.coordinate(name) - np.pi / 2
    t = sol.t
    up = np.nonzero((x[:-1] < 0) & (x[1:] >= 0))[0]
    crossings = t[up] - x[up] * (t[up + 1] - t[up]) / (x[up + 1] - x[up])
    omega = 2 * np.pi / np.mean(np.diff(crossings))
    R = np.mean(sol.coordinate("R"))
    assert omega == pytest.approx(np.sqrt(p.g / R), rel=2e-3)


def test_unforced_spectrum_has_the_papers_two_peaks(paper: CraneParameters) -> None:
    """Sec. 4.3: peaks near 1.75 and 5.4. The second is a third-order combination tone of the two
    payload swing modes, not a linear mode: the nearest linear mode is heavily damped."""
    duration = 400.0
    omega, S = free_vibration_spectrum("RS", paper, duration=duration)
    peaks = spectrum_peaks(omega, S, count=8)
    assert len(peaks) >= 8
    w1, w2 = sorted(pk.omega for pk in peaks[:2])
    assert 1.7 < w1 < w2 < 1.85  # the payload swing, in-plane and out-of-plane
    high = [pk for pk in peaks if 5.2 < pk.omega < 5.6]
    assert high, "no peak near 5.4"
    bin_width = 2 * np.pi / duration
    combos = [a * w1 + (3 - a) * w2 for a in range(4)]
    for pk in high:
        assert min(abs(pk.omega - c) for c in combos) < 2.5 * bin_width
    modes = linear_modes("RS", paper)
    near = [m for m in modes if 4.5 < m.omega < 6.5]
    assert near and all(m.zeta > 0.1 for m in near)
    swing = [m for m in modes if abs(m.omega - w1) < 0.05 or abs(m.omega - w2) < 0.05]
    assert len(swing) == 2 and all(m.zeta < 0.01 for m in swing)


def test_cabin_height_shifts_energy_only(paper: CraneParameters) -> None:
    """l_q (paper-notes N3) moves U by (m_r + m_b + m_m) g l_q and changes no motion."""
    opts = SolverOptions(dt_out=0.05)
    low = dataclasses.replace(paper, lengths=dataclasses.replace(paper.lengths, l_q=0.0))
    a = simulate("RS", paper, duration=2.0, options=opts)
    b = simulate("RS", low, duration=2.0, options=opts)
    np.testing.assert_allclose(a.y, b.y, rtol=0, atol=1e-12)
    m = paper.inertias
    shift = (m.m_r + m.m_b + m.m_m) * paper.g * paper.lengths.l_q
    np.testing.assert_allclose(a.energy() - b.energy(), shift, rtol=1e-12)


def test_table_a5_puts_the_interfaces_where_the_ground_is(paper: CraneParameters) -> None:
    """u_gx = 1 and u_g2(0) = A: both sides of the HS1 cut start at x = 1, y = 0.1 (paper-notes N4)."""
    sys_ = load_system("HS1")
    obs = sys_.observe(0.0, sys_.initial_state(paper), sys_.parameter_vector(paper))
    for side in ("upstream", "downstream"):
        x, y = (obs[sys_.observables.index(f"base.{side}.{c}")] for c in ("x", "y"))
        assert (x, y) == (1.0, pytest.approx(0.1))


@pytest.mark.parametrize("system", ["HS1", "HS2", "HS3"])
def test_observing_without_forces_changes_nothing_else(system: str, paper: CraneParameters) -> None:
    """forces=False skips the equations of motion in the observation: every other observable is the
    same to the bit, the interface forces are NaN, and asking a Solution for them is an error."""
    with_f = simulate(system, paper, duration=2.0, options=SolverOptions(dt_out=0.05))
    without = simulate(system, paper, duration=2.0, options=SolverOptions(dt_out=0.05), forces=False)
    names = with_f.system.observables
    force_cols = [i for i, n in enumerate(names) if n.endswith((".F_x", ".F_y", ".M_z"))]
    cuts = with_f.system.split.cuts
    cut_cols = [names.index(f"{c.joint}.{k}") for c in cuts for k in ("F_x", "F_y", "M_z")]
    rest = [i for i in range(len(names)) if i not in force_cols]
    assert np.array_equal(with_f.observed[:, rest], without.observed[:, rest])
    assert np.all(np.isnan(without.observed[:, cut_cols])) and np.all(np.isfinite(with_f.observed))
    joint = with_f.system.split.cuts[0].joint
    assert np.max(np.abs(with_f.interface_force(joint))) > 0
    with pytest.raises(ConfigError, match=rf"{system}: the interface forces were not observed"):
        without.interface_force(joint)
