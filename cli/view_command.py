"""`hybridlab view FILE.mcap [--save OUT.rrd] [--scale S]`: a recorded run in Rerun.

Without --save the Rerun viewer (the `rerun` beside this Python, else on PATH) is spawned and the run
streamed into it; with --save nothing is shown and the .rrd file is written (open it later with
`rerun OUT.rrd`). Library errors (ConfigError,
RunError) reach `hybridlab.cli.main`, which prints them as one line.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

#: shown in --help; the value used is hybridlab.view.rerun_view.DEFAULT_SCALE (a test keeps them equal),
#: imported only when the command runs (it pulls in numpy, the solver and the MCAP reader)
DEFAULT_SCALE_TEXT = "20"


def _scale(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--scale = {text!r} is not a number") from None
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"--scale = {text!r} must be a positive finite number")
    return v


def _rrd(text: str) -> Path:
    path = Path(text)
    if path.suffix != ".rrd":
        raise argparse.ArgumentTypeError(f"--save {text!r}: expected a file name ending in .rrd")
    return path


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The subcommand `view`."""
    v = sub.add_parser("view", help="show a recorded run in Rerun (or --save it as an .rrd file)")
    v.add_argument("file", type=Path, help="the run's MCAP recording (runs/<id>/run.mcap)")
    v.add_argument(
        "--save", type=_rrd, metavar="OUT.rrd", help="write an .rrd file instead of opening a viewer"
    )
    v.add_argument(
        "--scale",
        type=_scale,
        help=f"magnification of the support frames' 3D displacements, dimensionless ({DEFAULT_SCALE_TEXT})",
    )


def view_command(args: argparse.Namespace) -> int:
    """Build the view of one recording: save it (--save) or stream it to a spawned viewer."""
    # lazy: this module builds `hybridlab view`'s parser for every command; the view imports Rerun
    from hybridlab.view.rerun_view import DEFAULT_SCALE, save_rrd, spawn_viewer

    scale = DEFAULT_SCALE if args.scale is None else args.scale
    stats = save_rrd(args.file, args.save, scale) if args.save else spawn_viewer(args.file, scale)
    print(stats.line(), flush=True)
    return 0


__all__ = ["add_parser", "view_command"]
