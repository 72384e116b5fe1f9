"""The configuration of one distributed run: what every node must agree on (its hash is checked at the
handshake), as a typed frozen object with the paper's values as defaults and a JSON form for the wire
and for `hybridlab node ROLE --config FILE`.
"""

from __future__ import annotations

import hashlib
import json
import math
import secrets
import time
from dataclasses import asdict, dataclass, field, fields, is_dataclass, replace
from pathlib import Path
from typing import Any

from hybridlab.config.fmu_mapping import FmuMapping
from hybridlab.config.lab import Lab
from hybridlab.config.plan import plan_of
from hybridlab.errors import ConfigError
from hybridlab.interface.keys import validate_name
from hybridlab.mechanics.linear import LinearStructure
from hybridlab.mechanics.parameters import CraneParameters
from hybridlab.mechanics.splits import SPLITS, get_split

#: `hybridlab run`'s default divergence guard, in units of `kinetic_energy_scale`: 1,430 J for the
#: paper's crane, 20 times the largest kinetic energy of RS at Omega = 1.75, 5.05, 7 and 10 over t = 300
#: (71 J, at 7) and 30 times that of any node of HS1-HS3 at Omega = 1.75 to 9 over t = 20 (46 J); HS1
#: with the ATS unlimited (`--ats-drift none`) passes it at t = 2.5 s (3,300 J by t = 20).
KINETIC_ENERGY_GUARD = 2.0


def kinetic_energy_scale(params: CraneParameters) -> float:
    """The crane's energy scale [J]: the potential energy of lifting the cabin, boom and payload by
    the cable length, (m_r + m_b + m_m) g R_0, plus the kinetic energy of the whole crane moving at the
    ground's peak velocity, M (A Omega)^2 / 2 (M: every mass of Table A.2, the four support frames'
    M_top + M_bottom each)."""
    m, ex = params.inertias, params.excitation
    upper = m.m_r + m.m_b + m.m_m
    total = 4 * (m.M_top + m.M_bottom) + upper
    return upper * params.g * params.lengths.R_0 + 0.5 * total * (ex.A * ex.Omega) ** 2


def default_max_kinetic_energy(params: CraneParameters) -> float:
    """`--max-kinetic-energy`'s default [J]: KINETIC_ENERGY_GUARD times `kinetic_energy_scale`."""
    return KINETIC_ENERGY_GUARD * kinetic_energy_scale(params)


@dataclass(frozen=True)
class Limits:
    """A lab controller's interlocks, per actuator channel and load cell; None = off (the default).

    Translational channels (x, y) and the rotational one (delta) have their own limits: stroke is the
    achieved motion's distance from where it started [m, rad], velocity its rate [m/s, rad/s], force the
    measured load [N, N m]; kinetic_energy bounds each substructure node's kinetic energy [J] (the
    divergence guard; a non-finite state always stops the run).
    """

    stroke_m: float | None = None
    stroke_rad: float | None = None
    velocity_m_s: float | None = None
    velocity_rad_s: float | None = None
    force_N: float | None = None
    moment_Nm: float | None = None
    kinetic_energy_J: float | None = None

    def __post_init__(self) -> None:
        problems = [
            f"limits.{f.name} = {getattr(self, f.name)!r} must be a positive finite number or null"
            for f in fields(self)
            if getattr(self, f.name) is not None
            and (
                isinstance(getattr(self, f.name), bool)
                or not isinstance(getattr(self, f.name), int | float)
                or not math.isfinite(getattr(self, f.name))
                or getattr(self, f.name) <= 0
            )
        ]
        if problems:
            raise ConfigError(problems)

    def per_channel(self, kind: str) -> tuple[float, float, float]:
        """(x, y, delta) limit of `kind` ("stroke", "velocity", "force"); inf where off."""
        t, r = {
            "stroke": (self.stroke_m, self.stroke_rad),
            "velocity": (self.velocity_m_s, self.velocity_rad_s),
            "force": (self.force_N, self.moment_Nm),
        }[kind]
        inf = float("inf")
        return (t or inf, t or inf, r or inf)


