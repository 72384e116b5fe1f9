"""A co-simulation FMU stepped in the lockstep, through FMPy: FMI 2.0 and 3.0.

`FmuUnit` is one instance: its parameters set from the mapping, its inputs set and its `doStep(t_k, dt)`
taken once per lockstep step, its outputs read at t_{k+1}. It knows nothing of roles or messages; the
specimen node (`hybridlab.nodes.roles.fmu_specimen`) and the actuator's channels
(`hybridlab.nodes.roles.actuator_lab`) wrap it. `inspect` reads an FMU's modelDescription and lists every
problem of a mapping against it (ConfigError); `resolve` pins the model (name, guid, version) into the
mapping when a run is configured.

Over a step an input is a polynomial in the time s since t_k (`hybridlab.nodes.roles.inputs`). An FMI 2.0
FMU that declares canInterpolateInputs gets its derivatives at t_k (fmi2SetRealInputDerivatives, up to
order 5), so it follows the same polynomial as the built-in kernels; any other FMU holds the inputs set
at t_k over the step (FMI's default). After the step, the inputs at t_{k+1} are set before the outputs
are read, so an output that feeds through from an input (a load cell on a driven specimen) is that of
t_{k+1}.
"""

from __future__ import annotations

import atexit
import ctypes
import math
import shutil
import tempfile
import zipfile
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from hybridlab.config.fmu_mapping import FmuMapping, FmuModel, Kind, check_model
from hybridlab.config.run import RunConfig
from hybridlab.errors import ConfigError, RunError
from hybridlab.mechanics.splits import get_split

MAX_ORDER = 5  # highest input derivative set (the lockstep's polynomials are quintic)
_FACTORIAL = (1.0, 1.0, 2.0, 6.0, 24.0, 120.0)
_EXTRACTED: dict[tuple[str, int, int], str] = {}  # (path, size, mtime) -> unzip folder, shared by instances
_LIVE: list[FmuUnit] = []


def _fmpy() -> Any:
    try:
        import fmpy  # lazy: FMPy loads only for a run with an FMU
    except ImportError:  # (a dependency of hybridlab: only a broken install lacks it)
        raise ConfigError("FMPy is not installed: pip install fmpy") from None
    return fmpy


def inspect(mapping: FmuMapping, kind: Kind, channels: tuple[str, ...], where: str) -> Any:
    """The FMU's modelDescription, after checking `mapping` against it; ConfigError lists every problem,
    each naming the FMU."""
    fmpy = _fmpy()
    path = Path(mapping.fmu)
    label = mapping.label
    if not path.is_file():
        raise ConfigError(f"{where}: {label}: no such file {mapping.fmu}")
    try:
        md = fmpy.read_model_description(str(path), validate=False)
        platforms = list(fmpy.supported_platforms(str(path)))
    except (zipfile.BadZipFile, KeyError) as e:
        raise ConfigError(f"{where}: {label}: not an FMU ({e})") from None
    except Exception as e:  # FMPy raises plain Exception (and lxml's errors) for a malformed description
        raise ConfigError(f"{where}: {label}: unreadable modelDescription.xml ({e})") from None
    problems = check_model(mapping, md, platforms, str(fmpy.platform), kind, channels, where)
    if problems:
        raise ConfigError([f"{where}: {p}" for p in problems])
    return md


def resolve(mapping: FmuMapping, kind: Kind, channels: tuple[str, ...], where: str) -> FmuMapping:
    """`mapping` checked against its FMU and pinned to it (`model`: name, guid, version, FMI version)."""
    md = inspect(mapping, kind, channels, where)
    model = FmuModel(md.modelName, md.guid, md.version or "", md.fmiVersion)
    return replace(mapping, model=model)


def _unzip(path: Path) -> str:
    st = path.stat()
    key = (str(path.resolve()), st.st_size, st.st_mtime_ns)
    folder = _EXTRACTED.get(key)
    if folder is None:
        folder = tempfile.mkdtemp(prefix=f"hybridlab-fmu-{path.stem}-")
        _fmpy().extract(str(path), folder)
        _EXTRACTED[key] = folder
    return folder


