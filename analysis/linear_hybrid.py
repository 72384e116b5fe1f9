"""The linear structure's hybrid test in closed form (paper-notes N15): receptance, steady state,
the delay at which the hybrid loop goes unstable, and the emulator's own lockstep effect.

Notation. s [1/s] is the Laplace variable, omega [rad/s] a real frequency (s = i omega). For the
structure of `hybridlab.mechanics.linear` with n C masses:
    Z_C(s) = M s^2 + C s + K          (n, n) [N/m], the numerical chain,
    Z_P(s) = m_P s^2 + c_P s + k_P    [N/m], the specimen,
    B(s)   = the excitation per unit amplitude on the chain (n,): e_force_at [N/N] for a force, or
             (k_1 + c_1 s) e_0 [N/m] for a ground displacement.
An actuator with transfer function G(s) = X_P/X_C (achieved over commanded motion) closes the loop
through the load cell: (Z_C + Z_P G e e^T) X = B amplitude, e = e_{n-1} the interface mass. With
G = 1 that is the monolithic structure (for n = 1: 1/((m_C + m_P) s^2 + (c_C + c_P) s + k_C + k_P)).

A transfer function argument G is None (ideal, G = 1), a complex number, an array of G(i omega) at the
frequencies given, or a callable of the complex s (array in, array out).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq, newton

from hybridlab.errors import ConfigError
from hybridlab.mechanics.linear import LinearStructure
from hybridlab.mechanics.parameters import Actuator

TransferFunction = Callable[[np.ndarray], np.ndarray] | np.ndarray | complex | None


def pi_smd(act: Actuator, tau: float = 0.0) -> Callable[[np.ndarray], np.ndarray]:
    """The paper's PI-controlled spring-mass-damper actuator D_c(s)/D_p(s) (Eqs. 73-74,
    `mechanics.actuator`) times a pure delay exp(-s tau) [s]: a callable of complex s."""

    def G(s: np.ndarray) -> np.ndarray:
        s = np.asarray(s, dtype=complex)
        d_c = (act.k_a + act.c_a * s) * (act.k_i + act.k_p * s)
        d_p = d_c + s * (act.m_a * s**2 + act.c_a * s + act.k_a)
        return np.asarray(d_c / d_p * np.exp(-s * tau))

    return G


def pure_delay(tau: float) -> Callable[[np.ndarray], np.ndarray]:
    """An ideal actuator behind a pure delay: G(s) = exp(-s tau), tau [s]."""
    return lambda s: np.exp(-np.asarray(s, dtype=complex) * tau)


def _g(G: TransferFunction, s: np.ndarray) -> np.ndarray:
    if G is None:
        return np.ones_like(s)
    if callable(G):
        return np.asarray(G(s), dtype=complex) * np.ones_like(s)
    g = np.asarray(G, dtype=complex)
    if g.ndim and g.shape != s.shape:
        raise ConfigError(f"G has shape {g.shape}, expected one value per frequency {s.shape}")
    return g * np.ones_like(s)


def impedances(structure: LinearStructure, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Z_C (..., n, n), Z_P (...), B (..., n)) at the complex s (...)."""
    s = np.asarray(s, dtype=complex)
    M, C, K = structure.matrices()
    ss = s[..., None, None]
    Z_C = M * ss**2 + C * ss + K
    Z_P = structure.m_P * s**2 + structure.c_P * s + structure.k_P
    B = np.zeros((*s.shape, structure.n), dtype=complex)
    if structure.excitation == "ground":
        B[..., 0] = structure.k_C[0] + structure.c_C[0] * s
    else:
        B[..., structure.force_at] = 1.0
    return Z_C, Z_P, B


def receptance(
    structure: LinearStructure, omega: np.ndarray | float, G: TransferFunction = None
) -> np.ndarray:
    """X(i omega) per unit excitation amplitude of every C mass, shape (*omega.shape, n) [m/N or m/m];
    the last entry is the interface (X_C). G is the actuator's transfer function (module docstring)."""
    s = 1j * np.asarray(omega, dtype=float)
    Z_C, Z_P, B = impedances(structure, s)
    n = structure.n
    Z = Z_C.copy()
    Z[..., n - 1, n - 1] += Z_P * _g(G, s)
    return np.linalg.solve(Z, B[..., None])[..., 0]


