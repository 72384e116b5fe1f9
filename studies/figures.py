"""The paper's Figs. 8-16 from a sweep (matplotlib, Agg backend, each as PNG and SVG).

Figs. 8-15: one error norm of Eqs. (163)-(165) against Omega for HS1-HS3, at the interface the paper uses
(the cabin base; HS2's boom pivot, paper-notes N8), with HS3's second interface dashed where it applies.
The y axis is logarithmic (the norms span four decades). Omega where the reference itself is chaotic
(`hybridlab.studies.chaos`) are shaded red, "sensitive" ones orange; a hybrid run whose own payload swung
to the pole (chaos.NEAR_POLE) is marked x on its curve, one where the instability monitor found a fast
mode of the loop's growing (analysis.instability, paper-notes N19) an open triangle; and the paper's
bounds of Sec. 4.2 (HS1 0.4, HS3 0.7; HS2's 0.04 on Fig. 8) are dotted lines in the system's colour.

Fig. 16: the spectrum of the unforced free vibration (Sec. 4.3) of all four systems, with an inset around
Omega = 5.4.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np

from hybridlab.studies.chaos import near_pole
from hybridlab.studies.sweep import RunStore, SweepConfig

COLORS = {"RS": "black", "HS1": "tab:blue", "HS2": "tab:orange", "HS3": "tab:green"}
REGIME_SHADE = {"chaotic": ("tab:red", 0.18), "sensitive": ("tab:orange", 0.10)}
BOUNDS = {"HS1": 0.4, "HS3": 0.7}

# (figure number, table column, paper caption)
NORM_FIGURES = (
    (8, "E_E^WS", "The Whole System Error of the total energy"),
    (9, "E_s^WS", "The Whole System Error of the states"),
    (10, "E^HI_delta", "The Hybrid Interface Error of δ"),
    (11, "E^HI_x", "The Hybrid Interface Error of $x_s$"),
    (12, "E^HI_y", "The Hybrid Interface Error of $y_s$"),
    (13, "E^HS_delta", "The Hybrid System Error of δ"),
    (14, "E^HS_x", "The Hybrid System Error of $x_s$"),
    (15, "E^HS_y", "The Hybrid System Error of $y_s$"),
)
LABELS = {
    "E_E^WS": r"$E_E^{WS}$",
    "E_s^WS": r"$E_s^{WS}$",
    "E^HI_delta": r"$E_\delta^{HI}$",
    "E^HI_x": r"$E_x^{HI}$",
    "E^HI_y": r"$E_y^{HI}$",
    "E^HS_delta": r"$E_\delta^{HS}$",
    "E^HS_x": r"$E_x^{HS}$",
    "E^HS_y": r"$E_y^{HS}$",
}


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _series(rows: list[dict[str, Any]], system: str, column: str) -> tuple[np.ndarray, np.ndarray]:
    pts = [(r["Omega"], r.get(column)) for r in rows if r["system"] == system]
    w = np.array([p[0] for p in pts], dtype=float)
    v = np.array([np.nan if p[1] is None else p[1] for p in pts], dtype=float)
    return w, v


def _regimes(rows: list[dict[str, Any]]) -> dict[float, str]:
    return {r["Omega"]: r["rs_regime"] for r in rows if r.get("rs_regime")}


def _shade(ax: Any, regimes: dict[float, str], omegas: list[float]) -> None:
    """Shade each flagged Omega over half the grid spacing on either side."""
    ws = sorted(omegas)
    half = 0.5 * (float(np.min(np.diff(ws))) if len(ws) > 1 else 0.1)
    for w, regime in regimes.items():
        if regime in REGIME_SHADE:
            color, alpha = REGIME_SHADE[regime]
            ax.axvspan(w - half, w + half, color=color, alpha=alpha, lw=0)


def norm_figure(rows: list[dict[str, Any]], number: int, column: str, caption: str) -> Any:
    """One of Figs. 8-15 as a matplotlib Figure."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7.0, 4.2), layout="constrained")
    omegas = sorted({r["Omega"] for r in rows})
    regimes = _regimes(rows)
    _shade(ax, regimes, omegas)
    swung = grew = False
    for system in ("HS1", "HS2", "HS3"):
        w, v = _series(rows, system, column)
        if not np.isfinite(v).any():
            continue
        ax.plot(w, v, color=COLORS[system], lw=1.3, marker="." if len(w) < 40 else None, label=system)
        flagged = np.array([regimes.get(x) == "chaotic" for x in w])
        if flagged.any():
            ax.plot(w[flagged], v[flagged], "o", mfc="none", color=COLORS[system], ms=4)
        _, pole = _series(rows, system, "min_abs_sin_phi")
        own = np.array([near_pole(x) for x in pole]) & ~flagged
        if own.any():
            ax.plot(w[own], v[own], "x", color=COLORS[system], ms=5)
            swung = True
        _, loop = _series(rows, system, "loop_windows")
        growing = np.nan_to_num(loop) > 0
        if growing.any():
            ax.plot(w[growing], v[growing], "^", mfc="none", color=COLORS[system], ms=4)
            grew = True
        if system == "HS3" and not column.endswith("^WS"):
            w2, v2 = _series(rows, system, f"{column}[boom]")
            if np.isfinite(v2).any():
                ax.plot(w2, v2, color=COLORS[system], lw=0.9, ls="--", label="HS3 [boom]")
        if system in BOUNDS:
            ax.axhline(BOUNDS[system], color=COLORS[system], ls=":", lw=0.9)
    if column == "E_E^WS":
        ax.axhline(0.04, color=COLORS["HS2"], ls=":", lw=0.9)
    ax.set_yscale("log")
    ax.set_xlabel(r"$\Omega$")
    ax.set_ylabel(LABELS[column])
    ax.set_title(f"Figure {number}: {caption} for all three hybrid systems as a function of Ω", fontsize=9)
    if any(reg == "chaotic" for reg in regimes.values()):
        ax.plot([], [], "s", color="tab:red", alpha=0.4, label="RS chaotic")
    if any(reg == "sensitive" for reg in regimes.values()):
        ax.plot([], [], "s", color="tab:orange", alpha=0.3, label="RS sensitive")
    if swung:
        ax.plot([], [], "x", color="grey", label="hybrid payload at the pole")
    if grew:
        ax.plot([], [], "^", mfc="none", color="grey", label="a fast mode grows (the loop's, N19)")
    ax.legend(fontsize=8, loc="best")
    ax.grid(True, which="major", alpha=0.3)
    return fig


