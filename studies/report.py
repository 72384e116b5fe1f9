"""`<out>/report.md`: the sweep's figures beside the statements of the paper's Section 4.

Each statement is checked on the table of norms (Eqs. 163-165, `norms.csv`) and the spectra of Fig. 16,
and marked *reproduced*, *partly reproduced*, *not reproduced* or *not tested* (when the grid or the
run cannot decide it), with our numbers. Every check is done twice: on every Omega, and without the Omega
where the reference itself is chaotic (`hybridlab.studies.chaos`), so the report can say which claims
those points affect. Where our result differs from the paper, the reason is given with the paper-notes
entry (docs/paper-notes.md, N1-N12) that settles the difference.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hybridlab.studies.figures import NORM_FIGURES, load_spectra
from hybridlab.studies.sweep import EXTRA, NORMS, SweepConfig, SweepOutcome

HYBRIDS = ("HS1", "HS2", "HS3")
SPIKE_AT = (1.75, 5.4)
SPIKE_HALF_WIDTH = 0.25  # Omega within this of 1.75 or 5.4 is "near" (and left out of the trend check)
SPIKE_RATIO = 2.0  # a point this many times its neighbours' median is a spike
Rows = list[dict[str, Any]]
#: every norm column of norms.csv: those of the first (or only) interface, then HS3's second (boom)
ALL_NORMS = (*NORMS, *EXTRA)


@dataclass(frozen=True)
class Claim:
    """One statement of Sec. 4 and what our sweep says about it."""

    section: str
    paper: str
    figures: str
    verdict: str
    numbers: str
    chaos: str = ""
    why: str = ""


# --- helpers -------------------------------------------------------------------------------------------


def _ok(rows: Rows) -> Rows:
    return [r for r in rows if r.get("status") == "ok"]


def _regular(rows: Rows) -> Rows:
    return [r for r in rows if r.get("rs_regime") != "chaotic"]


def _vals(rows: Rows, system: str, column: str) -> list[tuple[float, float]]:
    out = []
    for r in rows:
        v = r.get(column)
        if r["system"] == system and v is not None and math.isfinite(v):
            out.append((r["Omega"], float(v)))
    return sorted(out)


def _max(rows: Rows, system: str, columns: Iterable[str]) -> tuple[float, str, float] | None:
    """(largest value, its column, its Omega) over `columns` of `system`, or None."""
    best = None
    for c in columns:
        for w, v in _vals(rows, system, c):
            if best is None or v > best[0]:
                best = (v, c, w)
    return best


def _fmt(x: float | None) -> str:
    if x is None or not math.isfinite(x):
        return "n/a"
    return f"{x:.3g}"


def _grid_step(rows: Rows) -> float:
    ws = sorted({r["Omega"] for r in rows})
    return float(np.min(np.diff(ws))) if len(ws) > 1 else math.inf


def _both(rows: Rows, check: Callable[[Rows], tuple[str, str]]) -> tuple[str, str, str]:
    """(verdict, numbers) on every Omega, and a chaos note from the same check without chaotic Omega."""
    verdict, numbers = check(rows)
    n_chaos = len({r["Omega"] for r in rows if r.get("rs_regime") == "chaotic"})
    if n_chaos == 0:
        return verdict, numbers, "No Omega of this sweep is chaotic; not affected."
    v2, n2 = check(_regular(rows))
    if n2 == numbers:
        note = f"Without the {n_chaos} chaotic Omega: the same numbers (none of them enters); not affected."
    elif v2 == verdict:
        note = f"Without the {n_chaos} chaotic Omega: still {v2}. {n2}"
    else:
        note = f"**Affected**: without the {n_chaos} chaotic Omega it is {v2}. {n2}"
    return verdict, numbers, note


# --- the checks ----------------------------------------------------------------------------------------


def _bound(system: str, bound: float) -> Callable[[Rows], tuple[str, str]]:
    def check(rows: Rows) -> tuple[str, str]:
        m = _max(rows, system, ALL_NORMS)  # every interface: HS3's boom pivot too
        if m is None:
            return "not tested", f"no {system} runs."
        above = {c: sum(v > bound for _, v in _vals(rows, system, c)) for c in ALL_NORMS}
        n_pts = len(_vals(rows, system, "E_s^WS"))
        listed = ", ".join(f"{c} {n}" for c, n in above.items() if n) or "none"
        verdict = "reproduced" if m[0] <= bound else "not reproduced"
        return verdict, (
            f"largest {system} norm {_fmt(m[0])} ({m[1]} at Omega = {m[2]:g}); points above {bound:g}"
            f" out of {n_pts}: {listed}."
        )

    return check


def _hs2_above_one(rows: Rows) -> tuple[str, str]:
    v = _vals(rows, "HS2", "E_s^WS")
    if not v:
        return "not tested", "no HS2 runs."
    above = [w for w, x in v if x > 1]
    where = ", ".join(f"{w:g}" for w in above[:12]) + (" ..." if len(above) > 12 else "")
    return ("reproduced" if above else "not reproduced"), (
        f"HS2 E_s^WS > 1 at {len(above)} of {len(v)} Omega{(' (' + where + ')') if above else ''};"
        f" its largest is {_fmt(max(x for _, x in v))}, median {_fmt(statistics.median(x for _, x in v))}."
    )


def _hs2_energy(rows: Rows) -> tuple[str, str]:
    v = _vals(rows, "HS2", "E_E^WS")
    if not v:
        return "not tested", "no HS2 runs."
    w_max, x_max = max(v, key=lambda p: p[1])
    n_above = sum(x > 0.04 for _, x in v)
    return ("reproduced" if x_max <= 0.04 else "not reproduced"), (
        f"HS2 E_E^WS: largest {_fmt(x_max)} (Omega = {w_max:g}), above 0.04 at {n_above} of {len(v)}"
        f" Omega, median {_fmt(statistics.median(x for _, x in v))}."
    )


def _energy_below_states(rows: Rows) -> tuple[str, str]:
    parts, fracs = [], []
    for s in HYBRIDS:
        e = dict(_vals(rows, s, "E_E^WS"))
        st = dict(_vals(rows, s, "E_s^WS"))
        common = [w for w in e if w in st and st[w] > 0]
        if not common:
            continue
        frac = sum(e[w] < 0.1 * st[w] for w in common) / len(common)
        ratio = statistics.median(e[w] / st[w] for w in common)
        fracs.append(frac)
        parts.append(f"{s}: E_E^WS < E_s^WS / 10 at {100 * frac:.0f} % of Omega, median ratio {_fmt(ratio)}")
    if not fracs:
        return "not tested", "no hybrid runs."
    return ("reproduced" if min(fracs) >= 0.9 else "partly reproduced"), "; ".join(parts) + "."


def _ranking(rows: Rows) -> tuple[str, str]:
    lines, n_order, n = [], 0, 0
    for c in NORMS:
        means = {s: [x for _, x in _vals(rows, s, c)] for s in HYBRIDS}
        if not all(means.values()):
            continue
        m = {s: float(np.mean(v)) for s, v in means.items()}
        order = sorted(HYBRIDS, key=lambda s: m[s])
        n += 1
        n_order += order == ["HS1", "HS3", "HS2"]
        lines.append(f"{c}: {' < '.join(f'{s} {_fmt(m[s])}' for s in order)}")
    if n == 0:
        return "not tested", "needs runs of all three hybrid systems."
    verdict = (
        "reproduced" if n_order == n else ("partly reproduced" if n_order >= n / 2 else "not reproduced")
    )
    return verdict, f"mean over Omega, HS1 < HS3 < HS2 for {n_order} of {n} norms: " + "; ".join(lines) + "."


def _away_from_spikes(rows: Rows) -> Rows:
    return [r for r in rows if all(abs(r["Omega"] - w) > SPIKE_HALF_WIDTH for w in SPIKE_AT)]


def _spearman(x: list[float], y: list[float]) -> float:
    from scipy.stats import spearmanr

    if len(x) < 3:
        return math.nan
    return float(spearmanr(x, y).statistic)


def _trend(rows: Rows) -> tuple[str, str]:
    rows = _away_from_spikes(rows)
    rho: dict[tuple[str, str], float] = {}
    for s in HYBRIDS:
        for c in ALL_NORMS:
            v = _vals(rows, s, c)
            rho[s, c] = _spearman([w for w, _ in v], [x for _, x in v])
    finite = {k: r for k, r in rho.items() if math.isfinite(r)}
    if not finite:
        return "not tested", "too few Omega away from 1.75 and 5.4."
    key = [finite.get((s, c), math.nan) for s in HYBRIDS for c in ("E^HS_delta", "E^HS_x")]
    n_up = sum(r > 0.5 for r in finite.values())
    fig1314 = "; ".join(
        f"{s} {c} {_fmt(finite.get((s, c)))}" for s in HYBRIDS for c in ("E^HS_delta", "E^HS_x")
    )
    verdict = (
        "reproduced"
        if all(r > 0.5 for r in key)
        else ("partly reproduced" if n_up >= len(finite) / 2 else "not reproduced")
    )
    return verdict, (
        f"Spearman rank correlation of the norm with Omega (Omega within {SPIKE_HALF_WIDTH} of 1.75 and"
        f" 5.4 left out): Figs. 13-14: {fig1314}. Over all {len(finite)} curves, {n_up} have rho > 0.5;"
        f" median rho {_fmt(statistics.median(finite.values()))}."
    )


def spikes(rows: Rows, system: str, column: str) -> list[float]:
    """Omega where the curve is a local maximum at least SPIKE_RATIO times its +-3-point median."""
    v = _vals(rows, system, column)
    w = np.array([p[0] for p in v])
    x = np.array([p[1] for p in v])
    out = []
    for i in range(len(x)):
        lo, hi = max(0, i - 3), min(len(x), i + 4)
        nb = np.delete(x[lo:hi], i - lo)
        if nb.size < 2 or x[i] <= 0:
            continue
        local_max = x[i] >= x[max(0, i - 1)] and x[i] >= x[min(len(x) - 1, i + 1)]
        if local_max and x[i] >= SPIKE_RATIO * float(np.median(nb)):
            out.append(float(w[i]))
    return out


def _spikes(rows: Rows) -> tuple[str, str]:
    step = _grid_step(rows)
    if step > 0.1:
        return "not tested", f"the grid step {step:g} is too coarse to resolve spikes (needs <= 0.1)."
    near = dict.fromkeys(SPIKE_AT, 0)
    elsewhere: list[float] = []
    n = 0
    for s in HYBRIDS:
        for c in ALL_NORMS:
            sp = spikes(rows, s, c)
            if not _vals(rows, s, c):
                continue
            n += 1
            for w0 in SPIKE_AT:
                near[w0] += any(abs(w - w0) <= SPIKE_HALF_WIDTH for w in sp)
            elsewhere += [w for w in sp if all(abs(w - w0) > SPIKE_HALF_WIDTH for w0 in SPIKE_AT)]
    if n == 0:
        return "not tested", "no hybrid runs."
    flagged = {r["Omega"] for r in rows if r.get("rs_regime") in ("sensitive", "chaotic")}
    spike_ws = {w for s in HYBRIDS for c in ALL_NORMS for w in spikes(rows, s, c)}
    both = all(k >= n / 2 for k in near.values())
    one = any(k >= n / 2 for k in near.values())
    common = sorted({round(w, 4) for w in elsewhere}, key=lambda w: -elsewhere.count(w))[:8]
    return ("reproduced" if both else "partly reproduced" if one else "not reproduced"), (
        f"of {n} curves (every norm at every interface of the 3 systems), {near[1.75]} have a spike"
        f" (>= {SPIKE_RATIO:g} x the median of"
        f" the 6 neighbours) within {SPIKE_HALF_WIDTH} of 1.75 and {near[5.4]} within {SPIKE_HALF_WIDTH}"
        f" of 5.4; spikes elsewhere: {len(elsewhere)}"
        + (f", most often at Omega = {', '.join(f'{w:g}' for w in sorted(common))}." if common else ".")
        + f" {len(spike_ws & flagged)} of the {len(spike_ws)} spike Omega are ones where RS is sensitive or"
        " chaotic."
    )


def _peaks(spectra: dict[str, tuple[np.ndarray, np.ndarray]]) -> tuple[str, str]:
    from hybridlab.analysis.modes import spectrum_peaks

    if "RS" not in spectra:
        return "not tested", "no RS spectrum."
    w, S = spectra["RS"]
    pk = spectrum_peaks(w, S, count=12, omega_max=10.0)
    low = [p for p in pk if 1.6 <= p.omega <= 1.9]
    high = [p for p in pk if 5.2 <= p.omega <= 5.6]
    listed = ", ".join(f"{p.omega:.3f} ({p.amplitude:.2g})" for p in sorted(pk, key=lambda p: p.omega))
    verdict = "reproduced" if low and high else ("partly reproduced" if low or high else "not reproduced")
    return verdict, f"RS free-vibration peaks (Omega, height relative to the largest): {listed}."


def _identical(spectra: dict[str, tuple[np.ndarray, np.ndarray]]) -> tuple[str, str]:
    from hybridlab.analysis.modes import spectrum_peaks

    if "RS" not in spectra or len(spectra) < 2:
        return "not tested", "needs the RS spectrum and at least one hybrid spectrum."
    w, S = spectra["RS"]
    keep = w <= 10.0
    bin_w = float(w[1] - w[0])
    ref_peaks = [p.omega for p in spectrum_peaks(w, S, count=8, omega_max=10.0) if p.amplitude >= 0.01]
    parts, same_peaks, same_level = [], True, True
    for s, (ws, Ss) in spectra.items():
        if s == "RS" or ws.shape != w.shape:
            continue
        rel = float(np.linalg.norm(Ss[keep] - S[keep]) / np.linalg.norm(S[keep]))
        pk = [p.omega for p in spectrum_peaks(ws, Ss, count=8, omega_max=10.0) if p.amplitude >= 0.001]
        shift = max(min(abs(a - b) for b in pk) for a in ref_peaks) if pk and ref_peaks else math.inf
        same_peaks &= shift <= 2 * bin_w
        same_level &= rel < 0.1
        parts.append(
            f"{s}: relative L2 difference from RS {_fmt(rel)}, largest shift of RS's peaks {_fmt(shift)}"
        )
    verdict = "not reproduced" if not same_peaks else "reproduced" if same_level else "partly reproduced"
    return verdict, (
        f"over Omega <= 10 with frequency bins of {bin_w:.4f} (RS peaks above 1 % of the largest: "
        f"{', '.join(f'{p:.3f}' for p in sorted(ref_peaks))}): " + "; ".join(parts) + ". Reproduced"
        " needs every RS peak within two bins in each hybrid spectrum and a difference below 0.1; with the"
        " peaks in place but a larger difference, partly."
    )


# --- the report ----------------------------------------------------------------------------------------

WHY_NORM_LEVEL = (
    "E_E^WS is normalised by the integral of E^2, and E carries the potential energy of the height l_q"
    " of the cabin base, which the paper never gives; we take l_q = l_s = 3 (E(0) = 893.9). With"
    " l_q = 0 (E(0) = 183.0) the same runs give E_E^WS about 4.8 times larger (paper-notes N3, its table)."
    " So the level of Fig. 8 and the 0.04 bound cannot be compared; the ranking across systems and Omega"
    " can."
)
WHY_HS3 = (
    "HS3's second interface is our causal reading of Eqs. (157)-(161): the measured cabin pivot drives the"
    " computational boom (paper-notes N7), and HS2/HS3's boom-pivot norms use the pose at the cut"
    " (N8). The paper's literal HS3 is over-constrained, so its HS3 curves may come from a different"
    " set-up."
)
WHY_BOUNDS = (
    "The interface norms divide by the reference's own interface motion (Eq. 164). delta, the torsion of"
    " the support, is tiny in RS, so E^HI_delta is a ratio of two small numbers; and the constant ground"
    " offset u_gx = 1 (N4) makes |a_x| large and E_x small. The actuators start at rest on their command"
    " (N5), which removes a start-up transient the paper may have had."
)


def claims(rows: Rows, spectra: dict[str, tuple[np.ndarray, np.ndarray]]) -> list[Claim]:
    """Every checked statement of Sec. 4, in the paper's order."""
    ok = _ok(rows)
    out: list[Claim] = []

    def add(
        section: str, paper: str, figs: str, check: Callable[[Rows], tuple[str, str]], why: str = ""
    ) -> None:
        verdict, numbers, chaos = _both(ok, check)
        out.append(
            Claim(section, paper, figs, verdict, numbers, chaos, why if verdict != "reproduced" else "")
        )

    add(
        "4.1",
        "Errors are smallest towards Omega = 0 and grow towards 10; the C/P errors of Figs. 13-14"
        " approximately grow with Omega.",
        "13, 14 (and 8-15)",
        _trend,
    )
    add("4.1", "In some cases the L2 error goes above 1, for example HS2 in Fig. 9.", "9", _hs2_above_one)
    add(
        "4.1",
        "Even at higher frequencies the energy error of HS2 never goes above 0.04.",
        "8",
        _hs2_energy,
        WHY_NORM_LEVEL,
    )
    add(
        "4.1",
        "The errors are typically much smaller for E_E^WS than for E_s^WS.",
        "8, 9",
        _energy_below_states,
        WHY_NORM_LEVEL,
    )
    add("4.2", "All of the L2 errors for HS1 never go above 0.4.", "8-15", _bound("HS1", 0.4), WHY_BOUNDS)
    add(
        "4.2",
        "HS3 typically has a larger error than HS1, yet never goes above 0.7.",
        "8-15",
        _bound("HS3", 0.7),
        WHY_BOUNDS + " " + WHY_HS3,
    )
    add(
        "4.2",
        "On average HS1 provides the best results, followed by HS3, and HS2 is the worst.",
        "8-15",
        _ranking,
        WHY_HS3,
    )
    add(
        "4.3",
        "Fairly smooth curves except around Omega = 1.75 and 5.4, which have what seem to be random spikes.",
        "8-15",
        _spikes,
    )
    v, n = _peaks(spectra)
    out.append(
        Claim(
            "4.3",
            "The unforced frequency response has peaks around Omega = 1.75 and 5.4.",
            "16",
            v,
            n,
            "Fig. 16 is unforced: no Omega, not affected.",
            "" if v == "reproduced" else "See paper-notes N12.",
        )
    )
    v, n = _identical(spectra)
    out.append(
        Claim(
            "4.3",
            "All four systems have nearly identical frequency responses.",
            "16",
            v,
            n,
            "Fig. 16 is unforced: no Omega, not affected.",
        )
    )
    return out


