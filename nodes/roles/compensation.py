"""What stands between the command and an actuator's controller: a compensator, then a transport delay.

All work on one vector of channels in the actuator's stroke (the pose less the pose at installation,
paper-notes N16), once per lockstep step:
- `Horiuchi`: polynomial (Lagrange) extrapolation of the command over the delay it assumes (Horiuchi
  et al. 1999); order n through the last n+1 command samples.
- `AdaptiveTimeSeries`: the ATS compensator (Chae, Kazemibidokhti and Ricles 2013): the command sent is
  a0 x_t + a1 x_t' + a2 x_t'' of the target x_t, with (a0, a1) fitted every step by weighted least
  squares to how the commands sent relate to the measured stroke, u = a0 x_m + a1 x_m' + a2 x_m'' (an
  inverse model of the actuator, its delay included), where the fit is conditioned, and within bounds
  and a limit on how fast adapting may move the command.
- `DelayLine`: the controller sees the command of tau seconds ago, tau not necessarily a whole number
  of steps, as a polynomial over the step.
"""

from __future__ import annotations

import math

import numpy as np

from hybridlab.nodes.roles import inputs as poly
from hybridlab.nodes.roles.sensors import Butterworth2


def lagrange_weights(x: float, n: int) -> np.ndarray:
    """Weights w (n+1,) so that sum_j w_j f(-j) is the value at x of the degree-n polynomial through
    f(0), f(-1), ..., f(-n) (unit spacing)."""
    nodes = -np.arange(n + 1, dtype=float)
    w = np.ones(n + 1)
    for j in range(n + 1):
        others = [m for m in range(n + 1) if m != j]
        w[j] = np.prod([x - nodes[m] for m in others]) / np.prod([nodes[j] - nodes[m] for m in others])
    return w


