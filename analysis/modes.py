"""Natural frequencies of the linearised crane and the spectrum of its unforced free vibration.

`linear_modes` linearises y' = f(y) about the static equilibrium (gravity only, no ground motion) and
returns the eigenvalues as natural frequencies and damping ratios. `free_vibration_peaks` is the
paper's Fig. 16 set-up (Sec. 4.3): u_g2 = 0, Table A.5 initial conditions, the spectrum of the response.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
from scipy.signal import find_peaks

from hybridlab.analysis.monolithic import STATE_COORDINATES, SolverOptions, simulate
from hybridlab.errors import RunError
from hybridlab.mechanics.parameters import CraneParameters
from hybridlab.mechanics.systems import System, load_system


@dataclass(frozen=True)
class Mode:
    omega: float  # undamped natural frequency |lambda|, rad per unit time
    zeta: float  # damping ratio -Re(lambda)/|lambda|
    omega_d: float  # damped frequency Im(lambda)
    dominant: str  # coordinate (or actuator state) with the largest share of the eigenvector


def _jacobian(sys_: System, y: np.ndarray, p: np.ndarray, ideal: bool) -> np.ndarray:
    fun = sys_.module.rhs_ideal if ideal else sys_.module.rhs
    n = y.size
    J = np.empty((n, n))
    f0, f1 = np.empty(n), np.empty(n)
    for j in range(n):
        h = 1e-6 * max(1.0, abs(y[j]))
        yp, ym = y.copy(), y.copy()
        yp[j] += h
        ym[j] -= h
        fun(0.0, yp, p, f0)
        fun(0.0, ym, p, f1)
        J[:, j] = (f0 - f1) / (2 * h)
    return J


def _zero_accelerations(
    sys_: System, p: np.ndarray, y: np.ndarray, idx: list[int], *, tol: float, iterations: int, what: str
) -> np.ndarray:
    """Newton on the coordinates `idx` of `y` until their accelerations vanish (rates kept)."""
    nq = sys_.nq
    rows = [nq + i for i in idx]
    f = np.empty_like(y)
    for _ in range(iterations):
        sys_.module.rhs_ideal(0.0, y, p, f)
        acc = f[rows]
        if np.max(np.abs(acc)) < tol:
            return y
        J = _jacobian(sys_, y, p, True)[np.ix_(rows, idx)]
        y[idx] -= np.linalg.lstsq(J, acc, rcond=None)[0]
    raise RunError(f"{sys_.name}: {what} not found (residual {np.max(np.abs(acc)):.3g})")


def static_equilibrium(sys_: System, params: CraneParameters) -> np.ndarray:
    """State at rest under gravity with no ground motion, by Newton on the accelerations."""
    y = sys_.initial_state(params, A=0.0)
    for name in ("phi", "theta"):  # hanging straight down: e_R = -E3
        y[sys_.coordinates.index(name)] = np.pi / 2
    return _zero_accelerations(
        sys_,
        sys_.parameter_vector(params, A=0.0),
        y,
        list(range(sys_.nq)),
        tol=1e-11,
        iterations=50,
        what="static equilibrium",
    )


def relax_stiff(
    sys_: System, params: CraneParameters, y: np.ndarray, names: tuple[str, ...] = ("dR", "gamma")
) -> np.ndarray:
    """`y` with the stiff coordinates (cable stretch, boom bending) moved to their quasi-static values.

    The other coordinates and all rates are kept; the stiff ones are set so that their accelerations
    vanish, so a start at rest does not ring the cable (8,900 rad/s) and boom (590 rad/s) modes.
    """
    idx = [sys_.coordinates.index(n) for n in names]
    return _zero_accelerations(
        sys_,
        sys_.parameter_vector(params),
        y.copy(),
        idx,
        tol=1e-12,
        iterations=20,
        what="quasi-static stiff coordinates",
    )


#: an eigenvalue whose imaginary part is at most this fraction of its modulus is a real pole (zeta
#: above 1 - 5e-9): a finite-difference Jacobian splits a double real root into such a pair
REAL_POLE_RTOL = 1e-4


@dataclass(frozen=True)
class RealPole:
    """A real eigenvalue lambda = -rate: a motion that decays (or grows, rate < 0) without oscillating."""

    rate: float  # -lambda [1/s]
    time_constant: float  # 1 / rate [s]
    dominant: str


def linear_poles(system: str, params: CraneParameters | None = None) -> tuple[list[Mode], list[RealPole]]:
    """(oscillatory modes sorted by frequency, real poles sorted by rate) of the system linearised about
    static equilibrium. For a hybrid system the actuator loops are included, so its extra (actuator)
    poles appear too; rigid or neutral zero roots are left out."""
    params = params or CraneParameters()
    sys_ = load_system(system)
    y = static_equilibrium(sys_, params)
    J = _jacobian(sys_, y, sys_.parameter_vector(params, A=0.0), False)
    lam, vec = np.linalg.eig(J)
    names = list(sys_.coordinates) * 2 + [f"actuator[{i}]" for i in range(sys_.n_state - 2 * sys_.nq)]
    modes, real = [], []
    for k in np.argsort(np.abs(lam)):
        lk = lam[k]
        w = abs(lk)
        if w < 1e-9:
            continue  # a rigid or neutral zero root
        dominant = names[int(np.argmax(np.abs(vec[:, k])))]
        if abs(lk.imag) <= REAL_POLE_RTOL * w:
            rate = float(-lk.real)
            real.append(RealPole(rate, 1.0 / rate if rate != 0 else float("inf"), dominant))
        elif lk.imag > 0:  # one of each conjugate pair
            modes.append(Mode(float(w), float(-lk.real / w), float(lk.imag), dominant))
    return modes, sorted(real, key=lambda r: r.rate)


def linear_modes(system: str, params: CraneParameters | None = None) -> list[Mode]:
    """The oscillatory modes of `linear_poles`, sorted by frequency."""
    return linear_poles(system, params)[0]


@dataclass(frozen=True)
class Peak:
    omega: float  # rad per unit time
    amplitude: float  # relative to the largest peak


def free_vibration_spectrum(
    system: str,
    params: CraneParameters | None = None,
    *,
    duration: float = 400.0,
    options: SolverOptions | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """(omega, S): the Hann-windowed amplitude spectrum of the unforced response (u_g2 = 0).

    S sums, over the 12 reference coordinates, each coordinate's spectrum divided by its own maximum,
    so the slow payload swing and the small structural motions both show.
    """
    params = (params or CraneParameters()).with_excitation(A=0.0)
    options = options or SolverOptions(dt_out=0.05)
    sol = simulate(system, params, duration=duration, options=options, forces=False)
    x = sol.state_vector()[:, : len(STATE_COORDINATES)]
    x = x - x.mean(axis=0)
    win = np.hanning(x.shape[0])[:, None]
    spec = np.abs(np.fft.rfft(x * win, axis=0))
    omega = 2 * np.pi * np.fft.rfftfreq(x.shape[0], d=options.dt_out)
    mx = spec.max(axis=0)
    S = np.sum(spec / np.where(mx > 0, mx, 1.0), axis=1)
    return omega, S


def spectrum_peaks(
    omega: np.ndarray, S: np.ndarray, *, count: int = 8, omega_max: float = 12.0
) -> list[Peak]:
    """The `count` largest local maxima of S below omega_max, by amplitude (relative to the largest)."""
    keep = (omega > 0) & (omega <= omega_max)
    w, s = omega[keep], S[keep]
    idx, _ = find_peaks(s)
    idx = idx[np.argsort(s[idx])[::-1][:count]]
    top = s[idx].max() if idx.size else 1.0
    return [Peak(float(w[i]), float(s[i] / top)) for i in idx]


def clamped(params: CraneParameters, factor: float = 1e6) -> CraneParameters:
    """The same crane with its support structure made `factor` times stiffer (a clamped base)."""
    K = tuple(k * factor for k in params.stiffness.K)
    return replace(params, stiffness=replace(params.stiffness, K=K))
