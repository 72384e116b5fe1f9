"""Interface signals over one lockstep step as polynomials in the time s in [0, dt] since t_k.

A node holds an input at the two ends of its step when the producer stepped before it (interpolation)
and only at t_k and earlier when the producer steps after it (extrapolation: the lockstep rule of
docs/architecture.md).
Each function returns coefficients c[0..5] of sum_j c_j s^j for every channel: shape (n, 6). A motion
polynomial also gives the rate and acceleration that a node uses, so pose, rate and acceleration of a
driven interface are always consistent.
"""

from __future__ import annotations

import numpy as np
from numba import njit

N_COEF = 6


@njit(cache=True)
def hermite5(
    u0: np.ndarray, v0: np.ndarray, a0: np.ndarray, u1: np.ndarray, v1: np.ndarray, a1: np.ndarray, h: float
) -> np.ndarray:
    """Quintic matching value, rate and acceleration at s = 0 and s = h (achieved motion, O(h^6))."""
    d = u1 - (u0 + v0 * h + 0.5 * a0 * h * h)
    dv = v1 - (v0 + a0 * h)
    da = a1 - a0
    c = np.zeros((len(u0), N_COEF))
    c[:, 0], c[:, 1], c[:, 2] = u0, v0, 0.5 * a0
    c[:, 3] = (10.0 * d - 4.0 * dv * h + 0.5 * da * h * h) / h**3
    c[:, 4] = (-15.0 * d + 7.0 * dv * h - da * h * h) / h**4
    c[:, 5] = (6.0 * d - 3.0 * dv * h + 0.5 * da * h * h) / h**5
    return c


@njit(cache=True)
def hermite3(u0: np.ndarray, v0: np.ndarray, u1: np.ndarray, v1: np.ndarray, h: float) -> np.ndarray:
    """Cubic matching value and rate at s = 0 and s = h (command, O(h^4))."""
    c = np.zeros((len(u0), N_COEF))
    c[:, 0], c[:, 1] = u0, v0
    c[:, 2] = (3.0 * (u1 - u0) - (2.0 * v0 + v1) * h) / h**2
    c[:, 3] = (2.0 * (u0 - u1) + (v0 + v1) * h) / h**3
    return c


@njit(cache=True)
def linear(f0: np.ndarray, f1: np.ndarray, h: float) -> np.ndarray:
    """Straight line from f0 at s = 0 to f1 at s = h (a measured force known at both ends)."""
    c = np.zeros((len(f0), N_COEF))
    c[:, 0], c[:, 1] = f0, (f1 - f0) / h
    return c


def as_rows(x: np.ndarray) -> np.ndarray:
    """A message's rows as the kernels take them (they are float arrays already, from the codec or a node)."""
    return x if type(x) is np.ndarray else np.asarray(x, dtype=float)


