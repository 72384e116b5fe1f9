"""The kinds of actuator a channel of the actuator node may have, one class each behind one interface
(as OpenFresco's Control classes): the paper's PI controller and spring-mass-damper (Eqs. 73-74,
`hybridlab.mechanics.actuator`), the RTHS benchmark's servo-hydraulic loop
(`hybridlab.mechanics.servo_hydraulic`) and a co-simulation FMU of one channel's plant
(`hybridlab.nodes.roles.fmu`). The lab configuration names a kind per channel (`ChannelLab.actuator`,
one of `hybridlab.config.lab.ACTUATORS`); a new kind is a subclass of ActuatorKind whose `name` is
added to ACTUATORS.

Every kind drives its columns of the node's buffers (`Bench`): per column (x, y, delta of each cut
joint) the achieved pose u_p [m or rad] and rate w and the PI integral z (`Bench.x`, (3, columns)),
and the achieved acceleration (`Bench.acc`). A kind that is `in_stroke` follows the stroke command
(the pose less the pose it was installed at, `Bench.offset`, as a lab zeroes its actuators with the
specimen in place) and its pose is its stroke plus that offset; any other follows the pose itself.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from hybridlab.config.fmu_mapping import ACTUATOR_OUTPUTS
from hybridlab.config.lab import ChannelLab, Lab
from hybridlab.interface.messages import CHANNELS
from hybridlab.mechanics import servo_hydraulic as servo
from hybridlab.mechanics.actuator import advance, pi_smd_acceleration
from hybridlab.nodes.roles import inputs as poly
from hybridlab.nodes.roles.fmu import FmuUnit


@dataclass
class Bench:
    """The actuator node's channels, as every kind sees them (columns: 3 per cut joint, x, y, delta).

    x (3, columns): u_p, w, z, and acc (columns,): u_p'', both written in place by the kinds; offset,
    start_v (columns,): the command (pose) and its rate at t = 0; gains: (m_a, c_a, k_a, k_p, k_i);
    substeps: RK4 sub-steps per step of dt [s]; lab, settings, names: the lab configuration, and each
    column's settings and name "<joint>.<channel>"."""

    x: np.ndarray
    acc: np.ndarray
    offset: np.ndarray
    start_v: np.ndarray
    gains: np.ndarray
    dt: float
    substeps: int
    lab: Lab
    settings: tuple[ChannelLab, ...]
    names: tuple[str, ...]


class ActuatorKind(ABC):
    """The actuators of one kind among the node's columns (`cols`, sorted), stepped on the command
    polynomials of the controller (n, poly.N_COEF) over one step."""

    name: ClassVar[str]  # as the lab configuration names it
    in_stroke: ClassVar[bool]  # commanded and reporting in stroke (True) or in pose (False)
    kinds: ClassVar[dict[str, type[ActuatorKind]]] = {}  # every kind by name, in definition order

    def __init_subclass__(cls, **kwargs: object) -> None:
        super().__init_subclass__(**kwargs)
        if "name" in cls.__dict__:  # (a named kind, not a base of kinds)
            ActuatorKind.kinds[cls.name] = cls

    def __init__(self, bench: Bench, cols: np.ndarray) -> None:
        self.bench, self.cols = bench, cols

    @abstractmethod
    def initial(self, cols: np.ndarray, u: np.ndarray, v: np.ndarray) -> None:
        """Write the acceleration at t = 0 of `cols` (some of self.cols) on the command pose u and
        rate v (cols,) at t = 0."""

    @abstractmethod
    def advance(self, k: int, cols: np.ndarray, coef: np.ndarray) -> None:
        """Step `cols` (some of self.cols) over step k on their command polynomials `coef`."""

    @property
    def state_names(self) -> tuple[str, ...]:
        """Names of the states of its own that the kind adds to the node's state (beyond u_p, w, z)."""
        return ()

    def state(self) -> np.ndarray:
        return np.zeros(0)


class InStroke(ActuatorKind):
    """A kind commanded in its stroke: its outputs (stroke, rate, acceleration) at t = 0 are `start`
    (3, len(cols)), its pose the stroke plus the offset."""

    in_stroke = True
    start: np.ndarray

    def initial(self, cols: np.ndarray, u: np.ndarray, v: np.ndarray) -> None:
        self.bench.acc[cols] = self.start[2, np.searchsorted(self.cols, cols)]

    def _set_stroke(self, cols: np.ndarray, out: np.ndarray) -> None:
        """Write (stroke, rate, acceleration) (3, len(cols)) of `cols`."""
        b = self.bench
        b.x[0, cols] = out[0] + b.offset[cols]
        b.x[1, cols] = out[1]
        b.acc[cols] = out[2]


