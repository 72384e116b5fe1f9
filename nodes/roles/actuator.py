"""The actuator/controller node: the PI controller and spring-mass-damper actuator of every interface
channel (Eqs. 73-74, `hybridlab.mechanics.actuator`). It receives commands and sends achieved motion;
it never sees a substructure (OpenFresco's "control" layer: it only drives and reads).
"""

from __future__ import annotations

import math

import numpy as np

from hybridlab.config.lab import Lab
from hybridlab.config.plan import Signal
from hybridlab.config.run import RunConfig
from hybridlab.errors import RunError
from hybridlab.mechanics.actuator import advance, pi_smd_acceleration
from hybridlab.nodes.roles import inputs as poly
from hybridlab.nodes.roles.actuator_lab import LabChannels, warm_up
from hybridlab.nodes.roles.base import Rows, StepNode, initial_interface

CHANNELS = ("x", "y", "delta")


class ActuatorNode(StepNode):
    role = "actuator"

    def __init__(self, config: RunConfig) -> None:
        super().__init__(config)
        self.joints = tuple(c.joint for c in self.system.split.cuts)
        nq, n = self.system.nq, len(self.joints)
        blocks = self.y0[2 * nq : 2 * nq + 9 * n].reshape(n, 3, 3)  # (joint, u_p|w|z, channel)
        # x (u_p, w, z of every channel) and acc (u_p'') are rows of one buffer, so that an achieved
        # message's rows are one gather from it (`_achieved`); both are only ever written in place
        self.buf = np.zeros((4, 3 * n))
        self.x, self.acc = self.buf[:3], self.buf[3]
        self.x[:] = blocks.transpose(1, 0, 2).reshape(3, 3 * n)
        a = self.params.actuator
        self.gains = np.array([a.m_a, a.c_a, a.k_a, a.k_p, a.k_i])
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
        self.lab: LabChannels | None = None  # a lab's imperfections; None: the paper's ideal
        if config.lab != Lab():
            cmd = [self.start[j]["command"] for j in self.joints]
            u0, v0 = np.concatenate([c[:3] for c in cmd]), np.concatenate([c[3:6] for c in cmd])
            self.lab = LabChannels(config.lab, self.joints, u0, v0, config.dt)
            sc = self.lab.stroke_cols  # servo-hydraulic and FMU channels
            self.x[0, sc] = u0[sc] + self.lab.stroke_out[0]
            self.x[1, sc] = self.lab.stroke_out[1]
            warm_up(self.lab)
        # compile (or load from numba's cache) before the run, not during its first step; the
        # interface polynomials' many specialisations are compiled by `hybridlab.nodes.runtime.warmup`
        advance(config.dt, 1, self.x.copy(), np.zeros((3 * n, poly.N_COEF)), self.gains, self.acc.copy())

    @property
    def state_names(self) -> tuple[str, ...]:
        names = tuple(f"{j}.{v}_{c}" for v in ("u_p", "w", "z") for j in self.joints for c in CHANNELS)
        return names + (self.lab.servo_state_names if self.lab is not None else ())

    def state(self) -> np.ndarray:
        if self.lab is not None and self.lab.xs.size:
            return np.concatenate([self.x.reshape(-1), self.lab.xs.reshape(-1)])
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

    def _initial(self, joints: tuple[str, ...], inputs: Rows) -> Rows:
        g = self.gains
        for j in joints:
            c = self._command_at_start(inputs, j)
            i = 3 * self.joints.index(j)
            for ch in range(3):
                self.acc[i + ch] = pi_smd_acceleration(
                    c[ch], c[3 + ch], self.x[0, i + ch], self.x[1, i + ch], self.x[2, i + ch], *g
                )
        if self.lab is not None:
            cols = self._columns(joints)
            cmd = [self._command_at_start(inputs, j) for j in joints]
            u, v = np.concatenate([c[:3] for c in cmd]), np.concatenate([c[3:6] for c in cmd])
            self.lab.initial(cols, u, v)
            sc = cols[self.lab.is_stroke(cols)]
            self.acc[sc] = self.lab.stroke_out[2, np.searchsorted(self.lab.stroke_cols, sc)]
        for s in self.inputs:
            if not s.lagged and s in inputs:
                self.history[s].append(np.asarray(inputs[s], dtype=float))
        return self._achieved(joints)

    def _step(self, k: int, joints: tuple[str, ...], inputs: Rows) -> Rows:
        cols = self._columns(joints)
        if self.lab is not None:
            self._step_lab(k, joints, cols, inputs)
        else:
            self._step_ideal(joints, cols, inputs)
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

    def _step_ideal(self, joints: tuple[str, ...], cols: np.ndarray, inputs: Rows) -> None:
        """The paper's best case: every channel's PI loop follows the command polynomial."""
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
        if len(cols) == self.x.shape[1]:
            advance(dt, self.m, self.x, coef, self.gains, self.acc)
        else:
            x, acc = np.ascontiguousarray(self.x[:, cols]), np.empty(len(cols))
            advance(dt, self.m, x, coef, self.gains, acc)
            self.x[:, cols], self.acc[cols] = x, acc

    def _step_lab(self, k: int, joints: tuple[str, ...], cols: np.ndarray, inputs: Rows) -> None:
        """A lab's channels: compensator, delay, sensor, and the paper's, a servo-hydraulic or an FMU's
        actuator."""
        assert self.lab is not None
        rows = [np.asarray(inputs[self.source[j][0]])[self.source[j][1]] for j in joints]
        lagged = any(self.source[j][0].lagged for j in joints)
        u, v = np.concatenate([r[:3] for r in rows]), np.concatenate([r[3:6] for r in rows])
        coef = self.lab.command(k, cols, u, v, lagged, self.x[0, cols])
        stroke = self.lab.is_stroke(cols)
        pc = cols[~stroke]
        if pc.size:
            x, acc = np.ascontiguousarray(self.x[:, pc]), np.empty(pc.size)
            advance(self.config.dt, self.m, x, np.ascontiguousarray(coef[~stroke]), self.gains, acc)
            self.x[:, pc], self.acc[pc] = x, acc
        if stroke.any():
            out, sel = self.lab.advance_strokes(k, cols, coef, self.m)
            sc = cols[sel]
            self.x[0, sc], self.x[1, sc], self.acc[sc] = out[0], out[1], out[2]
