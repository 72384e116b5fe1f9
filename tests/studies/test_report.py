"""`studies/report.py`: the claims checked on every interface of a system (HS3's boom pivot too), their
margins, and the borderline verdicts: those that a change of the norms within their uncertainty flips."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np

from hybridlab.studies.report import ALL_NORMS, CHAOTIC_SPREAD, UNVERIFIED_FACTOR, Uncertainty, claims
from hybridlab.studies.sweep import EXTRA, NORMS, read_table

CLI = [sys.executable, "-m", "hybridlab.cli"]
QUICK = ["sweep", "--quick", "--omega", "0.5,2,3.5,5", "--duration", "20", "--workers", "2"]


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


def _summary(report: str) -> dict[str, str]:
    """The summary table of a report.md: statement -> the verdict as shown."""
    out = {}
    for line in report.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 4 and cells[0].startswith("4.") and cells[3].startswith("**"):
            out[cells[1]] = cells[3].strip("*")
    return out


def _nominal(shown: str) -> str:
    """'borderline (X here, ...)' -> X; any other verdict as it is."""
    return shown.removeprefix("borderline (").split(" here")[0]


def _uncertainty(rows: list[dict[str, Any]]) -> Uncertainty:
    return Uncertainty(rows, 8.6e-5, "the full grid's accuracy check")


def test_a_verdict_at_its_threshold_is_borderline_and_one_far_from_it_is_not() -> None:
    rows = _rows()
    (hs1,) = [c for c in claims(rows, {}, _uncertainty(rows)) if "HS1 never go above 0.4" in c.paper]
    assert hs1.verdict == "reproduced" and not hs1.borderline
    assert "the largest HS1 norm 0.1 against 0.4: 75 % below it" in hs1.margin, hs1.margin
    for r in rows:
        if r["system"] == "HS1" and r["Omega"] == 3.0:
            r["E^HI_y"] = 0.39999  # 2.5e-5 below the bound, inside u_0 = 8.6e-5
    (hs1,) = [c for c in claims(rows, {}, _uncertainty(rows)) if "HS1 never go above 0.4" in c.paper]
    assert hs1.verdict == "reproduced" and hs1.reachable == ("reproduced", "not reproduced")
    assert hs1.shown == "borderline (reproduced here, not reproduced within the uncertainty)"
    for r in rows:
        r["rs_regime"] = "chaotic" if r["Omega"] == 3.0 else "regular"
        if r["system"] == "HS1" and r["Omega"] == 3.0:
            r["E^HI_y"] = 0.3  # a chaotic run's norm moves by up to CHAOTIC_SPREAD
    (hs1,) = [c for c in claims(rows, {}, _uncertainty(rows)) if "HS1 never go above 0.4" in c.paper]
    assert (
        hs1.borderline and f"within the uncertainty 0.133 to {0.3 * (1 + CHAOTIC_SPREAD):.3g}" in hs1.margin
    )


def test_the_full_grids_norms_moved_within_their_uncertainty_flip_only_borderline_verdicts() -> None:
    """docs/sweep/norms.csv with every norm moved at random within its uncertainty (and to either end):
    a verdict that changes is one the report marks borderline, and the new verdict is one it names."""
    rows = [r for r in read_table(Path(__file__).parents[2] / "docs" / "sweep" / "norms.csv")]
    unc = _uncertainty([r for r in rows if r["status"] == "ok"])
    nominal = {c.paper: c for c in claims(rows, {}, unc)}
    assert any(c.borderline for c in nominal.values()) and not all(c.borderline for c in nominal.values())
    rng = np.random.default_rng(22)
    flips = 0
    for trial in range(8):
        moved = []
        for r in rows:
            u = unc.of(r) if r["status"] == "ok" else 0.0
            side = (1.0, -1.0)[trial] if trial < 2 else None
            moved.append(r | {c: r[c] * (1 + u) ** (side if side is not None else rng.uniform(-1, 1))
                              for c in ALL_NORMS if r.get(c) is not None})  # fmt: skip
        for c in claims(moved, {}, unc):
            was = nominal[c.paper]
            if c.verdict != was.verdict:
                flips += 1
                assert was.borderline and c.verdict in was.reachable, (c.paper, was.reachable, c.verdict)
    assert flips > 0  # the moves are large enough to matter where the report says so


def test_quick_sweeps_at_two_tolerances_flip_no_verdict_that_is_not_borderline(tmp_path: Path) -> None:
    """A quick sweep at rtol 1e-5 and at 3e-5: their norms differ by less than the report's uncertainty
    where RS is regular, and a verdict that differs between the two reports is borderline in both."""
    reports, tables = {}, {}
    for rtol, atol in (("1e-5", "1e-7"), ("3e-5", "3e-7")):
        out = tmp_path / rtol
        r = subprocess.run(
            [*CLI, *QUICK, "--rtol", rtol, "--atol", atol, "--out", str(out)],
            capture_output=True, text=True, timeout=600, check=False,
        )  # fmt: skip
        assert r.returncode == 0, r.stderr
        reports[rtol] = _summary((out / "report.md").read_text())
        tables[rtol] = {(x["system"], x["Omega"]): x for x in read_table(out / "norms.csv")}
    a, b = reports["1e-5"], reports["3e-5"]
    assert len(a) == len(b) == 10
    for paper, shown in a.items():
        if shown.split(" (")[0] != b[paper].split(" (")[0]:
            assert shown.startswith("borderline") and b[paper].startswith("borderline"), (
                paper,
                shown,
                b[paper],
            )
    loose = list(tables["3e-5"].values())
    unc = Uncertainty(loose, UNVERIFIED_FACTOR * 3e-5, "10 x rtol")
    for key, x in tables["1e-5"].items():
        y = tables["3e-5"][key]
        for c in ALL_NORMS:
            if x.get(c) is not None and y["rs_regime"] != "chaotic":
                assert abs(x[c] - y[c]) <= unc.of(y) * abs(y[c]), (key, c, x[c], y[c], unc.of(y))
