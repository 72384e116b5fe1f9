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
`--system HS1,HS2,HS3` measures each in turn, each with its own ring. Last, (5) the cost of an FMU
role's step against the built-in one (`fmu_step_costs`).
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path
from typing import Any

from bench_ring import ring_rate  # beside this file: the bare zenoh ring


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--system", default="HS1", help="a system or a comma-separated list (HS1,HS2,HS3)")
    ap.add_argument("--duration", type=float, default=10.0)
    args = ap.parse_args()
    steps = 0
    for system in args.system.split(","):
        steps = measure(system, args.duration)
    for line in fmu_step_costs(steps):
        print(line)


def measure(system: str, duration: float) -> int:
    """Measure and print one system's figures; its number of steps."""
    from hybridlab.config.run import RunConfig
    from hybridlab.nodes.runtime.inprocess import run_inprocess
    from hybridlab.nodes.runtime.launcher import launch
    from hybridlab.nodes.runtime.shell import DEFAULT_SLICE_US, NODE_SLICE_ENV
    from hybridlab.recorder.process import command as recorder_command

    cfg = RunConfig(run_id=f"bench-{os.getpid()}-{system}", system=system, duration=duration)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        res = launch(cfg, Path(tmp), recorder=recorder_command)  # with the MCAP recorder attached
        total = time.perf_counter() - t0
        mcap = (res.run_dir / "run.mcap").stat().st_size
        step_times = res.trajectory.step_times
        bare = launch(cfg.with_changes(run_id=f"{cfg.run_id}-bare"), Path(tmp))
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
    print(f"distributed (recorded) / bare ring = {dist / ring:.2f}  (sliced {dist / ring_sliced:.2f})")
    if step_times is not None:
        print(f"step time (recorded)   {step_times.line()}")
    return cfg.steps


def fmu_step_costs(steps: int) -> list[str]:
    """The cost of a step of an FMU role against the built-in role it replaces, each node
    stepped alone in this process on the same synthetic inputs (a 1.75 rad/s sine): the linear
    structure's specimen (physical role) and HS1's three servo-hydraulic channels (actuator role). The
    example FMUs are built by fmus/build.py into a temporary folder first."""
    import subprocess
    import sys

    import numpy as np

    from hybridlab.config.fmu_mapping import FmuMapping
    from hybridlab.config.lab import ChannelLab, Lab
    from hybridlab.config.run import RunConfig
    from hybridlab.mechanics.linear import LinearStructure
    from hybridlab.nodes.roles import inputs as poly
    from hybridlab.nodes.roles.base import initial_interface
    from hybridlab.nodes.roles.fmu import resolve_run
    from hybridlab.nodes.runtime.inprocess import make_node

    root = Path(__file__).resolve().parents[1]
    poly.warm_up()  # every specialisation of the interface polynomials compiled before timing

    def mapping(name: str, out: Path) -> FmuMapping:
        data = json.loads((root / "fmus" / f"{name}.json").read_text())
        data["fmu"] = str(out / f"{name}.fmu")
        return FmuMapping.from_dict(data, name)

    def cost(cfg: RunConfig, role: str) -> float:
        """us per step of `role` over `steps` steps."""
        node = make_node(cfg, role)
        start = initial_interface(node.system, node.y0, node.p)
        w, dt, stage = 1.75, cfg.dt, node.stages[0]

        def rows_at(t: float) -> dict[Any, np.ndarray]:
            s, c = 1e-3 * np.sin(w * t), 1e-3 * np.cos(w * t)
            rows = {}
            for sig in node.inputs:
                kind = "command" if sig.kind == "command" else "achieved"
                wave = [s, s, s, w * c, w * c, w * c] + ([-w * w * s] * 3 if kind == "achieved" else [])
                rows[sig] = np.array([start[j][kind] for j in sig.joints]) + np.array(wave)
            return rows

        node.initial_stage(stage, rows_at(0.0))
        inputs = [rows_at((k + 1) * dt) for k in range(steps)]
        t0 = time.perf_counter()
        for k in range(steps):
            node.step_stage(k, stage, inputs[k])
        return 1e6 * (time.perf_counter() - t0) / steps

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        build = [sys.executable, str(root / "fmus" / "build.py"), "--out", tmp]
        subprocess.run(build, check=True, capture_output=True, timeout=300)
        lin = RunConfig(run_id="bench-fmu", system="linear", structure=LinearStructure())
        lin_fmu = resolve_run(lin.with_changes(specimen=mapping("linear_specimen", out)))
        servo = RunConfig(run_id="bench-fmu", lab=Lab(default=ChannelLab(actuator="servo-hydraulic")))
        fmu_lab = Lab(default=ChannelLab(actuator="fmu", fmu=mapping("servo_hydraulic", out)))
        servo_fmu = resolve_run(servo.with_changes(lab=fmu_lab))
        rows = [
            ("linear specimen (physical)", cost(lin, "physical"), cost(lin_fmu, "physical")),
            ("HS1 servo-hydraulic x3 (actuator)", cost(servo, "actuator"), cost(servo_fmu, "actuator")),
        ]
    lines = [f"FMU step against the built-in one, each node alone, {steps} steps:"]
    lines += [f"  {name:<34} built-in {a:7.1f} us   FMU {b:7.1f} us   ({b / a:.1f}x)" for name, a, b in rows]
    return lines


if __name__ == "__main__":
    main()
