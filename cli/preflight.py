"""The command line's checks before a command starts: what the parser alone cannot judge (files and
directories, flags that need another, the live view's target, HYBRIDLAB_NODE_CPUS, a router's reachability
and credentials), and the endpoints of a run started by hand in peer mode. Used by `hybridlab.cli` only.
"""

from __future__ import annotations

import argparse
import os
import re
from pathlib import Path

#: --rerun TARGET: a running viewer's URL (rerun's own schemes), besides "spawn" and FILE.rrd
RERUN_URL = re.compile(r"rerun(\+https?)?://[^\s/:]+:\d{1,5}(/\S*)?")
ROLES = ("computational", "actuator", "physical", "coordinator")
_ZENOH_COMMANDS = ("node", "record", "replay")


def problems(args: argparse.Namespace) -> list[str]:
    """Every problem of `args` found without starting anything (empty if none)."""
    out: list[str] = []
    cmd = args.command
    if cmd == "simulate" and args.out is not None:
        out += _writable_file("--out", args.out)
    if cmd in ("run", "sweep") and args.out.exists() and not args.out.is_dir():
        out.append(f"--out {str(args.out)!r} is a file (expected a directory, made if absent)")
    if cmd == "delays":
        out += _writable_file("--out", args.out, made=True)
    if cmd == "view" and args.save is not None:
        if args.save.is_dir():
            out.append(f"--save {str(args.save)!r} is a directory (expected a file name ending in .rrd)")
        elif args.save.suffix != ".rrd":
            out.append(f"--save {str(args.save)!r}: expected a file name ending in .rrd")
        else:
            out += _writable_file("--save", args.save)
    if cmd in ("record", "recover") and args.out is not None:
        out += _writable_file("--out", args.out)
    if cmd in ("view", "replay", "recover") and not args.file.is_file():
        out.append(f"{str(args.file)!r} is not a file (expected an MCAP recording)")
    if cmd == "node":
        if args.role not in ROLES:
            out.append(f"role = {args.role!r} (expected one of {', '.join(ROLES)})")
        if args.with_recorder and args.role != "coordinator":
            out.append("--with-recorder is for the coordinator only")
    if cmd in ("node", "record", "compile") and args.config is not None and not args.config.is_file():
        out.append(f"--config {str(args.config)!r} is not a file (expected a run's config.json)")
    if cmd == "replay":
        if args.speed is not None and not args.publish:
            out.append("--speed paces --publish: give --publish too")
        if args.publish and args.substitute:
            out.append("--publish and --substitute are two different replays: give one")
        if (args.mode != "peer" or args.listen or args.connect) and not args.publish:
            out.append("--mode, --listen and --connect are for --publish")
    if cmd in _ZENOH_COMMANDS and args.mode == "client" and not args.connect:
        out.append("--mode client needs --connect tcp/HOST:PORT (the router to use)")
    if cmd == "run" and args.rerun is not None:
        out += _rerun_target(args.rerun)
    if cmd in ("run", "node"):
        out += _node_cpus()
    return out


def _writable_file(flag: str, path: Path, *, made: bool = False) -> list[str]:
    """A file may be written at `path`: its directory exists (or, if `made`, can be made), and it is not
    a directory itself."""
    parent = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        return [f"{flag} {str(path)!r} is a directory (expected a file name)"]
    if made:
        parent = next((p for p in path.absolute().parents if p.exists()), Path("/"))
    if not parent.is_dir():
        return [f"{flag} {str(path)!r}: directory {str(parent)!r} does not exist"]
    if not os.access(parent, os.W_OK):
        return [f"{flag} {str(path)!r}: directory {str(parent)!r} is not writable"]
    return []


def _rerun_target(target: str) -> list[str]:
    if target == "spawn" or RERUN_URL.fullmatch(target):
        return []
    if target.endswith(".rrd"):
        return _writable_file("--rerun", Path(target), made=True)
    return [
        f"--rerun {target!r}: expected nothing (a new viewer), a running viewer's URL "
        "(rerun+http://HOST:PORT/proxy) or a file name ending in .rrd"
    ]


def _node_cpus() -> list[str]:
    """HYBRIDLAB_NODE_CPUS names CPUs this process may run on (or is off)."""
    from hybridlab.nodes.runtime.shell import NODE_CPUS_ENV  # lazy: the shell imports zenoh

    text = os.environ.get(NODE_CPUS_ENV)
    if text is None or text.strip().lower() in ("", "off"):
        return []
    allowed = sorted(os.sched_getaffinity(0))
    try:
        wanted = {int(c) for c in text.split(",")}
    except ValueError:
        wanted = set()
    if not wanted or not wanted <= set(allowed):
        return [
            f"{NODE_CPUS_ENV}={text!r}: expected CPUs among {','.join(map(str, allowed))} "
            "(a comma list) or off"
        ]
    return []


def default_endpoints(args: argparse.Namespace) -> None:
    """The by-hand peer mesh (`interface.transport.default_peer_endpoints`) for a node, recorder or
    replay in peer mode given neither --listen nor --connect."""
    if args.command not in _ZENOH_COMMANDS or args.mode != "peer" or args.listen or args.connect:
        return
    if args.command == "replay" and not args.publish:
        return
    from hybridlab.interface.transport import default_peer_endpoints  # lazy: imports zenoh

    process = {"node": getattr(args, "role", ""), "record": "recorder", "replay": "replay"}[args.command]
    args.listen, args.connect = default_peer_endpoints(process)


def check_router(args: argparse.Namespace) -> None:
    """A client's router is there, takes its credentials and lets it publish (ConfigError if not)."""
    if args.command == "run":
        connect = args.connect
    elif args.command in _ZENOH_COMMANDS and args.mode == "client":
        connect = args.connect if args.command != "replay" or args.publish else []
    else:
        return
    if connect:
        from hybridlab.interface.transport import check_router as check  # lazy: imports zenoh

        check(connect, publishes=True)
