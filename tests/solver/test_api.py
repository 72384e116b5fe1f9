"""Tests of solve_radau (hybridlab.solver.api) against exact solutions and scipy's Radau.

Every problem is paired with its exact solution (or scipy at a much tighter tolerance) and a cap on the
cost; the caps are about twice the step counts observed when the tests were written (numba 0.68,
scipy 1.17), so a change that makes the controller much less efficient fails too.
"""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from hybridlab.solver import RadauResult, solve_radau


def rel_err(y: np.ndarray, y_ref: np.ndarray) -> float:
    """Max over components of max_t |y - y_ref| / max_t |y_ref| (each state on its own scale)."""
    return float(np.max(np.abs(y - y_ref).max(axis=0) / np.abs(y_ref).max(axis=0)))


# ---------------------------------------------------------------------------------------------------
# right-hand sides (numba): fun(t, y, params, out), jac(t, y, params, out2d)
# ---------------------------------------------------------------------------------------------------
@njit
def linear_fun(t, y, p, out):
    """y' = A y with A (n, n) stored row-major in params."""
    n = y.shape[0]
    for i in range(n):
        s = 0.0
        for j in range(n):
            s += p[i * n + j] * y[j]
        out[i] = s


@njit
def linear_jac(t, y, p, out):
    n = y.shape[0]
    for i in range(n):
        for j in range(n):
            out[i, j] = p[i * n + j]


@njit
def nonlinear_fun(t, y, p, out):
    """Logistic growth, a stiff Riccati equation and y' = -y^2 (all with closed-form solutions)."""
    out[0] = 2.0 * y[0] * (1.0 - y[0])
    out[1] = -p[0] * (y[1] * y[1] - 1.0)
    out[2] = -y[2] * y[2]


@njit
def nonlinear_jac(t, y, p, out):
    out[:, :] = 0.0
    out[0, 0] = 2.0 - 4.0 * y[0]
    out[1, 1] = -2.0 * p[0] * y[1]
    out[2, 2] = -2.0 * y[2]


@njit
def vdp_fun(t, y, p, out):
    out[0] = y[1]
    out[1] = p[0] * (1.0 - y[0] * y[0]) * y[1] - y[0]


@njit
def vdp_jac(t, y, p, out):
    out[0, 0] = 0.0
    out[0, 1] = 1.0
    out[1, 0] = -2.0 * p[0] * y[0] * y[1] - 1.0
    out[1, 1] = p[0] * (1.0 - y[0] * y[0])


@njit
def square_fun(t, y, p, out):
    out[0] = y[0] * y[0]


# ---------------------------------------------------------------------------------------------------
# problem 1: a stiff and a slow damped oscillator, coupled through a modal matrix
# ---------------------------------------------------------------------------------------------------
OMEGA = np.array([7300.0, 1.8])
ZETA = np.array([0.03, 0.01])
PHI = np.array([[1.0, 0.4], [-0.3, 1.0]])  # physical displacements x = PHI q
S_MODAL = np.kron(np.eye(2), PHI)  # y = [x, x'] = S_MODAL [q, q']


def modal_blocks() -> list[np.ndarray]:
    return [np.array([[0.0, 1.0], [-w * w, -2.0 * z * w]]) for w, z in zip(OMEGA, ZETA, strict=True)]


def pair_matrix() -> np.ndarray:
    a_modal = np.zeros((4, 4))
    for i, block in enumerate(modal_blocks()):
        a_modal[np.ix_([i, i + 2], [i, i + 2])] = block
    return S_MODAL @ a_modal @ np.linalg.inv(S_MODAL)


