"""The sweep's runs under emulated machines: which layer changes the bits of a solve, and what it costs.

    python benchmarks/bench_machines.py [--omegas 1.9] [--systems HS1 HS2] [--duration 1000]

Every variant solves the sweep's tasks (RS with its twin, then each hybrid and its norms, Eqs. 163-165, at
the sweep's default tolerances) in a fresh process whose environment emulates another x86-64 machine in
one layer:

* numba's target CPU (`NUMBA_CPU_NAME=generic`: no SSE4, AVX or FMA; numba's cache for it is
  `$NUMBA_CACHE_DIR-generic`, so its first run compiles);
* numpy's SIMD dispatch (`NPY_DISABLE_CPU_FEATURES=X86_V3`: the X86_V2 kernels);
* OpenBLAS's kernels (`OPENBLAS_CORETYPE=Prescott`);
* glibc's libm (`GLIBC_TUNABLES=glibc.cpu.hwcaps=-AVX2,-FMA`: the sin, cos, exp of a CPU without FMA).

It prints, per variant, whether RS's states are the host's bit for bit, the largest relative difference
of any final norm from the host's, and the wall time of the runs (compilation excluded).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile

VARIANTS = {
    "host": {},
    "numba generic": {"NUMBA_CPU_NAME": "generic"},
    "numpy X86_V2": {"NPY_DISABLE_CPU_FEATURES": "X86_V3"},
    "OpenBLAS Prescott": {"OPENBLAS_CORETYPE": "Prescott"},
    "libm without FMA": {"GLIBC_TUNABLES": "glibc.cpu.hwcaps=-AVX2,-FMA"},
}

_PROBE = """
import hashlib, json, sys, time
from hybridlab.studies.sweep import RunSettings, hybrid_task, reference_task, warm_up
omegas, systems, duration = json.loads(sys.argv[1])
s = RunSettings(duration=duration)
warm_up(("RS", *systems))
out = []
for w in omegas:
    t0 = time.perf_counter()
    ref = reference_task(s, w, True)
    run = {"Omega": w, "rs": hashlib.sha1(ref.y.tobytes()).hexdigest(), "norms": {}}
    for h in systems:
        run["norms"][h] = hybrid_task(s, h, w, ref)["norms"]
    run["wall"] = time.perf_counter() - t0
    out.append(run)
print(json.dumps(out))
"""


def probe(env: dict[str, str], args: list[object], cache: str) -> list[dict[str, object]]:
    full = os.environ | {"NUMBA_CACHE_DIR": cache} | env
    r = subprocess.run([sys.executable, "-c", _PROBE, json.dumps(args)], env=full, capture_output=True,
                       text=True, timeout=3600, check=True)  # fmt: skip
    return list(json.loads(r.stdout))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--omegas", type=float, nargs="+", default=[1.9])
    ap.add_argument("--systems", nargs="+", default=["HS1", "HS2"])
    ap.add_argument("--duration", type=float, default=1000.0)
    a = ap.parse_args()
    args: list[object] = [a.omegas, a.systems, a.duration]
    with tempfile.TemporaryDirectory() as tmp:
        root = os.environ.get("NUMBA_CACHE_DIR") or os.path.join(tmp, "numba")
        base = probe({}, args, root)
        for name, env in VARIANTS.items():
            cache = root + "-generic" if "NUMBA_CPU_NAME" in env else root
            runs = base if name == "host" else probe(env, args, cache)
            for mine, ref in zip(runs, base, strict=True):
                worst = max(
                    abs(v - ref["norms"][h][k]) / abs(ref["norms"][h][k])  # type: ignore[index]
                    for h, norms in mine["norms"].items()  # type: ignore[attr-defined]
                    for k, v in norms.items()
                )
                same = "same bits" if mine["rs"] == ref["rs"] else "other bits"
                print(f"{name:18s} Omega = {mine['Omega']:g}: RS {same}, norms {worst:.2e} apart,"
                      f" {mine['wall']:.1f} s")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
