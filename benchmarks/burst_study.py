"""The burst of HS1's cable mode at Omega = 1.75, t = 527.5 (paper-notes N19): resolved and not.

    python benchmarks/burst_study.py [--out docs/figures/burst]

Solves RS and HS1 to t = 530 (rtol 1e-7, atol 1e-9: about 5 s each), runs the instability monitor on
both, and from HS1's state at t = 526 solves the window again with a step limit (monolithic.resolve_growth)
at rtol 1e-6, 1e-8 and 1e-10, with the limit at a tenth and a twentieth of the mode's period, and with
scipy's explicit DOP853 (rtol 1e-10) from the same state. Prints the peak cable stretch rate |dR/dt| in
t = 526..530 of each and the monitor's windows; writes the figure (PNG, SVG) and the series (CSV).
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from hybridlab.analysis.instability import compare_with_reference, monitor
from hybridlab.analysis.monolithic import SolverOptions, observed_solution, resolve_growth, simulate
from hybridlab.mechanics.parameters import CraneParameters
from hybridlab.studies.figures import burst_figure, save_figure

OMEGA, T_END, T_SLICE = 1.75, 530.0, 526.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("docs/figures/burst"))
    args = ap.parse_args()
    params = CraneParameters().with_excitation(Omega=OMEGA)
    base = SolverOptions(rtol=1e-7, atol=1e-9)
    start = time.perf_counter()
    rs = simulate("RS", params, duration=T_END, options=base, forces=False)
    hs1 = simulate("HS1", params, duration=T_END, options=base, forces=False)
    solve_s = time.perf_counter() - start
    start = time.perf_counter()
    rs_rep = monitor(rs)
    rep = compare_with_reference(monitor(hs1), rs_rep)
    monitor_s = time.perf_counter() - start
    print(f"solves to t = {T_END:g}: {solve_s:.1f} s; monitor (RS and HS1): {monitor_s:.1f} s")
    print("\n".join(rs_rep.summary_lines() + rep.summary_lines()))

    i0 = int(np.searchsorted(hs1.t, T_SLICE))
    sys_ = hs1.system
    p = sys_.parameter_vector(params)
    piece = observed_solution(
        sys_, params, p, hs1.t[i0:], hs1.y[i0:], ideal=False, forces=False, wall=0.0, stats=dict(hs1.stats)
    )
    col = sys_.nq + sys_.coordinates.index("dR")
    t = hs1.t[i0:]
    series: dict[str, np.ndarray] = {"unresolved (rtol 1e-7)": hs1.y[i0:, col]}
    runs = [(1e-6, 0.1), (1e-8, 0.1), (1e-8, 0.05), (1e-10, 0.1)]
    print(f"{'solve':<34}{'peak |dR/dt| [m/s]':>20}{'at t [s]':>10}{'wall [s]':>10}{'steps':>9}")
    print(f"{'unresolved, rtol 1e-7':<34}{np.abs(series['unresolved (rtol 1e-7)']).max():>20.3g}")
    for rtol, frac in runs:
        opts = replace(base, rtol=rtol, atol=rtol / 100)
        start = time.perf_counter()
        res = resolve_growth(piece, opts, forces=False, period_fraction=frac)
        wall = time.perf_counter() - start
        v = res.y[:, col]
        k = int(np.argmax(np.abs(v)))
        name = f"resolved, rtol {rtol:g}, h <= T/{round(1 / frac)}"
        series[name] = v
        print(
            f"{name:<34}{abs(v[k]):>20.3g}{t[k]:>10.2f}{wall:>10.1f}"
            f"{res.stats['nsteps'] - hs1.stats['nsteps']:>9}"
        )
        st = res.stats
        print(
            f"  windows {st['growth_windows']}, resolved {st['resolved_windows']},"
            f" unresolved {st['unresolved_windows']}"
        )
    start = time.perf_counter()
    v = _dop853(sys_, p, t, hs1.y[i0], col)
    k = int(np.argmax(np.abs(v)))
    series["DOP853, rtol 1e-10"] = v
    print(
        f"{'DOP853 (explicit, order 8) 1e-10':<34}{abs(v[k]):>20.3g}{t[k]:>10.2f}"
        f"{time.perf_counter() - start:>10.1f}"
    )
    fig = burst_figure(t, series, rep.windows)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    for path in save_figure(fig, args.out):
        print(f"wrote {path}")
    names = list(series)
    np.savetxt(
        args.out.with_suffix(".csv"),
        np.column_stack([t] + [series[n] for n in names]),
        delimiter=",",
        header=",".join(["t"] + [f"dR_d: {n}" for n in names]),
        comments="",
    )
    print(f"wrote {args.out.with_suffix('.csv')}")


def _dop853(sys_, p, t, y0, col):
    """The cable's stretch rate from y0 at t[0] by scipy's DOP853 (rtol 1e-10, atol 1e-12) at t."""
    from scipy.integrate import solve_ivp

    def f(tt: float, yy: np.ndarray) -> np.ndarray:
        out = np.empty_like(yy)
        sys_.module.rhs(tt, yy, p, out)
        return out

    sol = solve_ivp(f, (t[0], t[-1]), y0, method="DOP853", t_eval=t, rtol=1e-10, atol=1e-12)
    return sol.y[col]


if __name__ == "__main__":
    main()
