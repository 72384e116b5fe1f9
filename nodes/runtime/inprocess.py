"""Every role of a run stepped in one process, in the lockstep order, without zenoh.

The same step functions and the same message rows as the distributed run, so a distributed run must
reproduce it bit for bit (a test checks it); also the fast way to study the emulator's splitting error.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from hybridlab.config.plan import Signal, plan_of
from hybridlab.config.run import RunConfig
from hybridlab.errors import AbortError, RunError
from hybridlab.nodes.roles.actuator import ActuatorNode
from hybridlab.nodes.roles.base import Rows, StepNode
from hybridlab.nodes.roles.fmu_specimen import FmuSpecimenNode
from hybridlab.nodes.roles.substructure import SubstructureNode
from hybridlab.nodes.runtime.lockstep import lockstep

if TYPE_CHECKING:
    from hybridlab.analysis.trajectory import Trajectory


def make_node(config: RunConfig, role: str) -> StepNode:
    if role == "actuator":
        return ActuatorNode(config)
    if role == "physical" and config.specimen is not None:  # the specimen as an FMU
        return FmuSpecimenNode(config)
    return SubstructureNode(config, role)


def run_inprocess(config: RunConfig) -> Trajectory:
    """Run `config` to its end; states sampled every dt_out.

    Every role steps through `lockstep` as in its own process; the roles' stages are run in the plan's
    order, each on the messages the others published (by signal and step) before it."""
    plan = plan_of(config.system)
    nodes = {r: make_node(config, r) for r in plan.roles}
    mailbox: dict[tuple[Signal, int], np.ndarray] = {}
    samples: dict[str, list[np.ndarray]] = {r: [] for r in plan.roles}
    every = config.state_every

    def outbox(node: StepNode) -> tuple[Callable[[int, int, Rows], None], Callable[[int], None]]:
        def publish(k: int, i: int, rows: Rows) -> None:
            for s, v in rows.items():
                mailbox[s, k] = v

        def publish_state(k: int) -> None:
            if k % every == 0:
                samples[node.role].append(node.state())

        return publish, publish_state

    schedules = {r: lockstep(n, config.steps, *outbox(n)) for r, n in nodes.items()}
    start = time.perf_counter()
    needs = {r: next(s) for r, s in schedules.items()}
    order = [(st.role, nodes[st.role].inputs, schedules[st.role]) for st in plan.stages]
    pop = mailbox.pop
    try:
        for _ in range(config.steps + 1):  # the initial stages, then every step
            for role, inputs, schedule in order:
                rows = {inputs[n]: pop((inputs[n], k)) for n, k in needs[role]}
                try:
                    needs[role] = schedule.send(rows)
                except StopIteration:  # the role's last stage of the run
                    needs[role] = []
    except AbortError as e:  # named as the shell names it: the role and the step it could not compute
        raise RunError(f"{e.node} at step {e.step}: {e.reason}") from None
    wall = time.perf_counter() - start
    t = np.arange(len(samples[plan.roles[0]])) * config.dt_out
    # lazy: a role's process imports make_node, and the trajectory's analysis (the monolithic solver,
    # scipy) would add to every role's start-up
    from hybridlab.analysis.trajectory import Trajectory

    return Trajectory(config, t, {r: np.array(v) for r, v in samples.items()}, wall)
