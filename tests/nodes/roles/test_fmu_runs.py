"""FMUs as lab roles in real distributed runs: (a) the linear structure's specimen as an FMU
against the built-in specimen and the closed form, (b) HS1 with every channel's actuator the
servo-hydraulic FMU against the built-in servo-hydraulic run, bit for bit; the FMU in the recording's
metadata, replay --substitute of an FMU role; an FMU whose doStep fails or returns NaN aborting the run
at that step (exit 3) with the recording kept."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from hybridlab.analysis import linear_hybrid as lh
from hybridlab.cli import main
from hybridlab.config.fmu_mapping import FmuMapping
from hybridlab.config.lab import ChannelLab, Lab
from hybridlab.config.run import RunConfig
from hybridlab.interface import keys
from hybridlab.mechanics.linear import LinearStructure
from hybridlab.nodes.roles.fmu import resolve_run
from hybridlab.nodes.runtime.inprocess import run_inprocess
from hybridlab.nodes.runtime.launcher import launch
from hybridlab.recorder.process import command as recorder_command
from hybridlab.recorder.reader import read_run
from hybridlab.recorder.replay import substitute

REPO = Path(__file__).resolve().parents[3]
SDOF = LinearStructure(c_C=(4.0,), c_P=0.5, m_P=0.2, Omega=11.0)  # an inertial specimen, near resonance


def example(name: str, fmu_dir: Path, **parameters: float) -> dict[str, Any]:
    """The mapping file of fmus/<name>.json on the FMU built into `fmu_dir`."""
    data = json.loads((REPO / "fmus" / f"{name}.json").read_text())
    data["fmu"] = str(fmu_dir / f"{name}.fmu")
    data["parameters"] = {**data["parameters"], **parameters}
    return data


def specimen_of(structure: LinearStructure, fmu_dir: Path, **faults: float) -> FmuMapping:
    s = structure
    data = example("linear_specimen", fmu_dir, m_P=s.m_P, c_P=s.c_P, k_P=s.k_P, **faults)
    return FmuMapping.from_dict(data, "specimen")


def test_a_linear_run_with_the_specimen_fmu_matches_the_built_in_and_the_closed_form(
    fmu_dir: Path, tmp_path: Path
) -> None:
    built_in = RunConfig(
        run_id=f"fmu-lin-{os.getpid()}", system="linear", structure=SDOF, duration=8.0, dt_out=0.01
    )
    cfg = resolve_run(built_in.with_changes(specimen=specimen_of(SDOF, fmu_dir)))
    res = launch(cfg, tmp_path, recorder=recorder_command)
    assert set(res.exit_codes.values()) == {0}
    ref, fmu_inprocess = run_inprocess(built_in), run_inprocess(cfg)
    for role, states in fmu_inprocess.states.items():  # the distributed run is the in-process one
        assert np.array_equal(res.trajectory.states[role], states), role
    x = res.trajectory.states["computational"][:, 0]
    x_ref = ref.states["computational"][:, 0]
    # The built-in specimen follows the achieved motion through its own RK4 (Baumgarte, N9) and reads
    # its load cell there; the FMU reads it at the achieved motion itself: a difference of that
    # integration's error, far below the lockstep's (~1e-5 of the closed form)
    assert np.max(np.abs(x - x_ref)) < 1e-9 * np.max(np.abs(x_ref))
    assert np.ptp(x) > 1e-3
    c = lh.compare_run(SDOF, cfg.params.actuator, res.trajectory.t, x, delay=0.0, dt=cfg.dt, window=2.0)
    assert abs(c.amplitude_error) < 1e-4 and abs(c.phase_error) < 1e-4, c
    # the specimen's reported coordinates are the achieved pose it was driven to
    assert np.max(np.abs(res.trajectory.states["physical"] - ref.states["physical"])) < 1e-8
    # the recording names the FMU, and the FMU role re-runs against it bit for bit
    rec = read_run(tmp_path / cfg.run_id / "run.mcap")
    assert cfg.specimen is not None and cfg.specimen.model is not None
    meta = rec.metadata["fmu/physical"]
    assert meta["guid"] == cfg.specimen.model.guid and meta["model_name"] == "linear_specimen"
    assert meta["version"] == "1.0" and meta["fmi_version"] == "2.0"
    report = substitute(rec, "physical")
    assert report.matches and report.outputs == cfg.steps + 1, report.line()


def test_an_fmi3_specimen_runs_as_its_fmi2_build_bit_for_bit(fmu_dir: Path) -> None:
    built_in = RunConfig(run_id="fmu-fmi3", system="linear", structure=SDOF, duration=1.0)
    runs = {}
    for suffix in ("", "-fmi3"):
        data = example("linear_specimen", fmu_dir, m_P=SDOF.m_P, c_P=SDOF.c_P, k_P=SDOF.k_P)
        data["fmu"] = str(fmu_dir / f"linear_specimen{suffix}.fmu")
        cfg = resolve_run(built_in.with_changes(specimen=FmuMapping.from_dict(data, "specimen")))
        assert cfg.specimen is not None and cfg.specimen.model is not None
        assert cfg.specimen.model.fmi_version == ("3.0" if suffix else "2.0")
        runs[suffix] = run_inprocess(cfg)
    for role, states in runs[""].states.items():
        assert np.array_equal(runs["-fmi3"].states[role], states), role


def test_hs1_with_the_servo_fmu_is_the_built_in_servo_hydraulic_run_bit_for_bit(
    fmu_dir: Path, tmp_path: Path
) -> None:
    servo = FmuMapping.from_dict(example("servo_hydraulic", fmu_dir), "--actuator-fmu")
    built_in = RunConfig(
        run_id=f"fmu-hs1-{os.getpid()}",
        duration=0.5,
        lab=Lab(default=ChannelLab(actuator="servo-hydraulic")),
    )
    cfg = resolve_run(built_in.with_changes(lab=Lab(default=ChannelLab(actuator="fmu", fmu=servo))))
    res = launch(cfg, tmp_path, recorder=recorder_command)
    assert set(res.exit_codes.values()) == {0}
    ref = run_inprocess(built_in)
    for role, states in ref.states.items():
        got = res.trajectory.states[role]
        n = got.shape[1]  # (the built-in actuator also reports its servo states; the FMU's are its own)
        assert np.array_equal(got, states[:, :n]), role
    assert np.ptp(res.trajectory.states["actuator"][:, 0]) > 1e-4  # it moved
    rec = read_run(tmp_path / cfg.run_id / "run.mcap")
    assert rec.metadata["fmu/actuator.default"]["model_name"] == "servo_hydraulic"
    report = substitute(rec, "actuator")
    assert report.matches, report.line()


@pytest.mark.parametrize(
    ("fault", "cause"),
    [("fail_at", "doStep at t = 0.2 s failed"), ("nan_at", "output F (base.F_x) is nan at t = 0.2 s")],
)
def test_a_faulty_fmu_aborts_the_run_at_its_step_and_the_recording_keeps_every_step_before(
    fmu_dir: Path, tmp_path: Path, fault: str, cause: str, capsys: pytest.CaptureFixture[str]
) -> None:
    mapping = tmp_path / "specimen.json"
    mapping.write_text(json.dumps(example("linear_specimen", fmu_dir, **{fault: 0.2})))
    run_id = f"fmu-{fault.replace('_', '-')}-{os.getpid()}"
    argv = ["run", "--system", "linear", "--specimen", str(mapping), "--duration", "1"]
    code = main([*argv, "--run-id", run_id, "--out", str(tmp_path)])
    err = [line for line in capsys.readouterr().err.splitlines() if not line.startswith("progress")]
    assert code == 3
    # the step it could not compute: doStep from t = 0.2 (to step 201) fails; NaN is read at t = 0.2
    step = 201 if fault == "fail_at" else 200
    (line,) = [line for line in err if "aborted" in line]
    assert line.startswith(f"hybridlab: run aborted at step {step}: physical: fmu linear_specimen"), line
    assert cause in line
    rec = read_run(tmp_path / run_id / "run.mcap")
    assert rec.metadata["abort"]["node"] == "physical" and cause in rec.metadata["abort"]["reason"]
    forces = rec.messages[keys.signal(run_id, "physical", "computational", "measured_force")]
    assert sorted(m.message.step for m in forces if m.message is not None) == list(range(step))
