"""The three substructures of the crane, symbolically (sympy): kinetic energy T, potential energy U,
Rayleigh dissipation D and the pose each hands to the next one (paper, Eqs. 5-35).

Only `hybridlab.mechanics.derive` imports this module. Every velocity is derived by differentiating a
position (`Kinematics.ddt`), never copied from the paper (paper-notes N2).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import sympy as sp

# Ground motion (Eq. 10) and its first two derivatives: the generated code's `g` argument, in this order.
GROUND = sp.symbols("u_g1 u_g2 ud_g1 ud_g2 udd_g1 udd_g2")
u_g1, u_g2, ud_g1, ud_g2, udd_g1, udd_g2 = GROUND

P = {
    name: sp.Symbol(name)
    for name in [
        "l_x",
        "l_y",
        "l_r",
        "l_ax",
        "l_az",
        "l_b",
        "l_t",
        "R_0",
        "l_q",
        "M_1",
        "M_2",
        "m_r",
        "m_b",
        "m_m",
        "J_r3",
        "J_b1",
        "J_b2",
        "J_b3",
        "K_11",
        "K_12",
        "K_22",
        "C_11",
        "C_12",
        "C_22",
        "k_b",
        "k_m",
        "c_b",
        "c_m",
        "g",
        "alpha",
        "beta",
    ]
}

Pose = tuple[sp.Expr, sp.Expr, sp.Expr]  # (x, y, delta): E1, E2 position and rotation about E3


@dataclass
class Kinematics:
    """Generalized coordinates q, their rates qd, and the total time derivative along them."""

    q: list[sp.Symbol] = field(default_factory=list)
    qd: list[sp.Symbol] = field(default_factory=list)

    def add(self, names: Sequence[str]) -> list[sp.Symbol]:
        new = [sp.Symbol(n) for n in names]
        self.q += new
        self.qd += [sp.Symbol(f"{n}_d") for n in names]
        return new

    def rate(self, s: sp.Symbol) -> sp.Symbol:
        return self.qd[self.q.index(s)]

    def ddt(self, expr: sp.Expr) -> sp.Expr:
        """d/dt of expr(q, qd, ground) without the q'' terms (exact for expressions free of qd)."""
        out = sum((sp.diff(expr, qi) * qdi for qi, qdi in zip(self.q, self.qd, strict=True)), sp.S.Zero)
        for x, xd in ((u_g1, ud_g1), (u_g2, ud_g2), (ud_g1, udd_g1), (ud_g2, udd_g2)):
            out += sp.diff(expr, x) * xd
        return out


def _dot(a: Sequence[sp.Expr], b: Sequence[sp.Expr]) -> sp.Expr:
    return sum((x * y for x, y in zip(a, b, strict=True)), sp.S.Zero)


@dataclass
class Energies:
    T: sp.Expr = sp.S.Zero
    U: sp.Expr = sp.S.Zero
    D: sp.Expr = sp.S.Zero


def support(kin: Kinematics, e: Energies) -> Pose:
    """Support structure, four two-storey frames u_j = [u_{2j-1}, u_{2j}] (Eqs. 7-9, 17, 18).

    Frames 1 and 3 (u1, u2, u5, u6) move along E1 with the ground's u_g1, frames 2 and 4 along E2 with
    u_g2: the total velocity is relative plus ground (Eqs. 66/151, not Eq. 33; paper-notes N1). Returns
    the cabin base pose (x_s, y_s, delta) of Eq. (18).
    """
    u = kin.add([f"u{i}" for i in range(1, 9)])
    M = sp.diag(P["M_1"], P["M_2"])
    K = sp.Matrix([[P["K_11"], P["K_12"]], [P["K_12"], P["K_22"]]])
    C = sp.Matrix([[P["C_11"], P["C_12"]], [P["C_12"], P["C_22"]]])
    for j in range(4):
        uj = sp.Matrix(u[2 * j : 2 * j + 2])
        ud = sp.Matrix([kin.rate(s) for s in u[2 * j : 2 * j + 2]])
        v_ground = ud_g1 if j % 2 == 0 else ud_g2  # j = 0, 2 are the paper's frames 1, 3
        ut = ud + sp.Matrix([v_ground, v_ground])
        e.T += (ut.T * M * ut)[0] / 2
        e.U += (uj.T * K * uj)[0] / 2
        e.D += (ud.T * C * ud)[0] / 2
    x_s = (u[0] + u[4]) / 2 + u_g1
    y_s = (u[2] + u[6]) / 2 + u_g2
    delta = ((u[0] - u[4]) / P["l_x"] + (u[2] - u[6]) / P["l_y"]) / 4
    return (x_s, y_s, delta)


def cabin(kin: Kinematics, e: Energies, base: Pose) -> Pose:
    """Rigid cabin on its base pose (Eqs. 11-13, 34). Returns the boom pivot pose (x_a, y_a, delta), Eq. (90).

    Its centre of mass is l_r above the base, on the rotation axis, so only J_r3 enters T.
    """
    x, y, d = base
    vx, vy, wd = kin.ddt(x), kin.ddt(y), kin.ddt(d)
    e.T += P["m_r"] * (vx**2 + vy**2) / 2 + P["J_r3"] * wd**2 / 2
    e.U += P["m_r"] * P["g"] * (P["l_q"] + P["l_r"])
    a = P["alpha"] + d
    return (x + P["l_ax"] * sp.cos(a), y + P["l_ax"] * sp.sin(a), d)


def boom(kin: Kinematics, e: Energies, pivot: Pose) -> None:
    """Flexible boom (angle gamma) with the payload on an extensible cable (R, phi, theta), Eqs. 13-35."""
    # The cable length enters as its stretch dR = R - R_0 (a coordinate of size ~1e-7 rather than ~3):
    # k_m (R - R_0) then carries no rounding of R, which otherwise floors the achievable tolerance.
    dR, phi, theta, gamma = kin.add(["dR", "phi", "theta", "gamma"])
    R = P["R_0"] + dR
    x, y, d = pivot
    z_a = P["l_q"] + P["l_r"] + P["l_az"]
    a, psi = P["alpha"] + d, P["beta"] + gamma
    r1 = (sp.cos(a), sp.sin(a), sp.S.Zero)
    r2 = (-sp.sin(a), sp.cos(a), sp.S.Zero)
    r3 = (sp.S.Zero, sp.S.Zero, sp.S.One)
    b1 = tuple(sp.cos(psi) * r1[i] + sp.sin(psi) * r3[i] for i in range(3))  # b_i = R_2 r_i, Eq. (20)
    b3 = tuple(-sp.sin(psi) * r1[i] + sp.cos(psi) * r3[i] for i in range(3))
    e_R = (sp.cos(theta) * sp.sin(phi), sp.cos(phi), -sp.sin(theta) * sp.sin(phi))  # Eq. (23)
    x_a = (x, y, z_a)
    x_b = tuple(x_a[i] + P["l_b"] * b1[i] for i in range(3))
    x_t = tuple(x_b[i] + P["l_t"] * b1[i] for i in range(3))
    x_m = tuple(x_t[i] + R * e_R[i] for i in range(3))
    v_b = [kin.ddt(c) for c in x_b]
    v_m = [kin.ddt(c) for c in x_m]
    # omega_b = -(beta' + gamma') r2 + (alpha' + delta') E3, Eq. (35), alpha and beta constant.
    w = tuple(-kin.rate(gamma) * r2[i] + kin.ddt(d) * r3[i] for i in range(3))
    J = (P["J_b1"], P["J_b2"], P["J_b3"])
    w_b = (_dot(w, b1), _dot(w, r2), _dot(w, b3))  # components in the boom basis b_i
    e.T += P["m_b"] * _dot(v_b, v_b) / 2 + P["m_m"] * _dot(v_m, v_m) / 2
    e.T += sum((J[i] * w_b[i] ** 2 for i in range(3)), sp.S.Zero) / 2
    e.U += P["m_b"] * P["g"] * x_b[2] + P["m_m"] * P["g"] * x_m[2]
    e.U += P["k_m"] * dR**2 / 2 + P["k_b"] * gamma**2 / 2
    e.D += P["c_m"] * kin.rate(dR) ** 2 / 2 + P["c_b"] * kin.rate(gamma) ** 2 / 2