@dataclass(frozen=True)
class RunConfig:
    """One lockstep run. Times in seconds; `params` holds Appendix A and the excitation (A, Omega).

    steps = duration / dt lockstep steps; every node publishes its state every dt_out (a multiple of dt);
    each substructure and actuator integrates its step in sub-steps no longer than max_substep;
    the measured force is extrapolated over a step with a polynomial of order `extrapolation` (0..2;
    None: the system's stable default, see force_extrapolation).
    """

    run_id: str
    system: str = "HS1"
    dt: float = 1e-3
    duration: float = 20.0
    dt_out: float = 0.01
    max_substep: float = 2.5e-4
    extrapolation: int | None = None
    inertia_compensation: bool = True
    step_deadline: float = 1.0
    startup_timeout: float = 60.0
    realtime: bool = False
    limits: Limits = field(default_factory=Limits)
    lab: Lab = field(default_factory=Lab)
    params: CraneParameters = field(default_factory=CraneParameters)
    # A configured structure instead of the crane (system "linear", paper-notes N15); None = the crane.
    structure: LinearStructure | None = None
    # The physical specimen as a co-simulation FMU (`hybridlab.config.fmu_mapping`); None: the
    # built-in substructure.
    specimen: FmuMapping | None = None

    def __post_init__(self) -> None:
        problems: list[str] = []
        if self.structure is not None:
            if not isinstance(self.structure, LinearStructure):
                problems.append(f"structure = {self.structure!r} must be an object of a linear structure")
            if self.system != "linear":
                problems.append(f"system = {self.system!r} must be 'linear' with a structure")
        elif not isinstance(self.system, str) or self.system not in SPLITS:
            choices = ", ".join(SPLITS)
            problems.append(f"system = {self.system!r} (expected one of {choices}; linear with a structure)")
        for name in ("realtime", "inertia_compensation"):
            if not isinstance(getattr(self, name), bool):
                problems.append(f"{name} = {getattr(self, name)!r} must be true or false")
        if not isinstance(self.limits, Limits):
            problems.append(f"limits = {self.limits!r} must be an object of limits")
        if not isinstance(self.lab, Lab):
            problems.append(f"lab = {self.lab!r} must be an object of lab imperfections")
        if not isinstance(self.params, CraneParameters):
            problems.append(f"params = {self.params!r} must be an object of crane parameters")
        for name in ("dt", "duration", "dt_out", "max_substep", "step_deadline", "startup_timeout"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) or v <= 0:
                problems.append(f"{name} = {v!r} must be a positive finite number of seconds")
        if not problems:
            for name in ("duration", "dt_out"):
                ratio = getattr(self, name) / self.dt
                if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio) or round(ratio) < 1:
                    problems.append(
                        f"{name} = {getattr(self, name)!r} must be a whole number of dt = {self.dt!r}"
                    )
        if not problems and isinstance(self.lab, Lab):
            problems += _lab_problems(self)
        if not problems and self.specimen is not None:
            problems += _specimen_problems(self)
        if self.extrapolation is not None and (
            self.extrapolation not in (0, 1, 2) or isinstance(self.extrapolation, bool)
        ):
            problems.append(f"extrapolation = {self.extrapolation!r} must be 0, 1, 2 or null (the system's)")
        try:
            validate_name("run id", self.run_id)
        except ConfigError as e:
            problems += e.problems
        if problems:
            raise ConfigError(problems)

    @property
    def steps(self) -> int:
        return round(self.duration / self.dt)

    @property
    def state_every(self) -> int:
        return round(self.dt_out / self.dt)

    def force_extrapolation(self) -> int:
        """Order of the measured-force extrapolation: as configured, else 1 (second-order scheme), and 0
        for a split with two actuated interfaces (HS3) at dt > 1 ms, where order 1 lets large payload
        swings excite the boom (paper-notes N13)."""
        if self.extrapolation is not None:
            return self.extrapolation
        return 0 if len(get_split(self.system).cuts) > 1 and self.dt > 1e-3 * (1 + 1e-9) else 1

    def substeps(self) -> int:
        return max(1, math.ceil(self.dt / self.max_substep - 1e-9))

    def t(self, k: int) -> float:
        """t_k = k dt, computed from k (never accumulated)."""
        return k * self.dt

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["lab"] = self.lab.to_dict()
        d["specimen"] = self.specimen.to_dict() if self.specimen is not None else None
        return d

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))

    def hash(self) -> str:
        """sha256 of the canonical JSON: equal on every node of a run or the handshake fails."""
        return hashlib.sha256(self.to_json().encode()).hexdigest()[:16]

    def save(self, path: Path) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(self.to_dict(), indent=2, sort_keys=True) + "\n")

    @staticmethod
    def from_dict(data: Any) -> RunConfig:
        """Build from parsed JSON; every unknown key or bad value is reported at once."""
        if not isinstance(data, dict):
            raise ConfigError(f"run configuration must be a JSON object, got {type(data).__name__}")
        problems: list[str] = []
        top = {f.name for f in fields(RunConfig)}
        for k in data:
            if k not in top:
                problems.append(f"unknown key {k!r} (expected one of {', '.join(sorted(top))})")

        def section(key: str, default: Any, build: Any) -> Any:
            """data[key] built, or `default` if absent; its problems join the list."""
            if key not in data:
                return default
            try:
                return build(data[key])
            except ConfigError as e:
                problems.extend(e.problems)
                return default

        params = section(
            "params", CraneParameters(), lambda d: _build(CraneParameters, d, "params", problems)
        )
        limits = section("limits", Limits(), lambda d: _build(Limits, d, "limits", problems))
        lab = section("lab", Lab(), Lab.from_dict)
        structure = section(  # null: the crane
            "structure",
            None,
            lambda d: None if d is None else _build(LinearStructure, d, "structure", problems),
        )
        specimen = section(  # null: the built-in physical substructure
            "specimen", None, lambda d: None if d is None else FmuMapping.from_dict(d, "specimen")
        )
        if "run_id" not in data:
            problems.append("missing key 'run_id'")
        if problems:
            raise ConfigError(problems)
        built = ("params", "limits", "lab", "structure", "specimen")
        kwargs = {k: v for k, v in data.items() if k not in built}
        return RunConfig(
            **kwargs, limits=limits, lab=lab, params=params, structure=structure, specimen=specimen
        )

    @staticmethod
    def load(path: Path) -> RunConfig:
        try:
            data = json.loads(Path(path).read_text(encoding="utf-8"))
        except json.JSONDecodeError as e:
            raise ConfigError(f"{path}: not valid JSON ({e.msg} at line {e.lineno})") from None
        except UnicodeDecodeError:
            raise ConfigError(f"{path}: not UTF-8 text (expected a run's config.json)") from None
        return RunConfig.from_dict(data)

    def with_changes(self, **changes: Any) -> RunConfig:
        return replace(self, **changes)


