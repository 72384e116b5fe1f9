"""The recorder as a process: `python -m hybridlab.recorder.process --run-id ID --out FILE [...]`.

The launcher starts a run's recorder this way, and `hybridlab record` runs the same `main`: it records
every message of one run into one MCAP file until the run ends (every role Done, or an Abort), SIGINT
or SIGTERM, or `startup_timeout` s without a message.
"""

from __future__ import annotations

import argparse
import logging
import signal
import sys
import threading
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Literal

from hybridlab.errors import EXIT_ABORTED, ConfigError, exit_status

if TYPE_CHECKING:
    import zenoh

Mode = Literal["peer", "client"]
MODULE = "hybridlab.recorder.process"


def _stderr_logging() -> None:
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("[recorder] %(message)s"))
    logger = logging.getLogger("hybridlab.recorder")
    logger.addHandler(handler)
    logger.setLevel(logging.INFO)
    logger.propagate = False


def read_config_json(path: Path | None) -> str | None:
    """The run's config.json as text, to be stored in the recording (None without a file)."""
    if path is None:
        return None
    try:
        return Path(path).read_text()
    except OSError as e:
        raise ConfigError(f"{path}: cannot read ({e.strerror or e})") from None


def main(
    conf: zenoh.Config,
    run_id: str,
    out: Path,
    *,
    config_json: str | None = None,
    startup_timeout: float = 60.0,
    all_keys: bool = False,
) -> int:
    """Record run `run_id` to `out`; 0 when the run ended well, 3 when it was aborted. Prints the
    recording's one-line statistics."""
    from hybridlab.recorder.recorder import record  # lazy: imports zenoh, as `command` callers need not

    _stderr_logging()
    stop, ready = threading.Event(), threading.Event()
    for sig in (signal.SIGTERM, signal.SIGINT):
        signal.signal(sig, lambda *_: stop.set())

    def announce() -> None:
        if ready.wait(30):
            print(f"recording run {run_id} to {out}", file=sys.stderr, flush=True)

    threading.Thread(target=announce, daemon=True).start()
    stats = record(
        conf,
        run_id,
        out,
        config_json=config_json,
        stop=stop,
        startup_timeout=startup_timeout,
        ready=ready,
        all_keys=all_keys,
    )
    print(stats.line(), flush=True)
    return EXIT_ABORTED if stats.reason == "abort" else 0


def command(
    run_id: str, path: Path, config_path: Path, *, listen: Sequence[str], connect: Sequence[str], mode: Mode
) -> list[str]:
    """The argv that starts the recorder of run `run_id` as a process of this Python."""
    cmd = [sys.executable, "-m", MODULE, "--run-id", run_id, "--out", str(path), "--config", str(config_path)]
    cmd += ["--mode", mode]
    for e in listen:
        cmd += ["--listen", e]
    for e in connect:
        cmd += ["--connect", e]
    return cmd


def _run(args: argparse.Namespace) -> int:
    from hybridlab.interface.transport import zenoh_config  # lazy: imports zenoh (see `main`)

    conf = zenoh_config(mode=args.mode, listen=args.listen, connect=args.connect)
    return main(conf, args.run_id, args.out, config_json=read_config_json(args.config))


if __name__ == "__main__":
    parser = argparse.ArgumentParser(prog=f"python -m {MODULE}", description=__doc__)
    parser.add_argument("--run-id", required=True)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--config", type=Path)
    parser.add_argument("--mode", choices=("peer", "client"), default="peer")
    parser.add_argument("--listen", action="append", default=[])
    parser.add_argument("--connect", action="append", default=[])
    arguments = parser.parse_args()
    from hybridlab.interface.transport import zenoh_config_error

    raise SystemExit(exit_status(lambda: _run(arguments), zenoh_config_error))
