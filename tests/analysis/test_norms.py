"""Eqs. (163)-(165) on signals whose norms are known in closed form."""

from __future__ import annotations

import numpy as np
import pytest

from hybridlab.analysis.monolithic import SolverOptions, simulate
from hybridlab.analysis.norms import error_norms, hybrid_interface, hybrid_system, whole_system
from hybridlab.errors import ConfigError

T = np.linspace(0.0, 10.0, 2001)
A = np.column_stack([np.sin(T), np.cos(T)])


def test_identical_signals_have_zero_error() -> None:
    assert whole_system(T, A, A)[-1] == 0.0
    assert hybrid_interface(T, A, A, A)[-1] == 0.0
    assert hybrid_system(T, A, A)[-1] == 0.0


def test_scaled_signal_gives_the_scale() -> None:
    eps = 0.03
    assert whole_system(T, A, (1 + eps) * A)[-1] == pytest.approx(eps, rel=1e-12)
    assert hybrid_interface(T, A, (1 + eps) * A, (1 - eps) * A)[-1] == pytest.approx(
        np.sqrt(2) * eps, rel=1e-12
    )
    assert hybrid_system(T, A, (1 + eps) * A)[-1] == pytest.approx(eps, rel=1e-12)  # normalised by a_c


def test_running_norm_of_a_known_integral() -> None:
    """a = 1, a_hat = 1 + t: E(t) = sqrt(t^3 / 3) / sqrt(t) = t / sqrt(3)."""
    t = np.linspace(0.0, 2.0, 200001)
    E = whole_system(t, np.ones_like(t), 1 + t)
    assert np.isnan(E[0])
    np.testing.assert_allclose(E[1000::1000], t[1000::1000] / np.sqrt(3), rtol=1e-6)


def test_scalar_energy_vector() -> None:
    E = 5.0 + np.sin(T)
    assert whole_system(T, E, E + 0.1)[-1] == pytest.approx(
        0.1 / np.sqrt(np.trapezoid(E**2, T) / T[-1]), rel=1e-9
    )


def test_paper_norms_need_the_reference_system() -> None:
    opts = SolverOptions(dt_out=0.05)
    hs1 = simulate("HS1", duration=0.5, options=opts)
    with pytest.raises(ConfigError, match="reference system is 'HS1', expected 'RS'"):
        error_norms(hs1, hs1)
    rs = simulate("RS", duration=0.5, options=opts)
    norms = error_norms(rs, hs1).final()
    assert set(norms) == {"E_s^WS", "E_E^WS"} | {
        f"E^{k}_{q}[base]" for k in ("HI", "HS") for q in ("delta", "x", "y")
    }
    assert all(np.isfinite(v) and v >= 0 for v in norms.values())
