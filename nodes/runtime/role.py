"""One lab role as a process: `python -m hybridlab.nodes.runtime.role ROLE --config FILE [--mode ...]`.

The launcher starts every role of a run this way, and `hybridlab node` runs the same `main`: the role's
zenoh session opens and declares the role's liveliness token, then the node is built (loading its
compiled equations) and stepped in lockstep until the run ends. The coordinator role runs the barrier
and collects the states instead.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Literal

from hybridlab.config.run import RunConfig
from hybridlab.errors import EXIT_ABORTED, AbortError, ConfigError, exit_status

if TYPE_CHECKING:
    import zenoh

    from hybridlab.nodes.roles.base import StepNode

ROLES = ("computational", "actuator", "physical", "coordinator")
#: a directory: each role writes ROLE.prof (cProfile) there
PROFILE_ENV = "HYBRIDLAB_PROFILE"
Mode = Literal["peer", "client"]


def check_role(role: str) -> str:
    """`role`, if it is one of ROLES; ConfigError otherwise."""
    if role not in ROLES:
        raise ConfigError(f"role = {role!r} (expected one of {', '.join(ROLES)})")
    return role


def main(conf: zenoh.Config, config: RunConfig, role: str, *, peer_mode: bool, with_recorder: bool) -> int:
    """Run `role` of `config` on a zenoh session opened with `conf`; 0 when the run completed, 3 when it
    was aborted (this role's line on stderr says why)."""
    # lazy: the command line builds its `node` parser from this module without loading zenoh or a role
    from hybridlab.nodes.runtime.inprocess import make_node
    from hybridlab.nodes.runtime.shell import log, run_node
    from hybridlab.nodes.runtime.warmup import prepare

    check_role(role)
    if role == "coordinator":
        # lazy: the coordinator's trajectory loads the monolithic solver, which no other role needs
        from hybridlab.nodes.runtime.coordinator import run_coordinator

        traj = run_coordinator(
            conf, config, peer_mode=peer_mode, listeners=("recorder",) if with_recorder else ()
        )
        print(f"run {config.run_id}: {config.steps} steps, wall {traj.wall_time:.2f} s", flush=True)
        return 0

    def build() -> StepNode:  # after the session is up, so the role is seen starting meanwhile
        prepare(config)
        return make_node(config, role)

    try:
        profile = os.environ.get(PROFILE_ENV)
        if profile:
            import cProfile  # lazy: only when profiling

            with cProfile.Profile() as prof:
                rep = run_node(conf, config, build, role)
            prof.dump_stats(str(Path(profile) / f"{role}.prof"))
        else:
            rep = run_node(conf, config, build, role)
    except AbortError as e:
        log(role, f"aborted: {e}")
        return EXIT_ABORTED
    log(role, f"done: {rep.steps} steps in {rep.wall_time:.3f} s, {rep.overruns} overruns")
    return 0


def command(
    role: str, config_path: Path, *, listen: Sequence[str], connect: Sequence[str], mode: Mode
) -> list[str]:
    """The argv that starts `role` as a process of this Python."""
    cmd = [
        sys.executable,
        "-m",
        "hybridlab.nodes.runtime.role",
        role,
        "--config",
        str(config_path),
        "--mode",
        mode,
    ]
    for e in listen:
        cmd += ["--listen", e]
    for e in connect:
        cmd += ["--connect", e]
    return cmd


def add_arguments(p: argparse.ArgumentParser, listen_help: str = "listen endpoint") -> None:
    """The flags of a role process (also those of `hybridlab node`)."""
    p.add_argument("role", help="computational, actuator, physical or coordinator")
    p.add_argument("--config", type=Path, required=True, help="the run's config.json")
    p.add_argument(
        "--mode",
        choices=("peer", "client"),
        default="peer",
        help="zenoh mode: peer or client (peer; client needs --connect to a router)",
    )
    p.add_argument("--listen", action="append", default=[], metavar="tcp/HOST:PORT", help=listen_help)
    p.add_argument("--connect", action="append", default=[], metavar="tcp/HOST:PORT", help="connect endpoint")
    p.add_argument(
        "--with-recorder", action="store_true", help="coordinator: wait for the recorder before Start"
    )


def run(args: argparse.Namespace) -> int:
    """`main` of parsed arguments: the configuration read, the zenoh configuration made."""
    from hybridlab.interface.transport import zenoh_config  # lazy: imports zenoh (see `main`)

    config = RunConfig.load(args.config)
    conf = zenoh_config(mode=args.mode, listen=args.listen, connect=args.connect)
    return main(conf, config, args.role, peer_mode=args.mode == "peer", with_recorder=args.with_recorder)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(prog="python -m hybridlab.nodes.runtime.role", description=__doc__)
    add_arguments(parser)
    arguments = parser.parse_args()
    from hybridlab.interface.transport import zenoh_config_error

    raise SystemExit(exit_status(lambda: run(arguments), zenoh_config_error))