def _build(cls: Any, data: Any, where: str, problems: list[str]) -> Any:
    if not isinstance(data, dict):
        problems.append(f"{where} must be an object, got {data!r}")
        return cls()
    known = {f.name: f for f in fields(cls)}
    kwargs: dict[str, Any] = {}
    for k, v in data.items():
        if k not in known:
            problems.append(f"unknown key {f'{where}.{k}'!r} (expected one of {', '.join(known)})")
            continue
        default = getattr(cls(), k) if not is_dataclass(cls) or k in known else None
        if is_dataclass(default):
            kwargs[k] = _build(type(default), v, f"{where}.{k}", problems)
        elif isinstance(default, tuple):
            kwargs[k] = tuple(v) if isinstance(v, list) else v
        else:
            kwargs[k] = v
    return cls(**kwargs)


def _lab_problems(config: RunConfig) -> list[str]:
    """What the lab settings get wrong for this run: channels of joints it does not cut, filters
    beyond the sampling rate's Nyquist frequency."""
    lab, out = config.lab, []
    cuts = {c.joint for c in get_split(config.system).cuts}
    for joint in sorted(lab.joints() - cuts):
        out.append(
            f"lab.channels: {config.system} has no cut joint {joint!r} "
            f"(expected one of {', '.join(sorted(cuts)) or 'none'})"
        )
    nyquist = 0.5 / config.dt
    for name, ch in (
        ("default", lab.default),
        *((f"channels.{n}", lab.resolved(n)) for n, _ in lab.channels),
    ):
        if ch.force_filter is not None and ch.force_filter >= nyquist:
            out.append(
                f"lab.{name}.force_filter = {ch.force_filter!r} Hz must be below the Nyquist "
                f"frequency {nyquist:g} Hz of dt = {config.dt!r}"
            )
    return out


def _specimen_problems(config: RunConfig) -> list[str]:
    """What the specimen's mapping gets wrong about this run's physical role (no FMU opened here: that is
    `hybridlab.nodes.roles.fmu.resolve`, before the run starts)."""
    spec = config.specimen
    if not isinstance(spec, FmuMapping):
        return [f"specimen = {spec!r} must be an FMU mapping {{fmu, inputs, outputs, parameters}}"]
    plan = plan_of(config.system)
    if "physical" not in plan.roles:
        return [f"specimen: {config.system} has no physical role"]
    joints = tuple(j for s in plan.inputs("physical") if s.kind == "achieved" for j in s.joints)
    return spec.interface_problems("specimen", joints, "specimen")


def new_run_id(system: str) -> str:
    """A fresh run id: system, UTC time and 4 random hex digits (two runs at once never share keys)."""
    return f"{system}-{time.strftime('%Y%m%dT%H%M%S', time.gmtime())}-{secrets.token_hex(2)}"
