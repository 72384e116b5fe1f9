"""The lockstep rate across hosts: every role in its own network namespace, a link delay between them.

    sudo .venv/bin/python benchmarks/bench_hosts.py [--delays 0,0.1,0.5,2] [--duration 1] [--plot FILE]

Needs root (it makes network namespaces) and `ip` and `tc` (iproute2). Every "host" is a network
namespace of its own: the computational node, the actuator, the physical node, the coordinator, and in
the router topology a `hybridlab router`; each is joined by a veth pair to a bridge in one more namespace
(the "switch"), on a private 10.x.y.0/24 network that exists only inside these namespaces. Nothing outside
them is touched, and every namespace made is removed at the end, on failure or Ctrl-C too.

The one-way delay d of every link (each host's way out) is set with `tc qdisc ... netem delay` where the
kernel has netem; a kernel without it (this 2-core machine's) gets a user-space delay line instead: every
host connects to the others through a relay in the switch namespace that holds each chunk of bytes for d
before passing it on, both ways (a TCP stream, so order is kept). Topologies:

- peer: zenoh's peer mesh, every host connected to every other, a trip is one link (d);
- router: every host a client of a `hybridlab router` on a host of its own, a trip is two links (2 d).

A lockstep step is three one-way trips in series (command, achieved, measured force), so the rate
cannot exceed 1 / (3 trip); the table gives that bound beside the rate, and 1 / (T0 + 3 trip), T0 the
step time measured at zero delay (the nodes' work and the local hops): what a lab can expect.
HS1, no recorder, roles unpinned (each host has its own CPUs in a real lab).
"""

from __future__ import annotations

import argparse
import atexit
import collections
import contextlib
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path

HOSTS = ("computational", "actuator", "physical", "coordinator", "router")
PORT = 7447
RELAY_PORT0 = 17447


@dataclass(frozen=True)
class Net:
    """The namespaces and addresses of one benchmark (prefix unique to this process)."""

    prefix: str
    subnet: str  # "10.X.Y"

    def ns(self, host: str) -> str:
        return f"{self.prefix}-{host[:5]}"

    def addr(self, host: str) -> str:
        return f"{self.subnet}.{HOSTS.index(host) + 1}" if host != "switch" else f"{self.subnet}.254"

    @property
    def switch(self) -> str:
        return f"{self.prefix}-switch"


def sh(*cmd: str) -> None:
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, timeout=30)


def make_net(net: Net, made: list[str]) -> None:
    """The switch namespace with a bridge, and a namespace per host joined to it by a veth pair."""
    sh("ip", "netns", "add", net.switch)
    made.append(net.switch)
    sw = ("ip", "-n", net.switch)
    sh(*sw, "link", "set", "lo", "up")
    sh(*sw, "link", "add", "br0", "type", "bridge")
    sh(*sw, "addr", "add", f"{net.addr('switch')}/24", "dev", "br0")
    sh(*sw, "link", "set", "br0", "up")
    for i, host in enumerate(HOSTS):
        ns = net.ns(host)
        sh("ip", "netns", "add", ns)
        made.append(ns)
        sh("ip", "-n", ns, "link", "set", "lo", "up")
        # the pair is made inside the host's namespace, then one end moved to the switch: no
        # interface ever appears outside these namespaces
        sh("ip", "-n", ns, "link", "add", "eth0", "type", "veth", "peer", "name", f"p{i}")
        sh("ip", "-n", ns, "link", "set", f"p{i}", "netns", net.switch)
        sh("ip", "-n", ns, "addr", "add", f"{net.addr(host)}/24", "dev", "eth0")
        sh("ip", "-n", ns, "link", "set", "eth0", "up")
        sh(*sw, "link", "set", f"p{i}", "master", "br0")
        sh(*sw, "link", "set", f"p{i}", "up")


def remove_net(made: list[str]) -> None:
    for ns in reversed(made):
        subprocess.run(["ip", "netns", "del", ns], stderr=subprocess.DEVNULL, timeout=30)
    made.clear()


