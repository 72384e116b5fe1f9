"""The FMU mapping of a role (config/fmu_mapping.py) and its check against a real FMU's
modelDescription (nodes/roles/fmu.py: inspect, resolve_run): every problem listed at once, each naming the
FMU; the faulty FMUs (another platform, model exchange only) refused before a run starts, exit 2."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from hybridlab.cli import main
from hybridlab.config.fmu_mapping import FmuMapping, Port, fmu_metadata
from hybridlab.config.lab import ChannelLab, Lab
from hybridlab.config.run import RunConfig
from hybridlab.errors import ConfigError
from hybridlab.nodes.roles.fmu import resolve_run

REPO = Path(__file__).resolve().parents[2]


def specimen(fmu: Path, **changes: Any) -> dict[str, Any]:
    """The README's mapping of example (a), with `fmu` and any key changed."""
    data = json.loads((REPO / "fmus" / "linear_specimen.json").read_text())
    data["fmu"] = str(fmu)
    data.update(changes)
    return data


def linear(mapping: dict[str, Any] | None) -> RunConfig:
    return RunConfig.from_dict(
        {"run_id": "fmu-map", "system": "linear", "structure": {}, "specimen": mapping}
    )


def test_the_example_mappings_resolve_and_pin_the_fmu(fmu_dir: Path) -> None:
    cfg = resolve_run(linear(specimen(fmu_dir / "linear_specimen.fmu")))
    assert cfg.specimen is not None and cfg.specimen.model is not None
    assert cfg.specimen.model.name == "linear_specimen" and cfg.specimen.model.fmi_version == "2.0"
    assert cfg.specimen.model.guid.startswith("{")
    # the pinned mapping survives the config's JSON form (what every node loads), hash and all
    again = RunConfig.from_dict(json.loads(cfg.to_json()))
    assert again == cfg and again.hash() == cfg.hash()
    meta = fmu_metadata(cfg.to_json())
    assert meta["fmu/physical"]["guid"] == cfg.specimen.model.guid
    assert meta["fmu/physical"]["model_name"] == "linear_specimen"
    assert meta["fmu/physical"]["version"] == "1.0"
    servo = FmuMapping.load(REPO / "fmus" / "servo_hydraulic.json", "--actuator-fmu")
    servo = FmuMapping(str(fmu_dir / "servo_hydraulic.fmu"), servo.inputs, servo.outputs, servo.parameters)
    hs1 = resolve_run(RunConfig(run_id="fmu-map", lab=Lab(default=ChannelLab(actuator="fmu", fmu=servo))))
    assert hs1.lab.default.fmu is not None and hs1.lab.default.fmu.model is not None
    assert set(fmu_metadata(hs1.to_json())) == {"fmu/actuator.default"}


def test_a_mapping_file_takes_its_fmu_path_from_its_folder(tmp_path: Path) -> None:
    (tmp_path / "m.json").write_text(json.dumps(specimen(Path("sub/x.fmu"))))
    m = FmuMapping.load(tmp_path / "m.json", "--specimen")
    assert Path(m.fmu) == (tmp_path / "sub" / "x.fmu").resolve()


def test_an_unreadable_mapping_file_is_one_config_error_naming_it(tmp_path: Path) -> None:
    latin = tmp_path / "latin.json"
    latin.write_bytes(b'{"fmu": "sp\xe9cimen.fmu"}')
    broken = tmp_path / "broken.json"
    broken.write_text('{"fmu": ')
    for path, why in ((latin, "not UTF-8"), (broken, "not valid JSON"), (tmp_path / "none.json", "No such")):
        with pytest.raises(ConfigError, match=why) as info:
            FmuMapping.load(path, "--specimen")
        assert str(info.value).startswith(f"--specimen {path}: ")


def test_the_shape_and_the_interface_are_checked_without_the_fmu() -> None:
    bad = specimen(
        Path("nowhere.fmu"),
        inputs={"x": {"interface": "base.z"}, "v": {"interface": "base.x_d", "unit": "m"}},
        outputs={},
        parameters={"k_P": "stiff"},
        colour="red",
    )
    with pytest.raises(ConfigError) as e:
        linear(bad)
    text = str(e.value)
    for part in ("unknown key 'specimen.colour'", "parameters.k_P = 'stiff'"):
        assert part in text
    ok_shape = specimen(
        Path("nowhere.fmu"),
        inputs={"x": {"interface": "base.z"}, "v": {"interface": "base.x_d", "unit": "m"}},
        outputs={},
    )
    with pytest.raises(ConfigError) as e:
        linear(ok_shape)
    assert len(e.value.problems) == 3, e.value.problems
    text = str(e.value)
    assert "interface 'base.z' is not an input of the specimen" in text
    assert "unit 'm', but base.x_d is in 'm/s'" in text
    assert "at least one load cell force" in text
    with pytest.raises(ConfigError, match=r"needs lab\.default\.fmu"):
        RunConfig(run_id="x", lab=Lab(default=ChannelLab(actuator="fmu")))
    with pytest.raises(ConfigError, match="has no physical role"):
        RunConfig.from_dict({"run_id": "x", "system": "RS", "specimen": specimen(Path("a.fmu"))})


