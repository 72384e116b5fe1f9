"""The linear structure's node equations (paper-notes N15), in numba, with the interface of the
crane's generated node modules (`mechanics/generated/node_*`), so `hybridlab.nodes.roles.substructure` runs
them unchanged.

p is the parameter vector of `hybridlab.mechanics.linear.PARAMETERS` (read by position below).

Side C ("computational", commands the joint "base"): y = (x[n], v[n], model actuator u_p[3], w[3], z[3])
[m, m/s]; inp[3] = the measured force (F_x, F_y, M_z) [N] (F_x acts as -F_x on the last mass; F_y, M_z
are zero by the channel convention); cmd[9] = the interface pose (x_C, 0, 0), rate (x_C', 0, 0) and
the interface model's force madd u_m'' (paper-notes N13); lam[0].

Side P ("physical", follows "base"): y = (x_P, x_P'); inp[9] = the achieved pose, rate and
acceleration (x, y, delta, ..._d, ..._dd); x_P is driven to them with the Baumgarte rate omega_c
(paper-notes N9); lam[3] = the load cell (m_P x_P'' + c_P x_P' + k_P x_P, 0, 0) [N]; cmd[0].

Input polynomials coef[N_COEF, 6] as in the generated modules: row r is sum_j coef[r, j] s^j in the
time s since the step's start; pose rows come first (P side: 3 rows), force rows after (C side: 3).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from hybridlab.mechanics.actuator import pi_smd_acceleration
from hybridlab.mechanics.linear import JOINT, PARAMETERS

SIDE_C, SIDE_P = 0, 1


@njit(cache=True)
def excitation(t, p, f):
    """Adds the excitation's force at time t [s] to f[n] [N]: amplitude cos(Omega t) on mass
    force_at, or a ground displacement amplitude cos(Omega t) [m] through k_1 and c_1."""
    a, w = p[10], p[11]
    if p[12] > 0.5:
        f[0] += p[5] * a * math.cos(w * t) - p[3] * a * w * math.sin(w * t)
    else:
        f[int(p[13])] += a * math.cos(w * t)


@njit(cache=True)
def chain_forces(x, v, p, f):
    """Writes the springs' and dampers' forces on the C masses into f[n] [N]."""
    n = x.shape[0]
    f[0] = -p[5] * x[0] - p[3] * v[0]
    if n == 2:
        s = p[6] * (x[1] - x[0]) + p[4] * (v[1] - v[0])
        f[0] += s
        f[1] = -s


@njit(cache=True)
def evaluate_C(t, y, p, inp, madd, dy, lam, cmd):
    """Writes dy[2n + 9], cmd[9] (lam is empty): the chain with -inp[0] on its last mass."""
    n = int(p[0])
    x = y[0:n]
    v = y[n : 2 * n]
    f = np.empty(n)
    chain_forces(x, v, p, f)
    excitation(t, p, f)
    pos = np.zeros(3)
    vel = np.zeros(3)
    pos[0] = x[n - 1]
    vel[0] = v[n - 1]
    am = np.empty(3)
    o = 2 * n
    for i in range(3):
        cmd[i] = pos[i]
        cmd[3 + i] = vel[i]
        am[i] = pi_smd_acceleration(
            pos[i], vel[i], y[o + i], y[o + 3 + i], y[o + 6 + i], p[14], p[15], p[16], p[17], p[18]
        )
        dy[o + i] = y[o + 3 + i]
        dy[o + 3 + i] = am[i]
        dy[o + 6 + i] = pos[i] - y[o + i]
    for i in range(3):
        cmd[6 + i] = madd[0, i, 0] * am[0] + madd[0, i, 1] * am[1] + madd[0, i, 2] * am[2]
    f[n - 1] -= inp[0] + cmd[6]
    for i in range(n):
        dy[i] = v[i]
        dy[n + i] = f[i] / p[1 + i]


@njit(cache=True)
def evaluate_P(t, y, p, inp, madd, dy, lam, cmd):
    """Writes dy[2] and lam[3]: x_P driven to inp's pose, the load cell's reaction."""
    wc = p[19]
    a = inp[6] - 2.0 * wc * (y[1] - inp[3]) - wc * wc * (y[0] - inp[0])
    dy[0] = y[1]
    dy[1] = a
    lam[0] = p[7] * a + p[8] * y[1] + p[9] * y[0]
    lam[1] = 0.0
    lam[2] = 0.0


@njit(cache=True)
def evaluate(side, t, y, p, inp, madd, dy, lam, cmd):
    if side == SIDE_C:
        evaluate_C(t, y, p, inp, madd, dy, lam, cmd)
    else:
        evaluate_P(t, y, p, inp, madd, dy, lam, cmd)


@njit(cache=True)
def inputs_at(coef, s, inp, nf):
    """inp at time s into the step from coef; the first 3 nf rows are poses (value, rate, accel.)."""
    for r in range(coef.shape[0]):
        v = 0.0
        d1 = 0.0
        d2 = 0.0
        for j in range(coef.shape[1] - 1, -1, -1):
            d2 = d2 * s + 2.0 * d1
            d1 = d1 * s + v
            v = v * s + coef[r, j]
        if r < 3 * nf:
            a = 9 * (r // 3) + r % 3
            inp[a] = v
            inp[a + 3] = d1
            inp[a + 6] = d2
        else:
            inp[9 * nf + r - 3 * nf] = v


@njit(cache=True)
def advance(side, t0, dt, m, y, p, coef, madd, lam, cmd, n_input):
    """Classical RK4 in m equal sub-steps over [t0, t0 + dt], y updated in place; lam and cmd are the
    outputs at t0 + dt with the inputs there (as the generated modules' advance)."""
    nf = 1 if side == SIDE_P else 0
    h = dt / m
    ns = y.shape[0]
    inp = np.empty(n_input)
    k1 = np.empty(ns)
    k2 = np.empty(ns)
    k3 = np.empty(ns)
    k4 = np.empty(ns)
    yt = np.empty(ns)
    lt = np.empty(lam.shape[0])
    ct = np.empty(cmd.shape[0])
    for i in range(m):
        s = i * h
        inputs_at(coef, s, inp, nf)
        evaluate(side, t0 + s, y, p, inp, madd, k1, lt, ct)
        inputs_at(coef, s + 0.5 * h, inp, nf)
        for j in range(ns):
            yt[j] = y[j] + 0.5 * h * k1[j]
        evaluate(side, t0 + s + 0.5 * h, yt, p, inp, madd, k2, lt, ct)
        for j in range(ns):
            yt[j] = y[j] + 0.5 * h * k2[j]
        evaluate(side, t0 + s + 0.5 * h, yt, p, inp, madd, k3, lt, ct)
        inputs_at(coef, s + h, inp, nf)
        for j in range(ns):
            yt[j] = y[j] + h * k3[j]
        evaluate(side, t0 + s + h, yt, p, inp, madd, k4, lt, ct)
        for j in range(ns):
            y[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
    inputs_at(coef, dt, inp, nf)
    evaluate(side, t0 + dt, y, p, inp, madd, k1, lam, cmd)


@njit(cache=True)
def energy_C(x, v, p):
    """(T, U) [J] of the C chain at positions x[n], rates v[n]."""
    n = x.shape[0]
    T = 0.0
    for i in range(n):
        T += 0.5 * p[1 + i] * v[i] * v[i]
    U = 0.5 * p[5] * x[0] * x[0]
    if n == 2:
        U += 0.5 * p[6] * (x[1] - x[0]) ** 2
    return T, U


@njit(cache=True)
def energy_P(x, v, p):
    """(T, U) [J] of the specimen at x_P, x_P'."""
    return 0.5 * p[7] * v * v, 0.5 * p[9] * x * x


class LinearNode:
    """One side's equations with the generated node modules' API (COORDINATES, FOLLOWS, COMMANDS,
    SYSTEM_INDEX, N_STATE, N_INPUT, N_COEF, PARAMETERS; evaluate, advance, energy)."""

    PARAMETERS = PARAMETERS

    def __init__(self, side: str, n: int) -> None:
        if side not in ("C", "P"):
            raise ValueError(f"side {side!r}")
        self.side = SIDE_C if side == "C" else SIDE_P
        self.n = n
        if side == "C":
            self.COORDINATES = tuple(f"x_{i + 1}" for i in range(n))
            self.SYSTEM_INDEX = tuple(range(n))
            self.FOLLOWS: tuple[str, ...] = ()
            self.COMMANDS: tuple[str, ...] = (JOINT,)
            self.N_STATE, self.N_INPUT = 2 * n + 9, 3
        else:
            self.COORDINATES = ("x_P",)
            self.SYSTEM_INDEX = (n,)
            self.FOLLOWS, self.COMMANDS = (JOINT,), ()
            self.N_STATE, self.N_INPUT = 2, 9
        self.NQ = len(self.COORDINATES)
        self.N_COEF = 3

    def evaluate(self, t, y, p, inp, madd, dy, lam, cmd) -> None:
        evaluate(self.side, t, y, p, inp, madd, dy, lam, cmd)

    def advance(self, t0, dt, m, y, p, coef, madd, lam, cmd) -> None:
        advance(self.side, t0, dt, m, y, p, coef, madd, lam, cmd, self.N_INPUT)

    def energy(self, t: float, y: np.ndarray, p: np.ndarray) -> tuple[float, float]:
        """(T, U) [J] of this side's bodies (the interface model's states excluded)."""
        if self.side == SIDE_C:
            T, U = energy_C(y[: self.n], y[self.n : 2 * self.n], p)
        else:
            T, U = energy_P(y[0], y[1], p)
        return float(T), float(U)