def pair_exact(y0: np.ndarray, dt_fast: float, n_fast: int, dt_slow: float, n_slow: int) -> np.ndarray:
    """exp(A t) y0 on the grid k dt_fast (k < n_fast), then n_fast dt_fast + k dt_slow (k < n_slow).

    expm is applied per mode (2x2 blocks) and per grid step: expm of the full matrix at t = 50 loses
    ~1e-8 relative accuracy to the stiff eigenvalue, more than the solver's error.
    """
    props = [[expm(b * dt) for b in modal_blocks()] for dt in (dt_fast, dt_slow)]
    q = np.linalg.solve(S_MODAL, y0)
    out = []
    for which, count in ((0, n_fast), (1, n_slow)):
        for _ in range(count):
            out.append(S_MODAL @ q)
            for i, prop in enumerate(props[which]):
                q[[i, i + 2]] = prop @ q[[i, i + 2]]
    return np.array(out)


def test_stiff_oscillator_pair_matches_matrix_exponential() -> None:
    a = pair_matrix()
    y0 = np.array([1e-3, 1.0, 0.0, 0.0])  # both modes excited; the stiff one decays within ~0.05 s
    t_eval = np.concatenate([1e-4 * np.arange(500), 0.05 + 0.1 * np.arange(500)])
    y_exact = pair_exact(y0, 1e-4, 500, 0.1, 500)
    res = solve_radau(linear_fun, (0.0, 50.0), y0, t_eval, rtol=1e-8, atol=1e-10, params=a.ravel())
    assert isinstance(res, RadauResult)
    assert res.status == 0, res.message
    assert res.y.shape == (1000, 4)
    np.testing.assert_array_equal(res.t, t_eval)
    assert rel_err(res.y, y_exact) < 1e-7  # observed 1.5e-9
    assert res.nsteps < 45_000  # observed 21,303


def test_stiff_oscillator_pair_analytic_jacobian_and_per_component_atol() -> None:
    a = pair_matrix()
    y0 = np.array([1e-3, 1.0, 0.0, 0.0])
    t_eval = 0.05 + 0.1 * np.arange(100)
    y_exact = pair_exact(y0, 0.05, 1, 0.1, 100)[1:]
    atol = np.array([1e-12, 1e-10, 1e-9, 1e-10])  # displacement/velocity scales differ
    res = solve_radau(
        linear_fun, (0.0, 10.0), y0, t_eval, rtol=1e-8, atol=atol, params=a.ravel(), jac=linear_jac
    )
    assert res.status == 0, res.message
    assert rel_err(res.y, y_exact) < 1e-7  # observed 1.2e-9
    assert res.nsteps < 28_000  # observed 13,585
    assert res.njev < 20  # exact Jacobian of a linear problem: observed 6


# ---------------------------------------------------------------------------------------------------
# problem 2: nonlinear, exactly solvable
# ---------------------------------------------------------------------------------------------------
LAMBDA = 1000.0
Y0_NONLINEAR = np.array([0.1, 3.0, 2.0])


def nonlinear_exact(t: np.ndarray) -> np.ndarray:
    logistic = 1.0 / (1.0 + (1.0 / Y0_NONLINEAR[0] - 1.0) * np.exp(-2.0 * t))
    k = (Y0_NONLINEAR[1] - 1.0) / (Y0_NONLINEAR[1] + 1.0)
    e = k * np.exp(-2.0 * LAMBDA * t)
    riccati = (1.0 + e) / (1.0 - e)  # y' = -lambda (y^2 - 1): stiff decay to 1 at rate 2 lambda
    inverse = Y0_NONLINEAR[2] / (1.0 + Y0_NONLINEAR[2] * t)
    return np.column_stack([logistic, riccati, inverse])


def solve_nonlinear(rtol: float, jac=None, stages: int = 3, t_eval: np.ndarray | None = None) -> RadauResult:
    if t_eval is None:
        t_eval = np.concatenate([np.linspace(0.0, 5e-3, 51), np.linspace(0.01, 10.0, 200)])
    return solve_radau(
        nonlinear_fun,
        (0.0, 10.0),
        Y0_NONLINEAR,
        t_eval,
        rtol=rtol,
        atol=1e-12,
        params=np.array([LAMBDA]),
        jac=jac,
        stages=stages,
    )