class FmuUnit:
    """One instantiated co-simulation FMU with the mapping's inputs and outputs as arrays.

    inputs: the mapping's input ports in order (`set_inputs` takes one value each); outputs likewise
    (`outputs` returns one value each). `name` is the instance name (e.g. the channel it drives)."""

    def __init__(self, mapping: FmuMapping, kind: Kind, channels: tuple[str, ...], where: str, name: str):
        md = inspect(mapping, kind, channels, where)
        self.mapping, self.label = mapping, f"fmu {md.modelName} ({Path(mapping.fmu).name}) [{name}]"
        self.model = FmuModel(md.modelName, md.guid, md.version or "", md.fmiVersion)
        self.fmi3 = md.fmiVersion.startswith("3")
        variables = {v.name: v for v in md.modelVariables}
        vr = {n: int(v.valueReference) for n, v in variables.items()}
        self.in_vr = [vr[p.variable] for p in mapping.inputs]
        self.out_vr = [vr[p.variable] for p in mapping.outputs]
        self.state_vr = {c: vr[v] for c, v in mapping.state}
        cs = md.coSimulation
        self.interpolates = bool(getattr(cs, "canInterpolateInputs", False)) and not self.fmi3
        from fmpy.fmi1 import FMICallException  # lazy: FMPy loads only for a run with an FMU

        folder = _unzip(Path(mapping.fmu))
        try:
            if self.fmi3:
                from fmpy.fmi3 import FMU3Slave  # lazy: as FMICallException

                self.fmu: Any = FMU3Slave(
                    guid=md.guid, unzipDirectory=folder, modelIdentifier=cs.modelIdentifier, instanceName=name
                )
                self.fmu.instantiate()
                self.fmu.enterInitializationMode(startTime=0.0)
                self._set_many([vr[n] for n, _ in mapping.parameters], [v for _, v in mapping.parameters])
                self.fmu.exitInitializationMode()
            else:
                from fmpy.fmi2 import FMU2Slave  # lazy: as FMICallException

                self.fmu = FMU2Slave(
                    guid=md.guid, unzipDirectory=folder, modelIdentifier=cs.modelIdentifier, instanceName=name
                )
                self.fmu.instantiate()
                self.fmu.setupExperiment(startTime=0.0)
                self.fmu.enterInitializationMode()
                self._set_many([vr[n] for n, _ in mapping.parameters], [v for _, v in mapping.parameters])
                self.fmu.exitInitializationMode()
        except FMICallException as e:
            raise ConfigError(f"{where}: {self.label}: initialization failed ({e})") from None
        except OSError as e:
            raise ConfigError(f"{where}: {self.label}: its binary does not load ({e})") from None
        self.closed = False
        _LIVE.append(self)
        # per-step calls go straight to the C functions with buffers made once (FMPy's convenience
        # methods build ctypes arrays on every call)
        n_in, n_out = len(self.in_vr), len(self.out_vr)
        self._in_vr = (ctypes.c_uint32 * max(1, n_in))(*self.in_vr)
        self._out_vr = (ctypes.c_uint32 * max(1, n_out))(*self.out_vr)
        self._in = np.zeros(max(1, n_in))
        self._out = np.zeros(max(1, n_out))
        self._in_p = self._in.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
        self._out_p = self._out.ctypes.data_as(ctypes.POINTER(ctypes.c_double))
        orders = MAX_ORDER * n_in
        self._der_vr = (ctypes.c_uint32 * max(1, orders))(*[v for _ in range(MAX_ORDER) for v in self.in_vr])
        self._der_order = (ctypes.c_int * max(1, orders))(
            *[o for o in range(1, MAX_ORDER + 1) for _ in range(n_in)]
        )
        self._der = np.zeros(max(1, orders))
        self._der_p = self._der.ctypes.data_as(ctypes.POINTER(ctypes.c_double))

    def _set_many(self, vrs: list[int], values: list[float]) -> None:
        if vrs:
            (self.fmu.setFloat64 if self.fmi3 else self.fmu.setReal)(vrs, values)

    def _call(self, what: str, t: float, f: Any, *args: Any) -> None:
        try:
            f(self.fmu.component, *args)
        except Exception as e:  # FMPy's FMICallException: the FMU returned error or fatal
            raise RunError(f"{self.label}: {what} at t = {t:.6g} s failed ({e})") from None

    def set_inputs(self, values: np.ndarray, t: float) -> None:
        """The mapped inputs' values (one per input port)."""
        n = len(self.in_vr)
        if not n:
            return
        self._in[:n] = values
        if self.fmi3:
            self._call("fmi3SetFloat64", t, self.fmu.fmi3SetFloat64, self._in_vr, n, self._in_p, n)
        else:
            self._call("fmi2SetReal", t, self.fmu.fmi2SetReal, self._in_vr, n, self._in_p)

    def set_polynomials(self, coef: np.ndarray, t: float) -> None:
        """The inputs over the coming step, coef (n_in, 6): sum_j coef[i, j] s^j. Sets the value at s = 0
        and, if the FMU interpolates inputs, the derivatives j! coef[i, j] at s = 0."""
        self.set_inputs(coef[:, 0], t)
        n = len(self.in_vr)
        if not self.interpolates or not n:
            return
        for o in range(1, MAX_ORDER + 1):
            self._der[(o - 1) * n : o * n] = coef[:, o] * _FACTORIAL[o]
        self._call(
            "fmi2SetRealInputDerivatives", t, self.fmu.fmi2SetRealInputDerivatives,
            self._der_vr, MAX_ORDER * n, self._der_order, self._der_p,
        )  # fmt: skip

    def do_step(self, t: float, dt: float) -> None:
        """doStep(t, dt); RunError naming the FMU if it fails or asks to end the simulation."""
        if not self.fmi3:
            self._call("doStep", t, self.fmu.fmi2DoStep, t, dt, 1)
            return
        try:
            _event, terminate, early, _last = self.fmu.doStep(t, dt)
        except Exception as e:
            raise RunError(f"{self.label}: doStep at t = {t:.6g} s failed ({e})") from None
        if terminate or early:
            raise RunError(f"{self.label}: doStep at t = {t:.6g} s ended early (terminateSimulation)")

    def outputs(self, t: float) -> np.ndarray:
        """The mapped outputs (a copy), each checked finite: RunError names the first that is not."""
        n = len(self.out_vr)
        if self.fmi3:
            self._call("fmi3GetFloat64", t, self.fmu.fmi3GetFloat64, self._out_vr, n, self._out_p, n)
        elif n:
            self._call("fmi2GetReal", t, self.fmu.fmi2GetReal, self._out_vr, n, self._out_p)
        out = self._out[:n].copy()
        if not math.isfinite(sum(out.tolist())):
            i = next(i for i, v in enumerate(out) if not math.isfinite(v))
            p = self.mapping.outputs[i]
            raise RunError(f"{self.label}: output {p.variable} ({p.interface}) is {out[i]} at t = {t:.6g} s")
        return out

    def read(self, vrs: list[int]) -> np.ndarray:
        """Any Real variables by value reference (for the recorded state)."""
        if not vrs:
            return np.zeros(0)
        values = (self.fmu.getFloat64 if self.fmi3 else self.fmu.getReal)(vrs)
        return np.asarray(values, dtype=float)

    def close(self) -> None:
        if self.closed:
            return
        self.closed = True
        try:
            self.fmu.terminate()
            self.fmu.freeInstance()
        except Exception:  # (a unit that failed is closed as far as it can be)
            pass


