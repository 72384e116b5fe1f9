"""One FMU stepped by hybridlab (nodes/roles/fmu.py): the example FMUs of fmus/ against the physics they state
(the specimen's load cell, the built-in servo-hydraulic kernel bit for bit), and a doStep that fails or
returns non-finite values ending the step with a RunError naming the FMU."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from hybridlab.config.fmu_mapping import FmuMapping
from hybridlab.errors import RunError
from hybridlab.mechanics import servo_hydraulic as servo
from hybridlab.nodes.roles.fmu import FmuUnit

REPO = Path(__file__).resolve().parents[3]


def mapping(name: str, fmu_dir: Path, suffix: str = "", **parameters: float) -> FmuMapping:
    data = json.loads((REPO / "fmus" / f"{name}.json").read_text())
    data["fmu"] = str(fmu_dir / f"{name}{suffix}.fmu")
    data["parameters"] = {**data["parameters"], **parameters}
    return FmuMapping.from_dict(data, name)


@pytest.mark.parametrize("suffix", ["", "-fmi3"])
def test_the_specimen_fmu_reads_its_load_cell_at_the_end_of_the_step(fmu_dir: Path, suffix: str) -> None:
    m_P, c_P, k_P = 0.2, 0.5, 50.0
    m = mapping("linear_specimen", fmu_dir, suffix, m_P=m_P, c_P=c_P, k_P=k_P)
    unit = FmuUnit(m, "specimen", (), "t", "p")
    assert unit.fmi3 == (suffix == "-fmi3")
    assert [p.variable for p in unit.mapping.inputs] == ["a", "v", "x"]
    rng = np.random.default_rng(1)
    for k in range(5):
        a, v, x = rng.normal(size=3)
        unit.do_step(k * 1e-3, 1e-3)
        unit.set_inputs(np.array([a, v, x]), (k + 1) * 1e-3)
        (force,) = unit.outputs((k + 1) * 1e-3)
        assert force == m_P * a + c_P * v + k_P * x
    assert unit.read([unit.state_vr["x_P"]])[0] == x


def test_the_servo_fmu_is_the_built_in_kernel_bit_for_bit(fmu_dir: Path) -> None:
    """The same RK4 over the same command polynomial (its derivatives set at the step's start), the
    same operations in the same order: the same bits, over 2,000 steps of a random quintic command."""
    unit = FmuUnit(mapping("servo_hydraulic", fmu_dir), "actuator", ("x",), "t", "base.x")
    assert unit.interpolates
    A, B, C = servo.state_space(servo.ServoHydraulic())
    x = np.zeros((servo.N_STATE, 1))
    out = np.empty((3, 1))
    order = [p.interface for p in unit.mapping.outputs]
    rng = np.random.default_rng(7)
    dt = 1e-3
    for k in range(2000):
        coef = rng.normal(size=(1, 6)) * np.array([1e-2, 1e-1, 1.0, 1e1, 1e2, 1e3]) * 1e-2
        unit.set_polynomials(coef, k * dt)
        unit.do_step(k * dt, dt)
        got = dict(zip(order, unit.outputs((k + 1) * dt), strict=True))
        servo.advance(dt, 4, x, coef, A, B, C, out)
        assert (got["achieved"], got["achieved_d"], got["achieved_dd"]) == tuple(out[:, 0]), k
    assert np.abs(out).max() > 0


FAULTS = [("fail_at", "doStep at t = 0.003 s failed"), ("nan_at", "is nan")]


@pytest.mark.parametrize("suffix", ["", "-fmi3"])
@pytest.mark.parametrize(("fault", "cause"), FAULTS)
def test_a_faulty_step_is_a_run_error_naming_the_fmu(
    fmu_dir: Path, fault: str, cause: str, suffix: str
) -> None:
    m = mapping("linear_specimen", fmu_dir, suffix, **{fault: 0.003})
    unit = FmuUnit(m, "specimen", (), "t", "physical")
    with pytest.raises(RunError) as e:
        for k in range(10):
            unit.do_step(k * 1e-3, 1e-3)
            unit.set_inputs(np.array([0.0, 0.0, 0.01]), (k + 1) * 1e-3)
            unit.outputs((k + 1) * 1e-3)
    assert f"fmu linear_specimen (linear_specimen{suffix}.fmu)" in str(e.value) and cause in str(e.value)
    assert k == 3 if fault == "fail_at" else k == 2
