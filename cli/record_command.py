"""`hybridlab record`, `hybridlab recover` and `hybridlab replay`: MCAP recording of a run and its replay.

Library errors (ConfigError, RunError) reach `hybridlab.cli.main`, which prints them as one line.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from hybridlab.cli.arg_types import positive
from hybridlab.errors import EXIT_ABORTED

if TYPE_CHECKING:
    import zenoh

EXIT_MISMATCH = 1


def _zenoh_conf(args: argparse.Namespace) -> zenoh.Config:
    from hybridlab.interface.transport import zenoh_config  # lazy: imports zenoh

    return zenoh_config(mode=args.mode, listen=args.listen, connect=args.connect)


def record_command(args: argparse.Namespace) -> int:
    """Record one run until it ends (every role Done, or Abort), SIGINT/SIGTERM, or --timeout of silence."""
    from hybridlab.recorder import process  # lazy: the parser of every command is built from this module

    return process.main(
        _zenoh_conf(args),
        args.run_id,
        args.out,
        config_json=process.read_config_json(args.config),
        startup_timeout=args.timeout,
        all_keys=args.all_keys,
    )


def recover_command(args: argparse.Namespace) -> int:
    """Rewrite a recording without summary (a killed recorder) into a complete file."""
    # lazy: the parser of every command is built from this module
    from hybridlab.recorder.reader import recover

    st = recover(args.file, args.out)
    if st.was_complete and st.out.resolve() == Path(args.file).resolve():
        print(f"{args.file} is complete ({st.messages} messages in {st.chunks} chunks): nothing to recover")
        return 0
    what = "copied" if st.was_complete else "recovered"
    tail = f"; the torn tail ({st.dropped_bytes} bytes) was dropped" if st.dropped_bytes else ""
    print(
        f"{what} {st.messages} messages on {st.channels} channels ({st.chunks} complete chunks) "
        f"from {st.path} to {st.out}{tail}"
    )
    return 0


def replay_command(args: argparse.Namespace) -> int:
    """The live run's summary from a recording; or --publish it on zenoh; or --substitute one role.

    A partial recording (aborted run, salvaged file) is analysed as far as it goes, with a line saying
    what is missing. The summary's exit status is the live run's: 3 for an aborted or diverged run."""
    # lazy: the parser of every command is built from this module
    from hybridlab.recorder.reader import read_run

    rec = read_run(args.file)
    salvaged = f" (no summary: read its {rec.chunks} complete chunks)" if rec.recovered else ""
    if args.publish:
        from hybridlab.recorder.replay import publish  # lazy: as read_run

        st = publish(rec, _zenoh_conf(args), speed=args.speed, wait=args.wait)
        if not st.matched:
            print(
                f"hybridlab: replay reached nobody: no subscriber appeared within {args.wait:g} s "
                f"(start `hybridlab record --run-id ID --out FILE --all-keys` first){salvaged}",
                file=sys.stderr,
            )
            return EXIT_ABORTED
        print(f"published {st.messages} messages on {st.keys} keys in {st.seconds:.2f} s{salvaged}")
        return 0
    if args.substitute:
        from hybridlab.recorder.replay import substitute  # lazy: as read_run

        report = substitute(rec, args.substitute)
        print(report.line() + salvaged)
        return 0 if report.matches else EXIT_MISMATCH
    # lazy: the parser of every command is built from this module
    from hybridlab.analysis.summary import summarise
    from hybridlab.cli.summary_text import summary_text
    from hybridlab.recorder.replay import lockstep_digest, trajectory_from_recording
    from hybridlab.recorder.step_times import recorded_step_times

    traj = trajectory_from_recording(rec)
    config = traj.config
    omega = config.structure.Omega if config.structure is not None else config.params.excitation.Omega
    print(
        f"replay of run {config.run_id} from {args.file}{salvaged}: {config.system}, "
        f"Omega = {omega:g} rad/s, {config.steps} steps of dt = {config.dt:g} s, "
        f"config hash {config.hash()}",
        flush=True,
    )
    for line in traj.missing:
        print(f"recording: {line}")
    if config.realtime and not any(m.kind == "done" for m in rec.order):
        print("recording: no Done message, so the overruns of the nodes are not known (0 below)")
    result = summarise(config, traj, step_times=recorded_step_times(rec, config))
    print(summary_text(result))
    digest, count = lockstep_digest(rec)
    print(f"recording: {count} lockstep messages, payload SHA-256 {digest}")
    if traj.abort is not None:
        a = traj.abort
        print(f"recording: the run was aborted at step {a.step}: {a.node}: {a.reason}")
        return EXIT_ABORTED
    if not traj.complete:
        return EXIT_ABORTED  # the run ended before its last step, though the file names no abort
    return EXIT_ABORTED if result.diverged else 0


def add_parsers(sub: argparse._SubParsersAction) -> None:
    """The subcommands record, recover and replay."""

    def zenoh_args(p: argparse.ArgumentParser) -> None:
        p.add_argument("--mode", choices=("peer", "client"), default="peer", help="zenoh mode (peer)")
        p.add_argument(
            "--listen", action="append", default=[], metavar="tcp/HOST:PORT", help="listen endpoint"
        )
        p.add_argument(
            "--connect", action="append", default=[], metavar="tcp/HOST:PORT", help="connect endpoint"
        )

    r = sub.add_parser("record", help="record every message of one run to an MCAP file")
    r.add_argument("--run-id", required=True, help="the run to record")
    r.add_argument("--out", type=Path, required=True, help="the MCAP file to write")
    r.add_argument("--config", type=Path, help="the run's config.json (stored in the file; replay needs it)")
    r.add_argument(
        "--timeout",
        type=positive("--timeout"),
        default=60.0,
        help="stop after this long without a message (60 s)",
    )
    r.add_argument(
        "--all-keys",
        action="store_true",
        help="subscribe to every key as sent (a replay) instead of the nodes' batches for the recorder",
    )
    zenoh_args(r)

    c = sub.add_parser(
        "recover", help="rewrite a recording without summary (killed recorder) into a whole one"
    )
    c.add_argument("file", type=Path, help="the MCAP file")
    c.add_argument("--out", type=Path, help="where to write (default: replace FILE)")

    p = sub.add_parser(
        "replay", help="a recording's summary, or re-publish it, or re-run one role against it"
    )
    p.add_argument("file", type=Path, help="the MCAP file")
    p.add_argument("--publish", action="store_true", help="re-publish every message on zenoh in step order")
    p.add_argument("--speed", type=positive("--speed"), help="with --publish: pace at X times the sim time")
    p.add_argument(
        "--wait", type=positive("--wait"), default=10.0, help="with --publish: wait for a subscriber (10 s)"
    )
    p.add_argument(
        "--substitute", metavar="ROLE", help="re-run ROLE against the recording, compare bit for bit"
    )
    zenoh_args(p)


__all__ = ["add_parsers", "record_command", "recover_command", "replay_command"]
