"""The actuator/controller node: the controller and actuator of every interface channel, by default
the paper's PI controller and spring-mass-damper (Eqs. 73-74, `hybridlab.mechanics.actuator`), of
whichever kind the lab names per channel (`hybridlab.nodes.roles.actuator_kinds`). It receives
commands and sends achieved motion; it never sees a substructure (OpenFresco's "control" layer: it
only drives and reads).
"""

from __future__ import annotations

import math

import numpy as np

from hybridlab.config.lab import Lab
from hybridlab.config.plan import Signal
from hybridlab.config.run import RunConfig
from hybridlab.errors import RunError
from hybridlab.interface.messages import CHANNELS
from hybridlab.mechanics.layout import ACTUATOR_STATES
from hybridlab.nodes.roles import inputs as poly
from hybridlab.nodes.roles.actuator_kinds import ActuatorKind, Bench, kinds_of
from hybridlab.nodes.roles.actuator_lab import LabChannels
from hybridlab.nodes.roles.base import Rows, StepNode, initial_interface


class ActuatorNode(StepNode):
    role = "actuator"

    def __init__(self, config: RunConfig) -> None:
        super().__init__(config)
        self.joints = tuple(c.joint for c in self.system.split.cuts)
        n = len(self.joints)
        # (joint, u_p|w|z, channel)
        blocks = self.y0[self.system.layout.actuators].reshape(n, len(ACTUATOR_STATES), len(CHANNELS))
        # x (u_p, w, z of every channel) and acc (u_p'') are rows of one buffer, so that an achieved
        # message's rows are one gather from it (`_achieved`); both are only ever written in place
        self.buf = np.zeros((4, 3 * n))
        self.x, self.acc = self.buf[:3], self.buf[3]
        self.x[:] = blocks.transpose(1, 0, 2).reshape(3, 3 * n)
        a = self.params.actuator
        self.gains = np.array(a.values())
        self.x0 = self.x[0].copy()  # where every channel starts: its stroke is measured from here
        self.stroke_limit = np.tile(config.limits.per_channel("stroke"), n)
        self.velocity_limit = np.tile(config.limits.per_channel("velocity"), n)
        self.limited = bool(np.any(self.stroke_limit < np.inf) or np.any(self.velocity_limit < np.inf))
        self.columns: dict[tuple[str, ...], np.ndarray] = {}
        self.achieved_rows: dict[tuple[str, ...], tuple[tuple[Signal, np.ndarray], ...]] = {}
        self.sources: dict[tuple[str, ...], tuple[Signal, ...]] = {}
        self.m = config.substeps()
        self.start = initial_interface(self.system, self.y0, self.p)
        self.source: dict[str, tuple[Signal, int]] = {}
        for s in self.inputs:
            for r, j in enumerate(s.joints):
                self.source[j] = (s, r)
        self.history: dict[Signal, list[np.ndarray]] = {s: [] for s in self.inputs}
        cmd = [self.start[j]["command"] for j in self.joints]
        lab = config.lab
        self.bench = Bench(
            self.x,
            self.acc,
            np.concatenate([c[:3] for c in cmd]),
            np.concatenate([c[3:6] for c in cmd]),
            self.gains,
            config.dt,
            self.m,
            lab,
            tuple(lab.channel(j, c) for j in self.joints for c in CHANNELS),
            tuple(f"{j}.{c}" for j in self.joints for c in CHANNELS),
        )
        # each channel's actuator, of the kind the lab names for it (the paper's by default)
        self.kinds = kinds_of(self.bench)
        self.stateful = [kind for kind in self.kinds if kind.state_names]
        self.kind_columns: dict[tuple[str, ...], list[tuple[ActuatorKind, np.ndarray | None]]] = {}
        in_stroke = np.zeros(3 * n, dtype=bool)
        for kind in self.kinds:
            in_stroke[kind.cols] = kind.in_stroke
        # a lab's compensator, delay and sensor; None: the paper's ideal command
        self.lab = None if lab == Lab() else LabChannels(self.bench, in_stroke)

    @property
    def state_names(self) -> tuple[str, ...]:
        names = tuple(f"{j}.{v}_{c}" for v in ACTUATOR_STATES for j in self.joints for c in CHANNELS)
        return names + tuple(name for kind in self.stateful for name in kind.state_names)

    def state(self) -> np.ndarray:
        if self.stateful:
            return np.concatenate([self.x.reshape(-1), *(kind.state() for kind in self.stateful)])
        return self.x.reshape(-1).copy()

    def _command_at_start(self, inputs: Rows, joint: str) -> np.ndarray:
        sig, row = self.source[joint]
        return np.asarray(inputs[sig])[row] if sig in inputs else self.start[joint]["command"]

    def _achieved(self, joints: tuple[str, ...]) -> Rows:
        """The achieved messages of the channels of `joints`: (u_p, w, u_p'') of each joint's x, y, delta."""
        rows = self.achieved_rows.get(joints)
        if rows is None:
            rows = self.achieved_rows[joints] = tuple(
                (s, self._achieved_indices(s)) for s in self.outputs if set(s.joints) <= set(joints)
            )
        flat = self.buf.reshape(-1)
        return {s: flat[index] for s, index in rows}  # (copies)

    def _achieved_indices(self, s: Signal) -> np.ndarray:
        """Where the rows of output `s` are in self.buf.reshape(-1): (len(s.joints), 9)."""
        w = self.buf.shape[1]
        out = []
        for j in s.joints:
            i = 3 * self.joints.index(j)
            out.append([r * w + i + c for r in (0, 1, 3) for c in range(3)])  # x[0], x[1], acc
        return np.array(out)

    def initial(self, inputs: Rows) -> Rows:
        return self._initial(self.joints, inputs)

    def step(self, k: int, inputs: Rows) -> Rows:
        return self._step(k, self.joints, inputs)

    def initial_stage(self, i: int, inputs: Rows) -> Rows:
        return self._initial(self.plan.stages[i].joints, inputs)

    def step_stage(self, k: int, i: int, inputs: Rows) -> Rows:
        return self._step(k, self.plan.stages[i].joints, inputs)

    def _interlocks(self, cols: np.ndarray) -> None:
        """The controller's limits on stroke and velocity (config.limits); RunError names the channel."""
        x = self.x if len(cols) == self.x.shape[1] else self.x[:, cols]
        if not math.isfinite(sum(x.ravel().tolist())):  # inf or nan anywhere (cheaper than np.sum)
            raise RunError("the actuator state became non-finite")
        if not self.limited:
            return
        for what, values, limits, units in (
            ("stroke", np.abs(self.x[0, cols] - self.x0[cols]), self.stroke_limit[cols], ("m", "m", "rad")),
            ("velocity", np.abs(self.x[1, cols]), self.velocity_limit[cols], ("m/s", "m/s", "rad/s")),
        ):
            over = np.nonzero(values > limits)[0]
            if over.size:
                c = cols[over[0]]
                joint, ch = self.joints[c // 3], CHANNELS[c % 3]
                unit = units[c % 3]
                raise RunError(
                    f"interlock: {what} of {joint}.{ch} is {values[over[0]]:.4g} {unit}, "
                    f"beyond the limit {limits[over[0]]:g} {unit}"
                )

    def _columns(self, joints: tuple[str, ...]) -> np.ndarray:
        """The channel columns (x, y, delta of each) of `joints` in the node's state."""
        cols = self.columns.get(joints)
        if cols is None:
            cols = np.array([3 * self.joints.index(j) + c for j in joints for c in range(3)])
            self.columns[joints] = cols
        return cols

    def _kinds_of(self, joints: tuple[str, ...]) -> list[tuple[ActuatorKind, np.ndarray | None]]:
        """The kinds among the columns of `joints`, each with which of them are its (None: all)."""
        kinds = self.kind_columns.get(joints)
        if kinds is None:
            cols = self._columns(joints)
            kinds = self.kind_columns[joints] = []
            for kind in self.kinds:
                sel = np.isin(cols, kind.cols)
                if sel.any():
                    kinds.append((kind, None if sel.all() else sel))
        return kinds

    def _initial(self, joints: tuple[str, ...], inputs: Rows) -> Rows:
        cols = self._columns(joints)
        cmd = [self._command_at_start(inputs, j) for j in joints]
        u, v = np.concatenate([c[:3] for c in cmd]), np.concatenate([c[3:6] for c in cmd])
        for kind, sel in self._kinds_of(joints):
            if sel is None:
                kind.initial(cols, u, v)
            else:
                kind.initial(cols[sel], u[sel], v[sel])
        if self.lab is not None:
            self.lab.initial(cols, u, v)
        for s in self.inputs:
            if not s.lagged and s in inputs:
                self.history[s].append(np.asarray(inputs[s], dtype=float))
        return self._achieved(joints)

    def _step(self, k: int, joints: tuple[str, ...], inputs: Rows) -> Rows:
        cols = self._columns(joints)
        if self.lab is not None:
            coef = self._lab_command(k, joints, cols, inputs)
        else:
            coef = self._ideal_command(joints, cols, inputs)
        for kind, sel in self._kinds_of(joints):
            if sel is None:
                kind.advance(k, cols, coef)
            else:
                kind.advance(k, cols[sel], coef[sel])
        self._interlocks(cols)
        sources = self.sources.get(joints)
        if sources is None:
            sources = self.sources[joints] = tuple({self.source[j][0]: None for j in joints})
        for s in sources:
            h = self.history[s]
            rows = inputs[s]
            h.append(np.asarray(rows, dtype=float))
            if len(h) > 2:
                del h[0]
        return self._achieved(joints)

    def _ideal_command(self, joints: tuple[str, ...], cols: np.ndarray, inputs: Rows) -> np.ndarray:
        """The paper's best case: every channel's controller follows the command polynomial (its pose)."""
        dt = self.config.dt
        coef = np.zeros((len(cols), poly.N_COEF))
        for n, j in enumerate(joints):
            sig, row = self.source[j]
            h = self.history[sig]
            if sig.lagged:
                new = np.asarray(inputs[sig])[row]
                prev = h[-1][row][3:6] if h else None
                coef[3 * n : 3 * n + 3] = poly.taylor_command(new[:3], new[3:], prev, dt)
            else:
                poly.hermite3_into(coef, 3 * n, h[-1], poly.as_rows(inputs[sig]), row, dt)
        return coef

    def _lab_command(self, k: int, joints: tuple[str, ...], cols: np.ndarray, inputs: Rows) -> np.ndarray:
        """A lab's channels: the command through compensator, delay and sensor (`LabChannels.command`)."""
        assert self.lab is not None
        rows = [np.asarray(inputs[self.source[j][0]])[self.source[j][1]] for j in joints]
        lagged = any(self.source[j][0].lagged for j in joints)
        u, v = np.concatenate([r[:3] for r in rows]), np.concatenate([r[3:6] for r in rows])
        return self.lab.command(k, cols, u, v, lagged, self.x[0, cols])
