"""The paper's error norms against a lab's transport delay, with and without compensation.

Every point is one lockstep run of the emulator (in one process: the same step functions and messages
as a distributed run, which reproduces it bit for bit) with the delay on every actuator channel,
scored against the monolithic RS by Eqs. (163)-(165). A run that diverges is kept as such: with the
paper's actuator and no force filter HS1 goes unstable already near 1 ms (paper-notes N16).
"""

from __future__ import annotations

import csv
import math
import os
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace
from functools import cache
from pathlib import Path

import numpy as np

from hybridlab.analysis.linear_hybrid import fit_harmonic, steady_state
from hybridlab.analysis.monolithic import SolverOptions, simulate
from hybridlab.analysis.norms import error_norms
from hybridlab.config.lab import COMPENSATORS, ChannelLab
from hybridlab.config.run import RunConfig
from hybridlab.errors import RunError
from hybridlab.mechanics.parameters import CraneParameters
from hybridlab.nodes.runtime.inprocess import run_inprocess


@dataclass(frozen=True)
class DelayPoint:
    """One run: its delay [s] and compensator, and its final norms (empty if it diverged, with why)."""

    delay: float
    compensation: str
    norms: dict[str, float]
    failure: str = ""

    @property
    def diverged(self) -> bool:
        return bool(self.failure)


@cache
def _reference(params: CraneParameters, duration: float, dt_out: float) -> object:
    """The monolithic RS of a run (computed once per worker process; a Solution does not pickle)."""

    return simulate("RS", params, duration=duration, options=SolverOptions(dt_out=dt_out))


LINEAR_ERRORS = ("amplitude error vs ideal", "phase error vs ideal [rad]")


def linear_errors(config: RunConfig, t: np.ndarray, x: np.ndarray) -> dict[str, float]:
    """The linear structure's steady response x (m,) at t (m,) against the monolithic structure's
    closed form (the ideal actuator): |relative amplitude error| and |phase error| (paper-notes N15)."""

    st = config.structure
    assert st is not None
    amp, phase = fit_harmonic(t, x, st.Omega, min(2.0, 0.5 * config.duration))
    exact, exact_phase = steady_state(st)
    return {LINEAR_ERRORS[0]: abs(amp / exact - 1.0), LINEAR_ERRORS[1]: abs(phase - exact_phase)}


def _one(config: RunConfig) -> DelayPoint:

    ch = config.lab.default
    try:
        traj = run_inprocess(config)
    except RunError as e:
        return DelayPoint(ch.delay, ch.compensation, {}, str(e))
    if config.structure is not None:
        norms = linear_errors(config, traj.t, traj.states["computational"][:, config.structure.n - 1])
    else:
        reference = _reference(config.params, config.duration, config.dt_out)
        norms = error_norms(reference, traj.solution()).final()
    if not all(math.isfinite(v) for v in norms.values()):
        return DelayPoint(ch.delay, ch.compensation, {}, "non-finite norms")
    return DelayPoint(ch.delay, ch.compensation, norms)


def study(
    config: RunConfig,
    delays: list[float],
    compensations: tuple[str, ...] = COMPENSATORS,
    channel: ChannelLab | None = None,
    workers: int | None = None,
) -> list[DelayPoint]:
    """One run of `config` per (delay [s], compensator) with `channel`'s other settings on every
    channel (default: `config.lab.default`); `workers` processes (default: one per core)."""
    base = channel if channel is not None else config.lab.default
    jobs: list[RunConfig] = []
    for c in compensations:
        for d in delays:
            lab = replace(config.lab, default=replace(base, delay=float(d), compensation=c))
            jobs.append(config.with_changes(run_id=f"{config.run_id}-{c}-{len(jobs)}", lab=lab))
    n = workers or os.cpu_count() or 1
    if n == 1:
        return [_one(j) for j in jobs]
    with ProcessPoolExecutor(max_workers=n) as pool:
        return list(pool.map(_one, jobs))


def table(points: list[DelayPoint], norms: tuple[str, ...]) -> str:
    """A Markdown table: one row per delay, one column per compensator and norm."""
    comps = sorted({p.compensation for p in points}, key=COMPENSATORS.index)
    by = {(p.delay, p.compensation): p for p in points}
    head = ["delay [ms]"] + [f"{n} ({c})" for n in norms for c in comps]
    lines = ["| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
    for d in sorted({p.delay for p in points}):
        cells = [f"{1e3 * d:g}"]
        for n in norms:
            for c in comps:
                p = by.get((d, c))
                cells.append("-" if p is None else "diverges" if p.diverged else f"{p.norms[n]:.4g}")
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def save(points: list[DelayPoint], out: Path, norms: tuple[str, ...], title: str) -> list[Path]:
    """`out`.csv (every norm of every run), `out`.png and `out`.svg (the `norms` against delay)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.parent.mkdir(parents=True, exist_ok=True)
    keys = sorted({k for p in points for k in p.norms})
    with open(out.with_suffix(".csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["delay_s", "compensation", "diverged", *keys])
        for p in points:
            w.writerow([p.delay, p.compensation, int(p.diverged), *(p.norms.get(k, "") for k in keys)])
    fig, axes = plt.subplots(1, len(norms), figsize=(5.5 * len(norms), 4.2), squeeze=False)
    comps = sorted({p.compensation for p in points}, key=COMPENSATORS.index)
    for ax, n in zip(axes[0], norms, strict=True):
        finite = [p.norms[n] for p in points if not p.diverged]
        top = 1.15 * max(finite) if finite else 1.0  # diverged runs are drawn on one line above the rest
        for i, c in enumerate(comps):
            ps = sorted((p for p in points if p.compensation == c), key=lambda p: p.delay)
            d = np.array([1e3 * p.delay for p in ps])
            v = np.array([p.norms[n] if not p.diverged else np.nan for p in ps])
            (line,) = ax.plot(d, v, "o-", label=c)
            bad = np.array([p.diverged for p in ps])
            if bad.any():
                row = top * (1.0 + 0.025 * i)  # one row per compensator, so no cross hides another
                ax.plot(d[bad], np.full(bad.sum(), row), "x", color=line.get_color(), ms=8, mew=2)
        if any(p.diverged for p in points):
            ax.axhline(top, color="0.6", lw=0.8, ls=":")
            ax.annotate("diverged", (0.01, top), xycoords=("axes fraction", "data"), va="bottom", fontsize=8)
        ax.set_ylim(0.0, 1.15 * top)
        ax.set_xlabel("transport delay [ms]")
        ax.set_ylabel(n)
        ax.grid(True, alpha=0.3)
        ax.legend(title="compensation")
    fig.suptitle(title)
    fig.tight_layout()
    paths = [out.with_suffix(".csv")]
    for ext in (".png", ".svg"):
        fig.savefig(out.with_suffix(ext), dpi=120)
        paths.append(out.with_suffix(ext))
    plt.close(fig)
    return paths
