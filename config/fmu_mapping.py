"""Which variables of a co-simulation FMU are a lab role's interface, as part of the run
configuration, and the check of that mapping against the FMU's modelDescription.

Two kinds of role take an FMU:

- a **specimen** (the physical role): its inputs are the achieved motion of the joints it follows,
  `<joint>.<x|y|delta>` [m, rad], `..._d` [m/s, rad/s] and `..._dd` [m/s2, rad/s2]; its outputs are the
  load cells `<joint>.<F_x|F_y|M_z>` [N, N.m] (a channel it does not map reads 0: it carries no load);
  `state` names the FMU variables that are the substructure's coordinates and rates (`x_P`, `x_P_d`),
  so the run's norms apply (unmapped ones are NaN);
- an **actuator** (one channel's plant): its input is `command`, the desired stroke (the channel's
  pose less its pose at t = 0, paper-notes N16), and its outputs `achieved`, `achieved_d`,
  `achieved_dd`, the achieved stroke, rate and acceleration, in the channel's unit (m or rad).

A unit is SI in FMI's notation ("m", "m/s", "m/s2", "rad", "N", "N.m"). The mapping's own unit, if given,
and the FMU's declared unit, if it declares one, must both be the interface's. Nothing here imports
FMPy: `check_model` takes the modelDescription that `hybridlab.nodes.roles.fmu` reads.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from hybridlab.errors import ConfigError
from hybridlab.jsonfile import read_json

Kind = Literal["specimen", "actuator"]
CHANNELS = ("x", "y", "delta")
FORCES = ("F_x", "F_y", "M_z")
ACTUATOR_INPUTS = ("command",)
ACTUATOR_OUTPUTS = ("achieved", "achieved_d", "achieved_dd")
FMI_VERSIONS = ("2.0", "3.0")
_TRANSLATION = {"": "m", "_d": "m/s", "_dd": "m/s2"}
_ROTATION = {"": "rad", "_d": "rad/s", "_dd": "rad/s2"}


@dataclass(frozen=True)
class Port:
    """One interface quantity and the FMU variable that carries it; unit None: the interface's."""

    variable: str
    interface: str
    unit: str | None = None


@dataclass(frozen=True)
class FmuModel:
    """What the modelDescription says the FMU is: its modelName, guid, version and fmiVersion."""

    name: str
    guid: str
    version: str = ""
    fmi_version: str = ""