class Horiuchi:
    """Polynomial extrapolation of each channel's command over its assumed delay `tau` (n,) [s]."""

    def __init__(self, tau: np.ndarray, dt: float, order: int) -> None:
        self.order = order
        # weights[n][i]: channel i's extrapolation through n+1 samples (fewer at a run's start)
        self.weights = [
            np.array([lagrange_weights(t / dt, n) for t in np.asarray(tau, float)]) for n in range(order + 1)
        ]
        self.u: list[np.ndarray] = []
        self.v: list[np.ndarray] = []

    def __call__(self, u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The compensated command and rate for this step's command u, rate v (n,)."""
        self.u.insert(0, u)
        self.v.insert(0, v)
        del self.u[self.order + 1 :], self.v[self.order + 1 :]
        w = self.weights[len(self.u) - 1]  # (channels, samples)
        U, V = np.array(self.u), np.array(self.v)  # (samples, channels)
        return np.einsum("ij,ji->i", w, U), np.einsum("ij,ji->i", w, V)


class AdaptiveTimeSeries:
    """The ATS compensator of each channel; `tau` (n,) [s] sets its first coefficients (1, tau, tau^2/2),
    a pure delay's inverse to second order, kept until the fit is well conditioned (paper-notes N17).

    The fit is an exponentially weighted least squares with memory `window` [s], of the sent command on
    the measured stroke and its rate, both taken at the centre of a SMOOTH-sample quadratic fit (no lag);
    with `cutoff` [Hz] both sides first pass one Butterworth filter, which keeps their relation. a2 stays
    at its start: on a band-limited fit x'' is nearly -w^2 x, so a2 is not identifiable and a fitted one
    multiplies the fast content of the command by a2 w^2. `drift` (n,) bounds what adapting may change
    the command by, |da0 x_t| + |da1 x_t'| per second, in the channel's unit per second.
    """

    SMOOTH = 7  # samples of the local quadratic fit that gives the measured rate
    BOUNDS = ((0.5, 2.0), (0.0, 0.5))  # a0, a1 [s]
    CONDITION = 1e-6  # smallest eigenvalue of the scaled normal matrix that lets a channel adapt

    def __init__(
        self, tau: np.ndarray, dt: float, window: float, cutoff: float | None = None,
        drift: np.ndarray | None = None,
    ) -> None:  # fmt: skip
        n = len(tau)
        self.dt = dt
        self.fit_x, self.fit_u = (Butterworth2([cutoff] * n, dt) if cutoff else None for _ in range(2))
        self.prior = np.stack([np.ones(n), tau, 0.5 * np.asarray(tau) ** 2], axis=1)
        self.a = self.prior.copy()
        self.forget = math.exp(-dt / window)
        self.ready = window / dt * (1.0 - math.exp(-1.0))  # weight of one memory's samples
        self.drift = np.full(n, np.inf) if drift is None else np.asarray(drift, float)
        self.S = np.zeros((n, 2, 2))  # weighted sums of the features' products (x, x')
        self.b = np.zeros((n, 2))  # and of the features times the command less its a2 term
        self.weight = 0.0
        self.xm: list[np.ndarray] = []  # the (filtered) measured stroke, newest first
        self.sent: list[np.ndarray] = []  # the (filtered) commands sent at those samples
        self.last_sent: np.ndarray | None = None
        self.target: tuple[np.ndarray, np.ndarray] | None = None
        self.v_prev: np.ndarray | None = None
        self.acc_prev = np.zeros(n)
        t = (self.SMOOTH // 2 - np.arange(self.SMOOTH, dtype=float)) * dt  # centre at 0, newest first
        fit = np.linalg.pinv(np.stack([np.ones_like(t), t, t * t], axis=1))
        self.d1, self.d2 = fit[1], 2.0 * fit[2]

    def measured(self, x_m: np.ndarray) -> None:
        """The measured stroke at the sample the last command was sent for; updates the fit."""
        if self.last_sent is None:
            return
        sent = self.last_sent
        if self.fit_x is not None and self.fit_u is not None:
            x_m, sent = self.fit_x(x_m), self.fit_u(sent)
        self.xm.insert(0, x_m)
        self.sent.insert(0, sent)
        del self.xm[self.SMOOTH :], self.sent[self.SMOOTH :]
        if len(self.xm) < self.SMOOTH:
            return
        X, c = np.array(self.xm), self.SMOOTH // 2
        f = np.stack([X[c], self.d1 @ X], axis=1)  # (n, 2) at the centre sample
        u = self.sent[c] - self.prior[:, 2] * (self.d2 @ X)
        self.S = self.forget * self.S + f[:, :, None] * f[:, None, :]
        self.b = self.forget * self.b + f * u[:, None]
        self.weight = self.forget * self.weight + 1.0
        if self.weight >= self.ready:
            self._update()

    def _update(self) -> None:
        """Move each well-conditioned channel's a0, a1 towards the fit, within the bounds and drift."""
        lo, hi = np.array(self.BOUNDS).T
        for i in range(len(self.a)):
            scale = np.sqrt(np.diag(self.S[i]))
            if not np.all(scale > 0.0) or not np.all(np.isfinite(self.S[i])):
                continue  # a channel at rest or moving without rate: nothing to learn from
            g = self.S[i] / np.outer(scale, scale)
            if np.linalg.eigvalsh(g)[0] < self.CONDITION:
                continue
            a = np.clip(np.linalg.solve(g, self.b[i] / scale) / scale, lo, hi)
            step = a - self.a[i, :2]
            if self.target is not None:  # what the change would move the command by this step
                moved = abs(step[0] * self.target[0][i]) + abs(step[1] * self.target[1][i])
                if moved > self.drift[i] * self.dt:
                    step *= self.drift[i] * self.dt / moved
            self.a[i, :2] += step

    def __call__(self, u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The compensated command and rate for this step's target u, rate v (n,)."""
        acc = np.zeros_like(v) if self.v_prev is None else (v - self.v_prev) / self.dt
        jerk = (acc - self.acc_prev) / self.dt if self.v_prev is not None else np.zeros_like(v)
        self.v_prev, self.acc_prev = v.copy(), acc
        self.target = (u.copy(), v.copy())
        a0, a1, a2 = self.a[:, 0], self.a[:, 1], self.a[:, 2]
        uh = a0 * u + a1 * v + a2 * acc
        vh = a0 * v + a1 * acc + a2 * jerk
        self.last_sent = uh.copy()
        return uh, vh


class DelayLine:
    """Each channel's command polynomial delayed by its tau (n,) [s]; before t = 0 the command is
    continued backwards from its start (value u0, rate v0) as a straight line."""

    def __init__(self, tau: np.ndarray, dt: float, u0: np.ndarray, v0: np.ndarray) -> None:
        self.lag = np.asarray(tau, float) / dt  # in steps
        self.dt, self.u0, self.v0 = dt, np.asarray(u0, float), np.asarray(v0, float)
        self.keep = math.ceil(float(np.max(self.lag, initial=0.0))) + 2
        self.past: list[np.ndarray] = []  # coef (n, 6) of steps first, first+1, ..., k
        self.first = 0

    def _at(self, i: int, r: float) -> tuple[float, float]:
        """Value and rate of channel i at time r dt (r in steps, possibly fractional or negative)."""
        j = math.floor(r + 1e-9)
        s = max(0.0, (r - j) * self.dt)
        if j < self.first:
            t = r * self.dt
            return self.u0[i] + self.v0[i] * t, self.v0[i]
        j = min(j, self.first + len(self.past) - 1)
        c = self.past[j - self.first][i : i + 1]
        return float(poly.value(c, s, 0)[0]), float(poly.value(c, s, 1)[0])

    def __call__(self, k: int, coef: np.ndarray) -> np.ndarray:
        """The delayed polynomial over [t_k, t_k+1] given the command's `coef` (n, 6) over it."""
        if not self.past:
            self.first = k
        self.past.append(coef)
        if len(self.past) > self.keep:
            del self.past[0]
            self.first += 1
        out = coef.copy()
        for i, lag in enumerate(self.lag):
            if lag == 0.0:
                continue
            m = round(lag)
            if abs(lag - m) < 1e-9 and k - m >= self.first:  # a whole number of steps: exact
                out[i] = self.past[k - m - self.first][i]
                continue
            ua, va = self._at(i, k - lag)
            ub, vb = self._at(i, k + 1 - lag)
            out[i] = poly.hermite3(np.array([ua]), np.array([va]), np.array([ub]), np.array([vb]), self.dt)[0]
        return out
