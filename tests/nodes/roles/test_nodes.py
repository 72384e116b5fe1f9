"""The lab roles as pure step functions: interface polynomials, the dataflow plan, the run
configuration, and the partitioned (lockstep) scheme against the monolithic solver."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from hybridlab.analysis.monolithic import SolverOptions, simulate
from hybridlab.config.plan import plan_of
from hybridlab.config.run import RunConfig
from hybridlab.errors import ConfigError
from hybridlab.nodes.roles import inputs as poly
from hybridlab.nodes.runtime.inprocess import run_inprocess


def test_hermite_polynomials_match_both_ends() -> None:
    rng = np.random.default_rng(1)
    u0, v0, a0, u1, v1, a1 = rng.normal(size=(6, 3))
    h = 1e-3
    c5 = poly.hermite5(u0, v0, a0, u1, v1, a1, h)
    for d, (x0, x1) in enumerate(((u0, u1), (v0, v1), (a0, a1))):
        np.testing.assert_allclose(poly.value(c5, 0.0, d), x0, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(poly.value(c5, h, d), x1, rtol=1e-7, atol=1e-7)
    c3 = poly.hermite3(u0, v0, u1, v1, h)
    np.testing.assert_allclose(poly.value(c3, h), u1, rtol=1e-10)
    np.testing.assert_allclose(poly.value(c3, h, 1), v1, rtol=1e-9)


@pytest.mark.parametrize("order", [0, 1, 2])
def test_extrapolation_is_exact_for_polynomials_of_its_order(order: int) -> None:
    h = 0.01
    coef = np.array([0.3, -1.2, 2.5][: order + 1])

    def f(t: float) -> np.ndarray:
        return np.array([sum(c * t**j for j, c in enumerate(coef))])

    history = [f(-2 * h), f(-h), f(0.0)]
    c = poly.extrapolate(history, h, order)
    np.testing.assert_allclose(poly.value(c, h), f(h), rtol=1e-12)
    # with one sample only (the first step of a run), the order drops to 0
    np.testing.assert_allclose(poly.value(poly.extrapolate([f(0.0)], h, order), h), f(0.0))


def test_plans_of_every_system() -> None:
    assert plan_of("RS").roles == ("computational",) and plan_of("RS").signals == ()
    hs1 = plan_of("HS1")
    assert [(s.producer, s.consumer, s.kind, s.lagged) for s in hs1.signals] == [
        ("computational", "actuator", "command", False),
        ("actuator", "physical", "achieved", False),
        ("physical", "computational", "measured_force", True),
    ]
    hs3 = plan_of("HS3")
    channels = sum(3 * len(s.joints) for s in hs3.signals if s.kind == "achieved")
    assert channels == 6  # two interfaces, six actuator channels
    assert {s.joints for s in hs3.outputs("physical") if s.kind == "command"} == {("boom",)}
    # HS3's computational boom steps after the second actuator: its motion is interpolated, and only
    # forces are extrapolated (the cabin's base load cell, the boom's reaction), as in HS1 and HS2
    assert [(st.role, st.joints) for st in hs3.stages] == [
        ("computational", ("base",)),
        ("actuator", ("base",)),
        ("physical", ()),
        ("actuator", ("boom",)),
        ("computational", ("boom",)),
    ]
    lagged = {(s.kind, s.joints) for s in hs3.signals if s.lagged}
    assert lagged == {("measured_force", ("base",)), ("measured_force", ("boom",))}


def test_config_lists_every_problem_and_round_trips(tmp_path) -> None:
    with pytest.raises(ConfigError) as e:
        RunConfig(run_id="bad/id", system="HS9", dt=-1.0, extrapolation=5)
    text = str(e.value)
    for needle in ("HS9", "dt = -1.0", "extrapolation = 5", "bad/id"):
        assert needle in text
    cfg = RunConfig(run_id="r1", system="HS2", duration=1.0)
    path = tmp_path / "c.json"
    cfg.save(path)
    assert RunConfig.load(path) == cfg and RunConfig.load(path).hash() == cfg.hash()
    data = json.loads(path.read_text())
    data["params"]["inertias"]["m_m"] = -1.0
    data["bogus"] = 1
    path.write_text(json.dumps(data))
    with pytest.raises(ConfigError) as e:
        RunConfig.load(path)
    assert "bogus" in str(e.value) and "m_m" in str(e.value)
    assert cfg.with_changes(params=cfg.params.with_excitation(Omega=2.0)).hash() != cfg.hash()


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.sum((a - b) ** 2) / np.sum(b**2)))


def _difference(system: str, dt: float, duration: float) -> float:
    cfg = RunConfig(run_id="t", system=system, dt=dt, duration=duration, dt_out=0.02)
    cfg = cfg.with_changes(params=cfg.params.with_excitation(Omega=1.0))
    sol = run_inprocess(cfg).solution()
    mono = simulate(system, cfg.params, duration=duration, options=SolverOptions(1e-10, 1e-12, 0.02))
    return _rel(sol.state_vector(), mono.state_vector())


@pytest.mark.parametrize("system", ["HS1", "HS2"])
def test_lockstep_scheme_converges_at_second_order_to_the_monolithic_solution(system: str) -> None:
    coarse, fine = _difference(system, 2e-3, 2.0), _difference(system, 1e-3, 2.0)
    order = np.log2(coarse / fine)
    assert fine < 1e-4
    assert order > 1.6, (coarse, fine)


def test_hs3_converges_at_second_order_up_to_the_default_step() -> None:
    # HS3's default at dt <= 1e-3: the force extrapolated linearly, as in HS1 and HS2 (paper-notes N13)
    coarse, fine = _difference("HS3", 1e-3, 2.0), _difference("HS3", 5e-4, 2.0)
    assert fine < 2e-5 and np.log2(coarse / fine) > 1.6, (coarse, fine)


def test_hs3_converges_with_the_zero_order_force_hold_above_it() -> None:
    # HS3's default at dt > 1e-3: the measured force held over a step (paper-notes N13)
    assert RunConfig(run_id="t", system="HS3", dt=2e-3).force_extrapolation() == 0
    assert RunConfig(run_id="t", system="HS3", dt=1e-3).force_extrapolation() == 1
    coarse, fine = _difference("HS3", 4e-3, 2.0), _difference("HS3", 2e-3, 2.0)
    assert fine < 2e-4 and np.log2(coarse / fine) > 0.3, (coarse, fine)


def test_reference_system_as_one_node_matches_the_monolithic_solver() -> None:
    assert _difference("RS", 1e-3, 2.0) < 1e-6


def test_inprocess_runs_are_deterministic() -> None:
    cfg = RunConfig(run_id="t", system="HS1", duration=0.2)
    a, b = run_inprocess(cfg), run_inprocess(cfg)
    for r in a.states:
        assert np.array_equal(a.states[r], b.states[r])


_JSON = st.recursive(
    st.none() | st.booleans() | st.integers(-10, 10) | st.floats(allow_nan=True) | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=8), inner, max_size=3),
    max_leaves=8,
)
_KEYS = st.sampled_from(
    [
        "run_id",
        "system",
        "dt",
        "duration",
        "dt_out",
        "max_substep",
        "extrapolation",
        "step_deadline",
        "limits",
        "params",
        "realtime",
        "bogus",
    ]
)


@settings(max_examples=150, deadline=None)
@given(st.dictionaries(_KEYS, _JSON, max_size=6) | _JSON)
@example({"limits": {"\n": None}})  # found by a CI run: an unknown key is quoted, so it stays one line
@example({"lab": {"default": {"a\nb": 0}}})
def test_any_json_gives_a_config_or_a_config_error(data: object) -> None:
    """Property: arbitrary JSON never escapes as anything but ConfigError (one message per problem)."""
    try:
        RunConfig.from_dict(data)
    except ConfigError as e:
        assert e.problems and all(isinstance(p, str) and "\n" not in p for p in e.problems)
