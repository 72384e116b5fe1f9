"""The second structure with an exact answer (paper-notes N15): a linear chain split into a numerical
part and a specimen. Its closed form against the monolithic structure and its own characteristic
equation; the same lab nodes running it in process and over zenoh against the closed form, with and
without a delay; and the delay at which it goes unstable."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from hybridlab.analysis import linear_hybrid as lh
from hybridlab.analysis.trajectory import Trajectory
from hybridlab.config.lab import ChannelLab, Lab
from hybridlab.config.plan import plan_of
from hybridlab.config.run import RunConfig
from hybridlab.errors import ConfigError
from hybridlab.mechanics.actuator import transfer_function
from hybridlab.mechanics.linear import LinearStructure
from hybridlab.mechanics.parameters import Actuator
from hybridlab.mechanics.systems import system_of
from hybridlab.nodes.runtime.inprocess import run_inprocess
from hybridlab.recorder.process import command as recorder_command

ACT = Actuator()
SDOF = LinearStructure(c_C=(4.0,), c_P=0.5, m_P=0.2, Omega=11.0)  # near resonance, an inertial specimen
CHAIN = LinearStructure(
    m_C=(1.0, 0.5), c_C=(4.0, 1.0), k_C=(100.0, 80.0), k_P=40.0, c_P=0.5, m_P=0.1, Omega=8.0
)
LIGHT = LinearStructure()  # c = 2, k_C = 100, k_P = 50, massless specimen: tau_cr ~ c / k_P = 0.04 s


def config(structure: LinearStructure, duration: float, delay: float = 0.0, **kw: object) -> RunConfig:
    lab = Lab(channels=(("base.x", ChannelLab(delay=delay)),)) if delay else Lab()
    return RunConfig(
        run_id=f"lin-{os.getpid()}",
        system="linear",
        structure=structure,
        duration=duration,
        dt_out=0.01,
        lab=lab,
        **kw,
    )


def fit(tr: Trajectory, omega: float, last: float) -> tuple[float, float]:
    """(amplitude, phase) of the interface mass over the run's last `last` s."""
    structure = tr.config.structure
    assert structure is not None
    return lh.fit_harmonic(tr.t, tr.states["computational"][:, structure.n - 1], omega, last)


def growth_rate(t: np.ndarray, x: np.ndarray, v: np.ndarray, omega: float, start: float) -> float:
    """Slope [1/s] of log of the envelope sqrt(x^2 + (v/omega)^2) after `start`."""
    sel = t >= start
    return float(np.polyfit(t[sel], np.log(np.hypot(x[sel], v[sel] / omega)), 1)[0])


# --- configuration --------------------------------------------------------------------------------


def test_structure_is_json_configuration_with_every_problem_at_once(tmp_path: Path) -> None:
    cfg = config(CHAIN.with_changes(excitation="ground", x0=(0.01, 0.0)), 1.0)
    path = tmp_path / "config.json"
    cfg.save(path)
    back = RunConfig.load(path)
    assert back == cfg and back.hash() == cfg.hash()
    assert cfg.with_changes(structure=CHAIN.with_changes(k_P=41.0)).hash() != cfg.hash()
    data = json.loads(path.read_text())
    data["structure"] = {"m_C": [1.0, -2.0, 3.0], "k_P": -1, "excitation": "wind", "force_at": 5, "zeta": 1}
    with pytest.raises(ConfigError) as e:
        RunConfig.from_dict(data)
    msg = str(e.value)
    assert "\n" not in msg
    for part in ("unknown key 'structure.zeta'", "1 or 2 masses", "structure.m_C", "structure.k_P", "wind"):
        assert part in msg, part
    with pytest.raises(ConfigError, match="must be 'linear' with a structure"):
        RunConfig(run_id="x", system="HS1", structure=LIGHT)
    with pytest.raises(ConfigError, match="linear with a structure"):
        RunConfig(run_id="x", system="linear")
    assert RunConfig(run_id="x").structure is None  # the crane by default
    assert plan_of("linear").roles == ("computational", "actuator", "physical")


def test_handle_starts_the_actuator_at_rest_on_its_command() -> None:
    s = CHAIN.with_changes(x0=(0.01, -0.02), v0=(0.0, 0.3))
    h = system_of("linear", s)
    p = h.parameter_vector(RunConfig(run_id="x").params)
    y0 = h.initial_state(RunConfig(run_id="x").params)
    assert h.coordinates == ("x_1", "x_2", "x_P") and h.n_state == 2 * 3 + 9
    np.testing.assert_array_equal(y0[:3], [0.01, -0.02, -0.02])  # the specimen where the interface is
    act = y0[6:].reshape(3, 3)  # u_p, w, z per channel (x, y, delta)
    np.testing.assert_array_equal(act[0], [-0.02, 0.0, 0.0])
    np.testing.assert_array_equal(act[1], [0.3, 0.0, 0.0])
    np.testing.assert_allclose(act[2], act[0] / ACT.k_i)
    obs = h.observe(0.0, y0, p)
    names = h.observables
    assert obs[names.index("base.upstream.x")] == obs[names.index("base.downstream.x")] == -0.02


