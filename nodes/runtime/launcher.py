"""`hybridlab run`: every lab role as its own OS process on loopback, the coordinator in this one.

The embedded default: zenoh in peer mode, multicast and gossip scouting off, every process listening
on its own free loopback port (or, with HYBRIDLAB_MESH=unix, its own Unix socket) and connecting to
all the others (a full mesh, no router). With
`connect`, every process is instead a client of the zenoh router(s) given. Children run in their own
process groups and are ended by their group id, never by name; nothing is left running.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import subprocess
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

from hybridlab.analysis.trajectory import Trajectory
from hybridlab.config.plan import plan_of
from hybridlab.config.run import RunConfig
from hybridlab.errors import AbortError, ConfigError
from hybridlab.interface.transport import (
    free_tcp_endpoint,
    low_latency_runtime_env,
    unix_endpoint,
    zenoh_config,
)
from hybridlab.nodes.runtime import role as role_process
from hybridlab.nodes.runtime import warmup
from hybridlab.nodes.runtime.coordinator import Batches, Progress, Samples, Status, run_coordinator
from hybridlab.nodes.runtime.shell import NODE_CPUS_ENV

EXIT_GRACE = 3.0  # s a child may take to exit after the run aborted
#: s a child may take to exit after a completed run: the recorder writes its summary section then, and
#: a busy machine must not turn a finished run into a killed one
DONE_GRACE = 60.0
#: The embedded peer mesh runs over loopback TCP. HYBRIDLAB_MESH=unix: over Unix sockets in a private
#: temporary directory removed after the run, 0-15 % faster on one quiet machine and up to ~35 % when
#: other programs load the cores (interface.transport).
MESH_ENV = "HYBRIDLAB_MESH"


class RecorderCommand(Protocol):
    """The argv of the process that records run `run_id` to `path` (`hybridlab.recorder.process.command`:
    the recorder sits above this layer, so the caller hands it in)."""

    def __call__(
        self, run_id: str, path: Path, config_path: Path, *, listen: list[str], connect: list[str], mode: str
    ) -> list[str]: ...


@dataclass(frozen=True)
class LaunchResult:
    trajectory: Trajectory
    run_dir: Path
    exit_codes: dict[str, int]


def launch(
    config: RunConfig,
    out: Path,
    *,
    connect: list[str] | None = None,
    progress: Progress | None = None,
    recorder: RecorderCommand | None = None,
    on_samples: Samples | None = None,
    on_batch: Batches | None = None,
    status: Status | None = None,
) -> LaunchResult:
    """Start every role of `config` as a process (and, given its `recorder` command, the MCAP recorder
    writing run_dir/run.mcap),
    coordinate the run, and end every process. The run's equations are compiled here first if numba's
    cache does not hold them yet (`hybridlab.nodes.runtime.warmup`), so the roles only load them; `status`
    hears what the launch waits for (compiling, roles starting)."""
    if not warmup.is_compiled(config):
        if status is not None:
            status(f"compiling the {config.system} equations into numba's cache (first run only)")
        took = warmup.compile_run(config)
        if status is not None:
            status(f"compiled in {took:.1f} s")
    run_dir = out / config.run_id
    config_path = run_dir / "config.json"
    config.save(config_path)
    roles = plan_of(config.system).roles
    procs = (*roles, "recorder") if recorder is not None else roles
    sockets: str | None = None
    endpoints: dict[str, tuple[list[str], list[str]]]  # process -> (listen, connect)
    if connect:
        mode = "client"
        endpoints = {r: ([], list(connect)) for r in procs}
        coord_conf = zenoh_config(mode="client", connect=connect)
    else:
        mode = "peer"
        mesh = os.environ.get(MESH_ENV, "tcp")
        if mesh not in ("tcp", "unix"):
            raise ConfigError(f"{MESH_ENV}={mesh!r} (expected tcp or unix)")
        if mesh == "tcp":
            listen = {r: free_tcp_endpoint() for r in (*procs, "coordinator")}
        else:
            sockets = tempfile.mkdtemp(prefix="hybridlab-")
            listen = {r: unix_endpoint(sockets, r) for r in (*procs, "coordinator")}
        endpoints = {r: ([listen[r]], [listen[o] for o in listen if o != r]) for r in procs}
        coord_conf = zenoh_config(
            mode="peer", listen=[listen["coordinator"]], connect=[listen[o] for o in procs]
        )
    env = os.environ | low_latency_runtime_env()
    # The lab roles step one at a time (lockstep): sharing one CPU, each hop hands the step to a process
    # whose code is still in that CPU's caches, with no cross-CPU wake-up (HS1 with the recorder on the
    # 2-core machine: ~30% more steps/s than unpinned). HYBRIDLAB_NODE_CPUS in the environment chooses
    # the CPUs ("1", "0,1") or turns it off ("" or "off"); the recorder and the coordinator float.
    node_env = env | {NODE_CPUS_ENV: env.get(NODE_CPUS_ENV, default_node_cpus())}
    children: dict[str, subprocess.Popen[bytes]] = {}
    logs = {}
    try:
        for r in procs:  # the recorder last: it connects to endpoints that are already listening
            lst, con = endpoints[r]
            logs[r] = open(run_dir / f"{r}.log", "wb")  # noqa: SIM115 - closed in finally
            if r == "recorder":
                assert recorder is not None
                command = recorder(
                    config.run_id, run_dir / "run.mcap", config_path, listen=lst, connect=con, mode=mode
                )
            else:
                command = role_process.command(r, config_path, listen=lst, connect=con, mode=mode)
            children[r] = subprocess.Popen(
                command,
                stdin=subprocess.DEVNULL,
                stdout=logs[r],
                stderr=subprocess.STDOUT,
                env=env if r == "recorder" else node_env,
                start_new_session=True,
            )

        (run_dir / "pids.json").write_text(json.dumps({r: p.pid for r, p in children.items()}) + "\n")

        def external() -> AbortError | None:
            for r, p in children.items():
                code = p.poll()
                if code is not None and code != 0:
                    return AbortError(
                        r, 0, f"process {_status(code)}: {_last_line(run_dir / f'{r}.log')}".rstrip(": ")
                    )
            return None

        def on_abort(e: AbortError) -> None:
            stuck = children.get(e.node)
            if stuck is not None and stuck.poll() is None and "stalled" in e.reason:
                # A frozen process cannot exit by itself, and closing sessions linked to it waits on
                # it: end it now, before anyone closes.
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(stuck.pid, signal.SIGKILL)

        trajectory = run_coordinator(
            coord_conf,
            config,
            peer_mode=not connect,
            progress=progress,
            external=external,
            on_abort=on_abort,
            listeners=("recorder",) if recorder is not None else (),
            on_samples=on_samples,
            on_batch=on_batch,
            status=status,
        )
        codes = _reap(children, DONE_GRACE)
        failed = {r: c for r, c in codes.items() if c != 0}
        if failed:
            r, c = next(iter(failed.items()))
            raise AbortError(
                r, config.steps, f"process {_status(c)}: {_last_line(run_dir / f'{r}.log')}".rstrip(": ")
            )
        return LaunchResult(trajectory, run_dir, codes)
    finally:
        _reap(children)
        for f in logs.values():
            f.close()
        if sockets is not None:
            shutil.rmtree(sockets, ignore_errors=True)


def default_node_cpus(sample: float = 0.05) -> str:
    """The CPU the launcher gives the lab roles by default: of those this process may run on, the one
    least busy over `sample` seconds (so that runs started one after another spread), the last on a tie
    or where /proc/stat cannot be read."""
    allowed = sorted(os.sched_getaffinity(0))
    try:
        before = _busy_ticks()
        time.sleep(sample)
        after = _busy_ticks()
    except (OSError, ValueError):
        return str(allowed[-1])
    busy = {c: after.get(c, 0) - before.get(c, 0) for c in allowed}
    return str(min(reversed(allowed), key=lambda c: busy[c]))


def _busy_ticks() -> dict[int, int]:
    """CPU -> clock ticks spent busy so far (all of /proc/stat's times but idle and iowait)."""
    ticks = {}
    with open("/proc/stat") as f:
        for line in f:
            name, *fields = line.split()
            if name.startswith("cpu") and name != "cpu":
                t = [int(x) for x in fields]
                ticks[int(name[3:])] = sum(t) - t[3] - (t[4] if len(t) > 4 else 0)
    return ticks


def _reap(children: dict[str, subprocess.Popen[bytes]], grace: float = EXIT_GRACE) -> dict[str, int]:
    """Wait up to `grace` seconds for every child, then SIGKILL the process groups still there."""
    deadline = time.monotonic() + grace
    codes: dict[str, int] = {}
    for r, p in children.items():
        try:
            codes[r] = p.wait(max(0.0, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(p.pid, signal.SIGKILL)
            codes[r] = p.wait(5.0)
    return codes


def _status(code: int) -> str:
    if code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exited with status {code}"


def _last_line(path: Path) -> str:
    try:
        lines = [ln for ln in path.read_text(errors="replace").splitlines() if ln.strip()]
    except OSError:
        return ""
    return lines[-1] if lines else ""
