"""The chaos test of the sweep (hybridlab.studies.chaos): RS and its perturbed twin solved as one ODE."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from hybridlab.analysis.monolithic import SolverOptions, simulate
from hybridlab.errors import ConfigError
from hybridlab.mechanics.parameters import CraneParameters
from hybridlab.mechanics.systems import load_system
from hybridlab.studies.chaos import (
    PERTURBED_COORDINATE,
    classify,
    reference_with_twin,
    rhs_pair,
    separation_measures,
)


def _params(omega: float) -> CraneParameters:
    return CraneParameters().with_excitation(A=0.1, Omega=omega)


def test_separation_measures_of_an_exponential_growth() -> None:
    t = np.linspace(0.0, 40.0, 4001)
    a = np.column_stack([np.ones_like(t), np.zeros_like(t)])
    b = a + np.column_stack([np.zeros_like(t), 1e-9 * np.exp(0.5 * t)])
    s = separation_measures(t, a, b, 1e-9)
    # d reaches 1 % of |a| = 0.01 at t_b = ln(1e7) / 0.5 = 32.2, so lambda_T = 0.5
    assert s.saturation_time == pytest.approx(math.log(1e7) / 0.5, abs=0.02)
    assert s.lyapunov == pytest.approx(0.5, rel=1e-3)
    assert s.regime == "chaotic" and classify(5.0) == "regular" and classify(1e4) == "sensitive"


def test_the_paired_right_hand_side_is_rs_on_each_half() -> None:
    """y = [q, q', qd, qd']: each half gets system_RS.rhs exactly, and rows 0..23 are the rates 24..47."""
    rs = load_system("RS")
    p = rs.parameter_vector(_params(2.0))
    rng = np.random.default_rng(7)
    a = rs.initial_state(_params(2.0)) + 1e-2 * rng.standard_normal(24)
    b = a + 1e-3 * rng.standard_normal(24)
    fa, fb, f = np.empty(24), np.empty(24), np.empty(48)
    rs.module.rhs(0.3, a, p, fa)
    rs.module.rhs(0.3, b, p, fb)
    rhs_pair(0.3, np.concatenate([a[:12], b[:12], a[12:], b[12:]]), p, f)
    assert np.array_equal(f, np.concatenate([fa[:12], fb[:12], fa[12:], fb[12:]]))
    assert np.array_equal(f[:24], np.concatenate([a[12:], b[12:]]))


def test_rs_from_the_pair_is_rs_to_the_tolerance() -> None:
    opts = SolverOptions(rtol=1e-8, atol=1e-10)
    lone = simulate("RS", _params(1.75), duration=20.0, options=opts)
    paired, sens = reference_with_twin(_params(1.75), duration=20.0, options=opts)
    assert paired.t.shape == lone.t.shape and paired.observed.shape == lone.observed.shape
    diff = np.max(np.abs(paired.state_vector() - lone.state_vector()))
    assert 0 < diff < 1e-6
    assert np.max(np.abs(paired.energy() - lone.energy())) < 1e-6
    assert sens.perturbation == 1e-9 and sens.regime == "regular"
    assert paired.stats["min_abs_sin_phi"] == pytest.approx(lone.stats["min_abs_sin_phi"], abs=1e-6)


@pytest.mark.parametrize(("omega", "regime"), [(0.5, "regular"), (5.0, "chaotic")])
def test_chaos_measure_separates_regular_from_amplifying(omega: float, regime: str) -> None:
    _, s = reference_with_twin(_params(omega), duration=100.0, options=SolverOptions(dt_out=0.01))
    assert s.regime == regime
    if regime == "regular":
        assert s.growth < 10 and s.floor_E_s < 1e-8 and abs(s.lyapunov) < 0.03
    else:
        assert s.growth > 1e7 and s.floor_E_s > 1e-3 and s.lyapunov > 0.1
    json.dumps(s.as_dict())  # stored as JSON per run


def test_the_paired_twin_measures_the_crane_not_the_tolerance() -> None:
    """Omega = 0.5 is regular: the pair gives the same G at rtol 1e-5 as at 1e-8, while a twin solved
    apart at rtol 1e-5 (its own step sequence) separates by the solver's error, hundreds of times 1e-9."""
    loose, tight = SolverOptions(rtol=1e-5, atol=1e-7), SolverOptions(rtol=1e-8, atol=1e-10)
    rs, s_loose = reference_with_twin(_params(0.5), duration=100.0, options=loose)
    _, s_tight = reference_with_twin(_params(0.5), duration=100.0, options=tight)
    assert s_loose.growth == pytest.approx(s_tight.growth, rel=0.05) and s_loose.growth < 10
    y0 = rs.y[0].copy()
    y0[rs.system.coordinates.index(PERTURBED_COORDINATE)] += 1e-9
    apart = simulate("RS", _params(0.5), duration=100.0, options=loose, y0=y0)
    lone = simulate("RS", _params(0.5), duration=100.0, options=loose)
    s_apart = separation_measures(rs.t, lone.state_vector(), apart.state_vector(), 1e-9)
    assert s_apart.growth > 100 * s_loose.growth


def test_bad_twin_settings_are_one_line_errors() -> None:
    with pytest.raises(ConfigError, match=r"perturbation = -1e-09 must be a positive finite number"):
        reference_with_twin(_params(1.0), duration=1.0, perturbation=-1e-9)
    with pytest.raises(ConfigError, match=r"duration = 0 must be a positive finite number"):
        reference_with_twin(_params(1.0), duration=0)
    with pytest.raises(ConfigError, match=r"method = 'scipy-radau': the paired twin needs our solver"):
        reference_with_twin(_params(1.0), duration=1.0, options=SolverOptions(method="scipy-radau"))