# --- closed form ----------------------------------------------------------------------------------


def test_ideal_actuator_gives_the_monolithic_receptance() -> None:
    w = np.linspace(0.5, 30.0, 60)
    s = 1j * w
    m, c, k = 1 + SDOF.m_P, 4 + SDOF.c_P, 100 + SDOF.k_P
    np.testing.assert_allclose(lh.interface_receptance(SDOF, w), 1 / (m * s**2 + c * s + k), rtol=1e-12)
    # the chain: the specimen joins the last mass (2 x 2 by hand), force on mass 0 and ground motion
    m1, m2 = 1.0, 0.5 + CHAIN.m_P
    z11 = m1 * s**2 + 5.0 * s + 180.0
    z22 = m2 * s**2 + (1.0 + CHAIN.c_P) * s + 80.0 + CHAIN.k_P
    z12 = -(1.0 * s + 80.0)
    det = z11 * z22 - z12**2
    np.testing.assert_allclose(lh.reference_receptance(CHAIN, w), np.stack([z22, -z12], -1) / det[:, None])
    ground = lh.reference_receptance(CHAIN.with_changes(excitation="ground"), w)
    np.testing.assert_allclose(ground[:, 1], -z12 * (100.0 + 4.0 * s) / det, rtol=1e-12)


def test_actuator_transfer_functions() -> None:
    w = np.array([0.3, 3.0, 12.0, 80.0])
    np.testing.assert_allclose(lh.pi_smd(ACT)(1j * w), transfer_function(ACT, w), rtol=1e-13)
    tau = 0.013
    np.testing.assert_allclose(lh.pi_smd(ACT, tau)(1j * w), transfer_function(ACT, w) * np.exp(-1j * w * tau))
    G = transfer_function(ACT, w)  # an array of G(i omega) is the same as the callable
    np.testing.assert_allclose(lh.receptance(CHAIN, w, G), lh.receptance(CHAIN, w, lh.pi_smd(ACT)))
    with pytest.raises(ConfigError, match="one value per frequency"):
        lh.receptance(CHAIN, w, G[:2])


@pytest.mark.parametrize("actuator", [None, ACT])
@pytest.mark.parametrize("structure", [LIGHT, CHAIN], ids=["sdof", "chain"])
def test_critical_delay_is_a_root_of_the_characteristic_equation(
    structure: LinearStructure, actuator: Actuator | None
) -> None:
    G0 = None if actuator is None else lh.pi_smd(actuator)
    cr = lh.critical_delay(structure, G0)
    assert 0 < cr.tau < 1
    s = 1j * cr.omega
    scale = abs(lh.characteristic(structure, s, cr.tau + 0.01, G0))
    assert abs(lh.characteristic(structure, s, cr.tau, G0)) < 1e-9 * scale
    below = lh.pole_near(structure, 0.97 * cr.tau, s, G0)
    above = lh.pole_near(structure, 1.03 * cr.tau, s, G0)
    assert below.real < 0 < above.real
    assert abs(lh.critical_delay_approx(structure, G0) / cr.tau - 1) < 0.15


def test_the_c_minus_k_tau_approximation_is_the_small_delay_limit() -> None:
    light = LIGHT.with_changes(c_C=(0.05,))  # tau_cr ~ 1e-3 s: omega tau << 1
    assert lh.critical_delay_approx(light) == pytest.approx(0.05 / light.k_P, rel=1e-12)
    assert lh.critical_delay(light).tau == pytest.approx(0.05 / light.k_P, rel=2e-3)
    # enough damping that no delay destabilises: |L| < 1 at every frequency (the approximation misses it)
    assert lh.critical_delay(SDOF, lh.pi_smd(ACT)).tau == np.inf


