"""Constants of the s-stage Radau IIA method (order 2s - 1, stage order s) in the form the solver uses.

Pure numpy. The 3-stage method keeps scipy's closed-form constants (``scipy/integrate/_ivp/radau.py``:
``C``, ``E``, ``MU_REAL``, ``MU_COMPLEX``, ``T``, ``TI``, ``P``); :func:`radau_iia` constructs them for any
odd ``s`` (``tests/solver/test_tableau.py`` checks that it reproduces the 3-stage ones and Hairer's
``COERCV``/``COERTV`` values for ``s = 5``); the 5-stage method takes its constants stored bit for bit
(:func:`stored_tableau`), and :func:`method_constants` packs either set as the workspace takes it. For
``s`` stages (odd, so that ``A^-1`` has one real eigenvalue and ``(s - 1) / 2`` complex pairs):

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
from typing import Any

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


# The 5-stage constants as `radau_iia(5)` gives them with numpy's X86_V3 kernels and OpenBLAS's Zen
# kernels, stored bit for bit (float.hex). Constructed at import, they would change in the last bits with
# the CPU (numpy's SIMD dispatch and OpenBLAS's kernel choice reorder sums in legroots, inv and solve), and
# with them every solve: near the swing resonance such a change of the method grows to percent-level
# differences of the sweep's norms at t = 1000. tests/solver/test_tableau.py checks that the construction
# reproduces them.
_STORED_5: dict[str, Any] = {
    "c": (
        "0x1.d3cc2dd8d6d30p-5",
        "0x1.1b7cbc26ceaaep-2",
        "0x1.2acc5d7a90e51p-1",
        "0x1.b8716522b33bep-1",
        "0x1.0000000000000p+0",
    ),
    "a": (
        (
            "0x1.2b00db6e3fa2ap-4",
            "-0x1.b6081b306829bp-6",
            "0x1.3200b8a1aa031p-6",
            "-0x1.a605c5bc79bf9p-7",
            "0x1.4a7ccd96a885cp-8",
        ),
        (
            "0x1.3aee82311a74fp-3",
            "0x1.2b72b35cc066ep-3",
            "-0x1.2a8dccf20f1a9p-5",
            "0x1.5be1ebec3e8bbp-6",
            "-0x1.0408781419112p-7",
        ),
        (
            "0x1.1ed95fc4c15afp-3",
            "0x1.3224706ef9ea8p-2",
            "0x1.5736d75c3ae66p-3",
            "-0x1.16465e9a31559p-5",
            "0x1.669f591dfd1b2p-7",
        ),
        (
            "0x1.28be58d5a7eedp-3",
            "0x1.1b22d582aaa21p-2",
            "0x1.4d9df880051b2p-2",
            "0x1.07b19ee2f3aaep-3",
            "-0x1.015ff99971368p-6",
        ),
        (
            "0x1.26534b9cb85dap-3",
            "0x1.201bca8e6636dp-2",
            "0x1.3f4f73b8d3261p-2",
            "0x1.c8eab2b61c943p-3",
            "0x1.47ae147ae147ap-5",
        ),
    ),
    "t": (
        (
            "0x1.bce3049d456a7p-7",
            "-0x1.4f9c863603ac4p-7",
            "-0x1.868b5dfabb14dp-5",
            "-0x1.7820c3d05d51cp-7",
            "0x1.cb6719b83f676p-7",
        ),
        (
            "0x1.a81f754118406p-10",
            "0x1.9b041f87f5bfbp-5",
            "0x1.826214e5b71dfp-4",
            "-0x1.f695a1442b75ep-8",
            "-0x1.94d34a11716ffp-6",
        ),
        (
            "0x1.443b067594e16p-4",
            "-0x1.d8251c793664cp-3",
            "-0x1.a4abf2d1b7443p-4",
            "0x1.3dd30e1ded3a3p-6",
            "-0x1.4f0de33f576ccp-4",
        ),
        (
            "0x1.a6267562c2349p-2",
            "0x1.82f69e7e11143p-2",
            "-0x1.ddf22c5d83196p-2",
            "0x1.a1623391d6c8ep-2",
            "-0x1.98f319cae0a86p-3",
        ),
        ("0x1.0000000000000p+0", "0x1.0000000000000p+0", "0x0.0p+0", "0x1.0000000000000p+0", "0x0.0p+0"),
    ),
    "ti": (
        (
            "0x1.bb29c0f2d2fc3p+4",
            "0x1.99111aaad8a10p+3",
            "0x1.9aafc7bcbfa96p+1",
            "-0x1.e729c0562221ap-1",
            "0x1.7bac81b187479p-1",
        ),
        (
            "0x1.5607268d8e8fcp+2",
            "0x1.25fdcc267b024p+2",
            "-0x1.84a7748010aa8p+1",
            "0x1.0cf810f440d48p+0",
            "-0x1.175346c4058e8p-2",
        ),
        (
            "-0x1.dfc06c7c33fd3p+1",
            "0x1.fe135b74a3827p+1",
            "0x1.0b5ed2d023266p+0",
            "-0x1.2f2115716496bp+0",
            "0x1.ccb73e72d9b8ap-2",
        ),
        (
            "-0x1.0855c54b1b501p+5",
            "-0x1.1608005f0b111p+4",
            "-0x1.608533caefedcp-3",
            "-0x1.96330c92fc3b1p-4",
            "0x1.0ffd21b07b7fbp-1",
        ),
        (
            "0x1.1390f2f71cd12p+3",
            "-0x1.366654626d064p+3",
            "-0x1.ea2ba7f8366fbp+0",
            "-0x1.3597b31c9d9f1p+1",
            "0x1.0c2691306fb50p+0",
        ),
    ),
    "e": (
        "-0x1.bc7eb497617ccp+4",
        "0x1.d21bf7a91a9c7p+1",
        "-0x1.40a6f7ab19a78p+0",
        "0x1.2f1b0a045f176p-1",
        "-0x1.99999999995e5p-3",
    ),
    "p": (
        (
            "0x1.bc7eb49761840p+4",
            "-0x1.a00e434fe8a7ep+7",
            "0x1.06180c94f8341p+9",
            "-0x1.0fea0792124f5p+9",
            "0x1.8fc658b164e46p+7",
        ),
        (
            "-0x1.d21bf7a91ac40p+1",
            "0x1.378893bb8b34ep+6",
            "-0x1.08e5190e3c46ep+8",
            "0x1.3dad05c18ac46p+8",
            "-0x1.fc1766cb7c54dp+6",
        ),
        (
            "0x1.40a6f7ab19ca0p+0",
            "-0x1.d2adbaa2bf606p+4",
            "0x1.13ce497c6e583p+7",
            "-0x1.942e86a2e5e49p+7",
            "0x1.70694d16f289bp+6",
        ),
        (
            "-0x1.2f1b0a045f560p-1",
            "0x1.c394a601492bep+3",
            "-0x1.219560347a042p+6",
            "0x1.ec2c6603666d7p+6",
            "-0x1.00ab647b0cd02p+6",
        ),
        (
            "0x1.9999999999960p-3",
            "-0x1.3333333333343p+2",
            "0x1.9333333333326p+4",
            "-0x1.666666666664ap+5",
            "0x1.933333333330cp+4",
        ),
    ),
    "mu_real": "0x1.92595ee3123f0p+2",
    "mu_complex": (
        ("0x1.d3edcaaa04f81p+1", "-0x1.a2cc95da1851bp+2"),
        ("0x1.6cdc6b397464ap+2", "-0x1.9ae9fbb266466p+1"),
    ),
}


def stored_tableau() -> RadauTableau:
    """The stored 5-stage constants (`_STORED_5`) as a RadauTableau, the same bits on every machine."""
    d = _STORED_5

    def arr(key: str) -> np.ndarray:
        return np.array([[float.fromhex(x) for x in r] for r in d[key]] if isinstance(d[key][0], tuple)
                        else [float.fromhex(x) for x in d[key]])  # fmt: skip

    return RadauTableau(
        c=arr("c"), a=arr("a"), t=arr("t"), ti=arr("ti"), mu_real=float.fromhex(d["mu_real"]),
        mu_complex=np.array([complex(float.fromhex(r), float.fromhex(i)) for r, i in d["mu_complex"]]),
        e=arr("e"), p=arr("p"),
    )  # fmt: skip


def _five_stage() -> MethodConstants:
    tab = stored_tableau()
    return _pack(tab.c, tab.t, tab.ti, tab.e, tab.p, tab.mu_real, tab.mu_complex, NEWTON_MAXITER_5, True)


_METHODS: dict[int, MethodConstants] = {
    3: _pack(C, T, TI, E, P, MU_REAL, np.array([MU_COMPLEX]), NEWTON_MAXITER, False),
    5: _five_stage(),
}


def method_constants(stages: int) -> MethodConstants:
    """The constants of the 3-stage (scipy's closed forms, scipy's contraction estimate) or the 5-stage
    method (:func:`stored_tableau`; 11 Newton iterations and RADAU's mean contraction estimate)."""
    return _METHODS[stages]
