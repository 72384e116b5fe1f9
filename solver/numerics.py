"""The solver's jit decorators, machine constants and small vector helpers (numba, no allocation).

Every compiled function of the solver uses numba's numpy error model: ``x / 0`` gives inf/nan (as in
scipy), which the integration loop turns into status -3, instead of raising ``ZeroDivisionError``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

jit = njit(cache=True, error_model="numpy")
#: for the small helpers of the step's inner loops, inlined by numba into their callers
jit_inline = njit(cache=True, error_model="numpy", inline="always")

EPS = float(np.finfo(float).eps)
SQRT_EPS = EPS**0.5


@jit
def all_finite(x):
    """True if every entry of ``x`` (any shape) is finite."""
    s = 0.0
    for v in x.flat:
        s += v * 0.0  # nan for inf or nan entries, 0 otherwise
    return s == 0.0


@jit
def copy(src, dst):
    """``dst[:] = src`` for 1-D arrays (explicit loop: much cheaper to compile than slice assignment)."""
    for j in range(src.shape[0]):
        dst[j] = src[j]


@jit
def scaled_rms(x, scale):
    """RMS norm of ``x / scale`` (scipy's ``norm``)."""
    s = 0.0
    for j in range(x.shape[0]):
        v = x[j] / scale[j]
        s += v * v
    return np.sqrt(s / x.shape[0])
