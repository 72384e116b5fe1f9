"""The iteration matrices of the simplified Newton method, ``m/h I - J``: factor and solve.

The collocation system of an s-stage method, transformed by the eigenvectors ``T`` of the Butcher
matrix's inverse, splits into one real system with ``m = mu_real`` and ``(s - 1) / 2`` complex ones with
``m = mu_complex[k]`` (Hairer & Wanner II, Sec. IV.8).  When ``y[:m1]' = y[m1:2 m1]`` (a second-order
system in first-order form) the first ``m1`` unknowns are eliminated (RADAU5's ``M1 = M2`` option) and
only an ``(n - m1)``-matrix is factored.
"""

from __future__ import annotations

from hybridlab.solver.lu import lu_factor, lu_solve
from hybridlab.solver.numerics import jit


@jit
def factor_iteration_matrix(jac_mat, m_over_h, lu, piv, coupling, scale):
    """Factor ``m/h I - J`` (``J = jac_mat`` (n, n), ``m`` real or complex), reduced by ``m1`` leading rows.

    ``m1 = coupling.shape[1]``: when ``y[:m1]' = y[m1:2 m1]`` the first ``m1`` rows of ``J`` are
    ``[0 I 0]`` and the unknowns ``x[:m1]`` are eliminated: with ``c = h/m`` and ``J21 = J[m1:, :m1]``,
    ``lu`` (n - m1, n - m1) factors ``m/h I - J[m1:, m1:] - c J21 E`` (``E`` picks the rates
    ``x[m1:2 m1]``), ``coupling = c J21`` and ``scale[0] = c``.  ``m1 = 0`` is the full matrix.
    """
    m1 = coupling.shape[1]
    nr = lu.shape[0]
    c = 1.0 / m_over_h
    scale[0] = c
    for i in range(nr):
        for j in range(nr):
            lu[i, j] = -jac_mat[m1 + i, m1 + j]
        for j in range(m1):
            coupling[i, j] = c * jac_mat[m1 + i, j]
            lu[i, j] -= coupling[i, j]
        lu[i, i] += m_over_h
    lu_factor(lu, piv)


@jit
def solve_iteration_matrix(lu, piv, coupling, scale, b):
    """Solve ``(m/h I - J) x = b`` in place (``b`` (n,)) with the factors of
    :func:`factor_iteration_matrix`."""
    m1 = coupling.shape[1]
    if m1 == 0:
        lu_solve(lu, piv, b)
        return
    for i in range(lu.shape[0]):
        s = b[m1 + i]
        for j in range(m1):
            s += coupling[i, j] * b[j]
        b[m1 + i] = s
    lu_solve(lu, piv, b[m1:])
    c = scale[0]
    for j in range(m1):
        b[j] = c * (b[j] + b[m1 + j])


@jit
def factor_all(ws, h):
    """Factor the real ``mu_real/h I - J`` and every complex ``mu_complex[k]/h I - J`` of ``ws`` (a
    workspace.Workspace) at step ``h``; counts the factorisations in ``ws.nlu``."""
    jac_mat = ws.jac_mat
    mu_complex = ws.mu_complex
    factor_iteration_matrix(jac_mat, ws.mu_real / h, ws.lu_r, ws.piv_r, ws.coupling_r, ws.scale_r)
    lu_c, piv_c, coupling_c, scale_c = ws.lu_c, ws.piv_c, ws.coupling_c, ws.scale_c
    for k in range(mu_complex.shape[0]):
        factor_iteration_matrix(jac_mat, mu_complex[k] / h, lu_c[k], piv_c[k], coupling_c[k], scale_c[k])
    ws.nlu += 1 + mu_complex.shape[0]


@jit
def solve_real(ws, b):
    """Solve ``(mu_real/h I - J) x = b`` in place with the real factors of ``ws``."""
    solve_iteration_matrix(ws.lu_r, ws.piv_r, ws.coupling_r, ws.scale_r, b)


@jit
def solve_complex(ws, k, b):
    """Solve ``(mu_complex[k]/h I - J) x = b`` in place with the factors of complex pair ``k``."""
    solve_iteration_matrix(ws.lu_c[k], ws.piv_c[k], ws.coupling_c[k], ws.scale_c[k], b)
