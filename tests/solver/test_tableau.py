"""Tests of the Radau IIA constants (hybridlab.solver.tableau): the construction of radau_iia against
scipy's closed-form 3-stage constants and Hairer's RADAU values for 5 stages, and the order conditions."""

from __future__ import annotations

import numpy as np

from hybridlab.solver import tableau
from hybridlab.solver.tableau import method_constants, radau_iia, stored_tableau

# radau.f (E. Hairer), subroutines COERCV and COERTV for NS = 5: nodes, error weights DD1..DD5, the real
# eigenvalue U1 and the pairs ALPH + i BETA of A^-1, and the transformation T5
HAIRER_C5 = [
    0.05710419611451768219312,
    0.27684301363812382768,
    0.5835904323689168200567,
    0.8602401356562194478479,
]
HAIRER_DD5 = [
    -27.78093394406463730479,
    3.641478498049213152712,
    -1.252547721169118720491,
    0.5920031671845428725662,
]
HAIRER_U1 = 6.286704751729276645173
HAIRER_PAIRS5 = [
    3.655694325463572258243 + 6.543736899360077294021j,
    5.70095329867178941917 + 3.210265600308549888425j,
]
HAIRER_T5 = [
    [
        -0.01251758622050104589,
        -0.01024204781790882707,
        0.04767387729029572386,
        -0.01147851525522951471,
        -0.01401985889287541028,
    ],
    [
        -0.00149167015189538243,
        0.05017286451737105816,
        -0.09433181918161143698,
        -0.00766883074918016289,
        0.02470857842651852681,
    ],
    [
        -0.07298187638808714862,
        -0.23053953404341794672,
        0.10270304538012589979,
        0.01939846399882895091,
        0.08180035370375117084,
    ],
    [
        -0.38009144000356810413,
        0.37789390224886124954,
        0.46674413033249435929,
        0.40760117128019906662,
        0.19968242788680252594,
    ],
    [-0.92197897368121048849, 1.0, 0.0, 1.0, 0.0],
]


def test_tableau_construction_reproduces_the_three_stage_constants() -> None:
    """radau_iia(3) (nodes, collocation, eigen-decomposition, embedded estimate, dense output, all in
    numpy) against scipy's closed-form constants used by the 3-stage method: same conventions, 1e-12."""
    tab = radau_iia(3)
    for name, got, want in [
        ("C", tab.c, tableau.C),
        ("T", tab.t, tableau.T),
        ("TI", tab.ti, tableau.TI),
        ("MU_REAL", tab.mu_real, tableau.MU_REAL),
        ("MU_COMPLEX", tab.mu_complex[0], tableau.MU_COMPLEX),
        ("E", tab.e, tableau.E),
        ("P", tab.p, tableau.P),
    ]:
        scale = np.max(np.abs(want))
        assert np.max(np.abs(np.asarray(got) - np.asarray(want))) < 1e-12 * scale, name


