"""Constants of the s-stage Radau IIA method (order 2s - 1, stage order s) in the form the solver uses.

Pure numpy. The 3-stage method keeps scipy's closed-form constants (``scipy/integrate/_ivp/radau.py``:
``C``, ``E``, ``MU_REAL``, ``MU_COMPLEX``, ``T``, ``TI``, ``P``); :func:`radau_iia` constructs them for any
odd ``s`` (``tests/solver/test_tableau.py`` checks that it reproduces the 3-stage ones and Hairer's
``COERCV``/``COERTV`` values for ``s = 5``), and :func:`method_constants` packs either set as the
workspace takes it.  For ``s`` stages (odd, so that ``A^-1`` has one real eigenvalue and ``(s - 1) / 2``
complex pairs):

* nodes ``c``: the roots of ``P_s(2x - 1) - P_(s-1)(2x - 1)`` (Legendre polynomials; the zeros of the
  Radau right polynomial ``d^(s-1)/dx^(s-1) [x^(s-1) (x - 1)^s]``), ``c_s = 1``, polished by Newton steps;
* ``A^-1`` as the differentiation matrix of the collocation polynomial through ``(0, 0), (c_i, z_i)``
  (``Z = h A F`` means ``h F_i = u'(c_i)``), by the barycentric formula, and ``A`` from it;
* the eigenvalues of ``A^-1``: the roots of ``det(I - z A)``, the denominator of the (s-1, s) Padé
  approximation of ``exp(z)``, ``sum_j (-1)^j (2s-1-j)! s! / ((2s-1)! j! (s-j)!) z^j`` (Newton-polished);
* the transformation ``T`` with the conventions of scipy's ``radau.py``: column 0 the real eigenvector
  (eigenvalue ``mu_real``), columns ``2k+1, 2k+2`` the real and imaginary parts of the eigenvector of the
  pair ``alpha_k + i beta_k`` (``beta_k > 0``, pairs by increasing ``alpha_k``), every eigenvector scaled to a
  last component of 1; so ``T^-1 A^-1 T`` is block diagonal with blocks ``mu_real`` and
  ``[[alpha_k, beta_k], [-beta_k, alpha_k]]``, and the complex Newton system of pair ``k`` is
  ``(mu_complex_k / h I - J) (dW_(2k+1) + i dW_(2k+2)) = ...`` with ``mu_complex_k = alpha_k - i beta_k``
  (scipy's ``MU_COMPLEX``);
* the embedded error estimate of order ``s`` (Hairer & Wanner II, Sec. IV.8): the quadrature on the nodes
  ``(0, c_1..c_s)`` with weight ``gamma_0 = 1 / mu_real`` at 0 and order ``s`` has weights ``b_hat``; with
  ``err = (I - h gamma_0 J)^-1 (gamma_0 h f(t0, y0) + (b_hat - b)^T A^-1 Z)`` this is
  ``err = (mu_real / h I - J)^-1 (f(t0, y0) + Z^T e / h)`` with ``e = mu_real (b_hat^T A^-1 - (0, .., 0, 1))``
  (scipy's ``E``; Hairer's ``DD1..DDs``, ``e_s = -1 / s``);
* the dense output ``P``: the collocation polynomial is ``y0 + sum_k Q_k x^(k+1)``, ``x = (t - t0) / h``,
  with ``Q = Z^T P``, i.e. ``P = V^-T`` for ``V_ik = c_i^(k+1)``.

Hairer's Fortran codes scale ``T`` differently (RADAU5: the real eigenvector of unit length and the
imaginary parts with the opposite sign); scaling a column of ``T`` changes only the norm in which the
Newton increments are measured.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import factorial

import numpy as np
from numpy.polynomial import legendre

# --- the 3-stage method (scipy's radau.py) -----------------------------------------------------------
S6 = 6**0.5
C = np.array([(4 - S6) / 10, (4 + S6) / 10, 1.0])
E = np.array([-13 - 7 * S6, -13 + 7 * S6, -1.0]) / 3
MU_REAL = 3 + 3 ** (2 / 3) - 3 ** (1 / 3)
MU_COMPLEX = 3 + 0.5 * (3 ** (1 / 3) - 3 ** (2 / 3)) - 0.5j * (3 ** (5 / 6) + 3 ** (7 / 6))
T = np.array(
    [
        [0.09443876248897524, -0.14125529502095421, 0.03002919410514742],
        [0.25021312296533332, 0.20412935229379994, -0.38294211275726192],
        [1.0, 1.0, 0.0],
    ]
)
TI = np.array(
    [
        [4.17871859155190428, 0.32768282076106237, 0.52337644549944951],
        [-4.17871859155190428, -0.32768282076106237, 0.47662355450055044],
        [0.50287263494578682, -2.57192694985560522, 0.59603920482822492],
    ]
)
P = np.array(
    [
        [13 / 3 + 7 * S6 / 3, -23 / 3 - 22 * S6 / 3, 10 / 3 + 5 * S6],
        [13 / 3 - 7 * S6 / 3, -23 / 3 + 22 * S6 / 3, 10 / 3 - 5 * S6],
        [1 / 3, -8 / 3, 10 / 3],
    ]
)
NEWTON_MAXITER = 6  # scipy's limit of simplified Newton iterations per step (3 stages)
# radau.f allows NS = 5 five Newton iterations more than NS = 3 (NIT + 5; 12 with its default NIT = 7)
NEWTON_MAXITER_5 = NEWTON_MAXITER + 5
STAGES = (3, 5)  # the methods solve_radau offers


@dataclass(frozen=True)
class RadauTableau:
    """The constants of the ``s``-stage Radau IIA method; see the module docstring for the conventions."""

    c: np.ndarray  # (s,) nodes, c[-1] = 1
    a: np.ndarray  # (s, s) Butcher matrix
    t: np.ndarray  # (s, s) T, T^-1 A^-1 T block diagonal
    ti: np.ndarray  # (s, s) T^-1
    mu_real: float  # the real eigenvalue of A^-1 (1 / gamma_0)
    mu_complex: np.ndarray  # ((s - 1) / 2,) alpha_k - i beta_k
    e: np.ndarray  # (s,) error-estimate weights
    p: np.ndarray  # (s, s) dense-output matrix

    @property
    def stages(self) -> int:
        return int(self.c.shape[0])


def radau_nodes(s: int) -> np.ndarray:
    """The ``s`` Radau IIA nodes on (0, 1], increasing, the last one exactly 1."""
    coef = np.zeros(s + 1)
    coef[s] = 1.0
    coef[s - 1] = -1.0
    dcoef = legendre.legder(coef)
    x = np.sort(legendre.legroots(coef).real)
    for _ in range(3):
        x = x - legendre.legval(x, coef) / legendre.legval(x, dcoef)
    c = (x + 1.0) / 2.0
    c[-1] = 1.0
    return c


def collocation_inverse(c: np.ndarray) -> np.ndarray:
    """``A^-1``: derivatives at ``c_i`` of the Lagrange basis on ``(0, c_1..c_s)`` (barycentric formula)."""
    x = np.concatenate([[0.0], c])
    m = x.shape[0]
    diff = x[:, None] - x[None, :]
    np.fill_diagonal(diff, 1.0)
    w = 1.0 / np.prod(diff, axis=1)  # barycentric weights
    d = (w[None, :] / w[:, None]) / diff
    np.fill_diagonal(d, 0.0)
    d[np.arange(m), np.arange(m)] = -d.sum(axis=1)
    return d[1:, 1:]


def _inverse_eigenvalues(s: int) -> np.ndarray:
    """Roots of ``det(I - z A)`` (the (s-1, s) Padé denominator of exp), i.e. the eigenvalues of ``A^-1``."""

    def coefficient(j: int) -> float:
        return (
            (-1) ** j
            * factorial(2 * s - 1 - j)
            * factorial(s)
            / (factorial(2 * s - 1) * factorial(j) * factorial(s - j))
        )

    coef = np.array([coefficient(j) for j in range(s + 1)])
    poly = np.polynomial.Polynomial(coef)
    dpoly = poly.deriv()
    z = poly.roots().astype(complex)
    for _ in range(3):
        z = z - poly(z) / dpoly(z)
    return z


def _eigenvector(a_inv: np.ndarray, mu: complex) -> np.ndarray:
    """The eigenvector of ``a_inv`` for the simple eigenvalue ``mu``, scaled to a last component of 1."""
    s = a_inv.shape[0]
    m = a_inv.astype(complex) - mu * np.eye(s)
    # rows 0..s-2 of (A^-1 - mu I) v = 0 with v[-1] = 1
    v = np.linalg.solve(m[:-1, :-1], -m[:-1, -1])
    return np.concatenate([v, [1.0]])


def radau_iia(s: int) -> RadauTableau:
    """Construct the constants of the ``s``-stage Radau IIA method (``s`` odd, >= 3)."""
    if not (isinstance(s, int) and s >= 3 and s % 2 == 1):
        raise ValueError(f"radau_iia: s = {s!r}, expected an odd integer >= 3")
    c = radau_nodes(s)
    a_inv = collocation_inverse(c)
    a = np.linalg.inv(a_inv)
    lam = _inverse_eigenvalues(s)
    mu_real = float(lam[np.argmin(np.abs(lam.imag))].real)
    upper = sorted((z for z in lam if z.imag > 1e-8), key=lambda z: z.real)
    t = np.empty((s, s))
    t[:, 0] = _eigenvector(a_inv, mu_real).real
    for k, z in enumerate(upper):
        v = _eigenvector(a_inv, z)
        t[:, 2 * k + 1] = v.real
        t[:, 2 * k + 2] = v.imag
    ti = np.linalg.inv(t)
    mu_complex = np.array([z.conjugate() for z in upper])
    # embedded quadrature of order s on (0, c): gamma_0 at 0, b_hat on c
    vt = np.vander(c, s, increasing=True).T  # vt[k, i] = c_i^k
    rhs = 1.0 / np.arange(1, s + 1)
    rhs[0] -= 1.0 / mu_real
    b_hat = np.linalg.solve(vt, rhs)
    e = mu_real * (b_hat @ a_inv - np.eye(s)[-1])
    v_dense = c[:, None] ** np.arange(1, s + 1)[None, :]  # V_ik = c_i^(k+1)
    p = np.linalg.inv(v_dense).T
    return RadauTableau(c=c, a=a, t=t, ti=ti, mu_real=mu_real, mu_complex=mu_complex, e=e, p=p)


#: the method constants as the workspace takes them (:func:`method_constants`)
MethodConstants = tuple[
    np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, float, np.ndarray, int, bool
]


def _pack(
    c: np.ndarray,
    t: np.ndarray,
    ti: np.ndarray,
    e: np.ndarray,
    p: np.ndarray,
    mu_real: float,
    mu_complex: np.ndarray,
    newton_maxiter: int,
    mean_rate: bool,
) -> MethodConstants:
    """``(c, T, TI, TI_complex, E, P^T, mu_real, mu_complex, newton_maxiter, mean_rate)``, contiguous, with
    ``TI_complex[k] = TI[2k+1] + i TI[2k+2]`` (the rows of ``TI`` that give the unknown of complex pair
    ``k``) and ``mean_rate`` the choice of Newton contraction estimate (``collocation.solve_collocation``).
    """
    ti_complex = ti[1::2] + 1j * ti[2::2]
    arrays = (c, t, ti, ti_complex, e, p.T)
    c_, t_, ti_, tic_, e_, p_ = (np.ascontiguousarray(a) for a in arrays)
    mu_c = np.ascontiguousarray(mu_complex, dtype=np.complex128)
    return (c_, t_, ti_, tic_, e_, p_, float(mu_real), mu_c, int(newton_maxiter), bool(mean_rate))


def _five_stage() -> MethodConstants:
    tab = radau_iia(5)
    return _pack(tab.c, tab.t, tab.ti, tab.e, tab.p, tab.mu_real, tab.mu_complex, NEWTON_MAXITER_5, True)


_METHODS: dict[int, MethodConstants] = {
    3: _pack(C, T, TI, E, P, MU_REAL, np.array([MU_COMPLEX]), NEWTON_MAXITER, False),
    5: _five_stage(),
}


def method_constants(stages: int) -> MethodConstants:
    """The constants of the 3-stage (scipy's closed forms, scipy's contraction estimate) or the 5-stage
    method (:func:`radau_iia`; 11 Newton iterations and RADAU's mean contraction estimate)."""
    return _METHODS[stages]
