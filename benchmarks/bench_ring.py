"""A bare 3-process zenoh ring with a busy loop of W microseconds per hop, blocking or polling receive:
what the lockstep rate can be at a given per-node cost on this machine (the emulator's nodes spend
~110-155 us per step in compute and publish).

    python benchmarks/bench_ring.py            # W = 0, 30, 80 us; blocking and polling receive

(the same file is each ring process: `bench_ring.py INDEX STEPS ENDPOINTS WORK_US SPIN`)
"""

import os
import subprocess
import sys
import time

import zenoh

from hybridlab.interface.transport import (
    declare_publisher,
    free_tcp_endpoint,
    is_matching,
    low_latency_runtime_env,
    zenoh_config,
)

if len(sys.argv) < 2 or sys.argv[1] == "main":
    for work in (0, 30, 80):
        for spin in ("0", "1"):
            eps = ",".join(free_tcp_endpoint() for _ in range(3))
            env = os.environ | low_latency_runtime_env()
            procs = [
                subprocess.Popen(
                    [sys.executable, __file__, str(i), "5000", eps, str(work), spin],
                    stdout=subprocess.PIPE,
                    text=True,
                    env=env,
                    start_new_session=True,
                )
                for i in (1, 2, 0)
            ]
            out = procs[-1].communicate(timeout=120)[0]
            for p in procs:
                p.wait(20)
            print(f"work={work}us spin={spin}: {float(out):.0f} steps/s")
    sys.exit()
me, n, steps = int(sys.argv[1]), 3, int(sys.argv[2])
eps = sys.argv[3].split(",")
work = float(sys.argv[4]) * 1e-6
spin = sys.argv[5] == "1"
conf = zenoh_config(listen=[eps[me]], connect=[e for i, e in enumerate(eps) if i != me])
with zenoh.open(conf) as s:
    sub = s.declare_subscriber(f"bench/ring/{me}")
    pub = declare_publisher(s, f"bench/ring/{(me + 1) % n}")
    t_end = time.monotonic() + 30
    while not is_matching(pub) and time.monotonic() < t_end:
        time.sleep(0.01)
    time.sleep(0.5)
    payload = bytes(100)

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
    for k in range(steps):
        recv()
        e = time.perf_counter() + work
        while time.perf_counter() < e:
            pass
        if me != 0 or k < steps - 1:
            pub.put(payload)
    if me == 0:
        print(steps / (time.perf_counter() - t0))