@dataclass(frozen=True)
class FmuMapping:
    """An FMU as a role: the file, its interface ports, the parameters to set (name -> value) and, for a
    specimen, the coordinates it reports (coordinate -> FMU variable). `model` pins the FMU: filled in
    when the run is configured (`hybridlab.nodes.roles.fmu.resolve`), so every node and the recording agree on
    which FMU ran."""

    fmu: str
    inputs: tuple[Port, ...] = ()
    outputs: tuple[Port, ...] = ()
    parameters: tuple[tuple[str, float], ...] = ()
    state: tuple[tuple[str, str], ...] = ()
    model: FmuModel | None = None

    def __post_init__(self) -> None:
        # one order for each (by name), that of the mapping's JSON form with sorted keys
        for name in ("inputs", "outputs"):
            object.__setattr__(self, name, tuple(sorted(getattr(self, name), key=lambda p: p.variable)))
        for name in ("parameters", "state"):
            object.__setattr__(self, name, tuple(sorted(getattr(self, name))))

    @property
    def label(self) -> str:
        """How a message names this FMU: its model name (once known) and its file."""
        name = self.model.name if self.model is not None else Path(self.fmu).stem
        return f"fmu {name} ({Path(self.fmu).name})"

    def to_dict(self) -> dict[str, Any]:
        def ports(ps: tuple[Port, ...]) -> dict[str, Any]:
            return {
                p.variable: {"interface": p.interface, **({"unit": p.unit} if p.unit is not None else {})}
                for p in ps
            }

        d: dict[str, Any] = {
            "fmu": self.fmu,
            "inputs": ports(self.inputs),
            "outputs": ports(self.outputs),
            "parameters": dict(self.parameters),
        }
        if self.state:
            d["state"] = dict(self.state)
        if self.model is not None:
            m = self.model
            d["model"] = {"name": m.name, "guid": m.guid, "version": m.version, "fmi_version": m.fmi_version}
        return d

    @staticmethod
    def from_dict(data: Any, where: str, base: Path | None = None) -> FmuMapping:
        """Build from parsed JSON, every problem of its shape at once (ConfigError). A relative `fmu`
        path is taken from `base` (the mapping file's folder) when given."""
        problems: list[str] = []
        if not isinstance(data, dict):
            raise ConfigError(f"{where} must be an object {{fmu, inputs, outputs, parameters}}, got {data!r}")
        known = ("fmu", "inputs", "outputs", "parameters", "state", "model")
        for k in data:
            if k not in known:
                problems.append(f"unknown key {f'{where}.{k}'!r} (expected one of {', '.join(known)})")
        fmu = data.get("fmu")
        if not isinstance(fmu, str) or not fmu:
            problems.append(f"{where}.fmu = {fmu!r} must be the path of an .fmu file")
            fmu = ""
        elif base is not None and not Path(fmu).is_absolute():
            fmu = str((base / fmu).resolve())

        def ports(key: str) -> tuple[Port, ...]:
            raw = data.get(key, {})
            if not isinstance(raw, dict):
                problems.append(f"{where}.{key} must be an object of FMU variable -> {{interface, unit}}")
                return ()
            out = []
            for var, spec in raw.items():
                w = f"{where}.{key}.{var}"
                if not isinstance(spec, dict) or set(spec) - {"interface", "unit"} or "interface" not in spec:
                    problems.append(f"{w} = {spec!r} must be an object {{interface, unit}}")
                    continue
                iface, unit = spec["interface"], spec.get("unit")
                if not isinstance(iface, str) or (unit is not None and not isinstance(unit, str)):
                    problems.append(f"{w}: interface and unit must be strings")
                    continue
                out.append(Port(str(var), iface, unit))
            return tuple(out)

        inputs, outputs = ports("inputs"), ports("outputs")
        params = data.get("parameters", {})
        if not isinstance(params, dict):
            problems.append(f"{where}.parameters must be an object of name -> number")
            params = {}
        for name, v in params.items():
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                problems.append(f"{where}.parameters.{name} = {v!r} must be a finite number")
        state = data.get("state", {})
        if not isinstance(state, dict) or not all(isinstance(v, str) for v in state.values()):
            problems.append(f"{where}.state must be an object of coordinate -> FMU variable")
            state = {}
        model = None
        if "model" in data:
            m = data["model"]
            keys = {"name", "guid", "version", "fmi_version"}
            if not isinstance(m, dict) or set(m) - keys or not {"name", "guid"} <= set(m):
                problems.append(
                    f"{where}.model = {m!r} must be an object {{name, guid, version, fmi_version}}"
                )
            else:
                model = FmuModel(**{k: str(v) for k, v in m.items()})
        if problems:
            raise ConfigError(problems)
        return FmuMapping(
            fmu,
            inputs,
            outputs,
            tuple((str(k), float(v)) for k, v in params.items()),
            tuple((str(k), str(v)) for k, v in state.items()),
            model,
        )

    @staticmethod
    def load(path: Path, where: str) -> FmuMapping:
        """A mapping file (JSON); its `fmu` path is relative to the file's folder."""
        return FmuMapping.from_dict(read_json(path, where), where, base=Path(path).resolve().parent)

    def interface_problems(self, kind: Kind, joints: tuple[str, ...], where: str) -> list[str]:
        """What the mapping gets wrong about the role's interface (no FMU needed): unknown interface
        names, units that are not the interface's, a port mapped twice, outputs the role needs."""
        out: list[str] = []
        units = interface_units(kind, joints)
        for what, ports in (("inputs", self.inputs), ("outputs", self.outputs)):
            allowed = {n: u for n, (direction, u) in units.items() if direction == what}
            seen: set[str] = set()
            for p in ports:
                w = f"{where}.{what}.{p.variable}"
                if p.interface not in allowed:
                    out.append(
                        f"{w}: interface {p.interface!r} is not an {what[:-1]} of the {kind} "
                        f"(expected one of {', '.join(allowed)})"
                    )
                    continue
                if p.interface in seen:
                    out.append(f"{w}: interface {p.interface!r} is mapped twice")
                seen.add(p.interface)
                want = allowed[p.interface]
                if p.unit is not None and want is not None and p.unit != want:
                    out.append(f"{w}: unit {p.unit!r}, but {p.interface} is in {want!r}")
        mapped_out = {p.interface for p in self.outputs}
        if kind == "actuator":
            missing = [q for q in ACTUATOR_OUTPUTS if q not in mapped_out]
            if missing:
                out.append(f"{where}.outputs: an actuator gives {', '.join(missing)} (not mapped)")
            if "command" not in {p.interface for p in self.inputs}:
                out.append(f"{where}.inputs: an actuator takes the command (not mapped)")
            if self.state:
                out.append(f"{where}.state: only a specimen reports coordinates")
        elif not mapped_out:
            out.append(f"{where}.outputs: a specimen gives at least one load cell force")
        return out


def interface_units(kind: Kind, joints: tuple[str, ...]) -> dict[str, tuple[str, str | None]]:
    """interface name -> ("inputs" | "outputs", its SI unit; None: the channel's, m or rad)."""
    if kind == "actuator":
        return {
            **{q: ("inputs", None) for q in ACTUATOR_INPUTS},
            **{q: ("outputs", None) for q in ACTUATOR_OUTPUTS},
        }
    out: dict[str, tuple[str, str | None]] = {}
    for j in joints:
        for c in CHANNELS:
            for suffix, unit in (_ROTATION if c == "delta" else _TRANSLATION).items():
                out[f"{j}.{c}{suffix}"] = ("inputs", unit)
        for f in FORCES:
            out[f"{j}.{f}"] = ("outputs", "N.m" if f == "M_z" else "N")
    return out


