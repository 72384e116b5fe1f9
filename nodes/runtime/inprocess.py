"""Every role of a run stepped in one process, in the lockstep order, without zenoh.

The same step functions and the same message rows as the distributed run, so a distributed run must
reproduce it bit for bit (a test checks it); also the fast way to study the emulator's splitting error.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import numpy as np

from hybridlab.config.run import RunConfig
from hybridlab.errors import RunError
from hybridlab.nodes.roles.actuator import ActuatorNode
from hybridlab.nodes.roles.base import Rows, StepNode
from hybridlab.nodes.roles.substructure import SubstructureNode

if TYPE_CHECKING:
    from hybridlab.analysis.trajectory import Trajectory


def make_node(config: RunConfig, role: str) -> StepNode:
    if role == "actuator":
        return ActuatorNode(config)
    if role == "physical" and config.specimen is not None:  # the specimen as an FMU
        from hybridlab.nodes.roles.fmu_specimen import FmuSpecimenNode

        return FmuSpecimenNode(config)
    return SubstructureNode(config, role)


def run_inprocess(config: RunConfig) -> Trajectory:
    """Run `config` to its end; states sampled every dt_out."""
    from hybridlab.config.plan import plan_of

    plan = plan_of(config.system)
    nodes = [make_node(config, r) for r in plan.roles]
    by_role = {n.role: n for n in nodes}
    stages = [(i, by_role[st.role]) for i, st in enumerate(plan.stages)]
    start = time.perf_counter()
    mailbox: Rows = {}
    for i, node in stages:
        mailbox.update(node.initial_stage(i, {s: mailbox[s] for s in node.stage_inputs(i) if s in mailbox}))
    every = config.state_every
    samples: dict[str, list[np.ndarray]] = {n.role: [n.state()] for n in nodes}
    for k in range(config.steps):
        for i, node in stages:
            try:
                mailbox.update(node.step_stage(k, i, {s: mailbox[s] for s in node.stage_inputs(i)}))
            except RunError as e:  # named as the shell names it: the role and the step it could not compute
                raise RunError(f"{node.role} at step {k + 1}: {e}") from None
        if (k + 1) % every == 0:
            for n in nodes:
                samples[n.role].append(n.state())
    wall = time.perf_counter() - start
    t = np.arange(len(samples[plan.roles[0]])) * config.dt_out
    # (imported here: a role's process imports make_node, and the trajectory's analysis, the
    # monolithic solver with scipy, would add ~0.4 s to every role's start-up)
    from hybridlab.analysis.trajectory import Trajectory

    return Trajectory(config, t, {r: np.array(v) for r, v in samples.items()}, wall)
