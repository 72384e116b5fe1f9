"""One node's lockstep (`hybridlab.nodes.runtime.lockstep`): which input steps each stage is given,
when the initial stages run, when the state is published, and how a failing stage ends the run."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from hybridlab.config.run import RunConfig
from hybridlab.errors import AbortError, RunError
from hybridlab.nodes.roles.base import Rows, StepNode
from hybridlab.nodes.runtime.inprocess import make_node
from hybridlab.nodes.runtime.lockstep import lockstep


def hs3_computational(fail_at: tuple[int, int] | None = None) -> tuple[StepNode, list[Any]]:
    """HS3's computational role (stages 0 and 4: its measured force lagged, the achieved motion not),
    its stage computations replaced by a log of what each was given."""
    node = make_node(RunConfig(run_id="lockstep", system="HS3", duration=0.01), "computational")
    log: list[Any] = []

    def initial_stage(i: int, rows: Rows) -> Rows:
        log.append(("initial", i, sorted(s.kind for s in rows)))
        return {}

    def step_stage(k: int, i: int, rows: Rows) -> Rows:
        if (k, i) == fail_at:
            raise RunError("the state became non-finite")
        log.append(("step", k, i, sorted(s.kind for s in rows)))
        return {}

    node.initial_stage = initial_stage
    node.step_stage = step_stage
    return node, log


def drive(node: StepNode, steps: int, log: list[Any]) -> None:
    """Feed the schedule rows for what it asks, logging its requests and its publications."""
    schedule = lockstep(
        node,
        steps,
        lambda k, i, rows: log.append(("publish", k, i)),
        lambda k: log.append(("state", k)),
        lambda k: log.append(("begin", k)),
    )
    needs = next(schedule)
    try:
        while True:
            log.append(("needs", [(node.inputs[n].kind, k) for n, k in needs]))
            needs = schedule.send({node.inputs[n]: np.zeros((1, 9)) for n, _ in needs})
    except StopIteration:
        pass


def test_each_stage_gets_the_lagged_inputs_of_step_k_and_the_others_of_step_k_plus_1() -> None:
    node, log = hs3_computational()
    assert node.stages == (0, 4)
    drive(node, 2, log)

    def at(k: int) -> list[Any]:
        return [
            ("begin", k),
            ("needs", [("measured_force", k)]),  # lagged: step k
            ("step", k, 0, ["measured_force"]),
            ("publish", k + 1, 0),
            ("needs", [("achieved", k + 1)]),  # produced by an earlier stage: step k + 1
            ("step", k, 4, ["achieved"]),
            ("publish", k + 1, 4),
            ("state", k + 1),
        ]

    initial = [
        ("needs", []),  # the measured force comes from a later stage: not at step 0
        ("initial", 0, []),
        ("publish", 0, 0),
        ("needs", [("achieved", 0)]),
        ("initial", 4, ["achieved"]),
        ("publish", 0, 4),
        ("state", 0),
    ]
    assert log == initial + at(0) + at(1)


def test_a_stage_that_fails_names_the_node_at_the_step_it_could_not_compute() -> None:
    node, log = hs3_computational(fail_at=(1, 4))
    with pytest.raises(AbortError) as e:
        drive(node, 3, log)
    assert (e.value.node, e.value.step, e.value.reason) == ("computational", 2, "the state became non-finite")
    assert ("state", 1) in log and ("state", 2) not in log