def test_five_stage_tableau_matches_hairers_radau() -> None:
    tab = radau_iia(5)
    rel = 1e-12
    np.testing.assert_allclose(tab.c, [*HAIRER_C5, 1.0], rtol=rel)
    np.testing.assert_allclose(tab.e, [*HAIRER_DD5, -0.2], rtol=rel)
    assert abs(tab.mu_real - HAIRER_U1) < rel * HAIRER_U1
    np.testing.assert_allclose(tab.mu_complex, np.conj(HAIRER_PAIRS5), rtol=rel)
    # Hairer scales the real eigenvector to unit length and negates the imaginary parts
    t_hairer = tab.t * np.array([-1.0 / np.linalg.norm(tab.t[:, 0]), 1.0, -1.0, 1.0, -1.0])
    np.testing.assert_allclose(t_hairer, HAIRER_T5, rtol=0, atol=rel)
    # order conditions: stage order 5 (C(5)), quadrature order 9 (B(9)) with b = the last row of A
    for k in range(1, 6):
        np.testing.assert_allclose(tab.a @ tab.c ** (k - 1), tab.c**k / k, rtol=0, atol=1e-14)
    for k in range(1, 10):
        assert abs(tab.a[-1] @ tab.c ** (k - 1) - 1 / k) < 1e-14
    # T block-diagonalises A^-1: mu_real, then [[alpha, beta], [-beta, alpha]] per pair
    blocks = tab.ti @ np.linalg.inv(tab.a) @ tab.t
    expected = np.zeros((5, 5))
    expected[0, 0] = tab.mu_real
    for k, mu in enumerate(tab.mu_complex):
        i = 2 * k + 1
        expected[i : i + 2, i : i + 2] = [[mu.real, -mu.imag], [mu.imag, mu.real]]
    np.testing.assert_allclose(blocks, expected, rtol=0, atol=1e-11)
    # dense output: Q = Z^T P interpolates the stage values at the nodes
    z = np.arange(1.0, 6.0)
    q = z @ tab.p
    np.testing.assert_allclose([q @ tab.c[i] ** np.arange(1, 6) for i in range(5)], z, rtol=1e-13)


def test_method_constants_are_contiguous_and_match_the_tableaus() -> None:
    """The packed constants: scipy's closed forms for 3 stages, the stored ones for 5, TI's complex rows."""
    for stages, (c, t, ti, ti_complex, e, pt, mu_real, mu_complex, maxiter, mean_rate) in (
        (s, method_constants(s)) for s in tableau.STAGES
    ):
        ref = stored_tableau() if stages == 5 else None
        want_c = tableau.C if ref is None else ref.c
        want_p = tableau.P if ref is None else ref.p
        assert c.shape == (stages,) and np.array_equal(c, want_c)
        assert np.array_equal(pt, want_p.T)
        assert all(a.flags.c_contiguous for a in (c, t, ti, ti_complex, e, pt, mu_complex))
        assert mu_complex.shape == ((stages - 1) // 2,)
        np.testing.assert_array_equal(ti_complex, ti[1::2] + 1j * ti[2::2])
        assert (maxiter, mean_rate) == ((6, False) if stages == 3 else (11, True))
        assert isinstance(mu_real, float)


def test_the_five_stage_constants_are_stored_and_the_construction_reproduces_them() -> None:
    """The 5-stage method's constants are the stored bits; numpy's construction gives them to 1e-13."""
    stored, built = stored_tableau(), radau_iia(5)
    for name in ("c", "a", "t", "ti", "e", "p", "mu_complex"):
        got, want = np.asarray(getattr(built, name)), np.asarray(getattr(stored, name))
        assert np.max(np.abs(got - want)) <= 1e-13 * np.max(np.abs(want)), name
    assert abs(built.mu_real - stored.mu_real) <= 1e-13 * stored.mu_real
    assert np.array_equal(method_constants(5)[1], stored.t)


_METHOD_BITS = (
    "import hashlib, numpy as np\n"
    "from hybridlab.solver.tableau import method_constants\n"
    "print(hashlib.sha1(b''.join(np.asarray(a).tobytes() for a in method_constants(5)[:8])).hexdigest())\n"
)


def test_the_five_stage_method_has_the_same_bits_with_other_numpy_and_blas_kernels() -> None:
    """Other CPUs pick other numpy SIMD kernels and OpenBLAS kernels (emulated by disabling numpy's
    X86_V3 dispatch and forcing OpenBLAS's Prescott kernels): the method's constants stay the same bits."""
    import os
    import subprocess
    import sys

    def bits(**env: str) -> str:
        run = subprocess.run([sys.executable, "-c", _METHOD_BITS], env=os.environ | env, capture_output=True,
                             text=True, timeout=120, check=True)  # fmt: skip
        return run.stdout.strip()

    assert bits(NPY_DISABLE_CPU_FEATURES="X86_V3", OPENBLAS_CORETYPE="Prescott") == bits()
