"""Starting is not absent: a role that is alive but slow to build its node is waited for and reported as
starting, however short startup_timeout is; a role that dies while starting is named at once. The
roles run on real zenoh sessions on loopback (a peer mesh, one session per role, in threads)."""

from __future__ import annotations

import os
import threading
import time
from collections.abc import Callable

import numpy as np
import pytest

from hybridlab.config.plan import plan_of
from hybridlab.config.run import RunConfig
from hybridlab.errors import AbortError
from hybridlab.interface.transport import free_tcp_endpoint, zenoh_config
from hybridlab.nodes.roles.base import StepNode
from hybridlab.nodes.runtime.coordinator import run_coordinator
from hybridlab.nodes.runtime.inprocess import make_node, run_inprocess
from hybridlab.nodes.runtime.shell import run_node

ROLES = plan_of("HS1").roles


def _mesh(names: tuple[str, ...]) -> dict[str, object]:
    listen = {n: free_tcp_endpoint() for n in names}
    return {
        n: zenoh_config(mode="peer", listen=[listen[n]], connect=[listen[o] for o in names if o != n])
        for n in names
    }


def _start_roles(
    cfg: RunConfig, confs: dict[str, object], build: Callable[[str], StepNode]
) -> tuple[list[threading.Thread], dict[str, BaseException]]:
    errors: dict[str, BaseException] = {}

    def serve(role: str) -> None:
        try:
            run_node(confs[role], cfg, lambda: build(role), role)
        except BaseException as e:  # collected for the test to look at
            errors[role] = e

    threads = [threading.Thread(target=serve, args=(r,), daemon=True) for r in ROLES]
    for t in threads:
        t.start()
    return threads, errors


def test_a_role_slow_to_start_is_waited_for_and_reported_as_starting() -> None:
    cfg = RunConfig(
        run_id=f"slow-start-{os.getpid()}", system="HS1", duration=0.02, dt_out=0.01, startup_timeout=1.0
    )
    confs = _mesh((*ROLES, "coordinator"))

    def build(role: str) -> StepNode:
        if role == "physical":
            time.sleep(3.0)  # three times startup_timeout: compiling, on a slow machine
        return make_node(cfg, role)

    threads, errors = _start_roles(cfg, confs, build)
    said: list[str] = []
    traj = run_coordinator(confs["coordinator"], cfg, status=said.append)
    for t in threads:
        t.join(20)
    assert not errors
    assert any("physical starting" in s for s in said), said
    ref = run_inprocess(cfg)
    for role, states in ref.states.items():
        assert np.array_equal(traj.states[role], states), role


def test_a_role_that_dies_while_starting_is_named_within_seconds() -> None:
    cfg = RunConfig(run_id=f"dies-{os.getpid()}", system="HS1", duration=0.02, dt_out=0.01)
    confs = _mesh((*ROLES, "coordinator"))

    def build(role: str) -> StepNode:
        if role == "actuator":
            time.sleep(0.5)
            raise RuntimeError("the actuator's equations did not load")
        return make_node(cfg, role)

    threads, errors = _start_roles(cfg, confs, build)
    began = time.monotonic()
    with pytest.raises(AbortError) as info:
        run_coordinator(confs["coordinator"], cfg)
    took = time.monotonic() - began
    for t in threads:
        t.join(20)
    assert info.value.node == "actuator" and "lost while starting" in info.value.reason
    assert took < 0.5 * cfg.startup_timeout  # not the startup timeout: the token went
    assert isinstance(errors.get("actuator"), RuntimeError)
