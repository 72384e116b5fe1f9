"""The actuator kinds (`hybridlab.nodes.roles.actuator_kinds`): one class per kind behind one
interface, chosen per channel by the lab configuration; a new kind is one class and its name."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest

from hybridlab.config import lab as lab_config
from hybridlab.config.lab import Lab
from hybridlab.config.run import RunConfig
from hybridlab.nodes.roles import inputs as poly
from hybridlab.nodes.roles.actuator import ActuatorNode
from hybridlab.nodes.roles.actuator_kinds import (
    ActuatorKind,
    FmuActuator,
    PiSpringMassDamper,
    ServoHydraulic,
)

DT = 1e-3


def test_every_kind_the_lab_may_name_is_one_class() -> None:
    assert tuple(ActuatorKind.kinds) == lab_config.ACTUATORS
    assert ActuatorKind.kinds == {
        "pi-smd": PiSpringMassDamper,
        "servo-hydraulic": ServoHydraulic,
        "fmu": FmuActuator,
    }


def test_each_channel_gets_the_kind_its_lab_entry_names() -> None:
    lab = Lab(channels=(("base.y", (("actuator", "servo-hydraulic"),)),))
    node = ActuatorNode(RunConfig(run_id="kinds", system="HS3", dt=DT, duration=0.01, lab=lab))
    by_name = {type(k).name: [k.bench.names[c] for c in k.cols] for k in node.kinds}
    assert by_name["servo-hydraulic"] == ["base.y"]
    assert "base.y" not in by_name["pi-smd"] and len(by_name["pi-smd"]) == 3 * len(node.joints) - 1
    assert [n for n in node.state_names if ".servo_" in n] == [
        f"base.y.servo_{v}" for v in ("x", "x_d", "f", "q", "q_d")
    ]


@pytest.fixture
def rigid(monkeypatch: pytest.MonkeyPatch) -> Iterator[type[ActuatorKind]]:
    """A new kind, defined (which registers it) and its name added to the lab's, for one test: an
    actuator that is exactly where its command polynomial ends the step."""

    class Rigid(ActuatorKind):
        name = "test-rigid"
        in_stroke = False

        def initial(self, cols: np.ndarray, u: np.ndarray, v: np.ndarray) -> None:
            self.bench.x[0, cols], self.bench.x[1, cols], self.bench.acc[cols] = u, v, 0.0

        def advance(self, k: int, cols: np.ndarray, coef: np.ndarray) -> None:
            dt = self.bench.dt
            for d, row in ((0, self.bench.x[0]), (1, self.bench.x[1]), (2, self.bench.acc)):
                row[cols] = poly.value(coef, dt, d)

    monkeypatch.setattr(lab_config, "ACTUATORS", (*lab_config.ACTUATORS, Rigid.name))
    yield Rigid
    del ActuatorKind.kinds[Rigid.name]


def test_a_new_kind_is_one_class_and_its_name(rigid: type[ActuatorKind]) -> None:
    lab = Lab(channels=(("base.x", (("actuator", rigid.name),)),))
    node = ActuatorNode(RunConfig(run_id="rigid", system="HS1", dt=DT, duration=0.05, lab=lab))
    cmd = next(s for s in node.inputs if s.kind == "command")
    out = next(s for s in node.outputs if s.kind == "achieved")
    c0 = node.start["base"]["command"].copy()

    def command(t: float) -> np.ndarray:
        r = c0.copy()
        r[0] += 1e-3 * np.sin(2.0 * t)
        r[3] += 2e-3 * np.cos(2.0 * t)
        return r[None, :]

    node.initial({cmd: command(0.0)})
    for k in range(40):
        got = node.step(k, {cmd: command((k + 1) * DT)})[out][0]
    want = command(40 * DT)[0]
    # the rigid x channel ends every step on its command (the Hermite polynomial's end point)
    assert got[0] == pytest.approx(want[0], abs=1e-12) and got[3] == pytest.approx(want[3], abs=1e-9)
    assert [type(k) for k in node.kinds] == [PiSpringMassDamper, rigid]