def test_every_variable_problem_is_listed_at_once_naming_the_fmu(fmu_dir: Path) -> None:
    mapping = specimen(
        fmu_dir / "linear_specimen.fmu",
        inputs={
            "x": {"interface": "base.x"},
            "position": {"interface": "base.y"},  # missing
            "F": {"interface": "base.x_d"},  # an output mapped as an input
        },
        outputs={"a": {"interface": "base.F_x"}, "k_P": {"interface": "base.F_y"}},  # an input, a parameter
        parameters={"m_P": 1.0, "mass": 2.0, "x": 0.0},  # missing, an input
        state={"x_P": "nothing"},
    )
    with pytest.raises(ConfigError) as e:
        resolve_run(linear(mapping))
    problems = e.value.problems
    assert all("fmu linear_specimen (linear_specimen.fmu)" in p for p in problems), problems
    expected = (
        "inputs variable 'position' is not in its modelDescription",
        "inputs variable 'F' has causality output, not input",
        "inputs variable 'F' is in 'N', base.x_d in 'm/s'",
        "outputs variable 'a' has causality input, not output",
        "outputs variable 'k_P' has causality parameter, not output",
        "parameter 'mass' is not in its modelDescription",
        "parameter 'x' has causality input",
        "state x_P -> variable 'nothing' is not in its modelDescription",
        "outputs variable 'a' is in 'm/s2', base.F_x in 'N'",
        "outputs variable 'k_P' is in 'N/m', base.F_y in 'N'",
    )
    for part in expected:
        assert any(part in p for p in problems), (part, problems)
    assert len(problems) == len(expected), problems


@pytest.mark.parametrize(
    ("file", "cause"),
    [
        ("linear_specimen-win64.fmu", "has binaries for win64, not for this machine's linux64"),
        ("linear_specimen-me.fmu", "a model-exchange-only FMU (no co-simulation interface)"),
        ("absent.fmu", "no such file"),
    ],
)
def test_an_unusable_fmu_is_one_line_and_exit_2_before_the_run_starts(
    fmu_dir: Path, tmp_path: Path, file: str, cause: str, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "mapping.json"
    path.write_text(json.dumps(specimen(fmu_dir / file)))
    argv = ["run", "--system", "linear", "--specimen", str(path), "--out", str(tmp_path), "--duration", "0.1"]
    code = main(argv)
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1 and cause in err and Path(file).stem in err, err
    assert not any(tmp_path.glob("linear-*")), "nothing was started"


def test_the_actuator_units_follow_the_channel(fmu_dir: Path) -> None:
    """A servo FMU declares no unit (its stroke is the channel's); the specimen FMU's x is in m, so as
    an actuator of a rotational channel it is refused for its unit."""
    wrong = FmuMapping(
        str(fmu_dir / "linear_specimen.fmu"),
        inputs=(Port("x", "command"),),
        outputs=(Port("x", "achieved"), Port("v", "achieved_d"), Port("a", "achieved_dd")),
    )
    lab = Lab(channels=(("base.delta", ChannelLab(actuator="fmu", fmu=wrong)),))
    with pytest.raises(ConfigError) as e:
        resolve_run(RunConfig(run_id="x", lab=lab))
    text = str(e.value)
    assert "inputs variable 'x' is in 'm', command in 'rad'" in text
    assert "outputs variable 'x' has causality input, not output" in text
    assert "outputs variable 'a' is in 'm/s2', achieved_dd in 'rad/s2'" in text


def test_a_node_refuses_an_fmu_that_is_not_the_one_the_run_was_configured_with(fmu_dir: Path) -> None:
    from dataclasses import replace

    from hybridlab.nodes.runtime.inprocess import make_node

    cfg = resolve_run(linear(specimen(fmu_dir / "linear_specimen.fmu")))
    assert cfg.specimen is not None and cfg.specimen.model is not None
    other = replace(cfg.specimen.model, guid="{00000000-0000-0000-0000-000000000000}")
    moved = cfg.with_changes(specimen=replace(cfg.specimen, model=other))
    with pytest.raises(ConfigError) as e:
        make_node(moved, "physical")
    assert "the FMU file changed" in str(e.value) and "fmu linear_specimen" in str(e.value)
    make_node(cfg, "physical")  # the pinned one loads