def test_pure_delay_matches_an_independent_dde_integration() -> None:
    """m x'' + c x' + k_C x = -k_P x(t - tau) by fixed-step RK4 (method of steps, the delayed value
    by cubic Hermite between stored samples), its growth rate against the pole of the closed form."""
    m, c, kc, kp = 1.0, LIGHT.c_C[0], LIGHT.k_C[0], LIGHT.k_P
    cr = lh.critical_delay(LIGHT)
    h = 1e-3
    for f in (0.8, 1.2):
        lag = round(f * cr.tau / h)
        tau = lag * h
        n = 8000
        x, v = np.full(n + lag + 1, 0.01), np.zeros(n + lag + 1)  # history: at rest at 0.01 for t <= 0

        def acc(xi: float, vi: float, xd: float) -> float:
            return (-c * vi - kc * xi - kp * xd) / m

        for j in range(lag, lag + n):
            d0, d1 = x[j - lag], x[j - lag + 1]
            dm = 0.5 * (d0 + d1) + h * (v[j - lag] - v[j - lag + 1]) / 8
            k1x, k1v = v[j], acc(x[j], v[j], d0)
            k2x, k2v = v[j] + 0.5 * h * k1v, acc(x[j] + 0.5 * h * k1x, v[j] + 0.5 * h * k1v, dm)
            k3x, k3v = v[j] + 0.5 * h * k2v, acc(x[j] + 0.5 * h * k2x, v[j] + 0.5 * h * k2v, dm)
            k4x, k4v = v[j] + h * k3v, acc(x[j] + h * k3x, v[j] + h * k3v, d1)
            x[j + 1] = x[j] + h / 6 * (k1x + 2 * k2x + 2 * k3x + k4x)
            v[j + 1] = v[j] + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
        pole = lh.pole_near(LIGHT, tau, 1j * cr.omega)
        t = np.arange(n + 1) * h
        rate = growth_rate(t, x[lag:], v[lag:], pole.imag, 3.0)
        assert rate == pytest.approx(pole.real, abs=2e-3), (f, rate, pole)
        assert np.sign(rate) == np.sign(f - 1)


def test_lockstep_factor_is_second_order_in_the_step() -> None:
    w = 10.0
    for order, p in ((0, 1), (1, 2), (2, 3)):
        e1 = abs(lh.lockstep_factor(w, 1e-3, order) - 1)
        e2 = abs(lh.lockstep_factor(w, 5e-4, order) - 1)
        assert np.log2(e1 / e2) == pytest.approx(p, abs=0.1), order
    assert abs(lh.lockstep_factor(w, 1e-3, 1) - 1) < 5e-5  # the default order at dt = 1e-3


# --- node equations -------------------------------------------------------------------------------


def test_node_equations_conserve_energy_and_measure_the_specimen() -> None:
    s = CHAIN.with_changes(c_C=(0.0, 0.0), amplitude=0.0, x0=(0.01, -0.02), v0=(0.1, 0.0))
    h = system_of("linear", s)
    p = h.parameter_vector(RunConfig(run_id="x").params)
    y0 = h.initial_state(RunConfig(run_id="x").params)
    C = h.node_module("C")
    y = np.concatenate([y0[:2], y0[3:5], y0[6:]])  # (x, v) of the chain and its model actuator
    assert len(y) == C.N_STATE
    coef = np.zeros((C.N_COEF, 6))  # no measured force: the chain alone, undamped and unforced
    madd, lam, cmd = np.zeros((1, 3, 3)), np.zeros(0), np.zeros(9)
    e0 = sum(C.energy(0.0, y, p))
    for k in range(2000):
        C.advance(k * 1e-3, 1e-3, 4, y, p, coef, madd, lam, cmd)
    assert abs(sum(C.energy(2.0, y, p)) / e0 - 1) < 1e-9
    assert cmd[0] == y[1] and cmd[3] == y[3] and not np.any(cmd[[1, 2, 4, 5]])
    # the specimen driven along x = a sin(w t): the load cell reads m_P x'' + c_P x' + k_P x
    P = h.node_module("P")
    a, w, dt = 0.01, 7.0, 1e-3
    yp = np.zeros(2)
    yp[1] = a * w
    lam = np.zeros(3)
    for k in range(500):
        t0, t1 = k * dt, (k + 1) * dt
        c = np.zeros((3, 6))
        # the exact motion's Taylor polynomial about t0 (degree 5: error ~ (w dt)^6)
        for j in range(6):
            c[0, j] = a * w**j * np.sin(w * t0 + j * np.pi / 2) / np.prod(np.arange(1, j + 1))
        P.advance(t0, dt, 4, yp, p, c, np.zeros((0, 3, 3)), lam, np.zeros(0))
    x, v, acc = a * np.sin(w * t1), a * w * np.cos(w * t1), -a * w * w * np.sin(w * t1)
    assert lam[0] == pytest.approx(s.m_P * acc + s.c_P * v + s.k_P * x, rel=1e-8)
    assert yp[0] == pytest.approx(x, abs=1e-12) and lam[1] == lam[2] == 0.0


