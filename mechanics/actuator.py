"""The paper's actuator model: a spring-mass-damper driven by a PI controller, one per interface channel.

Eqs. (73)-(74), D_c[u_c] = D_p[u_p], factor as

    D_c = (k_a + c_a s)(k_i + k_p s),      D_p = D_c + s (m_a s^2 + c_a s + k_a),

which is the loop
    e = u_c - u_p,   v = k_p e + k_i z,   z' = e                       (PI controller)
    m_a u_p'' + c_a u_p' + k_a u_p = c_a v' + k_a v                    (actuator)
with state (u_p, w = u_p', z) per channel. The transfer function U_p/U_c = D_c/D_p has unit DC gain.
The state starts at rest on its command (paper-notes N5): u_p = u_c, w = u_c', z = u_c / k_i.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from hybridlab.mechanics.parameters import Actuator


@njit(cache=True)
def pi_smd_acceleration(
    u_c: float,
    v_c: float,
    u_p: float,
    w: float,
    z: float,
    m_a: float,
    c_a: float,
    k_a: float,
    k_p: float,
    k_i: float,
) -> float:
    """Achieved acceleration u_p'' of one channel (units of u per time^2).

    u_c, v_c: command and its rate; u_p, w, z: achieved motion, its rate, the PI integral state.
    """
    e = u_c - u_p
    v = k_p * e + k_i * z
    v_dot = k_p * (v_c - w) + k_i * e
    return (c_a * (v_dot - w) + k_a * (v - u_p)) / m_a


def transfer_function(act: Actuator, omega: np.ndarray | float) -> np.ndarray:
    """U_p/U_c = D_c(s)/D_p(s) at s = i omega (Eqs. 73-74); complex, shape of `omega`."""
    s = 1j * np.asarray(omega, dtype=float)
    d_c = (act.k_a + act.c_a * s) * (act.k_i + act.k_p * s)
    d_p = d_c + s * (act.m_a * s**2 + act.c_a * s + act.k_a)
    return np.asarray(d_c / d_p)


def initial_state(act: Actuator, u_c: np.ndarray, v_c: np.ndarray) -> np.ndarray:
    """Actuator state (u_p[3], w[3], z[3]) at rest on the command: no start-up transient."""
    u_c = np.asarray(u_c, dtype=float)
    return np.concatenate([u_c, np.asarray(v_c, dtype=float), u_c / act.k_i])


@njit(cache=True)
def _derivatives(coef, s, u_p, w, z, a, du, dw, dz):
    m_a, c_a, k_a, k_p, k_i = a[0], a[1], a[2], a[3], a[4]
    for i in range(u_p.shape[0]):
        u_c = 0.0
        v_c = 0.0
        for j in range(coef.shape[1] - 1, -1, -1):
            v_c = v_c * s + u_c
            u_c = u_c * s + coef[i, j]
        du[i] = w[i]
        dw[i] = pi_smd_acceleration(u_c, v_c, u_p[i], w[i], z[i], m_a, c_a, k_a, k_p, k_i)
        dz[i] = u_c - u_p[i]


@njit(cache=True)
def advance(dt, m, x, coef, a, acc):
    """Every channel's PI loop and actuator over one step: classical RK4 in m equal sub-steps.

    x: (3, n) = (u_p, w, z) per channel, updated in place; coef: (n, 6) command polynomial in the time
    s since the step's start (its derivative is the command rate); a = (m_a, c_a, k_a, k_p, k_i);
    acc: (n,) written with the achieved acceleration u_p'' at the end of the step.
    """
    n = x.shape[1]
    h = dt / m
    k = np.empty((4, 3, n))
    xt = np.empty((3, n))
    for step in range(m):
        s = step * h
        _derivatives(coef, s, x[0], x[1], x[2], a, k[0, 0], k[0, 1], k[0, 2])
        for r in range(3):
            for i in range(n):
                xt[r, i] = x[r, i] + 0.5 * h * k[0, r, i]
        _derivatives(coef, s + 0.5 * h, xt[0], xt[1], xt[2], a, k[1, 0], k[1, 1], k[1, 2])
        for r in range(3):
            for i in range(n):
                xt[r, i] = x[r, i] + 0.5 * h * k[1, r, i]
        _derivatives(coef, s + 0.5 * h, xt[0], xt[1], xt[2], a, k[2, 0], k[2, 1], k[2, 2])
        for r in range(3):
            for i in range(n):
                xt[r, i] = x[r, i] + h * k[2, r, i]
        _derivatives(coef, s + h, xt[0], xt[1], xt[2], a, k[3, 0], k[3, 1], k[3, 2])
        for r in range(3):
            for i in range(n):
                x[r, i] += h / 6.0 * (k[0, r, i] + 2.0 * k[1, r, i] + 2.0 * k[2, r, i] + k[3, r, i])
    _derivatives(coef, dt, x[0], x[1], x[2], a, k[0, 0], k[0, 1], k[0, 2])
    for i in range(n):
        acc[i] = k[0, 1, i]