def interface_receptance(
    structure: LinearStructure, omega: np.ndarray | float, G: TransferFunction = None
) -> np.ndarray:
    """X_C(i omega)/amplitude at the interface mass, shape of omega."""
    return receptance(structure, omega, G)[..., -1]


def reference_receptance(structure: LinearStructure, omega: np.ndarray | float) -> np.ndarray:
    """The exact (monolithic, G = 1) receptance of every C mass, (*omega.shape, n)."""
    return receptance(structure, omega, None)


def steady_state(
    structure: LinearStructure, G: TransferFunction = None, dof: int = -1
) -> tuple[float, float]:
    """(amplitude [m], phase [rad]) of mass `dof` at the structure's Omega: x(t) = a cos(Omega t + phase)."""
    h = complex(receptance(structure, structure.Omega, G)[dof]) * structure.amplitude
    return abs(h), float(np.angle(h))


def decay_rate(structure: LinearStructure) -> float:
    """sigma [1/s]: the slowest decay -Re(s) of the monolithic structure's free vibration (the poles of
    det(Z_C + Z_P e e^T) = 0), the rate at which a run's start-up transient dies out (0 if undamped)."""
    M, C, K = structure.matrices()
    n = structure.n
    M, C, K = M.copy(), C.copy(), K.copy()
    M[n - 1, n - 1] += structure.m_P
    C[n - 1, n - 1] += structure.c_P
    K[n - 1, n - 1] += structure.k_P
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]])
    return max(0.0, float(np.min(-np.linalg.eigvals(A).real)))


def loop_gain(structure: LinearStructure, omega: np.ndarray, G0: TransferFunction = None) -> np.ndarray:
    """The open loop L(i omega) = Z_P G0 [Z_C^-1]_{n-1,n-1}: the closed loop's characteristic
    equation is det Z_C (1 + L e^{-s tau}) = 0 for G = G0 e^{-s tau}. Shape of omega."""
    s = 1j * np.asarray(omega, dtype=float)
    Z_C, Z_P, _ = impedances(structure, s)
    return np.asarray(Z_P * _g(G0, s) * np.linalg.inv(Z_C)[..., -1, -1])


def characteristic(
    structure: LinearStructure, s: np.ndarray | complex, tau: float, G0: TransferFunction = None
) -> np.ndarray:
    """det(Z_C(s) + Z_P(s) G0(s) e^{-s tau} e e^T) at complex s: zero at the hybrid loop's poles.
    G0 must be None or a callable here (s is not on the imaginary axis)."""
    s = np.asarray(s, dtype=complex)
    Z_C, Z_P, _ = impedances(structure, s)
    Z = Z_C.copy()
    n = structure.n
    Z[..., n - 1, n - 1] += Z_P * _g(G0, s) * np.exp(-s * tau)
    return np.asarray(np.linalg.det(Z))


@dataclass(frozen=True)
class CriticalDelay:
    """The smallest delay tau [s] that puts a pole of the hybrid loop on the imaginary axis, at
    s = i omega [rad/s]; tau = inf if no delay does (|L| < 1 everywhere), 0 if any does (|L| >= 1
    at high frequency: a neutral loop, e.g. a specimen mass m_P >= m_C behind a pure delay)."""

    tau: float
    omega: float


def _frequency_grid(structure: LinearStructure) -> np.ndarray:
    M, _, K = structure.matrices()
    k = np.diag(K).max() + structure.k_P
    m = np.diag(M).min()
    w = np.sqrt(max(k, 1e-12) / m)
    return np.logspace(np.log10(w) - 4, np.log10(w) + 4, 40001)