def _samples(history: list[np.ndarray], order: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """(f0, fm1, fm2, n) for `_extrapolate`: the last order+1 samples of `history` (newest last),
    fewer at the start of a run, which lowers the order n."""
    n = min(order, len(history) - 1)
    f0 = history[-1]
    return f0, history[-2] if n >= 1 else f0, history[-3] if n >= 2 else f0, n


def extrapolate(history: list[np.ndarray], h: float, order: int) -> np.ndarray:
    """Polynomial through the last order+1 samples (history[-1] at s = 0, history[-2] at s = -h, ...),
    continued over the step; fewer samples at the start of a run lower the order."""
    f0, fm1, fm2, n = _samples(history, order)
    return _extrapolate(f0, fm1, fm2, h, n)


def extrapolate_history_into(
    c: np.ndarray, r0: int, history: list[np.ndarray], h: float, order: int, sign: float = 1.0
) -> None:
    """`extrapolate(history, h, order)` written into (sign > 0) or taken from (sign < 0) the rows
    c[r0 : r0 + len(history[-1])], in one compiled call."""
    f0, fm1, fm2, n = _samples(history, order)
    extrapolate_into(c, r0, f0, fm1, fm2, h, n, sign)


@njit(cache=True)
def _extrapolate(f0: np.ndarray, fm1: np.ndarray, fm2: np.ndarray, h: float, n: int) -> np.ndarray:
    c = np.zeros((len(f0), N_COEF))
    c[:, 0] = f0
    if n == 1:
        c[:, 1] = (f0 - fm1) / h
    elif n == 2:
        c[:, 1] = (3.0 * f0 - 4.0 * fm1 + fm2) / (2.0 * h)
        c[:, 2] = (f0 - 2.0 * fm1 + fm2) / (2.0 * h * h)
    return c


# Into a coefficient block: c[r0 : r0 + n] = the polynomials of row `r` of the messages' rows (one
# compiled call per port instead of six slices, an allocation and a slice assignment in Python; the same
# kernels, so the same bits).


@njit(cache=True)
def hermite5_into(c: np.ndarray, r0: int, cur: np.ndarray, new: np.ndarray, r: int, h: float) -> None:
    """hermite5 from the motion cur[r] (u, v, a of each channel) at s = 0 to new[r] at s = h."""
    a, b = cur[r], new[r]
    n = len(a) // 3
    c[r0 : r0 + n] = hermite5(a[:n], a[n : 2 * n], a[2 * n :], b[:n], b[n : 2 * n], b[2 * n :], h)


@njit(cache=True)
def hermite3_into(c: np.ndarray, r0: int, cur: np.ndarray, new: np.ndarray, r: int, h: float) -> None:
    """hermite3 from the command cur[r] (u, v of each channel) at s = 0 to new[r] at s = h."""
    a, b = cur[r], new[r]
    n = len(a) // 2
    c[r0 : r0 + n] = hermite3(a[:n], a[n:], b[:n], b[n:], h)


@njit(cache=True)
def linear_into(c: np.ndarray, r0: int, f0: np.ndarray, f1: np.ndarray, r: int, h: float) -> None:
    """linear from f0[r] at s = 0 to f1[r] at s = h."""
    a = f0[r]
    c[r0 : r0 + len(a)] = linear(a, f1[r], h)


@njit(cache=True)
def extrapolate_into(
    c: np.ndarray, r0: int, f0: np.ndarray, fm1: np.ndarray, fm2: np.ndarray, h: float, n: int, sign: float
) -> None:
    """c[r0 : r0 + len(f0)] = (sign > 0) or -= (sign < 0) the extrapolation of `extrapolate` (f0 at s = 0,
    fm1 at -h, fm2 at -2h, order n)."""
    if sign > 0:
        c[r0 : r0 + len(f0)] = _extrapolate(f0, fm1, fm2, h, n)
    else:
        c[r0 : r0 + len(f0)] -= _extrapolate(f0, fm1, fm2, h, n)


def taylor_motion(
    u0: np.ndarray, v0: np.ndarray, a0: np.ndarray, a_prev: np.ndarray | None, h: float
) -> np.ndarray:
    """Motion continued from its value, rate and acceleration at s = 0 (and the jerk from the previous
    acceleration, if known): a driven interface whose actuator steps after the node."""
    c = np.zeros((len(u0), N_COEF))
    c[:, 0], c[:, 1], c[:, 2] = u0, v0, 0.5 * a0
    if a_prev is not None:
        c[:, 3] = (a0 - a_prev) / (6.0 * h)
    return c


def taylor_command(u0: np.ndarray, v0: np.ndarray, v_prev: np.ndarray | None, h: float) -> np.ndarray:
    """Command continued from its value and rate at s = 0 (and the rate's change over the last step)."""
    c = np.zeros((len(u0), N_COEF))
    c[:, 0], c[:, 1] = u0, v0
    if v_prev is not None:
        c[:, 2] = (v0 - v_prev) / (2.0 * h)
    return c


def value(c: np.ndarray, s: float, derivative: int = 0) -> np.ndarray:
    """Evaluate the polynomials c (n, 6) or their first/second derivative at s (tests, actuator)."""
    powers = np.arange(N_COEF)
    if derivative == 0:
        return c @ (s**powers)
    if derivative == 1:
        return c[:, 1:] @ (powers[1:] * s ** (powers[1:] - 1))
    return c[:, 2:] @ (powers[2:] * (powers[2:] - 1) * s ** (powers[2:] - 2))


def warm_up() -> None:
    """Compile (or load from numba's cache) every kernel here, for writable and for read-only rows
    (decoded messages are read-only): a node does it before the run so no step waits for a compiler."""
    w = np.ones(3)
    r = np.ones(3)
    r.flags.writeable = False
    for a in (w, r):
        hermite5(a, a, a, a, a, a, 1e-3)
        hermite5(a, a, a, w, w, w, 1e-3)
        hermite5(w, w, w, a, a, a, 1e-3)
        hermite3(a, a, a, a, 1e-3)
        hermite3(w, w, a, a, 1e-3)
        linear(a, a, 1e-3)
        linear(w, a, 1e-3)
        for n in (0, 1, 2):
            _extrapolate(a, a, a, 1e-3, n)
            _extrapolate(a, w, w, 1e-3, n)
            for sign in (1.0, -1.0):
                extrapolate_into(np.zeros((3, N_COEF)), 0, a, a, a, 1e-3, n, sign)
                extrapolate_into(np.zeros((3, N_COEF)), 0, a, w, w, 1e-3, n, sign)
    for into, width in ((hermite5_into, 9), (hermite3_into, 6), (linear_into, 3)):
        rw, rr = np.ones((1, width)), np.ones((1, width))
        rr.flags.writeable = False
        for x in (rw, rr):
            for y in (rw, rr):
                into(np.zeros((3, N_COEF)), 0, x, y, 0, 1e-3)
