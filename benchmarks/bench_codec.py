"""Codec speed per message kind, and (with --transport) zenoh round trips with and without express.

    .venv/bin/python benchmarks/bench_codec.py               # µs per encode / decode of every kind
    .venv/bin/python benchmarks/bench_codec.py --transport   # plus ping-pong medians between 2 processes

The transport part runs each (runtime, express) case in a fresh pair of processes (ZENOH_RUNTIME is read
when zenoh starts): this process listens and pings, a child connects and echoes every sample back.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
import timeit
from collections.abc import Callable
from functools import partial

import numpy as np

from hybridlab.interface import codec, transport
from hybridlab.interface import messages as m

RUN = "bench-1"


def samples() -> dict[str, m.Message]:
    """One typical message of every kind (signals with one interface, as in HS1/HS2)."""
    rng = np.random.default_rng(1)
    return {
        "command": m.Command(RUN, 12_345, 123.45, ("base",), rng.normal(size=(1, 6))),
        "achieved": m.Achieved(RUN, 12_345, 123.45, ("base",), rng.normal(size=(1, 9))),
        "measured_force": m.MeasuredForce(RUN, 12_345, 123.45, ("base",), rng.normal(size=(1, 3))),
        "state": m.NodeState(RUN, 12_345, 123.45, "computational", rng.normal(size=24)),
        "hello": m.Hello(
            RUN, "physical", m.PROTOCOL_VERSION, "9f2c" * 8, 4242, "1db173cc1c7b51e6", ("a1b2",), ("u1", "u2")
        ),
        "start": m.Start(RUN, "9f2c" * 8, ("computational", "actuator", "physical")),
        "abort": m.Abort(RUN, 77, 0.77, "coordinator", "physical", "liveliness token lost"),
        "done": m.Done(RUN, 20_000, 200.0, "physical", 12.5, 3),
    }


def per_call_us(fn: Callable[[], object], number: int) -> float:
    """Best of 5 repeats of `number` calls, in µs per call."""
    return min(timeit.repeat(fn, number=number, repeat=5)) / number * 1e6


def bench_codec(number: int) -> None:
    print(f"{'kind':<15} {'bytes':>5} {'encode µs':>10} {'decode µs':>10} {'both µs':>8}")
    for kind, msg in samples().items():
        payload = codec.encode(msg)
        assert codec.decode(kind, payload) == msg
        enc = per_call_us(partial(codec.encode, msg), number)
        dec = per_call_us(partial(codec.decode, kind, payload), number)
        print(f"{kind:<15} {len(payload):>5} {enc:>10.2f} {dec:>10.2f} {enc + dec:>8.2f}")
    two = m.Achieved(RUN, 1, 0.01, ("base", "boom"), np.ones((2, 9)))
    payload = codec.encode(two)
    enc = per_call_us(lambda: codec.encode(two), number)
    dec = per_call_us(lambda: codec.decode("achieved", payload), number)
    print(f"{'achieved x2':<15} {len(payload):>5} {enc:>10.2f} {dec:>10.2f} {enc + dec:>8.2f}")


def echo(endpoint: str, express: bool) -> None:
    """Child: connect, echo every ping back as a pong until the payload b"stop"."""
    import zenoh

    with zenoh.open(transport.zenoh_config(connect=[endpoint])) as session:
        pub = transport.declare_publisher(session, "hybridlab/bench/pong", express=express)
        sub = session.declare_subscriber("hybridlab/bench/ping")
        while True:
            payload = sub.recv().payload.to_bytes()
            if payload == b"stop":
                return
            pub.put(payload)


def ping(express: bool, rounds: int) -> float:
    """Median round trip [µs] of an encoded Command to an echo child process and back.

    Runs in a child of bench_transport, so both ends use the ZENOH_RUNTIME it was given.
    """
    import zenoh

    endpoint = transport.free_tcp_endpoint()
    with zenoh.open(transport.zenoh_config(listen=[endpoint])) as session:
        sub = session.declare_subscriber("hybridlab/bench/pong")
        pub = transport.declare_publisher(session, "hybridlab/bench/ping", express=express)
        cmd = [sys.executable, __file__, "--echo", endpoint, "--express", str(int(express))]
        child = subprocess.Popen(cmd)
        try:
            if not transport.wait_matching(pub, 10.0):
                raise RuntimeError("echo process never subscribed")
            time.sleep(0.2)  # let the child's publisher meet our subscriber too
            payload = codec.encode(samples()["command"])
            times = []
            for i in range(rounds + 200):
                t0 = time.perf_counter()
                pub.put(payload)
                sub.recv()
                if i >= 200:  # warm-up
                    times.append(time.perf_counter() - t0)
            pub.put(b"stop")
            child.wait(timeout=10)
        finally:
            if child.poll() is None:
                child.kill()
                child.wait()
    return statistics.median(times) * 1e6


def bench_transport(rounds: int) -> None:
    print(f"\nping-pong, 2 processes, tcp/127.0.0.1, {rounds} rounds (median µs)")
    for low_latency in (False, True):
        env = {k: v for k, v in os.environ.items() if k != "ZENOH_RUNTIME"}
        if low_latency:
            env |= transport.low_latency_runtime_env()
        for express in (False, True):
            cmd = [sys.executable, __file__, "--ping", str(rounds), "--express", str(int(express))]
            rtt = float(subprocess.run(cmd, env=env, check=True, capture_output=True, text=True).stdout)
            runtime = "low-latency" if low_latency else "default"
            print(f"runtime {runtime:<12} express={express!s:<5} {rtt:8.1f} µs")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--number", type=int, default=20_000, help="calls per timing repeat")
    parser.add_argument("--transport", action="store_true", help="also measure zenoh round trips")
    parser.add_argument("--rounds", type=int, default=3_000, help="round trips per transport case")
    parser.add_argument("--echo", help=argparse.SUPPRESS)
    parser.add_argument("--ping", type=int, help=argparse.SUPPRESS)
    parser.add_argument("--express", type=int, default=1, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.echo:
        echo(args.echo, bool(args.express))
        return
    if args.ping:
        print(ping(bool(args.express), args.ping))
        return
    bench_codec(args.number)
    if args.transport:
        bench_transport(args.rounds)


if __name__ == "__main__":
    main()
