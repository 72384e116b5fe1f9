"""`analysis/modes.py`'s poles: oscillatory modes and real poles listed apart (`hybridlab modes`)."""

from __future__ import annotations

import pytest

from hybridlab.analysis.modes import REAL_POLE_RTOL, linear_poles
from hybridlab.cli import main


def test_hs1_lists_its_real_poles_apart_from_its_modes(capsys: pytest.CaptureFixture[str]) -> None:
    modes, real = linear_poles("HS1")
    # every oscillatory mode oscillates: its damped frequency is far above REAL_POLE_RTOL of |lambda|
    assert modes and all(m.omega_d > REAL_POLE_RTOL * m.omega and m.zeta < 0.999 for m in modes)
    swing = [m for m in modes if 1.7 < m.omega < 1.85]
    assert len(swing) == 2  # the payload's two swings
    # real poles (among them six at 20 1/s), none of them listed as a mode with zeta = 1
    assert real and all(r.rate > 0 and r.time_constant == pytest.approx(1 / r.rate) for r in real)
    assert any(abs(r.rate - 20.0) < 1e-3 for r in real)
    assert main(["modes", "--system", "HS1", "--duration", "20", "--peaks", "1"]) == 0
    out = capsys.readouterr().out
    assert "HS1: real poles (no oscillation" in out and " 1.0000 " not in out
