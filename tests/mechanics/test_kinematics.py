"""The generated energies against an independent numpy model of Eqs. (10)-(25), velocities by finite
differences of the positions (paper-notes N1, N2)."""

from __future__ import annotations

import numpy as np
import pytest

from hybridlab.mechanics.generated import body_support_cabin_boom as rs_body
from hybridlab.mechanics.parameters import CraneParameters
from hybridlab.mechanics.systems import load_system


def rot_z(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])  # Eq. (21)


def frames(v: dict[str, float], q: dict[str, float], ug: np.ndarray) -> dict[str, np.ndarray]:
    """Positions and rotations of Eqs. (10)-(25) from the reference coordinates."""
    u = [q[f"u{i}"] for i in range(1, 9)]
    x_s = np.array([(u[0] + u[4]) / 2 + ug[0], (u[2] + u[6]) / 2 + ug[1], v["l_q"]])  # Eq. (11)
    delta = ((u[0] - u[4]) / v["l_x"] + (u[2] - u[6]) / v["l_y"]) / 4  # Eq. (18)
    R1 = rot_z(v["alpha"] + delta)
    c, s = np.cos(v["beta"] + q["gamma"]), np.sin(v["beta"] + q["gamma"])
    B = R1 @ np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])  # b_i = R2 r_i, Eqs. (20), (22)
    x_r = x_s + np.array([0, 0, v["l_r"]])  # Eq. (12)
    x_a = x_r + v["l_ax"] * R1[:, 0] + np.array([0, 0, v["l_az"]])  # Eq. (13)
    x_b = x_a + v["l_b"] * B[:, 0]  # Eq. (14)
    x_t = x_b + v["l_t"] * B[:, 0]  # Eq. (15)
    ph, th, R = q["phi"], q["theta"], v["R_0"] + q["dR"]
    e_R = np.array([np.cos(th) * np.sin(ph), np.cos(ph), -np.sin(th) * np.sin(ph)])  # Eq. (23)
    return {"x_r": x_r, "x_b": x_b, "x_m": x_t + R * e_R, "R1": R1, "B": B, "u": np.array(u)}


def reference_energy(
    v: dict[str, float], q0: np.ndarray, qd: np.ndarray, g: np.ndarray
) -> tuple[float, float]:
    names = rs_body.COORDINATES
    h = 1e-6

    def at(t: float) -> dict[str, np.ndarray]:
        qt = dict(zip(names, q0 + t * qd, strict=True))
        return frames(v, qt, g[:2] + t * g[2:4])

    f0, fp, fm = at(0.0), at(h), at(-h)

    def d(key: str) -> np.ndarray:
        return (fp[key] - fm[key]) / (2 * h)

    T = 0.5 * v["m_m"] * d("x_m") @ d("x_m") + 0.5 * v["m_b"] * d("x_b") @ d("x_b")
    T += 0.5 * v["m_r"] * d("x_r") @ d("x_r")
    for key, J in (("R1", np.diag([0.0, 0.0, v["J_r3"]])), ("B", np.diag([v["J_b1"], v["J_b2"], v["J_b3"]]))):
        W = d(key) @ f0[key].T  # skew(omega)
        w = f0[key].T @ np.array([W[2, 1], W[0, 2], W[1, 0]])  # body-frame components
        T += 0.5 * w @ J @ w
    ud = d("u")
    M = np.diag([v["M_1"], v["M_2"]])
    for j in range(4):  # total velocity: relative + ground along the frame's direction (N1)
        ut = ud[2 * j : 2 * j + 2] + g[2 + (j % 2)]
        T += 0.5 * ut @ M @ ut
    K = np.array([[v["K_11"], v["K_12"]], [v["K_12"], v["K_22"]]])
    u = f0["u"]
    U = sum(0.5 * u[2 * j : 2 * j + 2] @ K @ u[2 * j : 2 * j + 2] for j in range(4))
    U += v["g"] * (v["m_m"] * f0["x_m"][2] + v["m_b"] * f0["x_b"][2] + v["m_r"] * f0["x_r"][2])
    U += 0.5 * v["k_m"] * q0[names.index("dR")] ** 2 + 0.5 * v["k_b"] * q0[names.index("gamma")] ** 2
    return float(T), float(U)


