"""The physical role as an FMU: a specimen whose interface is the achieved pose in and the
load cell's force out, as a lab's own model of it (Simulink, Modelica, C) hands it over.

The same step function as the built-in physical node (`hybridlab.nodes.roles.substructure`), with the FMU in
place of the node equations: over the step t_k -> t_{k+1} the achieved motion of every followed joint is
the quintic through its samples at both ends (or the Taylor extrapolation of a lagged one), the FMU's
mapped inputs follow it (`FmuUnit.set_polynomials`), `doStep(t_k, dt)` advances the FMU, and its
mapped outputs at t_{k+1} are the load cells (through the lab's sensors, if any). Configured by
`RunConfig.specimen` (`hybridlab.config.fmu_mapping`).
"""

from __future__ import annotations

import numpy as np

from hybridlab.config.fmu_mapping import CHANNELS, FORCES
from hybridlab.config.lab import Lab
from hybridlab.config.plan import Signal
from hybridlab.config.run import RunConfig
from hybridlab.errors import ConfigError
from hybridlab.nodes.roles import inputs as poly
from hybridlab.nodes.roles.base import Rows, StepNode, initial_interface
from hybridlab.nodes.roles.fmu import FmuUnit
from hybridlab.nodes.roles.sensors import LoadCells

_ORDER = {"": 0, "_d": 1, "_dd": 2}
_DERIVATIVE = np.array(
    [[1.0, 1.0, 1.0, 1.0, 1.0, 1.0], [1.0, 2.0, 3.0, 4.0, 5.0, 0.0], [2.0, 6.0, 12.0, 20.0, 0.0, 0.0]]
)


class FmuSpecimenNode(StepNode):
    """role "physical" of `config.system`, stepped by the FMU of `config.specimen`."""

    role = "physical"

    def __init__(self, config: RunConfig) -> None:
        super().__init__(config)
        mapping = config.specimen
        assert mapping is not None
        wrong = [s for s in self.inputs if s.kind != "achieved"] + [
            s for s in self.outputs if s.kind != "measured_force"
        ]
        if wrong:
            raise ConfigError(
                f"specimen: the physical role of {config.system} also {wrong[0].kind}s "
                f"({wrong[0].producer} -> {wrong[0].consumer}); an FMU specimen takes a pose and gives "
                "a force"
            )
        self.joints = tuple(j for s in self.inputs for j in s.joints)
        self.module = self.system.node_module("P")
        self.unit = FmuUnit(mapping, "specimen", (), "specimen", "physical")
        self.dt = config.dt
        # each input port: (followed joint's index, channel, derivative order)
        self.ports: list[tuple[int, int, int]] = []
        for p in mapping.inputs:
            joint, _, q = p.interface.partition(".")
            channel = next(c for c in CHANNELS if q == c or q.startswith(c + "_"))
            self.ports.append((self.joints.index(joint), CHANNELS.index(channel), _ORDER[q[len(channel) :]]))
        self.force_index = []  # where each output goes among the forces (3 per followed joint)
        for p in mapping.outputs:
            joint, _, f = p.interface.partition(".")
            self.force_index.append(3 * self.joints.index(joint) + FORCES.index(f))
        self.source = [(s, r) for s in self.inputs for r in range(len(s.joints))]
        self.history: dict[Signal, np.ndarray] = {}
        self.motion_end: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self.forces = np.zeros(3 * len(self.joints))
        self.load_cells = (
            LoadCells(config.lab, self.joints, self.role, config.dt) if config.lab != Lab() else None
        )
        self.start = initial_interface(self.system, self.y0, self.p)
        coords = tuple(self.module.COORDINATES)
        self._state_names = coords + tuple(f"{c}_d" for c in coords)
        unknown = [c for c, _ in mapping.state if c not in self._state_names]
        if unknown:
            raise ConfigError(
                f"specimen.state: {', '.join(unknown)} not among the physical side's coordinates "
                f"({', '.join(self._state_names)})"
            )
        state = dict(mapping.state)
        self.state_cols = [i for i, n in enumerate(self._state_names) if n in state]
        self.state_vr = [self.unit.state_vr[self._state_names[i]] for i in self.state_cols]

    @property
    def state_names(self) -> tuple[str, ...]:
        return self._state_names

    def state(self) -> np.ndarray:
        """The physical side's (q, qd) as the FMU reports them (`specimen.state`); NaN where unmapped."""
        out = np.full(len(self._state_names), np.nan)
        out[self.state_cols] = self.unit.read(self.state_vr)
        return out

    def _motion(self, rows: list[np.ndarray]) -> np.ndarray:
        """The mapped inputs' values from each followed joint's achieved row (pose, rate, acceleration)."""
        return np.array([rows[j][3 * o + c] for j, c, o in self.ports])

    def _outputs(self, t: float) -> Rows:
        self.forces[self.force_index] = self.unit.outputs(t)
        f = self.forces if self.load_cells is None else self.load_cells(self.forces)
        return {
            s: np.array([f[3 * self.joints.index(j) : 3 * self.joints.index(j) + 3] for j in s.joints])
            for s in self.outputs
        }

    def initial(self, inputs: Rows) -> Rows:
        rows = []
        for s, r in self.source:
            row = inputs[s][r] if s in inputs else self.start[s.joints[r]]["achieved"]
            rows.append(np.asarray(row, dtype=float))
            if s in inputs:
                self.history[s] = np.asarray(inputs[s], dtype=float)
        self.unit.set_inputs(self._motion(rows), 0.0)
        return self._outputs(0.0)

    def step(self, k: int, inputs: Rows) -> Rows:
        t, dt = self.config.t(k), self.dt
        ends: list[np.ndarray] = []
        coef = np.zeros((3 * len(self.joints), poly.N_COEF)) if self.unit.interpolates else None
        for i, (s, r) in enumerate(self.source):
            new = np.asarray(inputs[s], dtype=float)
            row = new[r]
            if s.lagged:  # known at t_k only: extrapolated from where the last step's motion ended
                prev = self.history[s][r][6:9] if s in self.history else None
                aim = poly.taylor_motion(row[:3], row[3:6], row[6:9], prev, dt)
                last = self.motion_end.get(i)
                u0, v0, a0 = (row[:3], row[3:6], row[6:9]) if last is None else last
                u1, v1, a1 = (poly.value(aim, dt, d) for d in (0, 1, 2))
                self.motion_end[i] = (u1, v1, a1)
                if coef is not None:
                    coef[3 * i : 3 * i + 3] = poly.hermite5(u0, v0, a0, u1, v1, a1, dt)
                ends.append(np.concatenate([u1, v1, a1]))
            else:
                if coef is not None:
                    poly.hermite5_into(coef, 3 * i, self.history[s], poly.as_rows(new), r, dt)
                ends.append(row)
        if coef is not None:
            ports = np.zeros((len(self.ports), poly.N_COEF))
            for n, (j, c, o) in enumerate(self.ports):  # the o-th derivative of the pose polynomial
                ports[n, : poly.N_COEF - o] = coef[3 * j + c, o:] * _DERIVATIVE[o, : poly.N_COEF - o]
            self.unit.set_polynomials(ports, t)
        self.unit.do_step(t, dt)
        self.unit.set_inputs(self._motion(ends), t + dt)
        for s in self.inputs:
            self.history[s] = np.asarray(inputs[s], dtype=float)
        return self._outputs(t + dt)
