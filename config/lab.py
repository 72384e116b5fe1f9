"""A lab's imperfections, per interface channel, as part of the run configuration.

All are off by default, so a run is the paper's best case. Each lives in the node that has it in a
real lab, never in the computational one: the transport delay, the actuator model, the displacement
sensor and the compensator in the actuator/controller node; the load cell (noise, ADC, filter) in the
node that measures the force (paper-notes N16). Units are the channel's: m for x and y, rad for delta;
forces in N, moments in N m.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields, replace
from typing import Any

from hybridlab.config.fmu_mapping import FmuMapping
from hybridlab.errors import ConfigError
from hybridlab.mechanics.servo_hydraulic import ServoHydraulic

ACTUATORS = ("pi-smd", "servo-hydraulic", "fmu")
COMPENSATORS = ("none", "horiuchi", "ats")
CHANNELS = ("x", "y", "delta")
#: the settings one channel names over the lab's default: ((key, value), ...), keys of ChannelLab
ChannelOverrides = tuple[tuple[str, Any], ...]


@dataclass(frozen=True)
class Adc:
    """An analog-to-digital converter: full scale +-range (channel unit), `bits` of resolution.
    A reading beyond full scale stops the run (the controller's over-range interlock)."""

    range: float
    bits: int = 16

    @property
    def step(self) -> float:
        return 2.0 * self.range / 2**self.bits


@dataclass(frozen=True)
class ChannelLab:
    """One interface channel's imperfections.

    delay: pure transport delay between the command and the actuator's controller [s];
    actuator: "pi-smd" (the paper's, Eqs. 73-74), "servo-hydraulic" (`mechanics.servo_hydraulic`) or
    "fmu" (a co-simulation FMU, `fmu` its mapping: `hybridlab.config.fmu_mapping`);
    displacement_noise / force_noise: standard deviation of white sensor noise, one sample per step;
    displacement_adc / force_adc: the sensors' converters (None: ideal);
    force_filter: cutoff [Hz] of the lab's second-order Butterworth filter on the measured force;
    compensation: "none", "horiuchi" (polynomial extrapolation over compensation_delay) or "ats"
    (adaptive time series); compensation_delay [s]: the delay the compensator assumes (None: `delay`).
    """

    delay: float = 0.0
    actuator: str = "pi-smd"
    displacement_noise: float = 0.0
    displacement_adc: Adc | None = None
    force_noise: float = 0.0
    force_adc: Adc | None = None
    force_filter: float | None = None
    compensation: str = "none"
    compensation_delay: float | None = None
    fmu: FmuMapping | None = None

    def problems(self, where: str) -> list[str]:
        out: list[str] = []

        def number(name: str, v: Any, *, positive: bool = False, optional: bool = False) -> None:
            if optional and v is None:
                return
            ok = not isinstance(v, bool) and isinstance(v, int | float) and math.isfinite(v)
            if not ok or v < 0 or (positive and v == 0):
                what = "a positive" if positive else "a non-negative"
                out.append(f"{where}.{name} = {v!r} must be {what} finite number" + (" or null" * optional))

        number("delay", self.delay)
        number("displacement_noise", self.displacement_noise)
        number("force_noise", self.force_noise)
        number("force_filter", self.force_filter, positive=True, optional=True)
        number("compensation_delay", self.compensation_delay, optional=True)
        if self.actuator not in ACTUATORS:
            out.append(f"{where}.actuator = {self.actuator!r} (expected one of {', '.join(ACTUATORS)})")
        if self.actuator == "fmu" and not isinstance(self.fmu, FmuMapping):
            out.append(f"{where}.actuator = 'fmu' needs {where}.fmu, the FMU's mapping (--actuator-fmu FILE)")
        elif self.fmu is not None and self.actuator != "fmu":
            out.append(f"{where}.fmu is set, but {where}.actuator = {self.actuator!r}, not 'fmu'")
        if isinstance(self.fmu, FmuMapping):
            out += self.fmu.interface_problems("actuator", (), f"{where}.fmu")
        if self.compensation not in COMPENSATORS:
            out.append(
                f"{where}.compensation = {self.compensation!r} (expected one of {', '.join(COMPENSATORS)})"
            )
        for name in ("displacement_adc", "force_adc"):
            adc = getattr(self, name)
            if adc is None:
                continue
            if not isinstance(adc, Adc):
                out.append(f"{where}.{name} = {adc!r} must be an object {{range, bits}} or null")
                continue
            r, b = adc.range, adc.bits
            if isinstance(r, bool) or not isinstance(r, int | float) or not math.isfinite(r) or r <= 0:
                out.append(f"{where}.{name}.range = {r!r} must be a positive finite number")
            if isinstance(b, bool) or not isinstance(b, int) or not 2 <= b <= 32:
                out.append(f"{where}.{name}.bits = {b!r} must be a whole number from 2 to 32")
        return out

    @property
    def assumed_delay(self) -> float:
        return self.delay if self.compensation_delay is None else self.compensation_delay


@dataclass(frozen=True)
class Lab:
    """The imperfections of every channel: `default` for all, `channels` overriding it for single
    channels named "<joint>.<x|y|delta>": a tuple of (name, ((key, value), ...)), only the keys that
    channel names, every other key its default's (a JSON object on file, {"base.x": {"delay": 0.003}}).
    A ChannelLab given for a channel names every key (it replaces the default for that channel).

    seed: the noise generator's seed (a noisy run is reproducible); servo: the servo-hydraulic loop of
    every channel that uses it; horiuchi_order: the extrapolating polynomial's order; the adaptive
    compensator's ats_window: memory [s] of its exponentially weighted least squares; ats_cutoff: cutoff
    [Hz] of the second-order Butterworth filter on both sides of its fit (None: unfiltered); ats_drift:
    how fast adapting may move a channel's command [m/s or rad/s]; 3e-5, without which HS1 diverges
    (None: no limit, as the linear structure's figure; paper-notes N17).
    """

    default: ChannelLab = field(default_factory=ChannelLab)
    channels: tuple[tuple[str, ChannelOverrides], ...] = ()
    seed: int = 0
    servo: ServoHydraulic = field(default_factory=ServoHydraulic)
    horiuchi_order: int = 3
    ats_window: float = 0.5
    ats_cutoff: float | None = None
    ats_drift: float | None = 3e-5

    def __post_init__(self) -> None:
        problems = (
            self.default.problems("lab.default")
            if isinstance(self.default, ChannelLab)
            else [f"lab.default = {self.default!r} must be an object of channel settings"]
        )
        known = {f.name for f in fields(ChannelLab)}
        overrides: list[tuple[str, ChannelOverrides]] = []
        for name, given in self.channels:
            if isinstance(given, ChannelLab):  # every key named
                given = tuple((k, getattr(given, k)) for k in sorted(known))
            elif isinstance(given, dict):
                given = tuple(sorted(given.items()))
            unknown = [k for k, _ in given if k not in known]
            if unknown:
                problems.append(f"lab.channels.{name} has unknown keys {', '.join(map(repr, unknown))}")
                given = tuple((k, v) for k, v in given if k in known)
            overrides.append((name, given))
        object.__setattr__(self, "channels", tuple(overrides))
        names = [n for n, _ in self.channels]
        for name, given in self.channels:
            joint, _, comp = name.partition(".")
            if not joint or comp not in CHANNELS:
                problems.append(f"lab.channels key {name!r} must be '<joint>.<x|y|delta>'")
            if isinstance(self.default, ChannelLab):
                problems += _channel_problems(self.default, given, f"lab.channels.{name}")
        if len(set(names)) != len(names):
            problems.append("lab.channels names a channel twice")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            problems.append(f"lab.seed = {self.seed!r} must be a non-negative whole number")
        if isinstance(self.horiuchi_order, bool) or self.horiuchi_order not in (1, 2, 3, 4):
            problems.append(f"lab.horiuchi_order = {self.horiuchi_order!r} must be 1, 2, 3 or 4")
        w = self.ats_window
        if isinstance(w, bool) or not isinstance(w, int | float) or not math.isfinite(w) or w <= 0:
            problems.append(f"lab.ats_window = {w!r} must be a positive finite number of seconds")
        for name, unit in (("ats_cutoff", "Hz"), ("ats_drift", "units per second")):
            c = getattr(self, name)
            if c is not None and (
                isinstance(c, bool) or not isinstance(c, int | float) or not math.isfinite(c) or c <= 0
            ):
                problems.append(f"lab.{name} = {c!r} must be a positive finite number of {unit} or null")
        if problems:
            raise ConfigError(problems)

    def channel(self, joint: str, comp: str) -> ChannelLab:
        """The settings of channel `comp` ("x", "y", "delta") of cut `joint`: the default's, with the
        keys its entry in `channels` names replaced."""
        return self.resolved(f"{joint}.{comp}")

    def resolved(self, name: str) -> ChannelLab:
        """The settings of the channel named "<joint>.<x|y|delta>" (see `channel`)."""
        return _resolve(self.default, dict(self.channels).get(name, ()))

    def joints(self) -> set[str]:
        return {n.partition(".")[0] for n, _ in self.channels}

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["default"] = _channel_dict(self.default)
        d["channels"] = {n: {k: _value_dict(v) for k, v in given} for n, given in self.channels}
        return d

    @staticmethod
    def from_dict(data: Any) -> Lab:
        """Build from parsed JSON; every unknown key or bad value is reported at once."""
        if not isinstance(data, dict):
            raise ConfigError(f"lab must be an object, got {data!r}")
        problems: list[str] = []
        known = {f.name for f in fields(Lab)}
        for k in data:
            if k not in known:
                problems.append(f"unknown key {f'lab.{k}'!r} (expected one of {', '.join(sorted(known))})")
        kwargs: dict[str, Any] = {k: v for k, v in data.items() if k in known}
        if "default" in data:
            kwargs["default"] = _channel(data["default"], "lab.default", problems)
        if "channels" in data:
            chans = data["channels"]
            if not isinstance(chans, dict):
                problems.append(f"lab.channels must be an object of channel settings, got {chans!r}")
                kwargs["channels"] = ()
            else:
                kwargs["channels"] = tuple(
                    (str(n), _overrides(c, f"lab.channels.{n}", problems)) for n, c in chans.items()
                )
        if "servo" in data:
            s = data["servo"]
            sk = {f.name for f in fields(ServoHydraulic)}
            if not isinstance(s, dict) or set(s) - sk:
                problems.append(
                    f"lab.servo = {s!r} must be an object with keys among {', '.join(sorted(sk))}"
                )
            else:
                try:
                    kwargs["servo"] = ServoHydraulic(**s)
                except ConfigError as e:
                    problems += [f"lab.{p}" for p in e.problems]
        if problems:  # also report what the top level gets wrong, with the channels set aside
            base = kwargs.get("default", ChannelLab())
            for n, given in kwargs.get("channels", ()):
                problems += _channel_problems(base, given, f"lab.channels.{n}")
            blank = {
                "default": ChannelLab(),
                "channels": tuple((n, ()) for n, _ in kwargs.get("channels", ())),
            }
            try:
                Lab(**(kwargs | blank))
            except (ConfigError, TypeError) as e:
                problems += e.problems if isinstance(e, ConfigError) else [str(e)]
            raise ConfigError(problems)
        return Lab(**kwargs)


def _resolve(default: ChannelLab, given: ChannelOverrides) -> ChannelLab:
    """`default` with the keys a channel names replaced; an FMU mapping belongs to actuator 'fmu', so
    a channel that names another actuator and no mapping drops the default's."""
    named = dict(given)
    merged = replace(default, **named)
    if "fmu" not in named and merged.actuator != "fmu":
        merged = replace(merged, fmu=None)
    return merged


def _channel_problems(default: ChannelLab, given: ChannelOverrides, where: str) -> list[str]:
    """What a channel's settings get wrong over `default`, apart from the default's own problems."""
    own = set(default.problems(where))
    return [p for p in _resolve(default, given).problems(where) if p not in own]


def _channel_dict(c: ChannelLab) -> dict[str, Any]:
    d = asdict(c)
    d["fmu"] = c.fmu.to_dict() if c.fmu is not None else None
    return d


def _value_dict(v: Any) -> Any:
    """One channel setting as JSON: an ADC or FMU mapping as its object, anything else as is."""
    if isinstance(v, Adc):
        return asdict(v)
    return v.to_dict() if isinstance(v, FmuMapping) else v


def _channel(data: Any, where: str, problems: list[str]) -> ChannelLab:
    ch = ChannelLab(**dict(_overrides(data, where, problems)))
    problems += ch.problems(where)
    return ch


def _overrides(data: Any, where: str, problems: list[str]) -> ChannelOverrides:
    """The keys a JSON object of channel settings names, with its ADCs and FMU mapping built; unknown
    keys reported. Their values are checked over the default they override (`Lab.__post_init__`)."""
    if not isinstance(data, dict):
        problems.append(f"{where} must be an object, got {data!r}")
        return ()
    known = {f.name for f in fields(ChannelLab)}
    kwargs: dict[str, Any] = {}
    for k, v in data.items():
        if k not in known:
            problems.append(f"unknown key {f'{where}.{k}'!r} (expected one of {', '.join(sorted(known))})")
        elif k.endswith("_adc") and isinstance(v, dict):
            if set(v) - {"range", "bits"} or "range" not in v:
                problems.append(f"{where}.{k} = {v!r} must be an object {{range, bits}}")
            else:
                kwargs[k] = Adc(**v)
        elif k == "fmu" and v is not None:
            try:
                kwargs[k] = FmuMapping.from_dict(v, f"{where}.fmu")
            except ConfigError as e:
                problems.extend(e.problems)
        else:
            kwargs[k] = v
    return tuple(sorted(kwargs.items()))
