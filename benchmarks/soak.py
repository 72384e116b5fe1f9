"""Soak: one long distributed HS1 run, recorded; zero lost or duplicated steps and flat memory.

    python benchmarks/soak.py [--steps 1000000]

Prints every process's resident memory (VmRSS) soon after the start and near the end, the recorder's
count of gaps and disorder (lost / repeated steps on every channel), and the lockstep rate.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import tempfile
import threading
import time
from pathlib import Path


def rss_kib(pid: int) -> int | None:
    try:
        text = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return None
    m = re.search(r"VmRSS:\s+(\d+) kB", text)
    return int(m.group(1)) if m else None


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=1_000_000)
    args = ap.parse_args()
    from hybridlab.config.run import RunConfig
    from hybridlab.nodes.runtime.launcher import LaunchResult, launch
    from hybridlab.recorder.process import command as recorder_command

    dt = 1e-3
    cfg = RunConfig(
        run_id=f"soak-{os.getpid()}",
        system="HS1",
        dt=dt,
        duration=args.steps * dt,
        dt_out=1.0,
        params=RunConfig(run_id="x").params.with_excitation(Omega=1.0),
    )
    with tempfile.TemporaryDirectory() as tmp:
        out: dict[str, object] = {}

        def go() -> None:
            try:
                out["result"] = launch(cfg, Path(tmp), recorder=recorder_command)
            except BaseException as e:
                out["error"] = e

        th = threading.Thread(target=go)
        started = time.monotonic()
        th.start()
        pids_file = Path(tmp) / cfg.run_id / "pids.json"
        while not pids_file.exists() and th.is_alive():
            time.sleep(0.5)
        pids = json.loads(pids_file.read_text())
        time.sleep(20)
        first = {r: rss_kib(p) for r, p in pids.items()} | {"launcher": rss_kib(os.getpid())}
        last = dict(first)
        while th.is_alive():
            th.join(10)
            now = {r: rss_kib(p) for r, p in pids.items()} | {"launcher": rss_kib(os.getpid())}
            last = {r: v if v is not None else last[r] for r, v in now.items()}
        wall = time.monotonic() - started
        if "error" in out:
            raise SystemExit(f"soak aborted: {out['error']}")
        recorder_line = (Path(tmp) / cfg.run_id / "recorder.log").read_text().strip().splitlines()[-1]
        res = out["result"]
    assert isinstance(res, LaunchResult)
    print(
        f"HS1, {cfg.steps:,} steps of dt = {dt:g} s in {wall:.0f} s "
        f"({cfg.steps / res.trajectory.wall_time:,.0f} steps/s)"
    )
    print("resident memory, KiB: process  after 20 s  near the end")
    for r in first:
        print(f"  {r:<14} {first[r]!s:>10} {last[r]!s:>10}")
    print(f"recorder: {recorder_line}")


if __name__ == "__main__":
    main()