def test_nonlinear_exact_solution() -> None:
    res = solve_nonlinear(1e-8)
    assert res.status == 0, res.message
    assert rel_err(res.y, nonlinear_exact(res.t)) < 1e-7  # observed 1.2e-9
    assert res.nsteps < 800  # observed 376


def test_error_decreases_with_rtol() -> None:
    errors, steps = [], []
    for rtol in (1e-4, 1e-6, 1e-8, 1e-10):
        res = solve_nonlinear(rtol)
        assert res.status == 0, res.message
        errors.append(rel_err(res.y, nonlinear_exact(res.t)))
        steps.append(res.nsteps)
    assert np.all(np.diff(errors) < 0), errors
    assert np.all(np.diff(steps) > 0), steps
    assert errors[-1] < 1e-4 * errors[0]  # observed 1.1e-5 -> 1.2e-11
    assert errors[-1] < 1e-9


def test_analytic_and_finite_difference_jacobians_agree() -> None:
    fd = solve_nonlinear(1e-9)
    an = solve_nonlinear(1e-9, jac=nonlinear_jac)
    assert fd.status == an.status == 0
    assert an.njev >= 1 and fd.njev >= 1
    assert an.nfev < fd.nfev  # the analytic Jacobian was used (no finite-difference evaluations)
    assert rel_err(fd.y, an.y) < 1e-8  # observed 1e-15
    assert rel_err(an.y, nonlinear_exact(an.t)) < 1e-8


# ---------------------------------------------------------------------------------------------------
# problem 3: Van der Pol, mu = 1000, against scipy's Radau at rtol = 1e-10
# ---------------------------------------------------------------------------------------------------
MU = 1000.0
VDP_T = 3000.0  # almost two relaxation periods (period ~ (3 - 2 ln 2) mu = 1614)


@pytest.fixture(scope="module")
def vdp_reference() -> tuple[np.ndarray, np.ndarray]:
    t_eval = np.linspace(0.0, VDP_T, 301)
    ref = solve_ivp(
        lambda t, y: [y[1], MU * (1 - y[0] ** 2) * y[1] - y[0]],
        (0.0, VDP_T),
        [2.0, 0.0],
        method="Radau",
        rtol=1e-10,
        atol=1e-10,
        t_eval=t_eval,
        jac=lambda t, y: [[0.0, 1.0], [-2 * MU * y[0] * y[1] - 1.0, MU * (1 - y[0] ** 2)]],
    )
    assert ref.status == 0
    return t_eval, ref.y.T


@pytest.mark.parametrize("jac", [None, vdp_jac], ids=["fd-jac", "analytic-jac"])
def test_van_der_pol_matches_scipy(vdp_reference, jac) -> None:
    t_eval, y_ref = vdp_reference
    res = solve_radau(
        vdp_fun,
        (0.0, VDP_T),
        np.array([2.0, 0.0]),
        t_eval,
        rtol=1e-8,
        atol=1e-8,
        params=np.array([MU]),
        jac=jac,
    )
    assert res.status == 0, res.message
    assert rel_err(res.y, y_ref) < 1e-5  # observed 8.4e-7
    assert res.nsteps < 5_600  # observed 2,769
    assert res.njev < res.nsteps / 5  # Jacobian reuse


def test_van_der_pol_same_algorithm_as_scipy() -> None:
    """Same tolerance as scipy: same step sequence, hence the same counters and the same answer."""
    t_eval = np.linspace(0.0, VDP_T, 31)
    kw = {"rtol": 1e-6, "atol": 1e-6}
    ref = solve_ivp(
        lambda t, y: [y[1], MU * (1 - y[0] ** 2) * y[1] - y[0]],
        (0.0, VDP_T),
        [2.0, 0.0],
        method="Radau",
        t_eval=t_eval,
        **kw,
    )
    res = solve_radau(vdp_fun, (0.0, VDP_T), np.array([2.0, 0.0]), t_eval, params=np.array([MU]), **kw)
    assert res.njev == ref.njev and res.nlu == ref.nlu
    # scipy does not count the finite-difference evaluations (2 per Jacobian here)
    assert res.nfev == ref.nfev + 2 * res.njev
    assert rel_err(res.y, ref.y.T) < 1e-8  # observed 1e-10


