"""Time to build the Rerun view (.rrd) of a t = 20, dt = 1e-3 HS1 run (target: under 5 s).

    .venv/bin/python benchmarks/bench_rerun.py                       # records the run once, then times
    .venv/bin/python benchmarks/bench_rerun.py --mcap runs/<id>/run.mcap --repeat 5

The recording is made once by a real distributed run (`hybridlab.nodes.runtime.launcher.launch`, the recorder
attached), unless --mcap names an existing one. Then, `--repeat` times, `save_rrd` builds the .rrd in
this process (median and best reported), one pass split into its phases: reading and decoding the MCAP
(`read_run`), the view's computations (`load_view`: trajectory, observables, RS reference solve, norms,
3D geometry, signals), and logging plus writing the file (`log_view` via `send_columns`). Last, the
command as a user runs it (`hybridlab view FILE --save OUT.rrd`, a fresh process, imports included).

    .venv/bin/python benchmarks/bench_rerun.py --live [--repeat 3] [--duration 20]

The live view's cost (target: under 10 % off the lockstep rate): distributed HS1 runs with the
recorder, alternately without and with the live view streaming into an .rrd file (`run --rerun
FILE.rrd`: the same LiveView as a viewer gets, its gRPC sink swapped for a file), in one sitting; the
lockstep rate is steps over the nodes' wall time (`Trajectory.wall_time`), the median of each kind.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from hybridlab.config.run import RunConfig
from hybridlab.nodes.runtime.launcher import launch
from hybridlab.recorder.process import command as recorder_command
from hybridlab.recorder.reader import read_run
from hybridlab.view.rerun_view import DEFAULT_SCALE, load_view, save_rrd

TARGET = 5.0  # s


def record_run(tmp: Path, duration: float, dt: float) -> Path:
    config = RunConfig(run_id="bench-rerun", system="HS1", duration=duration, dt=dt)
    t0 = time.perf_counter()
    res = launch(config, tmp, recorder=recorder_command)
    took = time.perf_counter() - t0
    print(f"recorded HS1 to t = {duration:g}, dt = {dt:g} ({config.steps} steps) in {took:.1f} s")
    return res.run_dir / "run.mcap"


def live_cost(tmp: Path, duration: float, dt: float, repeat: int) -> int:
    """Lockstep rate with and without the live view, alternating, in one sitting."""
    from hybridlab.view.rerun_live import LiveView

    rates: dict[str, list[float]] = {"without": [], "with": []}
    for i in range(repeat):
        for kind in ("without", "with"):
            config = RunConfig(run_id=f"bench-live-{kind}-{i}", system="HS1", duration=duration, dt=dt)
            live = LiveView(config, str(tmp / f"{config.run_id}.rrd")) if kind == "with" else None
            res = launch(
                config,
                tmp,
                on_samples=live.push if live is not None else None,
                on_batch=live.on_batch if live is not None else None,
                recorder=recorder_command,
            )
            busy = ""
            if live is not None:
                live.close()
                share = live.busy / res.trajectory.wall_time
                busy = f"; the live view busy {live.busy:.2f} s ({100 * share:.0f} % of one CPU over the run)"
            rate = config.steps / res.trajectory.wall_time
            rates[kind].append(rate)
            print(f"  run {i + 1} {kind:>7} the live view: {rate:7.0f} steps/s{busy}", flush=True)
    without, with_ = statistics.median(rates["without"]), statistics.median(rates["with"])
    slow = 1.0 - with_ / without
    print(
        f"HS1 t = {duration:g}, dt = {dt:g}, recorder on: median {without:.0f} steps/s without, "
        f"{with_:.0f} with the live view: {100 * slow:+.1f} % slower (target < 10 %: "
        f"{'meets' if slow < 0.10 else 'MISSES'} it)"
    )
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--mcap", type=Path, help="an existing recording (default: record a new run)")
    ap.add_argument("--duration", type=float, default=20.0, help="of the recorded run (20)")
    ap.add_argument("--dt", type=float, default=1e-3, help="lockstep step of the recorded run (1e-3)")
    ap.add_argument("--repeat", type=int, default=3, help="timed builds, or runs of each kind (--live) (3)")
    ap.add_argument("--live", action="store_true", help="the live view's cost on the lockstep rate")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="bench-rerun-") as d:
        tmp = Path(d)
        if args.live:
            return live_cost(tmp, args.duration, args.dt, args.repeat)
        mcap = args.mcap or record_run(tmp, args.duration, args.dt)
        out = tmp / "view.rrd"
        print(f"recording {mcap}: {mcap.stat().st_size / 1e6:.1f} MB")

        t0 = time.perf_counter()
        rec = read_run(mcap)
        t_read = time.perf_counter() - t0
        t0 = time.perf_counter()
        data = load_view(rec, DEFAULT_SCALE)
        t_compute = time.perf_counter() - t0

        totals = []
        stats = None
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            stats = save_rrd(mcap, out, DEFAULT_SCALE)
            totals.append(time.perf_counter() - t0)
        assert stats is not None
        rows = sum(stats.rows.values())
        print(
            f"view: {len(stats.rows)} entities, {rows:,} rows ({len(data.solution.t)} state samples, "
            f"{data.config.steps + 1} steps), .rrd {out.stat().st_size / 1e6:.1f} MB"
        )
        print("one pass, by phase:")
        print(f"  read and decode the MCAP        {t_read:6.2f} s ({rec.count:,} messages)")
        print(f"  compute (trajectory, RS, norms)  {t_compute:6.2f} s")
        print(f"  log (send_columns) and write     {stats.log_seconds:6.2f} s")
        print(
            f"save_rrd, {args.repeat} builds in process: median {statistics.median(totals):.2f} s, "
            f"best {min(totals):.2f} s"
        )

        cli = [sys.executable, "-m", "hybridlab.cli", "view", str(mcap), "--save", str(out)]
        t0 = time.perf_counter()
        res = subprocess.run(cli, capture_output=True, text=True, timeout=300)
        t_cli = time.perf_counter() - t0
        if res.returncode != 0:
            print(res.stderr.strip(), file=sys.stderr)
            return 1
        print(f"hybridlab view --save, fresh process:   {t_cli:.2f} s   ({res.stdout.strip()})")
        verdict = "meets" if max(statistics.median(totals), t_cli) < TARGET else "MISSES"
        print(f"target {TARGET:g} s: {verdict} it")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