@atexit.register
def _cleanup() -> None:
    for unit in _LIVE:
        unit.close()
    _LIVE.clear()
    for folder in _EXTRACTED.values():
        shutil.rmtree(folder, ignore_errors=True)
    _EXTRACTED.clear()


def resolve_run(config: RunConfig) -> RunConfig:
    """`config` with every FMU it names checked against its modelDescription and pinned (`resolve`),
    their paths absolute: the specimen and every channel whose actuator is an FMU. ConfigError lists
    the problems of all of them at once. A run without FMUs comes back unchanged."""
    problems: list[str] = []

    def pinned(mapping: FmuMapping, kind: Kind, channels: tuple[str, ...], where: str) -> FmuMapping:
        absolute = replace(mapping, fmu=str(Path(mapping.fmu).resolve()))
        try:
            return resolve(absolute, kind, channels, where)
        except ConfigError as e:
            problems.extend(e.problems)
            return mapping

    changes: dict[str, Any] = {}
    if config.specimen is not None:
        changes["specimen"] = pinned(config.specimen, "specimen", (), "specimen")
    lab = config.lab
    own = {n for n, given in lab.channels if "fmu" in dict(given)}  # channels naming their own FMU
    cuts = [c.joint for c in get_split(config.system).cuts]
    default_on = tuple(
        sorted(
            {
                c
                for j in cuts
                for c in ("x", "y", "delta")
                if f"{j}.{c}" not in own and lab.channel(j, c).actuator == "fmu"
            }
        )
    )
    if lab.default.fmu is not None and lab.default.actuator == "fmu" and default_on:
        default = replace(lab.default, fmu=pinned(lab.default.fmu, "actuator", default_on, "lab.default.fmu"))
        lab = replace(lab, default=default)
    channels = []
    for name, named in lab.channels:  # the settings each channel names over the default
        given = dict(named)
        if given.get("fmu") is not None and lab.resolved(name).actuator == "fmu":
            where = f"lab.channels.{name}.fmu"
            given["fmu"] = pinned(given["fmu"], "actuator", (name.partition(".")[2],), where)
        channels.append((name, tuple(sorted(given.items()))))
    if problems:
        raise ConfigError(problems)
    lab = replace(lab, channels=tuple(channels))
    if lab != config.lab:
        changes["lab"] = lab
    return config.with_changes(**changes) if changes else config