def _chaos_table(rows: Rows) -> list[str]:
    seen: dict[float, dict[str, Any]] = {}
    for r in rows:
        if r.get("rs_regime") in ("chaotic", "sensitive"):
            seen.setdefault(r["Omega"], r)
    if not seen:
        return ["No Omega of this sweep is sensitive or chaotic."]
    lines = [
        "| Omega | regime | growth G | lambda_T | floor E_s^WS(RS, RS') | min abs(sin phi) |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for w, r in sorted(seen.items()):
        lines.append(
            f"| {w:g} | {r['rs_regime']} | {_fmt(r.get('rs_growth'))} | {_fmt(r.get('rs_lyapunov'))} |"
            f" {_fmt(r.get('rs_floor_E_s'))} | {_fmt(r.get('rs_min_abs_sin_phi'))} |"
        )
    return lines


def _own_pole_lines(rows: Rows) -> list[str]:
    """The hybrid runs whose own payload swung to the pole where RS is not chaotic (chaos.NEAR_POLE)."""
    from hybridlab.studies.chaos import NEAR_POLE, near_pole

    hits: dict[str, list[float]] = {}
    for r in rows:
        if r.get("rs_regime") != "chaotic" and near_pole(r.get("min_abs_sin_phi")):
            hits.setdefault(r["system"], []).append(r["Omega"])
    if not hits:
        return []
    rs = {r["Omega"]: r for r in rows if near_pole(r.get("rs_min_abs_sin_phi"))}
    n_chaotic = sum(r.get("rs_regime") == "chaotic" for r in rs.values())
    runs = "; ".join(
        f"{s} at Omega = {', '.join(f'{w:g}' for w in sorted(ws))}" for s, ws in sorted(hits.items())
    )
    return [
        "",
        f"Where RS is not chaotic, {sum(map(len, hits.values()))} hybrid runs swung their own payload to"
        f" within |sin phi| < {NEAR_POLE:g} of the pole (paper-notes N10; marked x in the figures): {runs}."
        f" In this sweep {n_chaotic} of the {len(rs)} RS runs that came as close are chaotic. The hybrid's"
        " error drove it into that kind of swing, so these norms are large for that reason and are not"
        " reproducible either (the accuracy check shows it where it samples such a run).",
    ]


def _growth_lines(rows: Rows, settings: Any) -> list[str]:
    """The hybrid runs with a fast mode growing for a while (the instability monitor, paper-notes N19),
    per system: how many Omega, which, the largest growth rate; and whether RS has such windows."""
    ok = [r for r in _ok(rows) if r.get("growth_windows") is not None]
    if not ok:
        return []
    lines = [
        "",
        "## Where the hybrid loop makes a fast mode grow for a while",
        "",
        "The frozen-time eigenvalues of the linearised system along every solution"
        " (`analysis/instability.py`, paper-notes N19): a window is a time where a mode of at least 100 rad/s"
        " has a positive real part; the loop's if RS, monitored along its own solution, has no window there"
        " (marked ^ in the figures). The growth integral is the log of the mode's linearised amplification"
        " over the window. "
        + (
            "Every window was solved again with the step at most a tenth of the mode's period"
            " (`--resolve-growth`)."
            if getattr(settings, "resolve_growth", False)
            else "The solver's steps do not follow these modes: their bursts are damped, not solved"
            " (`--resolve-growth` solves them)."
        ),
        "",
        "| system | Omega with windows | the loop's | largest Re lambda [1/s] | largest integral"
        " | the loop's at Omega |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    rs_with = sorted({r["Omega"] for r in ok if (r.get("rs_growth_windows") or 0) > 0})
    for system in ("HS1", "HS2", "HS3"):
        mine = [r for r in ok if r["system"] == system]
        if not mine:
            continue
        hit = [r for r in mine if (r.get("growth_windows") or 0) > 0]
        loop = [r for r in mine if (r.get("loop_windows") or 0) > 0]
        top = max(hit, key=lambda r: r.get("growth_max_rate") or 0.0, default=None)
        big = max(hit, key=lambda r: r.get("growth_max_integral") or 0.0, default=None)
        where = ", ".join(f"{r['Omega']:g}" for r in loop) or "-"
        if top is None or big is None:
            lines.append(f"| {system} | 0 of {len(mine)} | 0 | - | - | - |")
            continue
        lines.append(
            f"| {system} | {len(hit)} of {len(mine)} | {len(loop)} | {_fmt(top['growth_max_rate'])}"
            f" (Omega = {top['Omega']:g}) | {_fmt(big['growth_max_integral'])} | {where} |"
        )
    lines += [
        "",
        f"RS has windows of its own at {len(rs_with)} Omega"
        + (f" ({', '.join(f'{w:g}' for w in rs_with)})." if rs_with else "."),
    ]
    return lines


def render(
    rows: Rows,
    config: SweepConfig,
    figures: dict[int, list[Path]],
    spectra: dict[str, tuple[np.ndarray, np.ndarray]],
    *,
    outcome: SweepOutcome | None = None,
    workers: int | None = None,
) -> str:
    """The report as Markdown."""
    s = config.settings
    cl = claims(rows, spectra)
    omegas = sorted({r["Omega"] for r in rows})
    n_chaos = len({r["Omega"] for r in rows if r.get("rs_regime") == "chaotic"})
    n_sens = len({r["Omega"] for r in rows if r.get("rs_regime") == "sensitive"})
    failed = [r for r in rows if r.get("status") != "ok"]
    md = [
        '# Reproduction of Section 4 of "Hybrid Simulation Theory for a Crane Structure"',
        "",
        f"Systems {', '.join(config.systems)}; {len(omegas)} values of Omega from {omegas[0]:g} to"
        f" {omegas[-1]:g} (step {_grid_step(rows):g}); u_g2 = A cos(Omega t), A = {s.amplitude:g} (Eq. 162);"
        f" norms at t = {s.duration:g} (Eqs. 163-165); monolithic {s.stages}-stage Radau IIA,"
        f" rtol {s.rtol:g}, atol {s.atol:g}, output and quadrature step {s.dt_out:g}."
        " The table is `norms.csv`.",
        "",
    ]
    if outcome is not None:
        md += [
            f"This call: {outcome.computed} runs computed in {outcome.wall_time:.1f} s on"
            f" {workers or '?'} Dask workers ({outcome.worker_time:.1f} worker-seconds),"
            f" {outcome.stored_before} were already stored, {len(outcome.failures)} failed.",
            "",
        ]
    if failed:
        md += ["**Runs missing or failed** (left out of every check):", ""]
        md += [
            f"- {r['system']} at Omega = {r['Omega']:g}: {r['status']} {r.get('error') or ''}" for r in failed
        ]
        md.append("")
    verdicts = [c.verdict for c in cl]
    md += [
        "## Summary",
        "",
        "| section | statement of the paper | figures | ours |",
        "| --- | --- | --- | --- |",
    ]
    md += [f"| {c.section} | {c.paper} | {c.figures} | **{c.verdict}** |" for c in cl]
    md += [
        "",
        f"{verdicts.count('reproduced')} reproduced, {verdicts.count('partly reproduced')} partly,"
        f" {verdicts.count('not reproduced')} not reproduced, {verdicts.count('not tested')} not tested.",
        "",
        "## Where the L2 norms mean nothing: chaotic reference runs",
        "",
        f"For every Omega, RS was solved together with a twin whose phi(0) is moved by {s.perturbation:g},"
        " as one ODE of twice the size, so that both see the same steps and d(t) measures the crane, not"
        " the solver; the distance d(t) of the two state vectors (Eq. B.2) was followed"
        " (`studies/chaos.py`). G = max d / d(0);"
        " lambda_T = ln(d(t_b)/d(0))/t_b up to saturation; the floor is E_s^WS between the two reference"
        " runs, the smallest state error any comparison with RS can resolve. Chaotic: G >= 1e6 (shaded red"
        " in the figures, open circles on the curves); sensitive: G >= 1e3 (orange).",
        "",
        f"{n_chaos} chaotic and {n_sens} sensitive Omega of {len(omegas)}:",
        "",
        *_chaos_table(rows),
        *_own_pole_lines(rows),
        *_growth_lines(rows, s),
        "",
        "Each claim below says what happens to it without the chaotic Omega. Claims whose verdict changes"
        " without them: "
        + (
            ", ".join(f'Sec. {c.section} "{c.paper}"' for c in cl if c.chaos.startswith("**Affected**"))
            or "none"
        )
        + ".",
        "",
        "## The statements, one by one",
        "",
    ]
    fig_of = {n: f for n, f in figures.items()}
    for c in cl:
        md += [f"### Sec. {c.section}: {c.paper}", "", f"**{c.verdict}** (Fig. {c.figures}). {c.numbers}", ""]
        if c.chaos:
            md += [f"Chaos: {c.chaos}", ""]
        if c.why:
            md += [f"Why ours differs: {c.why}", ""]
    md += ["## Figures", ""]
    for number, _, caption in NORM_FIGURES:
        if number in fig_of:
            md += [
                f"![Figure {number}](figures/{fig_of[number][0].name})",
                "",
                f"Figure {number}: {caption.replace('$', '')}.",
                "",
            ]
    if 16 in fig_of:
        md += [
            f"![Figure 16](figures/{fig_of[16][0].name})",
            "",
            "Figure 16: frequency response of the unforced system (u_g2 = 0, Table A.5), inset around 5.4."
            " The peak near 5.4 is a triplet of third-order combination tones of the two payload swing"
            " modes, not a linear resonance (paper-notes N12).",
            "",
        ]
    return "\n".join(md) + "\n"


def write_report(
    rows: Rows,
    config: SweepConfig,
    figures: dict[int, list[Path]],
    *,
    outcome: SweepOutcome | None = None,
    workers: int | None = None,
) -> Path:
    """Write <out>/report.md and return its path."""
    path = config.out / "report.md"
    path.write_text(render(rows, config, figures, load_spectra(config), outcome=outcome, workers=workers))
    return path