def has_netem(net: Net) -> bool:
    """Whether this kernel has the netem qdisc (tried on the switch's bridge, then removed)."""
    sw = ["ip", "netns", "exec", net.switch, "tc", "qdisc"]
    ok = subprocess.run([*sw, "add", "dev", "br0", "root", "netem", "delay", "1ms"], capture_output=True)
    if ok.returncode == 0:
        subprocess.run([*sw, "del", "dev", "br0", "root"], capture_output=True)
    return ok.returncode == 0


def set_netem(net: Net, delay_ms: float) -> None:
    """One-way delay `delay_ms` on every host's way out (its eth0), or none."""
    for host in HOSTS:
        tc = ["ip", "netns", "exec", net.ns(host), "tc", "qdisc"]
        subprocess.run([*tc, "del", "dev", "eth0", "root"], capture_output=True)
        if delay_ms > 0:
            sh(*tc, "add", "dev", "eth0", "root", "netem", "delay", f"{delay_ms}ms", "limit", "100000")


# ---- the user-space delay line (`relay` mode of this file, run inside the switch namespace) ----


def _pipe(src: socket.socket, dst: socket.socket, delay: float) -> None:
    """Copy src to dst, every chunk held `delay` s after it arrived (a reader and a writer thread)."""
    queue: collections.deque[tuple[float, bytes]] = collections.deque()
    ready = threading.Condition()

    def reader() -> None:
        with contextlib.suppress(OSError):
            while data := src.recv(1 << 16):
                with ready:
                    queue.append((time.perf_counter() + delay, data))
                    ready.notify()
        with ready:
            queue.append((0.0, b""))
            ready.notify()

    def writer() -> None:
        with contextlib.suppress(OSError):
            while True:
                with ready:
                    while not queue:
                        ready.wait()
                    due, data = queue.popleft()
                if not data:
                    dst.shutdown(socket.SHUT_WR)
                    return
                lag = due - time.perf_counter()
                if lag > 0:
                    time.sleep(lag)
                dst.sendall(data)

    for f in (reader, writer):
        threading.Thread(target=f, daemon=True).start()


def relay(routes: list[tuple[str, int, str, int]], delay: float) -> None:
    """Forward every (listen host, port) to its (target host, port), each way delayed by `delay` s."""

    def serve(server: socket.socket, target: tuple[str, int]) -> None:
        while True:
            client, _ = server.accept()
            try:
                upstream = socket.create_connection(target, timeout=5)
            except OSError:
                client.close()
                continue
            upstream.settimeout(None)
            for s in (client, upstream):
                s.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            _pipe(client, upstream, delay)
            _pipe(upstream, client, delay)

    for lhost, lport, thost, tport in routes:
        server = socket.create_server((lhost, lport))
        threading.Thread(target=serve, args=(server, (thost, tport)), daemon=True).start()
    print("ready", flush=True)
    signal.sigwait({signal.SIGTERM, signal.SIGINT})


# ---- one measurement ----