def specimen_unit(interface: str) -> str | None:
    """The SI unit of a specimen port "<joint>.<quantity>" (None: not a specimen port)."""
    _joint, _, q = interface.partition(".")
    return interface_units("specimen", ("j",)).get(f"j.{q}", ("", None))[1]


def channel_unit(interface: str, channel: str) -> str:
    """The SI unit of an actuator port on channel "x", "y" or "delta"."""
    units = _ROTATION if channel == "delta" else _TRANSLATION
    return units[interface[len("achieved") :] if interface.startswith("achieved") else ""]


def check_model(
    mapping: FmuMapping, md: Any, platforms: list[str], platform: str, kind: Kind,
    channels: tuple[str, ...], where: str,
) -> list[str]:  # fmt: skip
    """Every problem of `mapping` against the FMU's modelDescription `md` (FMPy's ModelDescription),
    each naming the FMU: its FMI version and interface, the platforms it has binaries for, and every
    variable's existence, type, causality and unit. `channels`: the channels an actuator FMU drives
    ("x", "y", "delta"; their units must agree with the FMU's declared ones)."""
    name = f"fmu {md.modelName} ({Path(mapping.fmu).name})"
    out: list[str] = []
    if md.fmiVersion not in FMI_VERSIONS:
        out.append(f"{name}: FMI {md.fmiVersion}, hybridlab steps FMI {' and '.join(FMI_VERSIONS)}")
    if md.coSimulation is None:
        out.append(f"{name}: a model-exchange-only FMU (no co-simulation interface); hybridlab steps "
                   "co-simulation FMUs, which bring their own solver")  # fmt: skip
    if platform not in platforms:
        have = ", ".join(p for p in platforms if p != "c-code") or "none"
        out.append(f"{name}: has binaries for {have}, not for this machine's {platform}")
    if mapping.model is not None and mapping.model.guid != md.guid:
        out.append(
            f"{name}: its guid {md.guid} is not the {mapping.model.guid} the run was configured with "
            "(the FMU file changed)"
        )
    variables = {v.name: v for v in md.modelVariables}
    real = ("Real", "Float64")
    for what, ports, causality in (
        ("inputs", mapping.inputs, "input"),
        ("outputs", mapping.outputs, "output"),
    ):
        for p in ports:
            v = variables.get(p.variable)
            w = f"{name}: {what} variable {p.variable!r}"
            if v is None:
                out.append(f"{w} is not in its modelDescription")
                continue
            if v.type not in real:
                out.append(f"{w} is {v.type}, not Real")
            if v.causality != causality:
                out.append(f"{w} has causality {v.causality}, not {causality}")
            declared = v.unit or (v.declaredType.unit if v.declaredType is not None else None)
            if not declared:
                continue
            if kind == "actuator":
                wanted = {channel_unit(p.interface, c) for c in channels}
            else:
                wanted = {specimen_unit(p.interface) or declared}
            if declared not in wanted:
                expected = " and ".join(sorted(wanted))
                out.append(f"{w} is in {declared!r}, {p.interface} in {expected!r}")
    for pname, _ in mapping.parameters:
        v = variables.get(pname)
        w = f"{name}: parameter {pname!r}"
        if v is None:
            out.append(f"{w} is not in its modelDescription")
            continue
        if v.type not in real:
            out.append(f"{w} is {v.type}, not Real")
        if v.causality != "parameter" or v.variability not in ("fixed", "tunable"):
            out.append(f"{w} has causality {v.causality} and variability {v.variability}, not a parameter")
    for coord, var in mapping.state:
        v = variables.get(var)
        if v is None:
            out.append(f"{name}: state {coord} -> variable {var!r} is not in its modelDescription")
        elif v.type not in real:
            out.append(f"{name}: state {coord} -> variable {var!r} is {v.type}, not Real")
    return out


def fmu_metadata(config_json: str | None) -> dict[str, dict[str, str]]:
    """MCAP metadata records of a run's FMUs: "fmu/<where>" -> file, modelName, guid, version,
    fmiVersion, from the configuration (JSON) that pinned them. Empty for a run without FMUs."""
    try:
        data = json.loads(config_json or "{}")
    except json.JSONDecodeError:
        return {}
    found: dict[str, dict[str, Any]] = {}
    if isinstance(data.get("specimen"), dict):
        found["physical"] = data["specimen"]
    lab = data.get("lab")
    lab = lab if isinstance(lab, dict) else {}
    channels = lab.get("channels")
    specs = [("default", lab.get("default")), *(channels.items() if isinstance(channels, dict) else ())]
    for where, spec in specs:
        if isinstance(spec, dict) and isinstance(spec.get("fmu"), dict):
            found[f"actuator.{where}"] = spec["fmu"]
    out = {}
    for where, m in found.items():
        model = m.get("model") or {}
        out[f"fmu/{where}"] = {
            "fmu": str(m.get("fmu", "")),
            "model_name": str(model.get("name", "")),
            "guid": str(model.get("guid", "")),
            "version": str(model.get("version", "")),
            "fmi_version": str(model.get("fmi_version", "")),
        }
    return out