# --- the nodes against the closed form ------------------------------------------------------------

CASES = {
    "sdof": (SDOF, 0.0, 8.0),
    "sdof-delay": (SDOF, 0.02, 8.0),
    "chain-ground-delay": (CHAIN.with_changes(excitation="ground", amplitude=0.01), 0.01, 12.0),
}


@pytest.mark.parametrize("case", list(CASES))
def test_inprocess_steady_state_matches_the_closed_form(case: str) -> None:
    structure, delay, duration = CASES[case]
    cfg = config(structure, duration, delay)
    tr = run_inprocess(cfg)
    x = tr.states["computational"][:, structure.n - 1]
    c = lh.compare_run(structure, cfg.params.actuator, tr.t, x, delay=delay, dt=cfg.dt, window=2.0)
    assert abs(c.amplitude_error) < 1e-4, c
    assert abs(c.phase_error) < 1e-4, c
    # the actuator (and the delay) change the answer far beyond that: the test tells them apart
    assert abs(c.amplitude_exact / c.amplitude_closed - 1) > 1e-2
    if delay:
        a0, ph0 = lh.steady_state(structure, lh.pi_smd(cfg.params.actuator))
        assert abs(a0 / c.amplitude_closed - 1) > 1e-2 or abs(ph0 - c.phase_closed) > 1e-2


def test_the_remaining_difference_is_the_lockstep_extrapolation() -> None:
    """At dt = 1e-3 the run differs from the closed form by ~1e-5; the emulator's own lockstep factor
    (the extrapolated measured force, `lockstep_factor`) accounts for most of it."""
    s = LIGHT.with_changes(Omega=12.0, c_C=(6.0,))
    cfg = config(s, 8.0)
    amp, phase = fit(run_inprocess(cfg), s.Omega, 2.0)
    G = lh.pi_smd(cfg.params.actuator)
    exact = lh.interface_receptance(s, s.Omega, G) * s.amplitude
    emulated = lh.emulated_receptance(s, s.Omega, G, cfg.dt, cfg.force_extrapolation())
    run = amp * np.exp(1j * phase)
    assert abs(run / exact - 1) < 1e-4
    assert abs(run / emulated - 1) < 0.05 * abs(run / exact - 1)


def test_the_delay_at_which_the_run_goes_unstable_is_the_predicted_one() -> None:
    s = LIGHT.with_changes(amplitude=0.0, x0=(0.01,))  # free vibration: the least damped pole alone
    G0 = lh.pi_smd(RunConfig(run_id="x").params.actuator)
    cr = lh.critical_delay(s, G0)
    taus, rates = [], []
    for f in (0.9, 1.1):
        tau = f * cr.tau
        tr = run_inprocess(config(s, 6.0, tau))
        pole = lh.pole_near(s, tau, 1j * cr.omega, G0)
        c = tr.states["computational"]
        rate = growth_rate(tr.t, c[:, 0], c[:, 1], pole.imag, 2.0)
        assert rate == pytest.approx(pole.real, abs=2e-3), (f, rate, pole)
        taus.append(tau)
        rates.append(rate)
    assert rates[0] < 0 < rates[1]  # stable just below, growing just above

    def zero(r: list[float]) -> float:  # where the growth rate crosses 0, linearly between the two
        return taus[0] - r[0] * (taus[1] - taus[0]) / (r[1] - r[0])

    observed = zero(rates)
    assert observed == pytest.approx(cr.tau, rel=5e-3)
    # the interpolation's own bias (~0.2 %) is the closed form's too: same interpolation, same answer
    assert observed == pytest.approx(
        zero([lh.pole_near(s, t, 1j * cr.omega, G0).real for t in taus]), rel=1e-3
    )


def test_distributed_linear_run_equals_the_inprocess_run_bit_for_bit(tmp_path: Path) -> None:
    from hybridlab.nodes.runtime.launcher import launch

    cfg = config(CHAIN.with_changes(x0=(0.01, 0.0)), 0.5).with_changes(run_id=f"lin-bits-{os.getpid()}")
    res = launch(cfg, tmp_path, recorder=recorder_command)
    ref = run_inprocess(cfg)
    assert set(res.exit_codes.values()) == {0}
    assert set(res.trajectory.states) == set(ref.states)
    for role, states in ref.states.items():
        assert np.array_equal(res.trajectory.states[role], states), role
    a = res.trajectory.states["computational"][:, 1]
    assert np.ptp(a) > 1e-3  # it moved
