"""A servo-hydraulic actuator under a proportional displacement controller, the alternative to the
paper's spring-mass-damper (the transfer-system model of the real-time hybrid simulation
benchmark, Silva et al. 2020), one per interface channel.

The loop, in the actuator's own stroke x (the channel's pose less its pose when the specimen was
installed: the actuator is zeroed there, paper-notes N16):

    u = K (x_d - x_m)                        proportional servo-controller, x_m the measured stroke
    q'' + b1 q' + b2 q = a1b0 u              servo-valve and flow, G_s = a1 b0 / (s^2 + b1 s + b2)
    f' + a3 f = q - a2 x'                    actuator chamber, G_a = 1 / (s + a3); a2 s is the
                                             control-structure interaction (the piston's own flow)
    m_s x'' + c_s x' + k_s x = f             the specimen as the transfer system sees it (identified)

with state (x, x', f, q, q'). X/X_d = K G / (1 + K G), G = G_s G_a / (m_s s^2 + c_s s + k_s + a2 s G_a).
Like the paper's model (Eqs. 73-74) the loop is linear in the command and is not loaded by the real
substructure's reaction; unlike it, its DC gain is not one (a P controller on a leaking actuator).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
from numba import njit

from hybridlab.errors import ConfigError

N_STATE = 5
STATE_NAMES = ("x", "x_d", "f", "q", "q_d")


@dataclass(frozen=True)
class ServoHydraulic:
    """Parameters of the loop above (SI; stroke in the channel's unit). The defaults follow the
    benchmark's identified plant with K = 1.2: a DC gain of 0.985, about 21 ms of delay up to 10 rad/s
    and a lightly damped oil-column mode near 420 rad/s."""

    a1b0: float = 2.13e13
    a2: float = 4.23e6
    a3: float = 3.3
    b1: float = 425.0
    b2: float = 1.0e5
    m_s: float = 29.1
    c_s: float = 114.6
    k_s: float = 1.19e6
    gain: float = 1.2

    def __post_init__(self) -> None:
        problems = [
            f"servo.{f.name} = {getattr(self, f.name)!r} must be a positive finite number"
            for f in fields(self)
            if isinstance(getattr(self, f.name), bool)
            or not isinstance(getattr(self, f.name), int | float)
            or not math.isfinite(getattr(self, f.name))
            or getattr(self, f.name) <= 0
        ]
        if problems:
            raise ConfigError(problems)
        worst = float(np.max(np.linalg.eigvals(state_space(self)[0]).real))
        if worst >= 0:
            raise ConfigError(
                f"servo: the closed servo loop is unstable (a pole at real part {worst:.3g} 1/s); "
                f"lower servo.gain = {self.gain!r}"
            )


def state_space(p: ServoHydraulic) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A (5, 5), B (5,), C (3, 5)): state' = A state + B x_d; C state = (x, x', x'')."""
    A = np.zeros((N_STATE, N_STATE))
    B = np.zeros(N_STATE)
    A[0, 1] = 1.0
    A[1, 0], A[1, 1], A[1, 2] = -p.k_s / p.m_s, -p.c_s / p.m_s, 1.0 / p.m_s
    A[2, 1], A[2, 2], A[2, 3] = -p.a2, -p.a3, 1.0
    A[3, 4] = 1.0
    A[4, 0], A[4, 3], A[4, 4] = -p.a1b0 * p.gain, -p.b2, -p.b1
    B[4] = p.a1b0 * p.gain
    C = np.zeros((3, N_STATE))
    C[0, 0] = C[1, 1] = 1.0
    C[2] = A[1]
    return A, B, C


def transfer_function(p: ServoHydraulic, omega: np.ndarray | float) -> np.ndarray:
    """X/X_d at s = i omega, closed form; complex, shape of `omega`."""
    s = 1j * np.asarray(omega, dtype=float)
    g_s = p.a1b0 / (s**2 + p.b1 * s + p.b2)
    g_a = 1.0 / (s + p.a3)
    g = g_s * g_a / (p.m_s * s**2 + p.c_s * s + p.k_s + p.a2 * s * g_a)
    return np.asarray(p.gain * g / (1.0 + p.gain * g))


def rest_on_ramp(A: np.ndarray, B: np.ndarray, u0: float, v0: float) -> np.ndarray:
    """The state that follows the command u0 + v0 t from t = 0 with no transient (shape (n,)).

    For state' = A state + B u and u = u0 + v0 t, state = P + Q t with Q = -A^-1 B v0 and
    P = A^-1 (Q - B u0) is the forced response; starting on it starts the run without a jolt.
    """
    q = -np.linalg.solve(A, B * v0)
    return np.asarray(np.linalg.solve(A, q - B * u0))


@njit(cache=True)
def _rates(A, B, coef, s, x, dx):
    n_state, n = x.shape
    for i in range(n):
        u = 0.0
        for j in range(coef.shape[1] - 1, -1, -1):
            u = u * s + coef[i, j]
        for r in range(n_state):
            acc = B[r] * u
            for c in range(n_state):
                acc += A[r, c] * x[c, i]
            dx[r, i] = acc


@njit(cache=True)
def advance(dt, m, x, coef, A, B, C, out):
    """Every channel's loop over one step: classical RK4 in m equal sub-steps.

    x: (5, n) states, updated in place; coef: (n, 6) desired-stroke polynomial in the time s since the
    step's start; A, B, C from `state_space`; out: (3, n) written with (x, x', x'') at the step's end.
    """
    n_state, n = x.shape
    h = dt / m
    k = np.empty((4, n_state, n))
    xt = np.empty((n_state, n))
    for step in range(m):
        s = step * h
        _rates(A, B, coef, s, x, k[0])
        for r in range(n_state):
            for i in range(n):
                xt[r, i] = x[r, i] + 0.5 * h * k[0, r, i]
        _rates(A, B, coef, s + 0.5 * h, xt, k[1])
        for r in range(n_state):
            for i in range(n):
                xt[r, i] = x[r, i] + 0.5 * h * k[1, r, i]
        _rates(A, B, coef, s + 0.5 * h, xt, k[2])
        for r in range(n_state):
            for i in range(n):
                xt[r, i] = x[r, i] + h * k[2, r, i]
        _rates(A, B, coef, s + h, xt, k[3])
        for r in range(n_state):
            for i in range(n):
                x[r, i] += h / 6.0 * (k[0, r, i] + 2.0 * k[1, r, i] + 2.0 * k[2, r, i] + k[3, r, i])
    for r in range(3):
        for i in range(n):
            acc = 0.0
            for c in range(n_state):
                acc += C[r, c] * x[c, i]
            out[r, i] = acc
