"""The sweep's chaos test at several tolerances: RS and its twin solved as one ODE, or apart.

    python benchmarks/bench_chaos.py [--omegas 0.5 1.75 1.9 3.0 5.45] [--rtols 1e-5 1e-6 1e-8]
        [--duration 1000]

For each Omega and rtol (atol = rtol / 100) it prints the amplification G = max d(t) / d(0) of a 1e-9
change of phi(0) (hybridlab.studies.chaos) measured two ways, and each way's wall time:

* paired: `chaos.reference_with_twin`, RS and its twin in one ODE (one step sequence), what the sweep does;
* apart: RS and its twin each solved by `simulate` with its own step sequence, as the sweep did before.

A G that changes with the tolerance measures the solver, not the crane. The regime thresholds are 1e3
(sensitive) and 1e6 (chaotic).
"""

from __future__ import annotations

import argparse
import sys
import time

from hybridlab.analysis.monolithic import SolverOptions, simulate
from hybridlab.errors import HybridlabError
from hybridlab.mechanics.parameters import CraneParameters
from hybridlab.studies.chaos import PERTURBED_COORDINATE, reference_with_twin, separation_measures


def measure(omega: float, rtol: float, duration: float) -> str:
    params = CraneParameters().with_excitation(A=0.1, Omega=omega)
    opts = SolverOptions(rtol=rtol, atol=rtol / 100)
    start = time.perf_counter()
    _, paired = reference_with_twin(params, duration=duration, options=opts, perturbation=1e-9)
    t_paired = time.perf_counter() - start
    start = time.perf_counter()
    rs = simulate("RS", params, duration=duration, options=opts)
    y0 = rs.y[0].copy()
    y0[rs.system.coordinates.index(PERTURBED_COORDINATE)] += 1e-9
    twin = simulate("RS", params, duration=duration, options=opts, y0=y0)
    apart = separation_measures(rs.t, rs.state_vector(), twin.state_vector(), 1e-9)
    t_apart = time.perf_counter() - start
    return (
        f"| {omega:g} | {rtol:g} | {paired.growth:.3g} ({paired.regime}) | {t_paired:.2f} |"
        f" {apart.growth:.3g} ({apart.regime}) | {t_apart:.2f} |"
    )


def main(omegas: list[float], rtols: list[float], duration: float) -> None:
    reference_with_twin(CraneParameters(), duration=1.0)  # numba: load the compiled code first
    print(f"RS, t = 0..{duration:g}, perturbation 1e-9 of phi(0), atol = rtol / 100")
    print("| Omega | rtol | G paired | wall s | G apart | wall s |\n| --- | --- | --- | --- | --- | --- |")
    for omega in omegas:
        for rtol in rtols:
            print(measure(omega, rtol, duration), flush=True)


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--omegas", type=float, nargs="+", default=[0.5, 1.75, 1.9, 3.0, 5.45])
    ap.add_argument("--rtols", type=float, nargs="+", default=[1e-5, 1e-6, 1e-8])
    ap.add_argument("--duration", type=float, default=1000.0)
    a = ap.parse_args()
    try:
        main(a.omegas, a.rtols, a.duration)
    except HybridlabError as e:
        sys.exit(f"bench_chaos: {e}")
