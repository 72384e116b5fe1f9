"""A bare 3-process zenoh ring with a busy loop of W microseconds per hop: what the lockstep rate can be
at a given per-node cost on this machine (the emulator's nodes spend ~100-130 us per step in decode,
compute, encode and publish). Three ways to receive: a blocking recv(), polling try_recv() (yielding
the CPU), or the work done in the subscriber's callback in zenoh's own thread with all three processes
on one CPU (what the emulator's shell and launcher do).

    python benchmarks/bench_ring.py            # W = 0, 30, 80 us; each way to receive; TCP and Unix sockets

(the same file is each ring process: `bench_ring.py INDEX STEPS ENDPOINTS WORK_US MODE`)
"""

import os
import subprocess
import sys
import tempfile
import threading
import time
from typing import Any

import zenoh

from hybridlab.interface.transport import (
    declare_publisher,
    free_tcp_endpoint,
    is_matching,
    low_latency_runtime_env,
    unix_endpoint,
    zenoh_config,
)
from hybridlab.nodes.runtime.shell import NODE_SLICE_ENV, request_slice

MODES = ("block", "spin", "callback")


def ring_rate(
    steps: int,
    work_us: float = 0.0,
    spin: bool = False,
    mode: str = "",
    link: str = "tcp",
    slice_us: str = "off",
) -> float:
    """Steps/s of a 3-process ring, one 100-byte message per hop, `work_us` of busy work per hop;
    `mode` one of MODES (default: "spin" if `spin` else "block"); "callback" pins the ring to one CPU;
    `link` "tcp" (loopback) or "unix" (Unix sockets); `slice_us` the scheduler slice every ring process
    asks for, as the emulator's nodes do (`hybridlab.nodes.runtime.shell.NODE_SLICE_ENV`;
    "off": the kernel's)."""
    mode = mode or ("spin" if spin else "block")
    with tempfile.TemporaryDirectory(prefix="ring-") as sockets:
        if link == "unix":
            eps = ",".join(unix_endpoint(sockets, str(i)) for i in range(3))
        else:
            eps = ",".join(free_tcp_endpoint() for _ in range(3))
        return _ring(steps, work_us, mode, eps, slice_us)


def _ring(steps: int, work_us: float, mode: str, eps: str, slice_us: str) -> float:
    env = os.environ | low_latency_runtime_env() | {NODE_SLICE_ENV: slice_us}
    procs = [
        subprocess.Popen(
            [sys.executable, __file__, str(i), str(steps), eps, str(work_us), mode],
            stdout=subprocess.PIPE,
            text=True,
            env=env,
            start_new_session=True,
        )
        for i in (1, 2, 0)
    ]
    try:
        out = procs[-1].communicate(timeout=120)[0]
    finally:
        for p in procs:
            try:
                p.wait(20)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, 9)
    return float(out)


def member(me: int, steps: int, eps: list[str], work: float, mode: str) -> None:
    """One process of the ring; process 0 starts it and prints the rate."""
    n = 3
    spin = mode == "spin"
    if mode == "callback":
        os.sched_setaffinity(0, {max(os.sched_getaffinity(0))})
    request_slice(os.environ.get(NODE_SLICE_ENV, "off"))
    conf = zenoh_config(listen=[eps[me]], connect=[e for i, e in enumerate(eps) if i != me])
    with zenoh.open(conf) as s:
        pub = declare_publisher(s, f"bench/ring/{(me + 1) % n}")
        payload = bytes(100)
        done = threading.Event()
        count = [0]

        def hop(_sample: zenoh.Sample) -> None:
            count[0] += 1
            e = time.perf_counter() + work
            while time.perf_counter() < e:
                pass
            if me != 0 or count[0] < steps:
                pub.put(payload)
            if count[0] == steps:
                done.set()

        sub: Any
        if mode == "callback":
            sub = s.declare_subscriber(f"bench/ring/{me}", zenoh.handlers.Callback(hop, indirect=False))
        else:
            sub = s.declare_subscriber(f"bench/ring/{me}")
        t_end = time.monotonic() + 30
        while not is_matching(pub) and time.monotonic() < t_end:
            time.sleep(0.01)
        time.sleep(0.5)

        def recv():
            if spin:
                end = time.perf_counter() + 0.01
                while time.perf_counter() < end:
                    x = sub.try_recv()
                    if x is not None:
                        return x
                    os.sched_yield()
            return sub.recv()

        t0 = time.perf_counter()
        if me == 0:
            pub.put(payload)
        if mode == "callback":
            done.wait(120)
        for k in range(steps if mode != "callback" else 0):
            recv()
            e = time.perf_counter() + work
            while time.perf_counter() < e:
                pass
            if me != 0 or k < steps - 1:
                pub.put(payload)
        if me == 0:
            print(steps / (time.perf_counter() - t0))


if __name__ == "__main__":
    if len(sys.argv) < 2 or sys.argv[1] == "main":
        for work_us in (0, 30, 80):
            for mode in MODES:
                for link in ("tcp", "unix"):
                    rate = ring_rate(5000, work_us, mode=mode, link=link)
                    print(f"work={work_us}us {mode} {link}: {rate:.0f} steps/s", flush=True)
    else:
        member(
            int(sys.argv[1]),
            int(sys.argv[2]),
            sys.argv[3].split(","),
            float(sys.argv[4]) * 1e-6,
            sys.argv[5],
        )