# ---------------------------------------------------------------------------------------------------
# failures: blow-up, non-finite derivative, step budget; argument checks
# ---------------------------------------------------------------------------------------------------
def test_blow_up_stops_with_too_small_step() -> None:
    """y' = y^2, y(0) = 1 has a pole at t = 1: the state stays finite (~1e12 at t = 1 - 1e-13)
    while the step collapses, so the solver stops - as scipy does - with 'step size too small'."""
    t_eval = np.array([0.0, 0.5, 0.9, 1.5, 2.0])
    res = solve_radau(square_fun, (0.0, 2.0), np.array([1.0]), t_eval)
    assert res.status == -1
    assert "step size" in res.message
    np.testing.assert_allclose(res.y[:, 0], 1.0 / (1.0 - res.t), rtol=1e-7)
    np.testing.assert_array_equal(res.t, t_eval[:3])
    assert res.nsteps < 4_000  # observed 1,967: it terminates instead of looping


def test_non_finite_derivative_gives_status_minus_3() -> None:
    # y0^2 overflows: the derivative is infinite at once
    res = solve_radau(square_fun, (0.0, 2.0), np.array([1e160]), np.array([0.0, 1.0]))
    assert res.status == -3
    assert "Non-finite" in res.message
    assert res.nsteps == 0
    res = solve_radau(square_fun, (0.0, 2.0), np.array([np.nan]), np.array([1.0]))
    assert res.status == -3
    assert res.t.shape == (0,) and res.y.shape == (0, 1)


def test_max_steps_gives_status_minus_2() -> None:
    t_eval = np.linspace(0.0, 10.0, 11)
    res = solve_radau(
        nonlinear_fun, (0.0, 10.0), Y0_NONLINEAR, t_eval, params=np.array([LAMBDA]), max_steps=20
    )
    assert res.status == -2
    assert res.nsteps == 20
    assert 0 < res.t.size < t_eval.size  # only the points reached are returned
    np.testing.assert_allclose(res.y, nonlinear_exact(res.t), rtol=1e-6)


def test_backward_integration_and_empty_interval() -> None:
    t_eval = np.linspace(1.0, 0.0, 11)
    res = solve_radau(square_fun, (1.0, 0.0), np.array([1.0]), t_eval)  # y = 1 / (2 - t)
    assert res.status == 0, res.message
    np.testing.assert_allclose(res.y[:, 0], 1.0 / (2.0 - t_eval), rtol=1e-7)
    same = solve_radau(nonlinear_fun, (1.0, 1.0), Y0_NONLINEAR, np.array([1.0]), params=np.array([LAMBDA]))
    assert same.status == 0 and same.nsteps == 0
    np.testing.assert_array_equal(same.y, Y0_NONLINEAR[None, :])


def test_argument_checks() -> None:
    y0 = np.array([1.0])
    with pytest.raises(TypeError):
        solve_radau(lambda t, y, p, out: None, (0.0, 1.0), y0, np.array([1.0]))
    with pytest.raises(ValueError, match="within"):
        solve_radau(square_fun, (0.0, 1.0), y0, np.array([2.0]))
    with pytest.raises(ValueError, match="sorted"):
        solve_radau(square_fun, (0.0, 1.0), y0, np.array([0.5, 0.2]))
    with pytest.raises(ValueError):
        solve_radau(square_fun, (0.0, 1.0), y0, np.array([1.0]), atol=-1.0)