@pytest.mark.parametrize("seed", range(5))
def test_generated_energy_matches_independent_model(seed: int, paper: CraneParameters) -> None:
    rng = np.random.default_rng(seed)
    v = paper.symbol_values()
    p = load_system("RS").parameter_vector(paper)
    n = len(rs_body.COORDINATES)
    q = rng.normal(scale=0.05, size=n)
    q[rs_body.COORDINATES.index("phi")] += 1.3
    q[rs_body.COORDINATES.index("theta")] += 1.4
    qd = rng.normal(size=n)
    g = np.concatenate([rng.normal(size=4), np.zeros(2)])
    T, U = rs_body.energy(q, qd, g, p)
    T_ref, U_ref = reference_energy(v, q, qd, g)
    assert T == pytest.approx(T_ref, rel=1e-8)
    assert U == pytest.approx(U_ref, rel=1e-12)


def test_rigid_ground_translation_carries_everything(paper: CraneParameters) -> None:
    """u = 0 and the ground moving at V: every mass moves with the ground (Eq. 33 as printed fails).

    Each planar frame carries its masses along its own direction only: frames 1 and 3 along E1,
    frames 2 and 4 along E2, so 2 (M_top + M_bottom) moves in each direction.
    """
    p = load_system("RS").parameter_vector(paper)
    n = len(rs_body.COORDINATES)
    q = np.zeros(n)
    q[rs_body.COORDINATES.index("phi")] = q[rs_body.COORDINATES.index("theta")] = 1.47
    V = np.array([0.3, -0.7])
    T, _ = rs_body.energy(q, np.zeros(n), np.array([1.0, 0.1, *V, 0.0, 0.0]), p)
    m = paper.inertias
    total = 2 * (m.M_top + m.M_bottom) + m.m_r + m.m_b + m.m_m
    assert T == pytest.approx(0.5 * total * V @ V, rel=1e-12)


def test_printed_payload_velocities_are_typos(paper: CraneParameters) -> None:
    """Eq. (32) and Eq. (65) differ from each other and from the derivative of Eq. (16)."""
    v = paper.symbol_values()
    names = rs_body.COORDINATES
    q0 = np.zeros(len(names))
    q0[names.index("phi")], q0[names.index("theta")] = 1.2, 0.9
    qd = np.zeros(len(names))
    qd[names.index("phi")], qd[names.index("theta")] = 0.4, -0.3
    h = 1e-6

    def x_m(t: float) -> np.ndarray:
        return frames(v, dict(zip(names, q0 + t * qd, strict=True)), np.zeros(2))["x_m"]

    v_fd = (x_m(h) - x_m(-h)) / (2 * h)  # the boom tip is at rest here, so v_m is the cable's part
    ph, th, R = 1.2, 0.9, v["R_0"]
    e_phi = np.array([np.cos(th) * np.cos(ph), -np.sin(ph), -np.sin(th) * np.cos(ph)])  # Eq. (24)
    e_th = np.array([-np.sin(th), 0.0, -np.cos(th)])  # Eq. (25)
    derived = R * 0.4 * e_phi + R * np.sin(ph) * -0.3 * e_th
    eq32 = R * -0.3 * e_th + R * np.sin(ph) * -0.3 * e_phi
    eq65 = R * -0.3 * e_phi + R * np.sin(ph) * -0.3 * e_th
    assert np.allclose(v_fd, derived, atol=1e-8)
    assert not np.allclose(v_fd, eq32, atol=1e-3)
    assert not np.allclose(v_fd, eq65, atol=1e-3)
