"""Dense output: the collocation polynomial of the last accepted step, at ``t_eval`` and as the Newton
starting guess of the next step.

The polynomial of the step from ``(t_old, y_old)`` of size ``h`` is ``y_old + sum_k Q[k] x^(k+1)``,
``x = (t - t_old) / h``, with ``Q = P^T Z`` (s, n) from the stage increments ``Z``
(``tableau.radau_iia``'s ``P``).
"""

from __future__ import annotations

from hybridlab.solver.numerics import jit, jit_inline


@jit_inline
def collocation_polynomial(x, sol_y_old, q, out):
    """``out = y_old + sum_k Q[k] x^(k+1)``, the collocation polynomial of the last step at ``x``.

    Powers outside, components inside: the inner loops are vectorised (a loop over the powers per
    component is a serial chain of multiplications).
    """
    n = sol_y_old.shape[0]
    for j in range(n):
        out[j] = sol_y_old[j]
    xp = x
    for k in range(q.shape[0]):
        for j in range(n):
            out[j] += q[k, j] * xp
        xp *= x


@jit
def starting_guess(ws, t, h):
    """Newton starting guess ``ws.z0 = sol(t + h c) - y`` from the previous dense output (zero at the
    start of a segment)."""
    z0 = ws.z0
    y = ws.y
    c = ws.c
    n = y.shape[0]
    s = c.shape[0]
    if not ws.has_sol:
        for i in range(s):
            for j in range(n):
                z0[i, j] = 0.0
        return
    sol_t_old = ws.sol_t_old
    sol_h = ws.sol_h
    sol_y_old = ws.sol_y
    q = ws.q
    for i in range(s):
        x = (t + h * c[i] - sol_t_old) / sol_h
        collocation_polynomial(x, sol_y_old, q, z0[i])
        for j in range(n):
            z0[i, j] -= y[j]


@jit
def write_dense(ws):
    """Write ``ws.y_out`` at the ``t_eval`` points up to ``ws.t`` from the last step's polynomial."""
    t_eval = ws.t_eval
    y_out = ws.y_out
    direction = ws.direction
    t_new = ws.t
    sol_t_old = ws.sol_t_old
    sol_h = ws.sol_h
    sol_y_old = ws.sol_y
    q = ws.q
    i_eval = ws.n_out
    m = t_eval.shape[0]
    while i_eval < m and direction * (t_eval[i_eval] - t_new) <= 0:
        x = (t_eval[i_eval] - sol_t_old) / sol_h
        collocation_polynomial(x, sol_y_old, q, y_out[i_eval])
        i_eval += 1
    ws.n_out = i_eval
