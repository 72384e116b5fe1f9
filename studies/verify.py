"""The sweep's accuracy check: sampled values of Omega solved again at tighter tolerances.

For each sampled Omega, RS and every hybrid system are solved with rtol and atol divided by `factor`
and every final norm of Eqs. (163)-(165) is set beside the sweep's. The largest relative difference
per system says how many digits of the table hold. The samples are drawn where RS is not chaotic
(`analysis.chaos`): there no tolerance makes the norms reproducible (`regular_omegas`).
"""

from __future__ import annotations

import csv
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from hybridlab.studies.chaos import NEAR_POLE, near_pole
from hybridlab.studies.sweep import RunSettings, RunStore, SweepConfig, hybrid_task, reference_task


def sample(omegas: tuple[float, ...], n: int) -> list[float]:
    """n values of the grid, evenly spread over it (both ends included when n >= 2)."""
    if n <= 0 or not omegas:
        return []
    idx = np.unique(np.round(np.linspace(0, len(omegas) - 1, min(n, len(omegas)))).astype(int))
    return [omegas[i] for i in idx]


def regular_omegas(config: SweepConfig) -> tuple[float, ...]:
    """The grid's values of Omega where the stored RS run is not chaotic. At a chaotic one no tolerance
    reproduces the norms, and a tight solve can cost 100x the sweep's (HS1 at Omega = 5: 3.3 s at rtol
    1e-6, over 5 min at 1e-8, its payload within |sin phi| = 0.003 of the pole, paper-notes N10)."""
    store = RunStore(config.out)
    return tuple(
        w
        for w in config.omegas
        if ((store.load("RS", w) or {}).get("sensitivity") or {}).get("regime") != "chaotic"
    )


def tightened(settings: RunSettings, factor: float) -> RunSettings:
    """The sweep's settings with rtol and atol divided by `factor`."""
    return replace(settings, rtol=settings.rtol / factor, atol=settings.atol / factor)


def submit(client: Any, config: SweepConfig, omegas: list[float], factor: float) -> list[dict[str, Any]]:
    """Solve RS and every hybrid system at each of `omegas` with tightened tolerances on the Dask
    `client` (one task per run, each hybrid after its RS); their final norms, per Omega."""
    tight = tightened(config.settings, factor)
    futures = []
    for w in omegas:
        ref = client.submit(reference_task, tight, w, False, pure=False)
        futures.append(
            (w, {s: client.submit(hybrid_task, tight, s, w, ref, pure=False) for s in config.hybrids})
        )
    return [
        {
            "Omega": w,
            "rtol": tight.rtol,
            "atol": tight.atol,
            "norms": {s: f.result()["norms"] for s, f in fs.items()},
        }
        for w, fs in futures
    ]


def compare(config: SweepConfig, checks: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per (Omega, system): the worst relative difference of a final norm, which norm, and
    whether RS is chaotic there (the sweep's own sensitivity measure)."""
    store = RunStore(config.out)
    rows = []
    for chk in checks:
        omega = chk["Omega"]
        rs = store.load("RS", omega) or {}
        chaotic = (rs.get("sensitivity") or {}).get("regime") == "chaotic"
        for system, tight in chk["norms"].items():
            rec = store.load(system, omega)
            if rec is None or rec.get("status") != "ok":
                continue
            diffs = {k: abs(rec["norms"][k] - v) / max(abs(v), 1e-300) for k, v in tight.items()}
            worst = max(diffs, key=lambda k: diffs[k])
            pole = float((rec.get("solver") or {}).get("min_abs_sin_phi", np.nan))
            rows.append({"Omega": omega, "system": system, "worst_norm": worst,
                         "worst_relative_difference": diffs[worst], "rs_chaotic": chaotic,
                         "min_abs_sin_phi": pole, "rtol": chk["rtol"], "atol": chk["atol"]})  # fmt: skip
    return rows


def write(rows: list[dict[str, Any]], path: Path) -> Path:
    keys = ["Omega", "system", "worst_norm", "worst_relative_difference", "rs_chaotic", "min_abs_sin_phi",
            "rtol", "atol"]  # fmt: skip
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    return path


def kinds(rows: list[dict[str, Any]]) -> tuple[list[dict[str, Any]], ...]:
    """The rows of `compare` as (regular, near the pole, RS chaotic): where the norms must hold to the
    tolerance; where the hybrid's own payload swung to within NEAR_POLE of the pole; where RS is chaotic."""
    return (
        [r for r in rows if not r["rs_chaotic"] and not near_pole(r.get("min_abs_sin_phi"))],
        [r for r in rows if not r["rs_chaotic"] and near_pole(r.get("min_abs_sin_phi"))],
        [r for r in rows if r["rs_chaotic"]],
    )


def report_section(rows: list[dict[str, Any]], settings: RunSettings, factor: float) -> str:
    """Markdown: the accuracy check, for the report."""
    if not rows:
        return ""

    regular, swung, chaotic = kinds(rows)
    lines = [
        "## Accuracy check",
        "",
        f"{len({r['Omega'] for r in rows})} values of Omega, sampled where RS is not chaotic, solved again "
        "with rtol and atol / "
        f"{factor:g} (rtol {settings.rtol / factor:g}, atol {settings.atol / factor:g}); the largest "
        "relative difference of any final norm of each system (`verification.csv`):",
        "",
        "| Omega | system | worst norm | relative difference | RS chaotic | min abs(sin phi) of the system |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        lines.append(
            f"| {r['Omega']:g} | {r['system']} | {r['worst_norm']} | {r['worst_relative_difference']:.2e} |"
            f" {'yes' if r['rs_chaotic'] else 'no'} | {r.get('min_abs_sin_phi', np.nan):.3g} |"
        )
    if regular:
        worst = max(regular, key=lambda r: r["worst_relative_difference"])
        d = worst["worst_relative_difference"]
        lines += [
            "",
            f"Where RS is not chaotic and the system's payload stays away from the pole, the sweep's norms"
            f" hold to {d:.1e} relative or better (worst: {worst['system']} {worst['worst_norm']} at"
            f" Omega = {worst['Omega']:g}).",
        ]
    if swung:
        lines += [
            "",
            "Where RS is regular but the hybrid's own payload swung to within |sin phi| < "
            f"{NEAR_POLE:g} of the pole (paper-notes N10), the hybrid is in a chaotic swing of its own, as RS"
            " is in its chaotic windows, and its norms are not reproducible either: "
            + "; ".join(
                f"{r['system']} at Omega = {r['Omega']:g} (|sin phi| >= {r['min_abs_sin_phi']:.2g},"
                f" {r['worst_norm']} {r['worst_relative_difference']:.1e} apart)"
                for r in swung
            )
            + ".",
        ]
    if chaotic:
        lines += ["Where RS is chaotic, no tolerance reproduces the norms: those rows say how far apart two"
                  " accurate solves end, not an error of the sweep."]  # fmt: skip
    return "\n".join(lines) + "\n"