def test_newton_hold_cuts_the_newton_failures_and_keeps_the_answer(vdp_reference) -> None:
    """5 stages on the stiff Van der Pol at a loose tolerance: the step grows back to where Newton fails
    unless it is held after a failure."""
    t_eval, y_ref = vdp_reference
    y0, mu = np.array([2.0, 0.0]), np.array([MU])
    runs = {
        hold: solve_radau(
            vdp_fun, (0.0, VDP_T), y0, t_eval, rtol=1e-4, atol=1e-4, params=mu, stages=5, newton_hold=hold
        )
        for hold in (0, 20)
    }
    for res in runs.values():
        assert res.status == 0, res.message
        assert rel_err(res.y, y_ref) < 1e-2
    assert runs[20].nrejected < 0.7 * runs[0].nrejected  # observed 22 against 45
    assert runs[20].nlu < runs[0].nlu
    with pytest.raises(ValueError, match=r"`newton_hold` = -1: expected a non-negative integer"):
        solve_radau(vdp_fun, (0.0, 1.0), np.array([2.0, 0.0]), t_eval[:1], newton_hold=-1)
    for bad in ({"min_jac_age": True}, {"min_jac_age": 2.5}, {"newton_hold": False}):
        ((name, value),) = bad.items()
        with pytest.raises(ValueError, match=rf"`{name}` = {value!r}: expected a non-negative integer"):
            solve_radau(vdp_fun, (0.0, 1.0), np.array([2.0, 0.0]), t_eval[:1], **bad)


def test_scaled_increments_and_second_order_keep_the_answer_and_cut_the_cost() -> None:
    """The options the crane uses (fd_scale, min_jac_age, second_order) on the stiff pair: the same exact
    answer, far fewer Jacobians and LU factorisations than scipy's adaptive increments."""
    a = pair_matrix()
    y0 = np.array([1e-3, 1.0, 0.0, 0.0])  # y = [x, x'], so y[:2]' = y[2:]: second order, m = 2
    t_eval = np.concatenate([1e-4 * np.arange(500), 0.05 + 0.1 * np.arange(500)])
    y_exact = pair_exact(y0, 1e-4, 500, 0.1, 500)
    plain = solve_radau(linear_fun, (0.0, 50.0), y0, t_eval, rtol=1e-8, atol=1e-10, params=a.ravel())
    tuned = solve_radau(
        linear_fun,
        (0.0, 50.0),
        y0,
        t_eval,
        rtol=1e-8,
        atol=1e-10,
        params=a.ravel(),
        fd_scale=1e-2,
        min_jac_age=10,
        second_order=2,
    )
    assert tuned.status == 0, tuned.message
    assert rel_err(tuned.y, y_exact) < 1e-7
    assert tuned.njev * 10 < plain.njev
    assert tuned.nlu * 3 < plain.nlu


# ---------------------------------------------------------------------------------------------------
# the 5-stage method (order 9): exact solutions, order, dense output, argument check
# ---------------------------------------------------------------------------------------------------
def test_five_stage_stiff_oscillator_pair_matches_matrix_exponential() -> None:
    a = pair_matrix()
    y0 = np.array([1e-3, 1.0, 0.0, 0.0])
    t_eval = np.concatenate([1e-4 * np.arange(500), 0.05 + 0.1 * np.arange(500)])
    y_exact = pair_exact(y0, 1e-4, 500, 0.1, 500)
    kw = {"rtol": 1e-6, "atol": 1e-8, "params": a.ravel(), "stages": 5}
    res = solve_radau(linear_fun, (0.0, 50.0), y0, t_eval, **kw)
    assert res.status == 0, res.message
    assert rel_err(res.y, y_exact) < 1e-6  # observed 1.0e-7
    assert res.nsteps < 2_000  # observed 1,059 (3 stages at these tolerances: 5,486)
    # the options the crane uses: second_order reduces the real and both complex systems
    tuned = solve_radau(
        linear_fun, (0.0, 50.0), y0, t_eval, fd_scale=1e-2, min_jac_age=10, second_order=2, **kw
    )
    assert tuned.status == 0, tuned.message
    assert rel_err(tuned.y, y_exact) < 1e-6
    assert tuned.njev < 50 and tuned.nlu < 3 * tuned.nsteps  # 3 factorisations (1 real, 2 complex) a solve


