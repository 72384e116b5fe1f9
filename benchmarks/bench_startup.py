"""Start-up of a distributed run: the time from the process's start to the first step, and the rate of
the first 10 % of the steps against the rest, measured in the same run.

    python benchmarks/bench_startup.py [--system HS1] [--duration 20] [--runs 3] [--cold]

Each run is a fresh Python process that imports hybridlab and calls the launcher, as `hybridlab run`
does (the recorder attached). `--cold` gives every run an empty NUMBA_CACHE_DIR: a new user's first run,
with the launcher compiling the run's equations before its roles start.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile

CHILD = r"""
import json, sys, time
began = time.monotonic()
import tempfile
from pathlib import Path
from hybridlab.config.run import RunConfig
from hybridlab.nodes.runtime.launcher import launch
from hybridlab.recorder.process import command as recorder_command

system, duration = sys.argv[1], float(sys.argv[2])
imported = time.monotonic()
seen, said = [], []
cfg = RunConfig(run_id=f"startup-{system}-{int(began * 1e3) % 10**9}", system=system, duration=duration)
with tempfile.TemporaryDirectory() as tmp:
    launch(cfg, Path(tmp), recorder=recorder_command,
           progress=lambda k, t: seen.append((time.monotonic(), k)),
           status=lambda s: said.append((time.monotonic() - began, s)))
first = next(t for t, k in seen if k >= 1)
tenth = next((t, k) for t, k in seen if k >= cfg.steps // 10)
end = seen[-1]
print(json.dumps({
    "imports": imported - began,
    "to_step_1": first - began,
    "first_10pct_rate": (tenth[1] - 1) / (tenth[0] - first),
    "rest_rate": (end[1] - tenth[1]) / (end[0] - tenth[0]),
    "compiled": [s for s in said if s[1].startswith("compiled")],
}))
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--system", default="HS1")
    ap.add_argument("--duration", type=float, default=20.0, help="simulated seconds per run [s]")
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--cold", action="store_true", help="an empty numba cache for every run")
    args = ap.parse_args()
    print(f"{args.system}, t = {args.duration:g} s at dt = 1 ms, {'cold' if args.cold else 'warm'} cache")
    print(f"{'run':>4}{'imports [s]':>13}{'to step 1 [s]':>15}{'first 10 %':>12}{'rest':>10}{'ratio':>8}")
    for i in range(args.runs):
        env = dict(os.environ)
        with tempfile.TemporaryDirectory() as cache:
            if args.cold:
                env["NUMBA_CACHE_DIR"] = cache
            out = subprocess.run(
                [sys.executable, "-c", CHILD, args.system, str(args.duration)],
                env=env, capture_output=True, text=True, timeout=1800, check=True,
            )  # fmt: skip
        r = json.loads(out.stdout.strip().splitlines()[-1])
        print(
            f"{i + 1:>4}{r['imports']:>13.2f}{r['to_step_1']:>15.2f}{r['first_10pct_rate']:>12,.0f}"
            f"{r['rest_rate']:>10,.0f}{r['first_10pct_rate'] / r['rest_rate']:>8.2f}"
            + (f"   (compiling: {r['compiled'][0][1]})" if r["compiled"] else "")
        )
    print("rates in steps/s; ratio: the first 10 % of the steps against the rest (goal >= 0.8)")


if __name__ == "__main__":
    main()
