"""The numba signatures of the right-hand side and Jacobian callbacks, and the Jacobian placeholder.

::

    fun(t: float, y: float64[::1], params: float64[::1], out: float64[::1]) -> None     # out = dy/dt
    jac(t: float, y: float64[::1], params: float64[::1], out: float64[:, ::1]) -> None  # out = df/dy

``out[i, j] = d f_i / d y_j`` for ``jac``.  The integration loop is compiled once for the first-class
function types of these signatures, so every ``fun``/``jac`` pair reuses its machine code, called
through a function pointer.
"""

from __future__ import annotations

from numba import njit, types

_f8 = types.float64
_vec = types.float64[::1]
_mat = types.float64[:, ::1]
FUN_SIGNATURE = types.void(_f8, _vec, _vec, _vec)
JAC_SIGNATURE = types.void(_f8, _vec, _vec, _mat)
FUN_TYPE = types.FunctionType(FUN_SIGNATURE)
JAC_TYPE = types.FunctionType(JAC_SIGNATURE)


@njit(JAC_SIGNATURE, cache=True, error_model="numpy")
def no_jac(t, y, params, out):
    """Placeholder passed as ``jac`` when the Jacobian is computed by finite differences."""
    out[:, :] = 0.0
