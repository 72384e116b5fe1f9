"""The computational and the physical node: the substructures on one side of every cut.

Both are the same step function over the node equations of the run's system handle (`node_module`):
the crane's generated ones (`mechanics/generated/node_*`) or a configured structure's
(`mechanics/linear_kernels.py`, paper-notes N15). A port the node follows is driven to the
actuator's achieved motion and yields the reaction (the load cell); a port it commands receives the
measured force and yields the command. The physical specimen is
"simulated analytically": RK4 in sub-steps of at most `max_substep` inside every lockstep step, as a
real specimen moves continuously between two controller samples.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from hybridlab.config.lab import Lab
from hybridlab.config.plan import Signal, cut_sides
from hybridlab.config.run import RunConfig
from hybridlab.errors import RunError
from hybridlab.mechanics.splits import SPLITS, get_split
from hybridlab.mechanics.systems import system_of
from hybridlab.nodes.roles import inputs as poly
from hybridlab.nodes.roles.base import Rows, StepNode, initial_interface
from hybridlab.nodes.roles.sensors import LoadCells


class SubstructureNode(StepNode):
    """role "computational" (side C) or "physical" (side P) of `config.system`."""

    def __init__(self, config: RunConfig, role: str) -> None:
        self.role = role
        super().__init__(config)
        side = "C" if role == "computational" else "P"
        self.module: Any = self.system.node_module(side)  # generated (crane) or configured (N15)
        m = self.module
        assert tuple(m.PARAMETERS) == tuple(self.system.module.PARAMETERS)
        idx = np.array(m.SYSTEM_INDEX, dtype=int)
        nq = self.system.nq
        model = []  # the interface model's actuator starts like the real one (paper-notes N5, N13)
        cuts = [c.joint for c in self.system.split.cuts]
        for j in m.COMMANDS:
            kc = cuts.index(j)
            model.append(self.y0[2 * nq + 9 * kc : 2 * nq + 9 * kc + 9])
        self.y = np.concatenate([self.y0[idx], self.y0[nq + idx], *model])
        self.n_body = 2 * len(idx)
        self.lam = np.zeros(3 * len(m.FOLLOWS))
        self.force_limit = np.tile(config.limits.per_channel("force"), len(m.FOLLOWS))
        self.force_limited = bool(np.any(self.force_limit < np.inf))
        self.cmd = np.zeros(9 * len(m.COMMANDS))
        # Interface model (paper-notes N13) on every port whose measured force is extrapolated.
        self.madd = np.zeros((len(m.COMMANDS), 3, 3))
        self.model_history: list[list[np.ndarray]] = [[] for _ in m.COMMANDS]
        self.m = config.substeps()
        self.start = initial_interface(self.system, self.y0, self.p)
        # where each port's input comes from
        self.follow_src = [self._source("achieved", j) for j in m.FOLLOWS]
        self.command_src = [self._source("measured_force", j) for j in m.COMMANDS]
        self.history: dict[Signal, list[np.ndarray]] = {s: [] for s in self.inputs}
        self.motion_end: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self._first_inputs: Rows = {}  # a first stage's inputs, for the last stage (HS3)
        self.order = config.force_extrapolation()
        self.load_cells: LoadCells | None = None
        if role == "physical" and m.FOLLOWS and config.lab != Lab():
            self.load_cells = LoadCells(config.lab, tuple(m.FOLLOWS), role, config.dt)
        if config.inertia_compensation:
            for i, (sig, _row) in enumerate(self.command_src):
                if sig.lagged:
                    self.madd[i] = interface_mass(config, m.COMMANDS[i])
        self.m = max(self.m, rk4_substeps(config.dt, self.spectral_radius()))
        # the ports whose modelled force is subtracted (N13), and each output's rows: indices into
        # self.cmd (commands) or into the load cells' reading (forces)
        self.modelled = tuple(i for i in range(len(m.COMMANDS)) if np.any(self.madd[i]))
        self.out_rows: tuple[tuple[Signal, bool, np.ndarray], ...] = tuple(
            (s, s.kind == "command", self._row_indices(s)) for s in self.outputs
        )
        # Compile (or load from numba's cache) before the run: a first step must not miss a deadline.
        # The interface polynomials' many specialisations are compiled by `hybridlab.nodes.runtime.warmup`;
        # a node loads the few it uses at their first call.
        m.advance(
            0.0,
            config.dt,
            1,
            self.y.copy(),
            self.p,
            np.zeros((m.N_COEF, poly.N_COEF)),
            self.madd,
            self.lam.copy(),
            self.cmd.copy(),
        )

    def spectral_radius(self) -> float:
        """Largest |eigenvalue| of this node's equations at t = 0 (1/s), from a finite-difference
        Jacobian: the stiff cable, the boom, and the interface model bound the stable RK4 sub-step."""
        m = self.module
        inp = np.zeros(m.N_INPUT)
        for i, (sig, row) in enumerate(self.follow_src):
            inp[9 * i : 9 * i + 9] = self.start[sig.joints[row]]["achieved"]
        n = m.N_STATE
        f0, f1 = np.empty(n), np.empty(n)
        lam, cmd = np.empty_like(self.lam), np.empty_like(self.cmd)
        m.evaluate(0.0, self.y, self.p, inp, self.madd, f0, lam, cmd)
        jac = np.empty((n, n))
        for j in range(n):
            e = max(1e-7, 1e-7 * abs(self.y[j]))
            yj = self.y.copy()
            yj[j] += e
            m.evaluate(0.0, yj, self.p, inp, self.madd, f1, lam, cmd)
            jac[:, j] = (f1 - f0) / e
        return float(np.max(np.abs(np.linalg.eigvals(jac))))

    def _row_indices(self, s: Signal) -> np.ndarray:
        """Where output `s`'s rows are: (len(s.joints), 6) into cmd, or (len(s.joints), 3) into forces."""
        m = self.module
        if s.kind == "command":
            return np.array([[9 * m.COMMANDS.index(j) + c for c in range(6)] for j in s.joints])
        return np.array([[3 * m.FOLLOWS.index(j) + c for c in range(3)] for j in s.joints])

    def _source(self, kind: str, joint: str) -> tuple[Signal, int]:
        for s in self.inputs:
            if s.kind == kind and joint in s.joints:
                return s, s.joints.index(joint)
        raise RunError(f"{self.role}: no {kind} input for joint {joint!r}")  # a plan/codegen mismatch

    @property
    def state_names(self) -> tuple[str, ...]:
        c = tuple(self.module.COORDINATES)
        return c + tuple(f"{n}_d" for n in c)

    def state(self) -> np.ndarray:
        """(q, qd) of this node's substructures (the interface model's states are internal)."""
        return self.y[: self.n_body].copy()

    def _remember(self, inputs: Rows) -> None:
        history = self.history
        for s, rows in inputs.items():
            h = history[s]
            h.append(np.asarray(rows, dtype=float))
            if len(h) > 3:
                del h[0]

    def _outputs(self) -> Rows:
        """This step's messages. The reactions `lam` go out as the load cells read them: ideal, or
        through the lab's sensors on a physical node (a computational reaction is computed)."""
        f = self.lam if self.load_cells is None else self.load_cells(self.lam)  # read once per step
        cmd = self.cmd
        return {s: (cmd if is_cmd else f)[rows] for s, is_cmd, rows in self.out_rows}  # (copies)

    def initial(self, inputs: Rows) -> Rows:
        m = self.module
        inp = np.zeros(m.N_INPUT)
        for i, (sig, row) in enumerate(self.follow_src):
            inp[9 * i : 9 * i + 9] = (
                inputs[sig][row] if sig in inputs else self.start[sig.joints[row]]["achieved"]
            )
        for i, (sig, row) in enumerate(self.command_src):
            if sig in inputs:
                inp[9 * len(m.FOLLOWS) + 3 * i : 9 * len(m.FOLLOWS) + 3 * i + 3] = inputs[sig][row]
        dy = np.empty(m.N_STATE)
        m.evaluate(0.0, self.y, self.p, inp, self.madd, dy, self.lam, self.cmd)
        self._remember_model()
        # An interpolated input's history starts with its step-0 message; an extrapolated one's starts
        # with the step-0 message it receives at step 0.
        self._remember({s: inputs[s] for s in self.inputs if not s.lagged and s in inputs})
        return self._outputs()

    def step(self, k: int, inputs: Rows) -> Rows:
        m, dt = self.module, self.config.dt
        coef = np.zeros((m.N_COEF, poly.N_COEF))
        for i, (sig, row) in enumerate(self.follow_src):
            h = self.history[sig]
            if not sig.lagged:
                poly.hermite5_into(coef, 3 * i, h[-1], poly.as_rows(inputs[sig]), row, dt)
                continue
            new = np.asarray(inputs[sig])[row]
            prev = h[-1][row][6:9] if h else None
            aim = poly.taylor_motion(new[:3], new[3:6], new[6:9], prev, dt)
            last = self.motion_end.get(i)
            # From where the last step's motion ended (pose, rate and acceleration stay continuous,
            # so the stiff boom and cable see no jump), to where the latest sample points.
            u0, v0, a0 = (new[:3], new[3:6], new[6:9]) if last is None else last
            u1, v1, a1 = (poly.value(aim, dt, d) for d in (0, 1, 2))
            coef[3 * i : 3 * i + 3] = poly.hermite5(u0, v0, a0, u1, v1, a1, dt)
            self.motion_end[i] = (u1, v1, a1)
        nf = len(m.FOLLOWS)
        for i, (sig, row) in enumerate(self.command_src):
            r0 = 3 * (nf + i)
            h = self.history[sig]
            if sig.lagged:  # through the last two rows and the new one
                samples = [x[row] for x in h[-2:]]
                samples.append(poly.as_rows(inputs[sig])[row])
                poly.extrapolate_history_into(coef, r0, samples, dt, self.order)
            else:
                poly.linear_into(coef, r0, h[-1], poly.as_rows(inputs[sig]), row, dt)
        for i in self.modelled:  # measured less modelled force, both extrapolated (N13)
            poly.extrapolate_history_into(coef, 3 * (nf + i), self.model_history[i], dt, self.order, -1.0)
        m.advance(self.config.t(k), dt, self.m, self.y, self.p, coef, self.madd, self.lam, self.cmd)
        self._remember_model()
        self._remember(inputs)
        if not math.isfinite(sum(self.y.tolist())):  # inf or nan anywhere (cheaper than a numpy reduction)
            raise RunError("the state became non-finite")  # the shell names the role and step k + 1
        self._interlocks(k)
        return self._outputs()

    # A node with two stages (HS3's computational node, `nodes.plan._stages`): the first stage advances
    # every body with the last rows of the later stage's inputs as a stand-in and keeps only its own
    # outputs; the last stage advances again from the same start with every input. The bodies of the two
    # stages share no equation, so the first stage's outputs are exactly those of the full step.
    def initial_stage(self, i: int, inputs: Rows) -> Rows:
        if len(self.stages) == 1:
            return self.initial(inputs)
        return self._in_stages(i, inputs, self.initial, {})

    def step_stage(self, k: int, i: int, inputs: Rows) -> Rows:
        if len(self.stages) == 1:
            return self.step(k, inputs)
        first = i == self.stages[0]
        later = {s: self.history[s][-1] for s in self.inputs if first and s.consumer_stage != i}
        return self._in_stages(i, inputs, lambda rows: self.step(k, rows), later)

    def _in_stages(self, i: int, inputs: Rows, advance: Any, stand_in: Rows) -> Rows:
        assert len(self.stages) == 2 and self.load_cells is None, "two stages, no load cells"
        if i == self.stages[0]:
            self._first_inputs = dict(inputs)
            kept = self._snapshot()
            rows = advance({**stand_in, **inputs})
            self._restore(kept)
        else:
            rows = advance({**self._first_inputs, **inputs})
        return {s: r for s, r in rows.items() if s.producer_stage == i}

    def _snapshot(self) -> tuple[Any, ...]:
        return (
            self.y.copy(),
            self.lam.copy(),
            self.cmd.copy(),
            {s: list(h) for s, h in self.history.items()},
            dict(self.motion_end),
            [list(h) for h in self.model_history],
        )

    def _restore(self, kept: tuple[Any, ...]) -> None:
        self.y, self.lam, self.cmd, self.history, self.motion_end, self.model_history = kept

    def _interlocks(self, k: int) -> None:
        """The load cells' limits and the divergence guard (config.limits); RunError says which."""
        lim = self.config.limits
        if self.force_limited:
            over = np.nonzero(np.abs(self.lam) > self.force_limit)[0]
            if over.size:
                i = over[0]
                joint, ch = self.module.FOLLOWS[i // 3], ("F_x", "F_y", "M_z")[i % 3]
                unit = "N m" if i % 3 == 2 else "N"
                raise RunError(
                    f"interlock: load cell {joint}.{ch} reads {self.lam[i]:.4g} {unit}, "
                    f"beyond the limit {self.force_limit[i]:g} {unit}"
                )
        if lim.kinetic_energy_J is not None:
            T, _U = self.module.energy(self.config.t(k + 1), self.y, self.p)
            if T > lim.kinetic_energy_J:
                raise RunError(
                    f"interlock: kinetic energy of the {self.role} substructure is {T:.4g} J, "
                    f"beyond the limit {lim.kinetic_energy_J:g} J (diverging?)"
                )

    def _remember_model(self) -> None:
        for i, h in enumerate(self.model_history):
            h.append(self.cmd[9 * i + 6 : 9 * i + 9].copy())
            if len(h) > 3:
                del h[0]


def rk4_substeps(dt: float, radius: float, margin: float = 2.5) -> int:
    """Sub-steps of one step so that h |lambda|max <= margin, inside RK4's stability region (2.78 on
    the real axis, 2.83 on the imaginary)."""
    return max(1, int(np.ceil(dt * radius / margin)))


def interface_mass(config: RunConfig, joint: str) -> np.ndarray:
    """The following side's instantaneous interface mass at `joint` at t = 0: dF/d(u_p'') (3, 3).

    It is the mass of every member beyond the joint, as if rigidly joined (in HS3 the boom rides on
    the cabin through the second actuator), taken from the one-cut split with the same cut; a lab
    identifies it on the installed specimen before the test (paper-notes N13).
    """
    own = getattr(system_of(config.system, config.structure), "interface_mass", None)
    if own is not None:  # a configured structure knows its specimen (paper-notes N15)
        return np.asarray(own(joint), dtype=float)
    split = get_split(config.system)
    cut = next(c for c in split.cuts if c.joint == joint)
    # a cut that is no one-cut split (HS3's boom, followed downstream): this split's own follower, the
    # only side beyond that joint
    one = next((s for s in SPLITS.values() if s.cuts == (cut,)), split)
    follower = next(f for j, _c, f in cut_sides(one) if j == joint)
    config = config.with_changes(system=one.name)
    node = SubstructureNode(config.with_changes(inertia_compensation=False), follower)
    m = node.module
    i = m.FOLLOWS.index(joint)
    inp = np.zeros(m.N_INPUT)
    inp[9 * i : 9 * i + 9] = node.start[joint]["achieved"]
    madd = np.zeros((len(m.COMMANDS), 3, 3))
    dy, lam, cmd = np.empty(m.N_STATE), np.empty(3 * len(m.FOLLOWS)), np.empty(9 * len(m.COMMANDS))
    m.evaluate(0.0, node.y, node.p, inp, madd, dy, lam, cmd)
    base = lam[3 * i : 3 * i + 3].copy()
    out = np.empty((3, 3))
    for j in range(3):
        e = inp.copy()
        e[9 * i + 6 + j] += 1.0
        m.evaluate(0.0, node.y, node.p, e, madd, dy, lam, cmd)
        out[:, j] = lam[3 * i : 3 * i + 3] - base
    return 0.5 * (out + out.T)
