"""Why the ATS at 0 ms beats the monolithic "theoretical best case" in `docs/figures/delay.png`
(paper-notes N16): the best case carries the paper's PI-SMD actuator and its lag, which the ATS partly
undoes; with an ideal actuator the monolithic HS1 is RS."""

from __future__ import annotations

import csv
from pathlib import Path

from hybridlab.analysis.monolithic import SolverOptions, simulate
from hybridlab.analysis.norms import error_norms
from hybridlab.mechanics.parameters import CraneParameters

FIGURE = Path(__file__).resolve().parents[2] / "docs" / "figures" / "delay.csv"


def test_the_ats_lands_between_the_ideal_and_the_papers_actuator() -> None:
    rows = list(csv.DictReader(FIGURE.open()))
    ats = next(float(r["E_s^WS"]) for r in rows if r["compensation"] == "ats" and float(r["delay_s"]) == 0)
    params, opts = CraneParameters(), SolverOptions(dt_out=0.01)
    rs = simulate("RS", params, duration=20.0, options=opts)
    paper, ideal = (
        error_norms(rs, simulate("HS1", params, duration=20.0, options=opts, ideal=i)).final()["E_s^WS"]
        for i in (False, True)
    )
    assert ideal < 1e-9 < 0.0030 < ats < 0.0035 < paper < 0.0050, (ideal, ats, paper)
