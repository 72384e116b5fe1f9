"""The lockstep of one node, written once: which input rows each of its stages needs, when its initial
stages run, when its state is published. The distributed shell (`hybridlab.nodes.runtime.shell`), the
in-process runner (`hybridlab.nodes.runtime.inprocess`) and replay's substitute
(`hybridlab.recorder.replay`) all drive a node through `lockstep`; they differ only in where the rows
come from and where the outputs go.

The schedule (`hybridlab.config.plan`): step 0 runs the node's stages in order, each on the step-0
messages of the producers staged before it (its non-lagged inputs). Step k -> k+1 runs them again,
each on the step-k message of a lagged input (one produced by a later stage) and the step-(k+1) message
of any other. After the node's last stage of step k its state at t_k is published.

`lockstep` is a coroutine: it yields the inputs the next stage needs, as (index into node.inputs, step)
pairs, and is sent their rows ({Signal: array}); it then computes the stage, hands its outputs to
`publish(k, i, rows)` (k the step of the outputs, i the stage's index into plan.stages) and yields the
next stage's needs. After the last stage of step k it calls `publish_state(k)`; `begin_step(k)`, if
given, is called before step k -> k+1 starts. A node's RunError at step k -> k+1 ends it as
AbortError(role, k + 1, reason): the node named at the step it could not compute.
"""

from __future__ import annotations

from collections.abc import Callable, Generator

from hybridlab.errors import AbortError, RunError
from hybridlab.nodes.roles.base import Rows, StepNode

#: the inputs a stage needs, as (index into node.inputs, step) pairs
Needs = list[tuple[int, int]]
#: yields the Needs of the next stage, is sent their rows
Schedule = Generator[Needs, Rows, None]


def stage_offsets(node: StepNode) -> list[tuple[int, list[tuple[int, int]]]]:
    """Per stage of `node` (its index into plan.stages), its inputs as (index into node.inputs, offset):
    the step-k -> k+1 stage needs each input's step k + offset (0 lagged, 1 otherwise)."""
    index = {s: n for n, s in enumerate(node.inputs)}
    return [(i, [(index[s], 0 if s.lagged else 1) for s in node.stage_inputs(i)]) for i in node.stages]


def lockstep(
    node: StepNode,
    steps: int,
    publish: Callable[[int, int, Rows], None],
    publish_state: Callable[[int], None],
    begin_step: Callable[[int], None] | None = None,
) -> Schedule:
    """Step `node` through `steps` steps as a coroutine (see the module's docstring)."""
    role = node.role
    offsets = stage_offsets(node)
    for i, ins in offsets:
        publish(0, i, node.initial_stage(i, (yield [(n, 0) for n, d in ins if d])))
    publish_state(0)
    step_stage = node.step_stage
    for k in range(steps):
        if begin_step is not None:
            begin_step(k)
        for i, ins in offsets:
            rows_in = yield [(n, k + d) for n, d in ins]
            try:
                rows = step_stage(k, i, rows_in)
            except RunError as e:  # e.g. a diverged state: the whole run stops, this node named at
                raise AbortError(role, k + 1, str(e)) from None  # the step it could not compute
            publish(k + 1, i, rows)
        publish_state(k + 1)


__all__ = ["Needs", "Schedule", "lockstep", "stage_offsets"]