class Processes:
    """Children, each in its own process group, ended by that group id."""

    def __init__(self) -> None:
        self.procs: list[subprocess.Popen[str]] = []

    def start(self, ns: str, cmd: list[str], log: Path, env: dict[str, str]) -> subprocess.Popen[str]:
        f = open(log, "w")  # noqa: SIM115 - the child holds it
        p = subprocess.Popen(
            ["ip", "netns", "exec", ns, *cmd],
            stdin=subprocess.DEVNULL,
            stdout=f,
            stderr=subprocess.STDOUT,
            text=True,
            env=env,
            start_new_session=True,
        )
        f.close()
        self.procs.append(p)
        return p

    def end(self) -> None:
        for p in self.procs:
            if p.poll() is None:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(p.pid, signal.SIGTERM)
        deadline = time.monotonic() + 3
        for p in self.procs:
            try:
                p.wait(max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(p.pid, signal.SIGKILL)
                p.wait(5)
        self.procs.clear()


def measure(net: Net, topology: str, delay_ms: float, netem: bool, duration: float, tmp: Path) -> float:
    """Steps/s of one HS1 run (no recorder) over `topology` with `delay_ms` on every link (by netem,
    else by the delay line; netem=True with delay_ms = 0: the links as they are)."""
    from hybridlab.config.run import RunConfig
    from hybridlab.interface.transport import low_latency_runtime_env

    run_id = f"hosts-{topology}-{str(delay_ms).replace('.', 'p')}-{'n' if netem else 'r'}-{os.getpid()}"
    config = RunConfig(run_id=run_id, system="HS1", duration=duration, step_deadline=5.0)
    work = tmp / run_id
    work.mkdir()
    config_path = work / "config.json"
    config.save(config_path)
    roles = ("computational", "actuator", "physical")
    env = os.environ | low_latency_runtime_env() | {"HYBRIDLAB_NODE_CPUS": "off"}
    listeners = (*roles, "coordinator") if topology == "peer" else ("router",)
    procs = Processes()
    try:
        if netem:
            set_netem(net, delay_ms)

            def reach(host: str) -> str:
                return f"tcp/{net.addr(host)}:{PORT}"
        else:
            routes = [
                (net.addr("switch"), RELAY_PORT0 + HOSTS.index(h), net.addr(h), PORT) for h in listeners
            ]
            relay_proc = procs.start(
                net.switch,
                [sys.executable, __file__, "relay", json.dumps(routes), str(delay_ms * 1e-3)],
                work / "relay.log",
                env,
            )
            _wait_line(relay_proc, work / "relay.log", "ready", 10)

            def reach(host: str) -> str:
                return f"tcp/{net.addr('switch')}:{RELAY_PORT0 + HOSTS.index(host)}"

        cli = [sys.executable, "-m", "hybridlab.cli"]
        if topology == "router":
            procs.start(
                net.ns("router"),
                [*cli, "router", "--listen", f"tcp/{net.addr('router')}:{PORT}"],
                work / "router.log",
                env,
            )
            time.sleep(1.0)
        for host in (*roles, "coordinator"):
            if topology == "peer":
                others = [reach(o) for o in (*roles, "coordinator") if o != host]
                where = ["--mode", "peer", "--listen", f"tcp/{net.addr(host)}:{PORT}"]
                where += [x for o in others for x in ("--connect", o)]
            else:
                where = ["--mode", "client", "--connect", reach("router")]
            procs.start(
                net.ns(host),
                [*cli, "node", host, "--config", str(config_path), *where],
                work / f"{host}.log",
                env,
            )
        coordinator = procs.procs[-1]
        coordinator.wait(timeout=120 + 40 * duration * (1 + delay_ms))
        # Each node's own wall time of its lockstep (its log's last line "done: N steps in X s"): the
        # coordinator's verdict at the very end of a run through the router can come too late (the
        # token of a node that finished may reach it before that node's Done).
        walls = []
        for host in roles:
            last = _last_line(work / f"{host}.log")
            if f"done: {config.steps} steps in " in last:
                walls.append(float(last.split(" steps in ")[1].split()[0]))
        if len(walls) == len(roles):
            return config.steps / max(walls)
        said = "; ".join(f"{h}: {_last_line(work / f'{h}.log')}" for h in (*roles, "coordinator"))
        raise RuntimeError(f"{topology} d = {delay_ms} ms: no result ({said})")
    finally:
        procs.end()


def _last_line(path: Path) -> str:
    if not path.exists():
        return ""
    lines = [ln for ln in path.read_text(errors="replace").splitlines() if ln.strip()]
    return lines[-1] if lines else ""


def _wait_line(p: subprocess.Popen[str], log: Path, word: str, timeout: float) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if word in log.read_text():
            return
        if p.poll() is not None:
            break
        time.sleep(0.05)
    raise RuntimeError(f"{log.name}: {log.read_text()[-400:]}")


def bound(topology: str, delay_ms: float) -> float:
    """The hop count's bound [steps/s]: three one-way trips in series, a trip one link (peer) or two
    (through the router); inf at zero delay."""
    trip = delay_ms * 1e-3 * (1 if topology == "peer" else 2)
    return 1.0 / (3 * trip) if trip > 0 else float("inf")


def model(topology: str, delay_ms: float, base: float) -> float:
    """The rate [steps/s] if a step takes `base` s (its time at zero delay: the nodes' work and the
    local hops) plus the three trips."""
    trip = delay_ms * 1e-3 * (1 if topology == "peer" else 2)
    return 1.0 / (base + 3 * trip) if base + trip > 0 else float("inf")


def plot(rows: list[tuple[str, float, float]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    for topology, color in (("peer", "tab:blue"), ("router", "tab:orange")):
        pts = [(d, r) for t, d, r in rows if t == topology]
        if not pts:
            continue
        d, r = zip(*pts, strict=True)
        ax.plot([max(x, 0.02) for x in d], r, "o-", color=color, label=f"{topology}: measured")
        dd = [x for x in d if x > 0]
        if dd:
            ax.plot(
                dd, [bound(topology, x) for x in dd], "--", color=color, label=f"{topology}: 1 / (3 trips)"
            )
        base = [1 / r for x, r in pts if x == 0]
        if base and dd:
            m = [model(topology, x, base[0]) for x in dd]
            ax.plot(dd, m, ":", color=color, label=f"{topology}: 1 / (T0 + 3 trips)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("one-way link delay [ms] (0 plotted at 0.02)")
    ax.set_ylabel("lockstep rate [steps/s]")
    ax.set_title("HS1 across network namespaces (2-core machine, shared)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    fig.savefig(path.with_suffix(".svg"))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--delays", default="0,0.1,0.5,2", help="one-way link delays [ms] (0,0.1,0.5,2)")
    ap.add_argument("--topologies", default="peer,router")
    ap.add_argument("--duration", type=float, default=1.0, help="simulated time of each run [s] (1)")
    ap.add_argument("--plot", type=Path, help="write the plot here (PNG, and SVG beside it)")
    args = ap.parse_args()
    if os.geteuid() != 0:
        print("bench_hosts: needs root (network namespaces)", file=sys.stderr)
        return 2
    for tool in ("ip", "tc"):
        if shutil.which(tool) is None:
            print(f"bench_hosts: `{tool}` missing (apt-get install -y iproute2)", file=sys.stderr)
            return 2
    delays = [float(d) for d in args.delays.split(",")]
    pid = os.getpid()
    net = Net(prefix=f"hlab{pid}", subnet=f"10.{200 + pid % 50}.{pid // 50 % 250}")
    made: list[str] = []
    atexit.register(remove_net, made)
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(3))  # (atexit then removes the namespaces)
    rows: list[tuple[str, float, float]] = []
    try:
        make_net(net, made)
        netem = has_netem(net)
        how = "tc netem" if netem else "a user-space delay line (this kernel has no netem)"
        print(f"HS1, {args.duration:g} s of dt = 1e-3 per run; link delay by {how}", flush=True)
        print(
            f"{'topology':<8} {'delay [ms]':>10} {'steps/s':>9} {'3 trips':>9} {'T0+3 trips':>11}", flush=True
        )
        with tempfile.TemporaryDirectory() as tmp:
            for topology in args.topologies.split(","):
                points = [(d, netem) for d in delays]
                if not netem:  # the links without the delay line: what the relay itself costs
                    points.insert(0, (-1.0, True))
                base = 0.0  # the step time at zero delay [s]
                for d, by_netem in points:
                    name = "direct" if d < 0 else f"{d:g}"
                    try:
                        rate = measure(net, topology, max(d, 0.0), by_netem, args.duration, Path(tmp))
                    except (RuntimeError, subprocess.TimeoutExpired) as e:
                        print(f"{topology:<8} {name:>10} failed: {e}", flush=True)
                        continue
                    if d < 0:
                        print(f"{topology:<8} {name:>10} {rate:>9,.0f}", flush=True)
                        continue
                    if d == 0:
                        base = 1 / rate
                    rows.append((topology, d, rate))
                    b, m = bound(topology, d), model(topology, d, base)
                    print(f"{topology:<8} {name:>10} {rate:>9,.0f} {b:>9,.0f} {m:>11,.0f}", flush=True)
    except (subprocess.CalledProcessError, RuntimeError, subprocess.TimeoutExpired) as e:
        detail = getattr(e, "stderr", None)
        print(f"bench_hosts: {e}" + (f": {detail.strip()}" if detail else ""), file=sys.stderr)
        return 3
    finally:
        remove_net(made)
    if args.plot and rows:
        plot(rows, args.plot)
        print(f"plot: {args.plot}")
    return 0


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "relay":
        relay([tuple(r) for r in json.loads(sys.argv[2])], float(sys.argv[3]))
    else:
        sys.exit(main())
