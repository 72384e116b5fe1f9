"""`<out>/report.md`: the sweep's figures beside the statements of the paper's Section 4.

Each statement is checked on the table of norms (Eqs. 163-165, `norms.csv`) and the spectra of Fig. 16,
and marked *reproduced*, *partly reproduced*, *not reproduced* or *not tested* (when the grid or the
run cannot decide it), with our numbers. Every check is done twice: on every Omega, and without the Omega
where the reference itself is chaotic (`hybridlab.studies.chaos`), so the report can say which claims
those points affect. Where our result differs from the paper, the reason is given with the paper-notes
entry (docs/paper-notes.md, N1-N12) that settles the difference.

Every verdict states its margin: the statistic that decides it, its threshold and how far apart they are.
The same check is also evaluated on the norms moved to the ends of their uncertainty (`Uncertainty`: the
accuracy check's spread where RS is regular, amplified by RS's sensitivity G, and the spread of
chaotic runs where RS is chaotic, next to a chaotic Omega, or the hybrid's payload near the pole). If
the verdict there differs, the claim reads *borderline* (paper-notes N20): a re-run on another machine
may land on either side.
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
# The relative spread of a final norm between two solves of a chaotic run (RS chaotic, or the hybrid's
# payload near the pole): two machines' full sweeps differ by up to 125 % there (README, the sweep).
CHAOTIC_SPREAD = 1.25
# Without an accuracy check the regular runs' spread is taken as this many times rtol (the full grid's
# check at rtol 1e-5 measured 8.6e-5).
UNVERIFIED_FACTOR = 10.0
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
    margin: str = ""
    reachable: tuple[str, ...] = ()  # the verdicts within the uncertainty (the nominal one first)

    @property
    def borderline(self) -> bool:
        return len(self.reachable) > 1

    @property
    def shown(self) -> str:
        """The verdict as the report shows it: 'borderline (X here, Y within the uncertainty)' or X."""
        if not self.borderline:
            return self.verdict
        return f"borderline ({self.verdict} here, {' or '.join(self.reachable[1:])} within the uncertainty)"


@dataclass(frozen=True)
class Outcome:
    """A check's result: the verdict, the numbers, the margin, the verdicts reachable within the
    uncertainty (the nominal one included)."""

    verdict: str
    numbers: str
    margin: str = ""
    reachable: frozenset[str] = frozenset()


class Uncertainty:
    """The relative uncertainty u of every final norm of the table, by (system, Omega): a norm x stands
    for anything in [x / (1 + u), x (1 + u)].

    Where RS is regular: u = u_0 max(1, G), u_0 the accuracy check's worst relative difference over its
    regular samples (or UNVERIFIED_FACTOR x rtol without a check), G RS's amplification (chaos.py) at
    this Omega or a grid neighbour (the hybrid's resonance sits a little apart from RS's), at most
    CHAOTIC_SPREAD. Where RS is chaotic, or the hybrid's payload came near the pole: CHAOTIC_SPREAD.
    """

    def __init__(self, rows: Rows, regular: float, source: str) -> None:
        self.regular, self.source = regular, source
        growth: dict[float, float] = {}
        for r in rows:
            g = r.get("rs_growth")
            g = math.inf if r.get("rs_regime") == "chaotic" else (g if g is not None and g > 0 else 1.0)
            growth[r["Omega"]] = max(growth.get(r["Omega"], 1.0), g)
        ws = sorted(growth)
        self.at: dict[float, float] = {}
        for i, w in enumerate(ws):
            g = max(growth[v] for v in ws[max(0, i - 1) : i + 2])
            self.at[w] = min(CHAOTIC_SPREAD, regular * max(1.0, g))

    @classmethod
    def of_sweep(cls, rows: Rows, rtol: float, checks: list[dict[str, Any]] | None) -> Uncertainty:
        from hybridlab.studies.verify import kinds  # lazy: verify imports the solver's tasks (sweep)

        regular = kinds(checks)[0] if checks else []
        if regular:
            u0 = max(float(r["worst_relative_difference"]) for r in regular)
            src = f"the accuracy check's worst relative difference over its {len(regular)} regular runs"
            return cls(rows, u0, src)
        return cls(rows, UNVERIFIED_FACTOR * rtol, f"{UNVERIFIED_FACTOR:g} x rtol (no accuracy check)")

    def of(self, row: dict[str, Any]) -> float:
        from hybridlab.studies.chaos import near_pole  # lazy: chaos loads the solver's numba code

        if row.get("rs_regime") == "chaotic" or near_pole(row.get("min_abs_sin_phi")):
            return CHAOTIC_SPREAD
        return self.at.get(row["Omega"], self.regular)


#: a side per row: +1 moves a norm to the top of its uncertainty, -1 to the bottom, 0 leaves it
Side = float | Callable[[dict[str, Any]], float]


# --- helpers -------------------------------------------------------------------------------------------


def _ok(rows: Rows) -> Rows:
    return [r for r in rows if r.get("status") == "ok"]


def _regular(rows: Rows) -> Rows:
    return [r for r in rows if r.get("rs_regime") != "chaotic"]


def _vals(
    rows: Rows, system: str, column: str, unc: Uncertainty | None = None, side: Side = 0.0
) -> list[tuple[float, float]]:
    """(Omega, norm) of `system`, sorted; with `unc`, each norm moved to (1 + u)^side times itself."""
    out = []
    for r in rows:
        v = r.get(column)
        if r["system"] == system and v is not None and math.isfinite(v):
            k = side(r) if callable(side) else side
            out.append((r["Omega"], float(v) * (1.0 + unc.of(r)) ** k if unc is not None and k else float(v)))
    return sorted(out)


def _max(
    rows: Rows, system: str, columns: Iterable[str], unc: Uncertainty | None = None, side: Side = 0.0
) -> tuple[float, str, float] | None:
    """(largest value, its column, its Omega) over `columns` of `system`, or None."""
    best = None
    for c in columns:
        for w, v in _vals(rows, system, c, unc, side):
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


def _both(rows: Rows, check: Check, unc: Uncertainty) -> tuple[Outcome, str]:
    """The check on every Omega, and a chaos note from the same check without chaotic Omega."""
    out = check(rows, unc)
    n_chaos = len({r["Omega"] for r in rows if r.get("rs_regime") == "chaotic"})
    if n_chaos == 0:
        return out, "No Omega of this sweep is chaotic; not affected."
    o2 = check(_regular(rows), unc)
    v2 = o2.verdict + (" (borderline)" if len(o2.reachable) > 1 else "")
    if o2.numbers == out.numbers:
        note = f"Without the {n_chaos} chaotic Omega: the same numbers (none of them enters); not affected."
    elif o2.verdict == out.verdict:
        note = f"Without the {n_chaos} chaotic Omega: still {v2}. {o2.numbers}"
    else:
        note = f"**Affected**: without the {n_chaos} chaotic Omega it is {v2}. {o2.numbers}"
    return out, note


# --- the checks ----------------------------------------------------------------------------------------

Check = Callable[[Rows, Uncertainty], Outcome]


def _reach(verdict: str, *others: str) -> frozenset[str]:
    return frozenset((verdict, *others))


def _against(name: str, value: float, threshold: float, lo: float, hi: float) -> str:
    """'NAME V against T: P % below (above) it; within the uncertainty LO to HI'."""
    rel = (value - threshold) / threshold
    where = "below" if rel < 0 else "above"
    return (
        f"{name} {_fmt(value)} against {threshold:g}: {100 * abs(rel):.3g} % {where} it;"
        f" within the uncertainty {_fmt(lo)} to {_fmt(hi)}"
    )


def _bound(system: str, bound: float) -> Check:
    def check(rows: Rows, unc: Uncertainty) -> Outcome:
        m = _max(rows, system, ALL_NORMS)  # every interface: HS3's boom pivot too
        if m is None:
            return Outcome("not tested", f"no {system} runs.")
        above = {c: sum(v > bound for _, v in _vals(rows, system, c)) for c in ALL_NORMS}
        n_pts = len(_vals(rows, system, "E_s^WS"))
        listed = ", ".join(f"{c} {n}" for c, n in above.items() if n) or "none"
        lo, hi = (_max(rows, system, ALL_NORMS, unc, k) for k in (-1.0, 1.0))
        assert lo is not None and hi is not None

        def verdict(x: float) -> str:
            return "reproduced" if x <= bound else "not reproduced"

        return Outcome(
            verdict(m[0]),
            f"largest {system} norm {_fmt(m[0])} ({m[1]} at Omega = {m[2]:g}); points above {bound:g}"
            f" out of {n_pts}: {listed}.",
            _against(f"the largest {system} norm", m[0], bound, lo[0], hi[0]),
            _reach(verdict(m[0]), verdict(lo[0]), verdict(hi[0])),
        )

    return check


def _hs2_above_one(rows: Rows, unc: Uncertainty) -> Outcome:
    v = _vals(rows, "HS2", "E_s^WS")
    if not v:
        return Outcome("not tested", "no HS2 runs.")
    above = [w for w, x in v if x > 1]
    where = ", ".join(f"{w:g}" for w in above[:12]) + (" ..." if len(above) > 12 else "")
    lo, hi = (max(x for _, x in _vals(rows, "HS2", "E_s^WS", unc, k)) for k in (-1.0, 1.0))
    top = max(x for _, x in v)
    n_lo, n_hi = (sum(x > 1 for _, x in _vals(rows, "HS2", "E_s^WS", unc, k)) for k in (-1.0, 1.0))

    def verdict(x: float) -> str:
        return "reproduced" if x > 1 else "not reproduced"

    return Outcome(
        verdict(top),
        f"HS2 E_s^WS > 1 at {len(above)} of {len(v)} Omega{(' (' + where + ')') if above else ''};"
        f" its largest is {_fmt(top)}, median {_fmt(statistics.median(x for _, x in v))}.",
        _against("the largest HS2 E_s^WS", top, 1.0, lo, hi)
        + f"; above 1 within the uncertainty at {n_lo} to {n_hi} Omega",
        _reach(verdict(top), verdict(lo), verdict(hi)),
    )


def _hs2_energy(rows: Rows, unc: Uncertainty) -> Outcome:
    v = _vals(rows, "HS2", "E_E^WS")
    if not v:
        return Outcome("not tested", "no HS2 runs.")
    w_max, x_max = max(v, key=lambda p: p[1])
    n_above = sum(x > 0.04 for _, x in v)
    lo, hi = (max(x for _, x in _vals(rows, "HS2", "E_E^WS", unc, k)) for k in (-1.0, 1.0))

    def verdict(x: float) -> str:
        return "reproduced" if x <= 0.04 else "not reproduced"

    return Outcome(
        verdict(x_max),
        f"HS2 E_E^WS: largest {_fmt(x_max)} (Omega = {w_max:g}), above 0.04 at {n_above} of {len(v)}"
        f" Omega, median {_fmt(statistics.median(x for _, x in v))}.",
        _against("the largest HS2 E_E^WS", x_max, 0.04, lo, hi),
        _reach(verdict(x_max), verdict(lo), verdict(hi)),
    )


def _energy_below_states(rows: Rows, unc: Uncertainty) -> Outcome:
    def shares(k: float) -> dict[str, tuple[float, float, int]]:
        """Per system: the share of Omega with E_E^WS < E_s^WS / 10, the median ratio, the count, with
        E_E^WS moved by side k and E_s^WS by -k (k = 1: against the claim)."""
        out = {}
        for s in HYBRIDS:
            e = dict(_vals(rows, s, "E_E^WS", unc, k))
            st = dict(_vals(rows, s, "E_s^WS", unc, -k))
            common = [w for w in e if w in st and st[w] > 0]
            if common:
                frac = sum(e[w] < 0.1 * st[w] for w in common) / len(common)
                out[s] = (frac, statistics.median(e[w] / st[w] for w in common), len(common))
        return out

    nominal = shares(0.0)
    if not nominal:
        return Outcome("not tested", "no hybrid runs.")
    parts = [
        f"{s}: E_E^WS < E_s^WS / 10 at {100 * f:.0f} % of Omega, median ratio {_fmt(r)}"
        for s, (f, r, _) in nominal.items()
    ]

    def verdict(sh: dict[str, tuple[float, float, int]]) -> str:
        return "reproduced" if min(f for f, _, _ in sh.values()) >= 0.9 else "partly reproduced"

    worst = min(nominal, key=lambda s: nominal[s][0])
    bad, good = shares(1.0), shares(-1.0)
    return Outcome(
        verdict(nominal),
        "; ".join(parts) + ".",
        f"the smallest share ({worst}) {100 * nominal[worst][0]:.1f} % against 90 % for reproduced;"
        f" within the uncertainty {100 * min(f for f, _, _ in bad.values()):.1f} to"
        f" {100 * min(f for f, _, _ in good.values()):.1f} %",
        _reach(verdict(nominal), verdict(bad), verdict(good)),
    )


def _ranking(rows: Rows, unc: Uncertainty) -> Outcome:
    lines, n_order, n_sure, n_possible, n = [], 0, 0, 0, 0
    for c in NORMS:
        means = {s: [x for _, x in _vals(rows, s, c)] for s in HYBRIDS}
        if not all(means.values()):
            continue
        m = {s: float(np.mean(v)) for s, v in means.items()}
        lo = {s: float(np.mean([x for _, x in _vals(rows, s, c, unc, -1.0)])) for s in HYBRIDS}
        hi = {s: float(np.mean([x for _, x in _vals(rows, s, c, unc, 1.0)])) for s in HYBRIDS}
        order = sorted(HYBRIDS, key=lambda s: m[s])
        n += 1
        n_order += order == ["HS1", "HS3", "HS2"]
        n_sure += hi["HS1"] < lo["HS3"] and hi["HS3"] < lo["HS2"]
        n_possible += lo["HS1"] < hi["HS3"] and lo["HS3"] < hi["HS2"]
        lines.append(f"{c}: {' < '.join(f'{s} {_fmt(m[s])}' for s in order)}")
    if n == 0:
        return Outcome("not tested", "needs runs of all three hybrid systems.")

    def verdict(k: int) -> str:
        return "reproduced" if k == n else ("partly reproduced" if k >= n / 2 else "not reproduced")

    return Outcome(
        verdict(n_order),
        f"mean over Omega, HS1 < HS3 < HS2 for {n_order} of {n} norms: " + "; ".join(lines) + ".",
        f"the order holds for {n_order} of {n} norms against {n} for reproduced and {n / 2:g} for partly;"
        f" within the uncertainty of the means, surely for {n_sure} and possibly for {n_possible}",
        _reach(verdict(n_order), verdict(n_sure), verdict(n_possible)),
    )


def _away_from_spikes(rows: Rows) -> Rows:
    return [r for r in rows if all(abs(r["Omega"] - w) > SPIKE_HALF_WIDTH for w in SPIKE_AT)]


def _spearman(x: list[float], y: list[float]) -> float:
    from scipy.stats import spearmanr

    if len(x) < 3 or len(set(y)) < 2:
        return math.nan  # undefined for a constant curve
    return float(spearmanr(x, y).statistic)


def _trend(rows: Rows, unc: Uncertainty) -> Outcome:
    rows = _away_from_spikes(rows)
    if not rows:
        return Outcome("not tested", "too few Omega away from 1.75 and 5.4.")
    mid = statistics.median(r["Omega"] for r in rows)

    def rhos(k: float) -> dict[tuple[str, str], float]:
        """Every curve's rho with the norms above the middle Omega moved by side k, those below by -k
        (k = 1: towards growth)."""
        rho = {}
        for s in HYBRIDS:
            for c in ALL_NORMS:
                v = _vals(rows, s, c, unc, lambda r: k if r["Omega"] > mid else -k)
                rho[s, c] = _spearman([w for w, _ in v], [x for _, x in v])
        return {key: r for key, r in rho.items() if math.isfinite(r)}

    finite = rhos(0.0)
    if not finite:
        return Outcome("not tested", "too few Omega away from 1.75 and 5.4.")
    key_curves = [(s, c) for s in HYBRIDS for c in ("E^HS_delta", "E^HS_x")]

    def verdict(rho: dict[tuple[str, str], float]) -> str:
        key = [rho.get(k, math.nan) for k in key_curves]
        n_up = sum(r > 0.5 for r in rho.values())
        return (
            "reproduced"
            if all(r > 0.5 for r in key)
            else ("partly reproduced" if n_up >= len(rho) / 2 else "not reproduced")
        )

    n_up = sum(r > 0.5 for r in finite.values())
    fig1314 = "; ".join(f"{s} {c} {_fmt(finite.get((s, c)))}" for s, c in key_curves)
    down, up = rhos(-1.0), rhos(1.0)

    def least(rho: dict[tuple[str, str], float]) -> float:
        return min((rho.get(k, math.nan) for k in key_curves), default=math.nan)

    return Outcome(
        verdict(finite),
        f"Spearman rank correlation of the norm with Omega (Omega within {SPIKE_HALF_WIDTH} of 1.75 and"
        f" 5.4 left out): Figs. 13-14: {fig1314}. Over all {len(finite)} curves, {n_up} have rho > 0.5;"
        f" median rho {_fmt(statistics.median(finite.values()))}.",
        _against("the smallest rho of Figs. 13-14", least(finite), 0.5, least(down), least(up))
        + f"; curves with rho > 0.5: {n_up} of {len(finite)} against {len(finite) / 2:g} for partly, within"
        f" the uncertainty {sum(r > 0.5 for r in down.values())} to {sum(r > 0.5 for r in up.values())}",
        _reach(verdict(finite), verdict(down), verdict(up)),
    )


def spikes(rows: Rows, system: str, column: str) -> list[float]:
    """Omega where the curve is a local maximum at least SPIKE_RATIO times its +-3-point median."""
    return _spike_test(rows, system, column)[0]


def _spike_test(
    rows: Rows, system: str, column: str, unc: Uncertainty | None = None
) -> tuple[list[float], list[float], list[float]]:
    """(spikes, sure spikes, possible spikes): the Omega that pass the spike test with the nominal norms,
    with the point at the bottom of its uncertainty and its neighbours at the top, and the other way."""
    v = _vals(rows, system, column)
    w = np.array([p[0] for p in v])
    x = np.array([p[1] for p in v])
    if unc is None:
        lo = hi = x
    else:
        lo = np.array([p[1] for p in _vals(rows, system, column, unc, -1.0)])
        hi = np.array([p[1] for p in _vals(rows, system, column, unc, 1.0)])
    out: tuple[list[float], list[float], list[float]] = ([], [], [])
    for i in range(len(x)):
        lo_i, hi_i = max(0, i - 3), min(len(x), i + 4)
        if hi_i - lo_i - 1 < 2 or x[i] <= 0:
            continue
        j, k = max(0, i - 1), min(len(x) - 1, i + 1)
        for kind, (me, them) in enumerate(((x, x), (lo, hi), (hi, lo))):
            nb = np.delete(them[lo_i:hi_i], i - lo_i)
            local_max = me[i] >= (them[j] if j != i else me[i]) and me[i] >= (them[k] if k != i else me[i])
            if local_max and me[i] >= SPIKE_RATIO * float(np.median(nb)):
                out[kind].append(float(w[i]))
    return out


def _spikes(rows: Rows, unc: Uncertainty) -> Outcome:
    step = _grid_step(rows)
    if step > 0.1:
        return Outcome(
            "not tested", f"the grid step {step:g} is too coarse to resolve spikes (needs <= 0.1)."
        )
    near = [dict.fromkeys(SPIKE_AT, 0) for _ in range(3)]  # nominal, sure, possible
    elsewhere: list[float] = []
    n = 0
    spike_ws: set[float] = set()
    for s in HYBRIDS:
        for c in ALL_NORMS:
            if not _vals(rows, s, c):
                continue
            found = _spike_test(rows, s, c, unc)
            n += 1
            spike_ws.update(found[0])
            for kind in range(3):
                for w0 in SPIKE_AT:
                    near[kind][w0] += any(abs(w - w0) <= SPIKE_HALF_WIDTH for w in found[kind])
            elsewhere += [w for w in found[0] if all(abs(w - w0) > SPIKE_HALF_WIDTH for w0 in SPIKE_AT)]
    if n == 0:
        return Outcome("not tested", "no hybrid runs.")
    flagged = {r["Omega"] for r in rows if r.get("rs_regime") in ("sensitive", "chaotic")}

    def verdict(k: dict[float, int]) -> str:
        both = all(v >= n / 2 for v in k.values())
        one = any(v >= n / 2 for v in k.values())
        return "reproduced" if both else "partly reproduced" if one else "not reproduced"

    common = sorted({round(w, 4) for w in elsewhere}, key=lambda w: -elsewhere.count(w))[:8]
    nominal, sure, possible = near
    return Outcome(
        verdict(nominal),
        f"of {n} curves (every norm at every interface of the 3 systems), {nominal[1.75]} have a spike"
        f" (>= {SPIKE_RATIO:g} x the median of"
        f" the 6 neighbours) within {SPIKE_HALF_WIDTH} of 1.75 and {nominal[5.4]} within {SPIKE_HALF_WIDTH}"
        f" of 5.4; spikes elsewhere: {len(elsewhere)}"
        + (f", most often at Omega = {', '.join(f'{w:g}' for w in sorted(common))}." if common else ".")
        + f" {len(spike_ws & flagged)} of the {len(spike_ws)} spike Omega are ones where RS is sensitive or"
        " chaotic.",
        "; ".join(
            f"curves with a spike near {w0:g}: {nominal[w0]} of {n} against {n / 2:g} (half), within the"
            f" uncertainty {sure[w0]} to {possible[w0]}"
            for w0 in SPIKE_AT
        ),
        _reach(verdict(nominal), verdict(sure), verdict(possible)),
    )


def _peaks(spectra: dict[str, tuple[np.ndarray, np.ndarray]], unc: Uncertainty) -> Outcome:
    from hybridlab.analysis.modes import spectrum_peaks  # lazy: modes loads the solver's numba code

    if "RS" not in spectra:
        return Outcome("not tested", "no RS spectrum.")
    w, S = spectra["RS"]
    pk = spectrum_peaks(w, S, count=12, omega_max=10.0)
    low = [p for p in pk if 1.6 <= p.omega <= 1.9]
    high = [p for p in pk if 5.2 <= p.omega <= 5.6]
    listed = ", ".join(f"{p.omega:.3f} ({p.amplitude:.2g})" for p in sorted(pk, key=lambda p: p.omega))
    verdict = "reproduced" if low and high else ("partly reproduced" if low or high else "not reproduced")
    # A window's peak counts if it is among the 12 highest: its margin is its height over the 13th's.
    nxt = spectrum_peaks(w, S, count=13, omega_max=10.0)[12:]
    cut = nxt[0].amplitude if nxt else 0.0
    found = [max(g, key=lambda p: p.amplitude) for g in (low, high) if g]
    weakest = min((p.amplitude for p in found), default=math.nan)
    factor = (1.0 + unc.regular) ** 2
    margin = (
        f"the weaker window's highest peak {_fmt(weakest)} against the 13th peak {_fmt(cut)}"
        f" ({_fmt(weakest / cut)} times it, the uncertainty {factor:.6g} times)"
        if cut > 0
        else f"the weaker window's highest peak {_fmt(weakest)}; the spectrum has no more than 12 peaks"
    )
    near_cut = cut > 0 and math.isfinite(weakest) and weakest / cut < factor
    return Outcome(verdict, f"RS free-vibration peaks (Omega, height relative to the largest): {listed}.",
                   margin, _reach(verdict, "partly reproduced" if near_cut and verdict == "reproduced"
                                  else verdict))  # fmt: skip


def _identical(spectra: dict[str, tuple[np.ndarray, np.ndarray]], unc: Uncertainty) -> Outcome:
    from hybridlab.analysis.modes import spectrum_peaks  # lazy: modes loads the solver's numba code

    if "RS" not in spectra or len(spectra) < 2:
        return Outcome("not tested", "needs the RS spectrum and at least one hybrid spectrum.")
    w, S = spectra["RS"]
    keep = w <= 10.0
    bin_w = float(w[1] - w[0])
    ref_peaks = [p.omega for p in spectrum_peaks(w, S, count=8, omega_max=10.0) if p.amplitude >= 0.01]
    parts, same_peaks, rels = [], True, []
    for s, (ws, Ss) in spectra.items():
        if s == "RS" or ws.shape != w.shape:
            continue
        rel = float(np.linalg.norm(Ss[keep] - S[keep]) / np.linalg.norm(S[keep]))
        pk = [p.omega for p in spectrum_peaks(ws, Ss, count=8, omega_max=10.0) if p.amplitude >= 0.001]
        shift = max(min(abs(a - b) for b in pk) for a in ref_peaks) if pk and ref_peaks else math.inf
        same_peaks &= shift <= 2 * bin_w
        rels.append(rel)
        parts.append(
            f"{s}: relative L2 difference from RS {_fmt(rel)}, largest shift of RS's peaks {_fmt(shift)}"
        )

    def verdict(largest: float) -> str:
        return "not reproduced" if not same_peaks else "reproduced" if largest < 0.1 else "partly reproduced"

    if not rels:
        return Outcome("not tested", "needs the RS spectrum and at least one hybrid spectrum.")
    top = max(rels)
    # Both spectra move by u relative: their difference, relative to |S|, by up to 2 u.
    lo, hi = top - 2 * unc.regular, top + 2 * unc.regular
    return Outcome(
        verdict(top),
        f"over Omega <= 10 with frequency bins of {bin_w:.4f} (RS peaks above 1 % of the largest: "
        f"{', '.join(f'{p:.3f}' for p in sorted(ref_peaks))}): " + "; ".join(parts) + ". Reproduced"
        " needs every RS peak within two bins in each hybrid spectrum and a difference below 0.1; with the"
        " peaks in place but a larger difference, partly.",
        _against("the largest relative L2 difference", top, 0.1, lo, hi),
        _reach(verdict(top), verdict(lo), verdict(hi)),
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


def claims(
    rows: Rows, spectra: dict[str, tuple[np.ndarray, np.ndarray]], unc: Uncertainty | None = None
) -> list[Claim]:
    """Every checked statement of Sec. 4, in the paper's order (`unc`: the norms' uncertainty, by default
    UNVERIFIED_FACTOR x an rtol of 1e-5)."""
    ok = _ok(rows)
    unc = unc or Uncertainty(ok, UNVERIFIED_FACTOR * 1e-5, f"{UNVERIFIED_FACTOR:g} x rtol 1e-5")
    out: list[Claim] = []

    def claim(section: str, paper: str, figs: str, o: Outcome, chaos: str, why: str = "") -> Claim:
        reach = (o.verdict, *sorted(o.reachable - {o.verdict}))
        why = why if o.verdict != "reproduced" or len(reach) > 1 else ""
        return Claim(section, paper, figs, o.verdict, o.numbers, chaos, why, o.margin, reach)

    def add(section: str, paper: str, figs: str, check: Check, why: str = "") -> None:
        o, chaos = _both(ok, check, unc)
        out.append(claim(section, paper, figs, o, chaos, why))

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
    unforced = "Fig. 16 is unforced: no Omega, not affected."
    o = _peaks(spectra, unc)
    out.append(
        claim(
            "4.3",
            "The unforced frequency response has peaks around Omega = 1.75 and 5.4.",
            "16",
            o,
            unforced,
            "See paper-notes N12.",
        )
    )
    o = _identical(spectra, unc)
    out.append(claim("4.3", "All four systems have nearly identical frequency responses.", "16", o, unforced))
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
    from hybridlab.studies.chaos import NEAR_POLE, near_pole  # lazy: chaos loads the solver's numba code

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
    checks: list[dict[str, Any]] | None = None,
) -> str:
    """The report as Markdown (`checks`: the accuracy check's rows, verify.compare, if it ran)."""
    s = config.settings
    unc = Uncertainty.of_sweep(_ok(rows), s.rtol, checks)
    cl = claims(rows, spectra, unc)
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
    md += [f"| {c.section} | {c.paper} | {c.figures} | **{c.shown}** |" for c in cl]
    n_border = sum(c.borderline for c in cl)
    md += [
        "",
        f"{verdicts.count('reproduced')} reproduced, {verdicts.count('partly reproduced')} partly,"
        f" {verdicts.count('not reproduced')} not reproduced, {verdicts.count('not tested')} not tested;"
        f" {n_border} of them borderline.",
        "",
        "Every verdict below states its margin, the deciding statistic against its threshold, and that"
        " statistic with the norms moved to the ends of their uncertainty. The uncertainty of a final norm"
        f" is relative: where RS is regular, u_0 = {unc.regular:.2g} ({unc.source}) times RS's"
        " amplification G at that Omega or a grid neighbour; where RS is chaotic, next to a chaotic"
        f" Omega, or the hybrid's payload near the pole, {CHAOTIC_SPREAD:g} (the spread of such runs between"
        " two machines). A verdict that changes within it reads **borderline**: a re-run on another machine"
        " may land on either side (paper-notes N20).",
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
        md += [f"### Sec. {c.section}: {c.paper}", "", f"**{c.shown}** (Fig. {c.figures}). {c.numbers}", ""]
        if c.margin:
            md += [f"Margin: {c.margin}.", ""]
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
    checks: list[dict[str, Any]] | None = None,
) -> Path:
    """Write <out>/report.md and return its path."""
    path = config.out / "report.md"
    spectra = load_spectra(config)
    path.write_text(render(rows, config, figures, spectra, outcome=outcome, workers=workers, checks=checks))
    return path
