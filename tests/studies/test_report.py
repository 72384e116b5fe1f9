"""`studies/report.py`: the claims checked on every interface of a system (HS3's boom pivot too)."""

from __future__ import annotations

from typing import Any

from hybridlab.studies.report import claims
from hybridlab.studies.sweep import EXTRA, NORMS


def _rows() -> list[dict[str, Any]]:
    rows = []
    for w in (1.0, 3.0, 5.0):
        for system in ("HS1", "HS2", "HS3"):
            row: dict[str, Any] = {"Omega": w, "system": system, "status": "ok", "rs_regime": "regular"}
            row.update(dict.fromkeys(NORMS, 0.1))
            row.update(dict.fromkeys(EXTRA, None))
            if system == "HS3":
                row["E^HI_delta"] = 0.363 if w == 5.0 else 0.2
                row.update(dict.fromkeys(EXTRA, 0.05))
                row["E^HI_delta[boom]"] = 0.415 if w == 5.0 else 0.9 if w == 3.0 else 0.05
            rows.append(row)
    return rows


def test_the_hs3_bound_considers_its_boom_interface() -> None:
    (hs3,) = [c for c in claims(_rows(), {}) if "HS3 typically has a larger error" in c.paper]
    assert hs3.numbers.startswith("largest HS3 norm 0.9 (E^HI_delta[boom] at Omega = 3)"), hs3.numbers
    assert "E^HI_delta[boom] 1" in hs3.numbers and hs3.verdict == "not reproduced"