class PiSpringMassDamper(ActuatorKind):
    """The paper's actuator: a PI controller on a spring-mass-damper (Eqs. 73-74), its states u_p, w,
    z in the node's buffer, RK4 in `substeps` sub-steps (`mechanics.actuator.advance`)."""

    name = "pi-smd"
    in_stroke = False

    def __init__(self, bench: Bench, cols: np.ndarray) -> None:
        super().__init__(bench, cols)
        # compile (or load from numba's cache) before the run, not during its first step
        n = bench.x.shape[1]
        advance(bench.dt, 1, bench.x.copy(), np.zeros((n, poly.N_COEF)), bench.gains, bench.acc.copy())

    def initial(self, cols: np.ndarray, u: np.ndarray, v: np.ndarray) -> None:
        x, acc, g = self.bench.x, self.bench.acc, self.bench.gains
        for n, c in enumerate(cols):
            acc[c] = pi_smd_acceleration(u[n], v[n], x[0, c], x[1, c], x[2, c], *g)

    def advance(self, k: int, cols: np.ndarray, coef: np.ndarray) -> None:
        b = self.bench
        if len(cols) == b.x.shape[1]:  # every column: in place
            advance(b.dt, b.substeps, b.x, coef, b.gains, b.acc)
        else:
            x, acc = np.ascontiguousarray(b.x[:, cols]), np.empty(len(cols))
            advance(b.dt, b.substeps, x, np.ascontiguousarray(coef), b.gains, acc)
            b.x[:, cols], b.acc[cols] = x, acc


class ServoHydraulic(InStroke):
    """The RTHS benchmark's servo-valve, chamber and control-structure interaction, one loop per column
    (`mechanics.servo_hydraulic`, the lab's `servo` parameters), at rest on its command at t = 0."""

    name = "servo-hydraulic"

    def __init__(self, bench: Bench, cols: np.ndarray) -> None:
        super().__init__(bench, cols)
        self.A, self.B, self.C = servo.state_space(bench.lab.servo)
        self.xs = np.zeros((servo.N_STATE, len(cols)))
        for n, col in enumerate(cols):  # at rest on its command (relative: at 0, moving at v0)
            self.xs[:, n] = servo.rest_on_ramp(self.A, self.B, 0.0, bench.start_v[col])
        self.start = self.C @ self.xs
        self._set_stroke(cols, self.start)
        # compile (or load from numba's cache) before the run, not during its first step
        x = np.zeros((servo.N_STATE, 1))
        servo.advance(1e-3, 1, x, np.zeros((1, poly.N_COEF)), self.A, self.B, self.C, np.empty((3, 1)))

    def advance(self, k: int, cols: np.ndarray, coef: np.ndarray) -> None:
        b = self.bench
        where = np.searchsorted(self.cols, cols)
        x = np.ascontiguousarray(self.xs[:, where])
        out = np.empty((3, len(where)))
        servo.advance(b.dt, b.substeps, x, np.ascontiguousarray(coef), self.A, self.B, self.C, out)
        self.xs[:, where] = x
        self._set_stroke(cols, out)

    @property
    def state_names(self) -> tuple[str, ...]:
        names = self.bench.names
        return tuple(f"{names[c]}.servo_{v}" for v in servo.STATE_NAMES for c in self.cols)

    def state(self) -> np.ndarray:
        return self.xs.reshape(-1)


class FmuActuator(InStroke):
    """Each column's plant as a co-simulation FMU (its `fmu` mapping): the stroke command's polynomial
    in, (stroke, rate, acceleration) out, in the channel's unit; the FMU's states are its own."""

    name = "fmu"

    def __init__(self, bench: Bench, cols: np.ndarray) -> None:
        super().__init__(bench, cols)
        self.units = [self._unit(bench.settings[c], bench.names[c], CHANNELS[c % 3]) for c in cols]
        self.start = np.zeros((3, len(cols)))
        for n, (unit, order) in enumerate(self.units):  # resting on a zero stroke command
            unit.set_inputs(np.zeros(1), 0.0)
            self.start[:, n] = unit.outputs(0.0)[order]
        self._set_stroke(cols, self.start)

    @staticmethod
    def _unit(setting: ChannelLab, name: str, channel: str) -> tuple[FmuUnit, list[int]]:
        """The FMU of one channel and where its outputs (stroke, rate, acceleration) are."""
        assert setting.fmu is not None
        unit = FmuUnit(setting.fmu, "actuator", (channel,), f"lab channel {name}", name)
        ports = setting.fmu.outputs
        return unit, [next(i for i, p in enumerate(ports) if p.interface == q) for q in ACTUATOR_OUTPUTS]

    def advance(self, k: int, cols: np.ndarray, coef: np.ndarray) -> None:
        dt = self.bench.dt
        t = k * dt
        out = np.empty((3, len(cols)))
        for n, where in enumerate(np.searchsorted(self.cols, cols)):
            unit, order = self.units[where]
            c = coef[n][None, :]
            unit.set_polynomials(c, t)
            unit.do_step(t, dt)
            unit.set_inputs(np.array([poly.value(c, dt)[0]]), t + dt)
            out[:, n] = unit.outputs(t + dt)[order]
        self._set_stroke(cols, out)


def kinds_of(bench: Bench) -> list[ActuatorKind]:
    """One ActuatorKind per kind the settings name, each with its columns, in ActuatorKind.kinds' order."""
    out = []
    for name, kind in ActuatorKind.kinds.items():
        cols = np.array([i for i, s in enumerate(bench.settings) if s.actuator == name], dtype=int)
        if cols.size:
            out.append(kind(bench, cols))
    return out


__all__ = [
    "ActuatorKind",
    "Bench",
    "FmuActuator",
    "InStroke",
    "PiSpringMassDamper",
    "ServoHydraulic",
    "kinds_of",
]
