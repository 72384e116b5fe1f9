"""The generated equations of one system (RS, HS1, HS2, HS3) as a typed handle: layout, parameters,
consistent initial state. Pure Python around `hybridlab.mechanics.generated`; no sympy.

`system_of` is the one dispatch between the crane and a configured structure (a run's
`RunConfig.structure`, paper-notes N15): both handles give the nodes the same layout, parameter
vector, initial state and node equations (`node_module`).
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from functools import cache
from types import ModuleType
from typing import Literal, TypeAlias

import numpy as np

from hybridlab.errors import ConfigError
from hybridlab.mechanics.actuator import initial_state as actuator_initial_state
from hybridlab.mechanics.linear import LinearStructure, LinearSystem
from hybridlab.mechanics.parameters import CONSTRAINT_RATE, CraneParameters
from hybridlab.mechanics.splits import JOINTS, MEMBERS, SPLITS, Split, get_split

Side = Literal["C", "P"]


@dataclass(frozen=True)
class System:
    """One split's equations: y = (q, qd, actuator states); see the generated module's docstring."""

    split: Split
    module: ModuleType

    @property
    def name(self) -> str:
        return self.split.name

    @property
    def coordinates(self) -> tuple[str, ...]:
        return tuple(self.module.COORDINATES)

    @property
    def nq(self) -> int:
        return int(self.module.NQ)

    @property
    def n_state(self) -> int:
        return int(self.module.N_STATE)

    @property
    def observables(self) -> tuple[str, ...]:
        return tuple(self.module.OBSERVABLES)

    def parameter_vector(self, params: CraneParameters, *, A: float | None = None) -> np.ndarray:
        """Values in the order of the generated PARAMETERS; `A` overrides the excitation amplitude."""
        values = params.symbol_values() | {"omega_c": CONSTRAINT_RATE}
        if A is not None:
            values["A"] = A
        return np.array([values[n] for n in self.module.PARAMETERS], dtype=float)

    def sides(self, joint: str) -> dict[Side, str]:
        """Which side of `joint` ("upstream"/"downstream") is computational (C) and physical (P).

        For a joint that is not cut both sides are one pose and both keys map to "upstream".
        """
        j = JOINTS.index(joint)
        if joint not in {c.joint for c in self.split.cuts}:
            return {"C": "upstream", "P": "upstream"}
        up = self.split.side(MEMBERS[j])
        return {up: "upstream", ("P" if up == "C" else "C"): "downstream"}

    def initial_state(self, params: CraneParameters, *, A: float | None = None) -> np.ndarray:
        """Table A.5 on the reference crane, carried to this split so that both sides of every cut agree
        at t = 0 and every actuator starts at rest on its command (paper-notes N4, N5)."""
        ic = params.initial
        named = {"dR": ic.R - params.lengths.R_0, "phi": ic.phi, "theta": ic.theta}
        if self.name != "RS":
            rs = load_system("RS")
            y_rs = rs.initial_state(params, A=A)
            obs = rs.observe(0.0, y_rs, rs.parameter_vector(params, A=A))
            names = rs.observables
            for joint, (x, y, d) in (
                ("base", ("x_s", "y_s", "delta_s")),
                ("boom", ("x_a", "y_a", "delta_a")),
            ):
                for sym, comp in zip((x, y, d), ("x", "y", "delta"), strict=True):
                    named[sym] = obs[names.index(f"{joint}.upstream.{comp}")]
                    named[sym + "_d"] = obs[names.index(f"{joint}.upstream.{comp}_d")]
        y0 = np.zeros(self.n_state)
        nq = self.nq
        for i, c in enumerate(self.coordinates):
            y0[i] = named.get(c, 0.0)
            y0[nq + i] = named.get(c + "_d", 0.0)
        if self.split.cuts:
            obs = self.observe(0.0, y0, self.parameter_vector(params, A=A), ideal=True)
            names = self.observables
            for k, cut in enumerate(self.split.cuts):
                side = "upstream" if cut.follower == "downstream" else "downstream"
                u_c = [obs[names.index(f"{cut.joint}.{side}.{c}")] for c in ("x", "y", "delta")]
                v_c = [obs[names.index(f"{cut.joint}.{side}.{c}_d")] for c in ("x", "y", "delta")]
                y0[2 * nq + 9 * k : 2 * nq + 9 * k + 9] = actuator_initial_state(params.actuator, u_c, v_c)
        return y0

    def observe(self, t: float, y: np.ndarray, p: np.ndarray, *, ideal: bool = False) -> np.ndarray:
        out = np.empty(len(self.module.OBSERVABLES))
        self.module.observe(t, y, p, ideal, out)
        return out

    def node_module(self, side: Side) -> ModuleType:
        """The generated equations of this split's side "C" or "P" (`mechanics/generated/node_*`)."""
        return importlib.import_module(f"hybridlab.mechanics.generated.node_{self.name}_{side}")


AnySystem: TypeAlias = System | LinearSystem


@cache
def _module(name: str) -> ModuleType:
    return importlib.import_module(f"hybridlab.mechanics.generated.system_{name}")


def load_system(name: str) -> System:
    """The system called `name` (ConfigError naming it if unknown)."""
    split = get_split(name)
    if split.name not in SPLITS:
        raise ConfigError(f"system {name!r} is a configured structure: it needs a structure")
    return System(split, _module(split.name))


def system_of(system: str, structure: LinearStructure | None = None) -> AnySystem:
    """The handle of a run's system: the crane's split `system`, or the configured `structure`."""
    if structure is None:
        return load_system(system)
    if get_split(system).name != LinearSystem(structure).name:
        raise ConfigError(f"system = {system!r} with a linear structure (expected 'linear')")
    return LinearSystem(structure)
