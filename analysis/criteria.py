"""Evaluation criteria of the real-time hybrid simulation benchmark (Silva, Dyke et al. 2020,
"Benchmark control problem for real-time hybrid simulation", Mech. Syst. Signal Process.), per actuator
channel, and the tracking indicator of Mercan & Ricles (2007). Pure numpy: no zenoh, no files.

    delay(target, measured, dt) -> float                  J1 in s (NaN: undefined), by cross-correlation
    normalised_rms_error(reference, response) -> float    J2 (target vs measured), J4 (RS vs hybrid), in %
    normalised_peak_error(reference, response) -> float   J3, J5, in %
    tracking_indicator(command, achieved) -> (n,)         TI, the area of the synchronised subspace plot
    tracking_criteria(command, achieved, dt) -> Tracking  J1 [ms], J2, J3 [%], TI at the end
    response_criteria(reference, response) -> (J4, J5)    [%]
    joint_tracking(command, achieved, dt) -> {q: Tracking}  every channel (x, y, delta) of a cut joint

Every series is 1-D, shape (n,), one sample per step dt, in the channel's unit (m or rad). Offsets
(paper-notes N14): the crane's interface channels sit at nonzero poses (x = 1 m at the cabin base), so J2,
J3, J4, J5 and TI measure both signals from the reference's first sample (the pose at t = 0, where the
run starts at rest on its command); a constant tracking offset therefore still counts as error. J1 removes
the means of the overlapping parts at every lag, so an offset does not move the delay.

A channel whose reference barely moves (max |x - x[0]| <= FLAT_ATOL + FLAT_RTOL max |x|) has no
normalised error and no delay: NaN. Bad input (shapes, non-finite samples, dt <= 0) is a ConfigError.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hybridlab.errors import ConfigError
from hybridlab.interface import messages as msg
from hybridlab.interface.messages import CHANNELS

FLAT_ATOL = 1e-12  # m or rad: below this motion a channel counts as still
FLAT_RTOL = 1e-9  # of the channel's largest |value|: rounding of a pose near 1 m is ~1e-16
MAX_DELAY = 0.5  # s: J1's default search window, +-MAX_DELAY ...
MAX_FRACTION = 0.5  # ... but at most this fraction of the record (the overlap must stay meaningful)


def _series(name: str, x: np.ndarray) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if a.ndim != 1:
        raise ConfigError(f"{name} has shape {a.shape} (expected a 1-D series)")
    if not np.all(np.isfinite(a)):
        raise ConfigError(f"{name} has non-finite samples")
    return a


def _pair(a_name: str, a: np.ndarray, b_name: str, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    x, y = _series(a_name, a), _series(b_name, b)
    if x.shape != y.shape:
        raise ConfigError(f"{a_name} {x.shape} and {b_name} {y.shape} must be equal 1-D series")
    return x, y


def is_flat(x: np.ndarray, *, atol: float = FLAT_ATOL, rtol: float = FLAT_RTOL) -> bool:
    """True if series `x` (n,) barely moves: max |x - x[0]| <= atol + rtol max |x| (or n < 2)."""
    a = np.asarray(x, dtype=float)
    if a.size < 2:
        return True
    return bool(np.max(np.abs(a - a[0])) <= atol + rtol * np.max(np.abs(a)))


# ---- J1: the delay ----


def _window(n: int, dt: float, max_delay: float, max_fraction: float) -> int:
    if not (dt > 0 and math.isfinite(dt)):
        raise ConfigError(f"dt = {dt!r} (expected a positive number of seconds)")
    if not (max_delay > 0):
        raise ConfigError(f"max_delay = {max_delay!r} (expected a positive number of seconds)")
    if not (0 < max_fraction < 1):
        raise ConfigError(f"max_fraction = {max_fraction!r} (expected 0 < max_fraction < 1)")
    return min(math.floor(max_delay / dt + 1e-9), math.floor(max_fraction * (n - 1)))


def _fft_pearson(x: np.ndarray, y: np.ndarray, lags: int) -> np.ndarray:
    """Pearson correlation of x[i] with y[i + k] over their overlap, k = -lags..lags: shape (2 lags + 1,)."""
    n = len(x)
    size = 1 << int(2 * n - 1).bit_length()
    c = np.fft.irfft(np.conj(np.fft.rfft(x, size)) * np.fft.rfft(y, size), size)
    k = np.arange(-lags, lags + 1)
    dot = c[k % size]  # sum_i x[i] y[i + k]
    cx, cy = np.concatenate([[0.0], np.cumsum(x)]), np.concatenate([[0.0], np.cumsum(y)])
    cxx, cyy = np.concatenate([[0.0], np.cumsum(x * x)]), np.concatenate([[0.0], np.cumsum(y * y)])
    m = n - np.abs(k)
    lo_x, hi_x = np.where(k >= 0, 0, -k), np.where(k >= 0, n - k, n)  # x[lo_x:hi_x] meets y[lo_y:hi_y]
    lo_y, hi_y = np.where(k >= 0, k, 0), np.where(k >= 0, n, n + k)
    sx, sy = cx[hi_x] - cx[lo_x], cy[hi_y] - cy[lo_y]
    vx = cxx[hi_x] - cxx[lo_x] - sx * sx / m
    vy = cyy[hi_y] - cyy[lo_y] - sy * sy / m
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.asarray((dot - sx * sy / m) / np.sqrt(vx * vy))


def _pearson_at(x: np.ndarray, y: np.ndarray, k: int) -> float:
    """The exact Pearson correlation of x[i] and y[i + k] over their overlap."""
    n = len(x)
    a, b = (x[: n - k], y[k:]) if k >= 0 else (x[-k:], y[: n + k])
    a, b = a - a.mean(), b - b.mean()
    den = math.sqrt(float(a @ a) * float(b @ b))
    return float(a @ b) / den if den > 0 else math.nan


def delay(
    target: np.ndarray,
    measured: np.ndarray,
    dt: float,
    *,
    max_delay: float = MAX_DELAY,
    max_fraction: float = MAX_FRACTION,
) -> float:
    """J1: how long the measured series lags the target, in seconds (negative: it leads); NaN if undefined.

    target, measured: (n,) sampled every `dt` s. The estimate maximises the cross-correlation coefficient
    rho(k) of target[i] and measured[i + k] over lags |k| dt <= min(max_delay, max_fraction * record);
    rho is normalised over each lag's overlap with that overlap's means removed, so neither a constant
    offset nor the shrinking overlap biases it. The maximum is refined by a parabola through rho at
    k* - 1, k*, k* + 1 (sub-sample). Undefined (NaN): either series barely moves (`is_flat`), the record
    is shorter than 5 samples, or the best lag is at the window's edge (the delay may lie beyond it:
    widen `max_delay`) or is no strict maximum (e.g. a pure ramp).
    """
    x, y = _pair("target", target, "measured", measured)
    n = len(x)
    lags = _window(n, dt, max_delay, max_fraction)
    if n < 5 or lags < 2 or is_flat(x) or is_flat(y):
        return math.nan
    x, y = x - x.mean(), y - y.mean()
    rho = _fft_pearson(x, y, lags)
    if not np.any(np.isfinite(rho)):
        return math.nan
    best = int(np.nanargmax(rho)) - lags
    if abs(best) >= lags:
        return math.nan
    r_m, r_0, r_p = (_pearson_at(x, y, best + d) for d in (-1, 0, 1))
    curvature = r_m - 2 * r_0 + r_p
    if not (curvature < 0 and r_0 >= max(r_m, r_p)):
        return math.nan
    return (best + 0.5 * (r_m - r_p) / curvature) * dt


# ---- J2 to J5: normalised errors ----


def _relative(
    reference: np.ndarray, response: np.ndarray, origin: float | None
) -> tuple[np.ndarray, np.ndarray] | None:
    r, m = _pair("reference", reference, "response", response)
    if r.size == 0 or is_flat(r):
        return None
    o = r[0] if origin is None else float(origin)
    return r - o, m - o


def normalised_rms_error(reference: np.ndarray, response: np.ndarray, origin: float | None = None) -> float:
    """100 % sqrt(sum (response - reference)^2 / sum (reference - origin)^2), both (n,); NaN if the
    reference barely moves. origin: the pose the motion is measured from (default reference[0]).
    J2 with (target, measured), J4 with (RS, hybrid)."""
    rel = _relative(reference, response, origin)
    if rel is None:
        return math.nan
    r, m = rel
    return 100.0 * math.sqrt(float(np.sum((m - r) ** 2)) / float(np.sum(r**2)))


def normalised_peak_error(reference: np.ndarray, response: np.ndarray, origin: float | None = None) -> float:
    """100 % max |response - reference| / max |reference - origin|, both (n,); NaN if the reference
    barely moves. J3 with (target, measured), J5 with (RS, hybrid)."""
    rel = _relative(reference, response, origin)
    if rel is None:
        return math.nan
    r, m = rel
    return 100.0 * float(np.max(np.abs(m - r))) / float(np.max(np.abs(r)))


# ---- the tracking indicator ----


def tracking_indicator(command: np.ndarray, achieved: np.ndarray, origin: float | None = None) -> np.ndarray:
    """The running tracking indicator of Mercan & Ricles (2007), shape (n,), in the channel's unit squared.

    With the command x^c on the horizontal axis and the achieved (measured) motion x^m on the vertical
    axis of the synchronised subspace plot, both measured from `origin` (default: the first command,
    where the plot starts; for an open path the area depends on the origin), trapezoid sums give
        A_i  = A_{i-1}  + (x^c_i + x^c_{i-1}) (x^m_i - x^m_{i-1}) / 2     (int x^c dx^m)
        TA_i = TA_{i-1} + (x^m_i + x^m_{i-1}) (x^c_i - x^c_{i-1}) / 2     (int x^m dx^c)
        TI_i = (A_i - TA_i) / 2,
    the area the plot has enclosed so far (Green's theorem). Perfect tracking stays on the diagonal and
    TI stays 0; an achieved motion that lags the command circles counter-clockwise and TI grows
    (pi a^2 sin(phi) per cycle for a sine of amplitude a lagging by phi); a lead makes it fall.
    """
    c, m = _pair("command", command, "achieved", achieved)
    ti = np.zeros_like(c)
    if len(c) > 1:
        o = c[0] if origin is None else float(origin)
        c, m = c - o, m - o
        a = 0.5 * (c[1:] + c[:-1]) * np.diff(m)
        ta = 0.5 * (m[1:] + m[:-1]) * np.diff(c)
        ti[1:] = 0.5 * np.cumsum(a - ta)
    return ti


# ---- per channel ----


@dataclass(frozen=True)
class Tracking:
    """How one actuator channel tracked its command; NaN marks an undefined value."""

    J1: float  # ms: delay of the achieved motion behind the command (> 0: lag)
    J2: float  # %: normalised RMS tracking error
    J3: float  # %: normalised peak tracking error
    TI: float  # unit^2 (m^2 or rad^2): the tracking indicator at the end (> 0: lag)


def tracking_criteria(
    command: np.ndarray, achieved: np.ndarray, dt: float, *, max_delay: float = MAX_DELAY
) -> Tracking:
    """J1-J3 and the final TI of one channel: command and achieved (n,) at every step dt [s]."""
    c, m = _pair("command", command, "achieved", achieved)
    j1 = delay(c, m, dt, max_delay=max_delay)
    ti = tracking_indicator(c, m)
    return Tracking(
        J1=1e3 * j1,
        J2=normalised_rms_error(c, m),
        J3=normalised_peak_error(c, m),
        TI=float(ti[-1]) if ti.size else math.nan,
    )


#: per cut joint: (command, achieved), each (n, 3) = (x [m], y [m], delta [rad]) at every step from step 0
JointSignals = dict[str, tuple[np.ndarray, np.ndarray]]
UNITS: dict[str, str] = {c: msg.UNITS[c] for c in CHANNELS}


def joint_tracking(
    command: np.ndarray, achieved: np.ndarray, dt: float, *, max_delay: float = MAX_DELAY
) -> dict[str, Tracking]:
    """`tracking_criteria` of every channel of one cut joint: command and achieved (n, 3) as in CHANNELS."""
    c, m = np.asarray(command, dtype=float), np.asarray(achieved, dtype=float)
    if c.ndim != 2 or c.shape[1] < 3 or c.shape[0] != m.shape[0] or m.ndim != 2 or m.shape[1] < 3:
        raise ConfigError(f"command {c.shape} and achieved {m.shape} must both be (n, 3) poses")
    return {q: tracking_criteria(c[:, i], m[:, i], dt, max_delay=max_delay) for i, q in enumerate(CHANNELS)}


def response_criteria(reference: np.ndarray, response: np.ndarray) -> tuple[float, float]:
    """(J4, J5) [%]: the normalised RMS and peak error of a hybrid run's response (n,) against the
    reference run's (n,) on the same grid, both measured from the reference's pose at t = 0."""
    r, m = _pair("reference", reference, "response", response)
    origin = float(r[0]) if r.size else None
    return normalised_rms_error(r, m, origin), normalised_peak_error(r, m, origin)


__all__ = [
    "CHANNELS",
    "FLAT_ATOL",
    "FLAT_RTOL",
    "MAX_DELAY",
    "MAX_FRACTION",
    "UNITS",
    "JointSignals",
    "Tracking",
    "delay",
    "is_flat",
    "joint_tracking",
    "normalised_peak_error",
    "normalised_rms_error",
    "response_criteria",
    "tracking_criteria",
    "tracking_indicator",
]