def test_five_stage_nonlinear_exact_solution_and_van_der_pol() -> None:
    for jac in (None, nonlinear_jac):
        res = solve_nonlinear(1e-8, jac, stages=5)
        assert res.status == 0, res.message
        assert rel_err(res.y, nonlinear_exact(res.t)) < 1e-8  # observed 9.6e-10
        assert res.nsteps < 150  # observed 74 (3 stages: 376)
    vdp = {
        stages: solve_radau(
            vdp_fun,
            (0.0, VDP_T),
            np.array([2.0, 0.0]),
            np.linspace(0.0, VDP_T, 301),
            rtol=1e-8,
            atol=1e-8,
            params=np.array([MU]),
            stages=stages,
        )
        for stages in (3, 5)
    }
    assert vdp[5].status == 0, vdp[5].message
    assert rel_err(vdp[5].y, vdp[3].y) < 1e-5  # against the 3-stage (which is checked against scipy above)
    assert vdp[5].nsteps * 2 < vdp[3].nsteps  # observed 561 against 2,769


def _nonstiff_errors(stages: int, rtols: tuple[float, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Errors and step counts on the nonlinear problem with lambda = 1 (not stiff), atol negligible."""
    t_eval = np.linspace(0.0, 10.0, 201)
    errors, steps = [], []
    for rtol in rtols:
        res = solve_radau(
            nonlinear_fun,
            (0.0, 10.0),
            Y0_NONLINEAR,
            t_eval,
            rtol=rtol,
            atol=1e-14,
            params=np.array([1.0]),
            stages=stages,
        )
        assert res.status == 0, res.message
        k = (Y0_NONLINEAR[1] - 1.0) / (Y0_NONLINEAR[1] + 1.0) * np.exp(-2.0 * t_eval)
        exact = nonlinear_exact(t_eval)
        exact[:, 1] = (1.0 + k) / (1.0 - k)  # the Riccati component with lambda = 1
        errors.append(rel_err(res.y, exact))
        steps.append(res.nsteps)
    return np.array(errors), np.array(steps)


def test_five_stage_has_higher_observed_order_than_three_stage() -> None:
    rtols = (1e-5, 1e-7, 1e-9, 1e-11)
    err3, steps3 = _nonstiff_errors(3, rtols)
    err5, steps5 = _nonstiff_errors(5, rtols)
    slope3 = np.polyfit(np.log(steps3), np.log(err3), 1)[0]  # observed -4.0
    slope5 = np.polyfit(np.log(steps5), np.log(err5), 1)[0]  # observed -6.0
    assert slope5 < slope3 - 1.0, (slope3, slope5)
    assert np.all(err5 <= 1.5 * err3)  # as accurate at each tolerance ...
    assert np.all(steps5 * 2 < steps3)  # ... with far fewer steps (observed 15..124 against 43..1,282)
    assert steps5[-1] * 5 < steps3[-1]


def test_five_stage_dense_output_between_steps() -> None:
    """~270 output points a step: the degree-5 collocation polynomial is as accurate between the steps
    as the solution at them (a discontinuity or a wrong dense-output matrix would show here)."""
    res = solve_nonlinear(1e-8, stages=5, t_eval=np.linspace(0.0, 10.0, 20_001))
    assert res.status == 0, res.message
    assert res.nsteps < 150  # observed 73
    assert rel_err(res.y, nonlinear_exact(res.t)) < 1e-8  # observed 1.1e-9


@pytest.mark.parametrize("stages", [1, 4, 7, 5.0, True, "5"])
def test_stages_must_be_three_or_five(stages) -> None:
    with pytest.raises(ValueError, match=r"`stages` = .*: expected 3 or 5\.$"):
        solve_radau(square_fun, (0.0, 1.0), np.array([1.0]), np.array([1.0]), stages=stages)


# ---------------------------------------------------------------------------------------------------
# max_step_windows: a step limit over a window where a fast mode grows
# ---------------------------------------------------------------------------------------------------
@njit
def burst_fun(t, y, p, out):
    """z' = (sigma(t) + i omega) z in (y0, y1), sigma = p[0] on [p[1], p[2]] and p[3] elsewhere, omega =
    p[4]; y2' = cos t, a slow part that alone sets the step."""
    sigma = p[0] if p[1] <= t <= p[2] else p[3]
    out[0] = sigma * y[0] - p[4] * y[1]
    out[1] = p[4] * y[0] + sigma * y[1]
    out[2] = np.cos(t)


BURST = np.array([60.0, 1.0, 1.3, -60.0, 2000.0])  # the fast mode grows by e^18 over [1, 1.3]


def burst_exact(t: np.ndarray, z0: float) -> np.ndarray:
    """|z|(t) of burst_fun from |z(0)| = z0."""
    grow, lo, hi, decay = BURST[:4]
    inside = np.clip(t, lo, hi) - lo
    return z0 * np.exp(grow * inside + decay * (t - inside))


def test_max_step_window_resolves_a_growing_mode_that_the_free_solve_damps() -> None:
    z0 = 1e-9 * np.exp(60.0)  # |z| = 1e-9 at t = 1, 6.6e-2 at t = 1.3, below atol before the window
    y0 = np.array([z0, 0.0, 0.0])
    t_eval = np.linspace(0.0, 2.0, 201)
    free = solve_radau(burst_fun, (0.0, 2.0), y0, t_eval, rtol=1e-6, atol=1e-6, params=BURST, stages=5)
    period = 2 * np.pi / BURST[4]
    windowed = solve_radau(
        burst_fun, (0.0, 2.0), y0, t_eval, rtol=1e-6, atol=1e-6, params=BURST, stages=5,
        max_step_windows=[(1.0, 1.6, period / 10)],
    )  # fmt: skip
    assert free.status == 0 and windowed.status == 0
    # the growth over the window (the amplitude at its start is below atol: noise of each solve)
    a, b = np.searchsorted(t_eval, 1.0), np.searchsorted(t_eval, 1.3)
    growth = lambda r: float(np.hypot(*r.y[b, :2]) / np.hypot(*r.y[a, :2]))  # noqa: E731
    exact = float(burst_exact(t_eval[b], 1.0) / burst_exact(t_eval[a], 1.0))  # e^18
    assert abs(growth(windowed) / exact - 1) < 1e-3, (growth(windowed), exact)  # observed 6e-6
    assert growth(free) < 1e-3 * exact, growth(free)  # observed 6e-10: the free solve damps the burst
    assert windowed.nsteps > 0.6 / (period / 10)  # at most period / 10 a step over the window ...
    assert np.all(np.isfinite(windowed.y))  # ... every output written, the window edges too
    assert np.allclose(windowed.y[:, 2], np.sin(t_eval), atol=1e-5)


def test_max_step_windows_empty_is_the_plain_solve_and_bad_windows_raise() -> None:
    y0 = np.array([1e-3, 0.0, 0.0])
    t_eval = np.linspace(0.0, 2.0, 51)
    plain = solve_radau(burst_fun, (0.0, 2.0), y0, t_eval, params=BURST, stages=5)
    empty = solve_radau(burst_fun, (0.0, 2.0), y0, t_eval, params=BURST, stages=5, max_step_windows=())
    assert np.array_equal(plain.y, empty.y) and plain.nfev == empty.nfev and plain.nlu == empty.nlu
    for bad in ([(1.0, 0.5, 0.1)], [(0.5, 1.0, 0.0)], [(0.5, 1.0)]):
        with pytest.raises(ValueError, match="max_step_windows"):
            solve_radau(burst_fun, (0.0, 2.0), y0, t_eval, params=BURST, max_step_windows=bad)