def spectrum_figure(spectra: dict[str, tuple[np.ndarray, np.ndarray]]) -> Any:
    """Fig. 16: free-vibration spectra of the four systems with an inset around Omega = 5.4."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7.0, 4.2), layout="constrained")
    inset = ax.inset_axes((0.07, 0.07, 0.27, 0.34))
    for system, (w, S) in spectra.items():
        keep = w <= 10.0
        ax.plot(w[keep], S[keep], color=COLORS[system], lw=1.0, label=system, alpha=0.85)
        zoom = (w >= 5.2) & (w <= 5.6)
        inset.plot(w[zoom], S[zoom], color=COLORS[system], lw=1.0, alpha=0.85)
    ax.set_yscale("log")
    ax.set_xlabel(r"$\Omega$")
    ax.set_ylabel("amplitude spectrum (sum of normalised coordinates)")
    ax.set_title("Figure 16: Frequency response of the unforced system", fontsize=9)
    inset.set_xlim(5.2, 5.6)
    inset.set_title("around Ω = 5.4", fontsize=7)
    inset.tick_params(labelsize=6)
    ax.legend(fontsize=8, loc="upper right")
    ax.grid(True, alpha=0.3)
    return fig


def load_spectra(config: SweepConfig) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """The stored spectra of the sweep's systems, as (omega, S) arrays."""
    store = RunStore(config.out)
    out = {}
    for system in config.systems:
        rec = store.load_spectrum(system)
        if rec is not None:
            out[system] = (np.asarray(rec["omega"], float), np.asarray(rec["S"], float))
    return out


def burst_figure(t: np.ndarray, series: dict[str, np.ndarray], windows: Any) -> Any:
    """The cable's stretch rate dR/dt [m/s] against t [s] for each solve in `series` ({label: (m,)}),
    linear (top) and as log10 |dR/dt| (bottom), the monitor's growth `windows` (GrowthWindow) shaded
    (paper-notes N19)."""
    plt = _pyplot()
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(9, 7), sharex=True)
    for k, (label, v) in enumerate(series.items()):
        style = {"color": "black", "lw": 1.6} if k == 0 else {"lw": 0.8, "alpha": 0.85}
        top.plot(t, v, label=label, **style)
        bottom.semilogy(t, np.maximum(np.abs(v), 1e-12), **style)
    for w in windows:
        if w.end >= t[0] and w.start <= t[-1]:
            for ax in (top, bottom):
                ax.axvspan(w.start, w.end, color="tab:red", alpha=0.12, lw=0)
    top.set_ylabel("cable stretch rate dR/dt [m/s]")
    bottom.set_ylabel("|dR/dt| [m/s]")
    bottom.set_xlabel("t [s]")
    top.set_title("HS1, Omega = 1.75: the cable's axial mode in its growth window (shaded)")
    top.legend(fontsize=7, loc="upper right")
    top.grid(alpha=0.3)
    bottom.grid(alpha=0.3, which="both")
    fig.tight_layout()
    return fig


def save_figure(fig: Any, stem: Path) -> list[Path]:
    """`fig` as <stem>.png and <stem>.svg, then closed; the two paths."""
    paths = [stem.with_suffix(".png"), stem.with_suffix(".svg")]
    for p in paths:
        fig.savefig(p, dpi=130 if p.suffix == ".png" else None)
    _pyplot().close(fig)
    return paths


def write_figures(rows: list[dict[str, Any]], config: SweepConfig) -> dict[int, list[Path]]:
    """Figs. 8-15 (when there are hybrid runs) and Fig. 16 under <out>/figures/; {number: [png, svg]}."""
    folder = config.out / "figures"
    folder.mkdir(parents=True, exist_ok=True)
    out: dict[int, list[Path]] = {}
    if config.hybrids:
        for number, column, caption in NORM_FIGURES:
            slug = re.sub(r"[^A-Za-z0-9]+", "_", column)
            out[number] = save_figure(
                norm_figure(rows, number, column, caption), folder / f"fig{number:02d}_{slug}"
            )
    spectra = load_spectra(config)
    if spectra:
        out[16] = save_figure(spectrum_figure(spectra), folder / "fig16_frequency_response")
    return out
