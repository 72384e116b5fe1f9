"""The PI + spring-mass-damper actuator alone against its closed form U_p/U_c = D_c/D_p (Eqs. 73-74)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from hybridlab.mechanics.actuator import initial_state, pi_smd_acceleration, transfer_function
from hybridlab.mechanics.parameters import Actuator

ACT = Actuator()


def _simulate(command, rate, y0: np.ndarray, t: np.ndarray) -> np.ndarray:
    a = ACT

    def f(tt: float, y: np.ndarray) -> list[float]:
        u_p, w, z = y
        acc = pi_smd_acceleration(command(tt), rate(tt), u_p, w, z, a.m_a, a.c_a, a.k_a, a.k_p, a.k_i)
        return [w, acc, command(tt) - u_p]

    jac = [  # the loop is linear: its Jacobian is constant
        [0.0, 1.0, 0.0],
        [-(a.c_a * a.k_i + a.k_a * (1 + a.k_p)) / a.m_a, -a.c_a * (1 + a.k_p) / a.m_a, a.k_a * a.k_i / a.m_a],
        [-1.0, 0.0, 0.0],
    ]
    sol = solve_ivp(f, (t[0], t[-1]), y0, t_eval=t, method="Radau", rtol=1e-9, atol=1e-12, jac=jac)
    assert sol.success
    return sol.y


def _d_polys() -> tuple[np.ndarray, np.ndarray]:
    a = ACT
    d_c = np.polymul([a.c_a, a.k_a], [a.k_p, a.k_i])  # (k_a + c_a s)(k_i + k_p s)
    d_p = np.polyadd(d_c, [a.m_a, a.c_a, a.k_a, 0.0])  # + s (m_a s^2 + c_a s + k_a)
    return d_c, d_p


def test_polynomials_are_eqs_73_74() -> None:
    a = ACT
    d_c, d_p = _d_polys()
    np.testing.assert_allclose(d_c, [a.c_a * a.k_p, a.k_a * a.k_p + a.c_a * a.k_i, a.k_a * a.k_i])
    np.testing.assert_allclose(
        d_p, [a.m_a, a.c_a * (1 + a.k_p), a.k_a * (1 + a.k_p) + a.c_a * a.k_i, a.k_a * a.k_i]
    )


@pytest.mark.parametrize("omega", [0.5, 1.75, 5.4, 10.0, 25.0])
def test_sine_response_matches_transfer_function(omega: float) -> None:
    periods = 2 * np.pi / omega
    t = np.linspace(0.0, 20.0 + 4 * periods, 4001)
    y = _simulate(lambda s: np.sin(omega * s), lambda s: omega * np.cos(omega * s), np.zeros(3), t)
    late = t > 20.0  # the slowest pole decays as exp(-1.3 t)
    basis = np.column_stack([np.sin(omega * t[late]), np.cos(omega * t[late])])
    (cs, cc), *_ = np.linalg.lstsq(basis, y[0, late], rcond=None)
    G = transfer_function(ACT, omega)
    assert complex(cs, cc) == pytest.approx(complex(G.real, G.imag), abs=1e-6)  # sin -> Re G sin + Im G cos


def test_step_response_matches_inverse_laplace() -> None:
    """Unit step of the command: u_p(t) = 1 + sum_k Res[D_c/(s D_p), p_k] e^(p_k t).

    D_c/D_p has relative degree 1, so u_p' jumps at t = 0+ to lim s G(s) = c_a k_p / m_a.
    """
    d_c, d_p = _d_polys()
    poles = np.roots(d_p)
    res = [np.polyval(d_c, pk) / (pk * np.polyval(np.polyder(d_p), pk)) for pk in poles]
    t = np.linspace(0.0, 8.0, 801)
    exact = 1.0 + np.real(sum(r * np.exp(pk * t) for r, pk in zip(res, poles, strict=True)))
    w0 = ACT.c_a * ACT.k_p / ACT.m_a
    y = _simulate(lambda s: 1.0, lambda s: 0.0, np.array([0.0, w0, 0.0]), t)
    np.testing.assert_allclose(y[0], exact, atol=1e-8)
    assert exact[-1] == pytest.approx(1.0, abs=1e-4)  # unit DC gain


def test_initial_state_is_at_rest_on_the_command() -> None:
    y = initial_state(ACT, np.array([1.0, 0.1, 0.0]), np.zeros(3))
    for c in range(3):
        acc = pi_smd_acceleration(
            [1.0, 0.1, 0.0][c], 0.0, y[c], y[3 + c], y[6 + c], ACT.m_a, ACT.c_a, ACT.k_a, ACT.k_p, ACT.k_i
        )
        assert acc == pytest.approx(0.0, abs=1e-13)
