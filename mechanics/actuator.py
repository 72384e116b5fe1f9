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