def critical_delay(structure: LinearStructure, G0: TransferFunction = None) -> CriticalDelay:
    """Exact critical delay of the loop G = G0 e^{-s tau}, from the characteristic equation on the
    imaginary axis: |L(i omega)| = 1 and e^{-i omega tau} = -1/L(i omega) (`loop_gain`). The loop
    is assumed stable at tau = 0; G0 None or a callable of s."""
    w = _frequency_grid(structure)
    mag = np.abs(loop_gain(structure, w, G0)) - 1.0
    if mag[-1] >= 0.0:
        return CriticalDelay(0.0, float("inf"))
    best = CriticalDelay(float("inf"), float("nan"))
    for i in np.nonzero(np.sign(mag[:-1]) != np.sign(mag[1:]))[0]:
        wc = brentq(
            lambda x: float(abs(loop_gain(structure, np.array(x), G0)) - 1.0), w[i], w[i + 1], xtol=1e-14
        )
        phi = float(np.angle(-1.0 / loop_gain(structure, np.array(wc), G0)))
        tau = ((-phi) % (2 * np.pi)) / wc
        if tau < best.tau:
            best = CriticalDelay(tau, wc)
    return best


def critical_delay_approx(structure: LinearStructure, G0: TransferFunction = None) -> float:
    """tau [s] at which a mode's effective damping vanishes with e^{-s tau} ~ 1 - s tau: for n = 1
    c_eff = (c_C + c_P) - (k_P - m_P omega_n^2) tau = 0 (c - k_P tau for a massless specimen). For a
    chain, per undamped mode r (mass-normalised phi_r) c_r - phi_r,n^2 (k_P - m_P omega_r^2) tau.
    With an actuator G0 ~ |G0| e^{-i omega tau_a} at omega_r, k_P is scaled by |G0(i omega_r)| and
    G0's equivalent delay tau_a = -arg G0(i omega_r) / omega_r is subtracted."""
    M, C, K = structure.matrices()
    M, C, K = M.copy(), C.copy(), K.copy()
    M[-1, -1] += structure.m_P
    C[-1, -1] += structure.c_P
    K[-1, -1] += structure.k_P
    lam, phi = np.linalg.eig(np.linalg.solve(M, K))
    best = float("inf")
    for r in range(len(lam)):
        v = np.real(phi[:, r])
        v = v / np.sqrt(v @ M @ v)
        wr = float(np.sqrt(np.real(lam[r])))
        gain = v[-1] ** 2 * (structure.k_P - structure.m_P * wr**2)
        if gain <= 0:
            continue
        g0 = complex(_g(G0, np.array(1j * wr)))
        best = min(best, float(v @ C @ v) / (gain * abs(g0)) + float(np.angle(g0)) / wr)
    return best


def pole_near(structure: LinearStructure, tau: float, guess: complex, G0: TransferFunction = None) -> complex:
    """The pole of the hybrid loop with delay tau [s] nearest `guess` (secant iteration on
    `characteristic`): its real part is the growth rate [1/s] of that mode, its imaginary part the
    frequency [rad/s]."""

    def f(s: complex) -> complex:
        return complex(characteristic(structure, np.asarray(s), tau, G0))

    return complex(newton(f, complex(guess), x1=complex(guess) * (1 + 1e-4) + 1e-6, tol=1e-12, maxiter=200))


def lockstep_factor(omega: np.ndarray | float, dt: float, order: int = 1) -> np.ndarray:
    """The emulator's lockstep gain on the measured force: the commanding node integrates its step
    [t_k, t_k + dt] with the force extrapolated from the samples at t_k, t_k - dt, ... (order 0, 1, 2;
    paper-notes N13). For F = e^{i omega t} the extrapolated force is e^{i omega t} p(t mod dt); the
    mean of p over a step is this factor (the rest are aliases at omega + 2 pi j/dt, far above the
    structure). 1 + O((omega dt)^(order + 1)); shape of omega."""
    if order not in (0, 1, 2):
        raise ConfigError(f"order = {order!r} must be 0, 1 or 2")
    theta = np.asarray(omega, dtype=float)[..., None] * dt
    sig = (np.arange(64) + 0.5) / 64  # midpoint rule, exact enough for these smooth integrands
    z = np.exp(-1j * theta)  # a sample one step back, relative to the latest
    f0, f1, f2 = 1.0, z, z * z
    if order == 0:
        ext = f0 * np.ones_like(sig)
    elif order == 1:
        ext = f0 + sig * (f0 - f1)
    else:
        ext = f0 + sig * (3 * f0 - 4 * f1 + f2) / 2 + sig**2 * (f0 - 2 * f1 + f2) / 2
    return np.asarray(np.mean(ext * np.exp(-1j * theta * sig), axis=-1))


