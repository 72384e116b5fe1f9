"""Lockstep rate of the distributed emulator beside the bare transport, measured in the same run.

    python benchmarks/bench_emulator.py [--system HS1] [--duration 10]

Prints: (1) the emulator's steps/s (every role its own process, the roles on one CPU, as `hybridlab run`
starts them: a zenoh peer mesh over loopback TCP, or Unix sockets with HYBRIDLAB_MESH=unix); (2) the
same lockstep computed in one process (the physics alone); (3) a bare 3-process zenoh ring (one message
per edge per step, no computation, blocking receive over tcp/127.0.0.1, unpinned: the fixed reference
the ratio has always been taken against; `bench_ring.py` also has the callback-on-one-CPU ring), and
the same ring with the scheduler slice the nodes ask for (`HYBRIDLAB_NODE_SLICE_US`, 100 us by
default); (4) the distribution of the recorded run's step time (p50, p99, p99.9, max: the wall time
between the first stage's messages of consecutive steps, from the recording's publish times).
`--system HS1,HS2,HS3` measures each in turn, each with its own ring.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from bench_ring import ring_rate  # beside this file: the bare zenoh ring


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--system", default="HS1", help="a system or a comma-separated list (HS1,HS2,HS3)")
    ap.add_argument("--duration", type=float, default=10.0)
    args = ap.parse_args()
    for system in args.system.split(","):
        measure(system, args.duration)


def measure(system: str, duration: float) -> None:
    from hybridlab.nodes.config import RunConfig
    from hybridlab.nodes.inprocess import run_inprocess
    from hybridlab.nodes.launcher import launch
    from hybridlab.nodes.shell import DEFAULT_SLICE_US, NODE_SLICE_ENV
    from hybridlab.recorder.reader import read_run
    from hybridlab.run_command import recorded_step_times

    cfg = RunConfig(run_id=f"bench-{os.getpid()}-{system}", system=system, duration=duration)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        res = launch(cfg, Path(tmp))  # with the MCAP recorder attached
        total = time.perf_counter() - t0
        mcap = (res.run_dir / "run.mcap").stat().st_size
        step_times = recorded_step_times(read_run(res.run_dir / "run.mcap"), cfg)
        bare = launch(cfg.with_changes(run_id=f"{cfg.run_id}-bare"), Path(tmp), record=False)
    dist = cfg.steps / res.trajectory.wall_time
    dist_bare = cfg.steps / bare.trajectory.wall_time
    one = run_inprocess(cfg)
    ring = ring_rate(cfg.steps)  # blocking receive, no work: the transport alone
    slice_us = os.environ.get(NODE_SLICE_ENV, str(DEFAULT_SLICE_US))
    ring_sliced = ring_rate(cfg.steps, slice_us=slice_us)  # the same, with the nodes' scheduler slice
    print(f"{system}, {cfg.steps} steps of dt = {cfg.dt:g} s")
    print(
        f"distributed lockstep   {dist:8,.0f} steps/s  with the recorder "
        f"(wall {res.trajectory.wall_time:.2f} s; "
        f"{total:.1f} s with start-up; MCAP {mcap / cfg.steps:.0f} bytes/step)"
    )
    print(f"  without the recorder {dist_bare:8,.0f} steps/s")
    print(f"same steps in-process  {cfg.steps / one.wall_time:8,.0f} steps/s  (physics only)")
    print(f"bare 3-process ring    {ring:8,.0f} steps/s  (transport only)")
    print(f"  with the nodes' slice{ring_sliced:8,.0f} steps/s  ({NODE_SLICE_ENV}={slice_us})")
    print(
        f"distributed (recorded) / bare ring = {dist / ring:.2f}  (with the slice {dist / ring_sliced:.2f})"
    )
    if step_times is not None:
        print(f"step time (recorded)   {step_times.line()}")


if __name__ == "__main__":
    main()
