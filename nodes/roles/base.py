"""The pure step function every lab role implements, and the initial interface state they share.

A node is (state, inputs) -> (state, outputs): `initial` gives its step-0 outputs, `step(k, inputs)`
advances its state from t_k to t_{k+1} and returns its outputs at t_{k+1}. Inputs and outputs are the
rows of the wire messages (Signal -> array (len(joints), width)); no zenoh here, so tests drive nodes
directly and the process shell (`hybridlab.nodes.runtime.shell`) only moves these arrays.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from functools import cached_property

import numpy as np

from hybridlab.config.plan import Plan, Signal, cut_sides, plan_of
from hybridlab.config.run import RunConfig
from hybridlab.mechanics.actuator import pi_smd_acceleration
from hybridlab.mechanics.systems import AnySystem, system_of

Rows = dict[Signal, np.ndarray]


class StepNode(ABC):
    """One lab role of one run."""

    role: str

    def __init__(self, config: RunConfig) -> None:
        self.config = config
        self.plan: Plan = plan_of(config.system)
        self.system: AnySystem = system_of(config.system, config.structure)
        self.params = config.params
        self.p = self.system.parameter_vector(self.params)
        self.y0 = self.system.initial_state(self.params)

    # (the plan and the role never change: looked up once, not on every step)
    @cached_property
    def inputs(self) -> tuple[Signal, ...]:
        return self.plan.inputs(self.role)

    @cached_property
    def outputs(self) -> tuple[Signal, ...]:
        return self.plan.outputs(self.role)

    @property
    @abstractmethod
    def state_names(self) -> tuple[str, ...]:
        """Names of `state()`'s entries (declared in the node's Hello, recorded with every NodeState)."""

    @abstractmethod
    def state(self) -> np.ndarray:
        """The node's full state at its current time."""

    @abstractmethod
    def initial(self, inputs: Rows) -> Rows:
        """Step-0 outputs; `inputs` holds the step-0 messages of the producers before this role."""

    @abstractmethod
    def step(self, k: int, inputs: Rows) -> Rows:
        """Advance t_k -> t_{k+1}: step-(k+1) rows of earlier producers, step-k rows of later ones."""

    # A node may step in more than one stage per step (the actuator: once per commanding side). A
    # single-stage node needs none of what follows.
    @cached_property
    def stages(self) -> tuple[int, ...]:
        """Indices into plan.stages of this node's stages, in order."""
        return self.plan.stages_of(self.role)

    def stage_inputs(self, i: int) -> tuple[Signal, ...]:
        return tuple(s for s in self.inputs if s.consumer_stage == i)

    def stage_outputs(self, i: int) -> tuple[Signal, ...]:
        return tuple(s for s in self.outputs if s.producer_stage == i)

    def initial_stage(self, i: int, inputs: Rows) -> Rows:
        return self.initial(inputs)

    def step_stage(self, k: int, i: int, inputs: Rows) -> Rows:
        return self.step(k, inputs)


def initial_interface(system: AnySystem, y0: np.ndarray, p: np.ndarray) -> dict[str, dict[str, np.ndarray]]:
    """Per cut joint the command (6: pose, rate) and achieved motion (9: pose, rate, acceleration) at t = 0.

    Every node derives these from the shared initial state (Table A.5 carried to the split, the
    actuators at rest on their commands, paper-notes N5), as a lab starts with the specimen installed
    at a known pose. Forces are never derived: they come from the node that measures them.
    """
    obs = system.observe(0.0, y0, p)
    names = system.observables
    a = p[[system.module.PARAMETERS.index(n) for n in ("m_a", "c_a", "k_a", "k_p", "k_i")]]
    out: dict[str, dict[str, np.ndarray]] = {}
    nq = system.nq
    for k, cut in enumerate(system.split.cuts):
        side = "upstream" if cut.follower == "downstream" else "downstream"
        cmd = np.array(
            [
                obs[names.index(f"{cut.joint}.{side}.{c}")]
                for c in ("x", "y", "delta", "x_d", "y_d", "delta_d")
            ]
        )
        act = y0[2 * nq + 9 * k : 2 * nq + 9 * k + 9]
        acc = np.array(
            [pi_smd_acceleration(cmd[i], cmd[3 + i], act[i], act[3 + i], act[6 + i], *a) for i in range(3)]
        )
        out[cut.joint] = {"command": cmd, "achieved": np.concatenate([act[:6], acc])}
    return out


__all__ = ["Rows", "StepNode", "cut_sides", "initial_interface"]
