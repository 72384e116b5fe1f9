"""Command-line flags shared by `run` and `delays`: a lab's imperfections (`hybridlab.config.lab`) and
the linear structure (`--system linear`, `--structure`)."""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

from hybridlab.config.fmu_mapping import FmuMapping
from hybridlab.config.lab import ACTUATORS, COMPENSATORS, Lab
from hybridlab.config.run import RunConfig
from hybridlab.errors import ConfigError
from hybridlab.jsonfile import read_json
from hybridlab.mechanics.linear import LinearStructure


def add_lab_args(p: argparse.ArgumentParser, *, delay: bool = True) -> None:
    """The flags that set every channel's imperfections (all off by default)."""
    g = p.add_argument_group("lab imperfections, every channel (all off by default; --lab for per-channel)")
    if delay:
        g.add_argument("--delay", type=float, metavar="S", help="transport delay before the controller [s]")
    g.add_argument("--actuator", choices=ACTUATORS, help="actuator model (pi-smd, the paper's)")
    g.add_argument(
        "--actuator-fmu",
        type=Path,
        metavar="MAPPING",
        help="every channel's actuator a co-simulation FMU: JSON of its mapping (sets --actuator fmu)",
    )
    g.add_argument("--compensation", choices=COMPENSATORS, help="delay compensation (none)")
    g.add_argument("--compensation-delay", type=float, metavar="S", help="delay the compensator assumes [s]")
    g.add_argument(
        "--displacement-noise", type=float, metavar="STD", help="displacement sensor noise [m, rad]"
    )
    g.add_argument("--force-noise", type=float, metavar="STD", help="load cell noise [N, N m]")
    g.add_argument(
        "--force-filter", type=float, metavar="HZ", help="load cell Butterworth filter cutoff [Hz]"
    )
    g.add_argument("--noise-seed", type=int, metavar="N", help="seed of the sensor noise (0)")
    g.add_argument(
        "--ats-drift",
        type=_drift,
        metavar="U/S",
        help="ATS: how fast adapting may move a command [m/s, rad/s], or none (3e-5)",
    )
    g.add_argument(
        "--lab", type=Path, metavar="FILE", help="JSON of the lab settings (per channel: see README)"
    )


_NO_LIMIT = "none"


def _drift(text: str) -> float | str:
    """--ats-drift's value: a number (checked by Lab) or "none" (no limit)."""
    if text.strip().lower() == _NO_LIMIT:
        return _NO_LIMIT
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number or none") from None


def lab_from_args(args: argparse.Namespace) -> Lab:
    """The Lab of `--lab FILE` (or none), with every flag given applied to its default channel."""
    lab = Lab()
    if getattr(args, "lab", None) is not None:
        lab = Lab.from_dict(read_json(args.lab, "--lab"))
    fmu_file = getattr(args, "actuator_fmu", None)
    fmu = FmuMapping.load(fmu_file, "--actuator-fmu") if fmu_file is not None else None
    if fmu is not None and args.actuator not in (None, "fmu"):
        raise ConfigError(f"--actuator-fmu {fmu_file}: with --actuator {args.actuator}, not fmu")
    flags = {
        "delay": getattr(args, "delay", None),
        "actuator": "fmu" if fmu is not None else args.actuator,
        "fmu": fmu,
        "compensation": args.compensation,
        "compensation_delay": args.compensation_delay,
        "displacement_noise": args.displacement_noise,
        "force_noise": args.force_noise,
        "force_filter": args.force_filter,
    }
    given = {k: v for k, v in flags.items() if v is not None}
    channel = replace(lab.default, **given)
    problems = channel.problems("lab") if given else []
    for name in given:  # name the flag, not the config key
        problems = [p.replace(f"lab.{name} ", f"--{name.replace('_', '-')} ") for p in problems]
    if problems:
        raise ConfigError(problems)
    lab = replace(lab, default=channel)
    if args.noise_seed is not None:
        lab = replace(lab, seed=args.noise_seed)
    drift = getattr(args, "ats_drift", None)
    if drift is not None:
        try:
            lab = replace(lab, ats_drift=None if drift == _NO_LIMIT else drift)
        except ConfigError as e:
            raise ConfigError(str(e).replace("lab.ats_drift ", "--ats-drift ")) from None
    return lab


def structure_from_args(args: argparse.Namespace) -> LinearStructure | None:
    """The linear structure of `--system linear` (its defaults, or `--structure FILE`); None otherwise."""

    path = getattr(args, "structure", None)
    if args.system != "linear":
        if path is not None:
            raise ConfigError(f"--structure {path}: only for --system linear, not {args.system!r}")
        return None
    if path is None:
        return LinearStructure()
    data = read_json(path, "--structure")
    return RunConfig.from_dict({"run_id": "x", "system": "linear", "structure": data}).structure