def emulated_receptance(
    structure: LinearStructure,
    omega: np.ndarray | float,
    G: TransferFunction,
    dt: float,
    order: int = 1,
    G_model: TransferFunction = None,
) -> np.ndarray:
    """X_C(i omega)/amplitude with the emulator's lockstep effect: the force the commanding node uses
    is the interface model's F_model = m_P s^2 G_model X_C (inside the step, exact; paper-notes N13)
    plus the extrapolated rest, E (F - F_model), E = `lockstep_factor`. G_model is the delay-free
    actuator the model copies (None: ideal); with m_P = 0 there is no model. Shape of omega."""
    omega = np.asarray(omega, dtype=float)
    s = 1j * omega
    Z_C, Z_P, B = impedances(structure, s)
    E = lockstep_factor(omega, dt, order)
    f_model = structure.m_P * s**2 * _g(G_model, s)
    n = structure.n
    Z = Z_C.copy()
    Z[..., n - 1, n - 1] += E * (Z_P * _g(G, s) - f_model) + f_model
    return np.asarray(np.linalg.solve(Z, B[..., None])[..., -1, 0])


def fit_harmonic(t: np.ndarray, x: np.ndarray, omega: float, window: float) -> tuple[float, float]:
    """(amplitude, phase [rad]) of x(t) ~ a cos(omega t + phase) + offset, least squares over the last
    `window` seconds of the samples t (m,) [s], x (m,)."""
    t, x = np.asarray(t, dtype=float), np.asarray(x, dtype=float)
    sel = t >= t[-1] - window - 1e-9
    if sel.sum() < 4:
        raise ConfigError(f"window = {window!r} s holds {sel.sum()} samples (expected at least 4)")
    A = np.column_stack([np.cos(omega * t[sel]), np.sin(omega * t[sel]), np.ones(sel.sum())])
    a, b, _ = np.linalg.lstsq(A, x[sel], rcond=None)[0]
    return float(np.hypot(a, b)), float(np.arctan2(-b, a))


@dataclass(frozen=True)
class LinearComparison:
    """A run of the linear structure against its closed form. Amplitudes [m], phases [rad] of the
    interface mass at the structure's Omega; delays [s]."""

    amplitude: float  # fitted from the run
    phase: float
    amplitude_closed: float  # the closed form with the run's actuator and delay
    phase_closed: float
    amplitude_emulated: float  # ... and the emulator's lockstep factor
    phase_emulated: float
    amplitude_exact: float  # the monolithic structure (ideal actuator)
    phase_exact: float
    tau_cr: float  # the actuator's critical delay: exact, and c_eff = 0
    tau_cr_approx: float

    @property
    def amplitude_error(self) -> float:
        """Relative amplitude error of the run against the closed form."""
        return self.amplitude / self.amplitude_closed - 1.0

    @property
    def phase_error(self) -> float:
        return self.phase - self.phase_closed


def compare_run(
    structure: LinearStructure,
    actuator: Actuator,
    t: np.ndarray,
    x: np.ndarray,
    *,
    delay: float = 0.0,
    dt: float = 1e-3,
    order: int = 1,
    window: float = 2.0,
) -> LinearComparison:
    """Fit the interface mass's samples x (m,) at t (m,) [s] over the last `window` s and set them
    beside the closed form for the paper's PI-SMD `actuator` behind `delay` [s], the same with the
    lockstep factor of step dt [s] and force extrapolation `order`, and the exact structure."""
    G = pi_smd(actuator, delay)
    a, ph = fit_harmonic(t, x, structure.Omega, window)
    ac, pc = steady_state(structure, G)
    h = complex(emulated_receptance(structure, structure.Omega, G, dt, order, pi_smd(actuator)))
    h *= structure.amplitude
    ae, pe = steady_state(structure)
    cr = critical_delay(structure, pi_smd(actuator))
    return LinearComparison(
        a,
        ph,
        ac,
        pc,
        abs(h),
        float(np.angle(h)),
        ae,
        pe,
        cr.tau,
        critical_delay_approx(structure, pi_smd(actuator)),
    )
