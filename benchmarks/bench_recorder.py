"""The MCAP recorder: messages per second it sustains without loss, and MCAP bytes per lockstep step.

    .venv/bin/python benchmarks/bench_recorder.py                 # both parts
    .venv/bin/python benchmarks/bench_recorder.py --messages 500000 --duration 20

Throughput: a `hybridlab record` process (peer mode, its own port) and this process publishing N
pre-encoded Command messages on one key as fast as zenoh's BLOCK congestion control lets it (the
recorder's FIFO fills, blocks, and throttles the publisher), between a Start and a Done so the recorder
ends by itself. Reported: the publisher's put rate, the end-to-end rate (first put to the finished
file), and the check that the file holds all N with steps 0..N-1 (no loss).

Bytes per step: a real HS1 run (lab roles as processes, clients of a `hybridlab router` process) with
the recorder attached as another client (a thread of this process); the file size over the steps. The same run
without the recorder gives the lockstep rate's cost of recording (noisy on 2 cores: compare a few).
"""

from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
import zenoh

from hybridlab.config.run import RunConfig
from hybridlab.interface import codec, keys
from hybridlab.interface import messages as m
from hybridlab.interface.transport import declare_publisher, free_tcp_endpoint, wait_matching, zenoh_config
from hybridlab.nodes.runtime.launcher import launch
from hybridlab.recorder.reader import read_run
from hybridlab.recorder.recorder import record


def bench_throughput(n: int, tmp: Path) -> None:
    run, endpoint, path = f"bench-rec-{os.getpid()}", free_tcp_endpoint(), tmp / "throughput.mcap"
    rng = np.random.default_rng(1)
    payloads = [
        codec.encode(m.Command(run, k, k * 1e-3, ("base",), rng.normal(size=(1, 6)))) for k in range(n)
    ]
    # --all-keys: the messages come as sent on their own key, not in the nodes' batches
    cmd = [sys.executable, "-m", "hybridlab.cli", "record", "--run-id", run, "--out", str(path), "--all-keys"]
    cmd += ["--listen", endpoint, "--timeout", "30"]
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True
    )
    try:
        with zenoh.open(zenoh_config(mode="peer", connect=[endpoint])) as session:
            pub = declare_publisher(session, keys.signal(run, "computational", "actuator", "command"))
            start = declare_publisher(session, keys.control(run, "start"))
            done = declare_publisher(session, keys.control(run, "done", "computational"))
            if not wait_matching(pub, 30):
                raise SystemExit("the recorder never subscribed")
            time.sleep(0.1)
            start.put(codec.encode(m.Start(run, "0" * 16, ("computational",))))
            t0 = time.perf_counter()
            for p in payloads:
                pub.put(p)
            t_put = time.perf_counter() - t0
            done.put(codec.encode(m.Done(run, n, n * 1e-3, "computational", t_put, 0)))
            out, err = proc.communicate(timeout=120)
            t_all = time.perf_counter() - t0
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(5)
    rec = read_run(path)
    steps = [x.step for x in rec.on(keys.signal(run, "computational", "actuator", "command"))]
    lossless = steps == list(range(n))
    print(f"throughput: {n} Command messages ({len(payloads[0])} bytes each) into one recorder process")
    print(f"  publisher puts       {n / t_put:>10,.0f} msg/s (BLOCK-throttled)")
    print(f"  end to end           {n / t_all:>10,.0f} msg/s (first put to finished file, {t_all:.2f} s)")
    print(f"  recorded             {len(steps)} of {n}, steps 0..{n - 1} without gap: {lossless}")
    print(f"  file                 {path.stat().st_size / n:.1f} bytes/message, {rec.chunks} chunks")
    print(f"  recorder says        {out.strip()}")
    if err.strip():
        print(f"  recorder stderr      {err.strip().splitlines()[-1]}")


def _router(endpoint: str) -> subprocess.Popen[str]:
    """A `hybridlab router` process (a router session inside this process made runs flaky)."""
    proc = subprocess.Popen(
        [sys.executable, "-m", "hybridlab.cli", "router", "--listen", endpoint],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
        start_new_session=True,
    )
    if proc.stdout is None or not proc.stdout.readline().startswith("router"):
        raise SystemExit("the router did not start")
    return proc


def _run(duration: float, tmp: Path, with_recorder: bool, tag: str) -> tuple[float, Path | None, int]:
    config = RunConfig(run_id=f"bench-{tag}-{os.getpid()}", system="HS1", duration=duration)
    endpoint = free_tcp_endpoint()
    path = tmp / f"{tag}.mcap"
    router = _router(endpoint)
    try:
        thread, result = None, {}
        if with_recorder:
            ready = threading.Event()

            def target() -> None:
                result["stats"] = record(
                    zenoh_config(mode="client", connect=[endpoint]),
                    config.run_id,
                    path,
                    config_json=config.to_json(),
                    ready=ready,
                    startup_timeout=60,
                )

            thread = threading.Thread(target=target, daemon=True)
            thread.start()
            ready.wait(10)
        res = launch(config, tmp / tag, connect=[endpoint])  # the recorder is the thread above
        if thread is not None:
            thread.join(60)
    finally:
        os.killpg(router.pid, signal.SIGTERM)
        router.wait(10)
    rate = config.steps / res.trajectory.wall_time
    return rate, (path if with_recorder else None), config.steps


def bench_bytes_per_step(duration: float, tmp: Path) -> None:
    bare, _, steps = _run(duration, tmp, False, "bare")
    rated, path, _ = _run(duration, tmp, True, "recorded")
    assert path is not None
    rec = read_run(path)
    size = path.stat().st_size
    payload = sum(len(x.data) for x in rec.order)
    lockstep = [x for x in rec.order if "/sig/" in x.topic or "/state/" in x.topic]
    control = rec.count - len(lockstep)
    print(f"HS1 lockstep run of {steps} steps (dt = 1e-3), roles as router clients, recorder a client too")
    print(
        f"  MCAP file            {size / 1024:.0f} KiB = {size / steps:.0f} bytes/step (zstd, 32 KiB chunks)"
    )
    print(
        f"  messages             {rec.count} ({len(lockstep) / steps:.2f} signal+state/step, "
        f"{control} control)"
    )
    print(f"  payload bytes        {payload / steps:.0f} bytes/step uncompressed")
    print(f"  lockstep rate        {bare:,.0f} steps/s without recorder, {rated:,.0f} with (one run each)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--messages", type=int, default=200_000, help="messages for the throughput part")
    ap.add_argument("--duration", type=float, default=5.0, help="HS1 run length for bytes/step, s (5)")
    ap.add_argument("--only", choices=("throughput", "bytes"), help="run one part")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        if args.only in (None, "throughput"):
            bench_throughput(args.messages, Path(d))
        if args.only in (None, "bytes"):
            bench_bytes_per_step(args.duration, Path(d))


if __name__ == "__main__":
    main()
