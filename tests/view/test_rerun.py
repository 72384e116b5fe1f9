"""`hybridlab view`: the Rerun view of a recording, built from real short runs (HS1 and HS3, t = 0.2,
recorded by the launcher) and read back from the saved .rrd with `rerun.chunk.RrdReader`; the crane's 3D
geometry against the generated energies; the tracking indicator on sines with a known lag.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.writer import Writer
from rerun.chunk import RrdReader

from hybridlab.analysis.monolithic import simulate
from hybridlab.cli import main
from hybridlab.config.run import RunConfig
from hybridlab.errors import ConfigError
from hybridlab.mechanics.generated import body_cabin_boom
from hybridlab.mechanics.parameters import CraneParameters
from hybridlab.mechanics.systems import load_system
from hybridlab.nodes.runtime.launcher import launch
from hybridlab.recorder.process import command as recorder_command
from hybridlab.recorder.reader import read_run
from hybridlab.recorder.replay import trajectory_from_recording
from hybridlab.view.rerun_geometry import boom_points, crane_geometry
from hybridlab.view.rerun_view import (
    CHANNELS,
    load_view,
    nice_ticks,
    norm_entity,
    recording_name,
    save_rrd,
    spawn_viewer,
    tracking_indicator,
    viewer_executable,
)

DURATION = 0.2


@dataclass
class Run:
    config: RunConfig
    mcap: Path
    rrd: Path


@dataclass
class Rrd:
    """A saved .rrd read back: per entity path, its temporal rows (sorted by step) and static columns."""

    application_id: str
    recording_id: str
    rows: dict[str, int] = field(default_factory=dict)
    timelines: dict[str, set[str]] = field(default_factory=lambda: defaultdict(set))
    columns: dict[str, dict[str, list[Any]]] = field(default_factory=dict)
    static: dict[str, dict[str, list[Any]]] = field(default_factory=dict)
    views: dict[str, str] = field(default_factory=dict)  # blueprint: view origin -> name
    blueprint: dict[str, dict[str, list[Any]]] = field(default_factory=dict)  # entity -> its columns


def read_rrd(path: Path) -> Rrd:
    reader = RrdReader(path)
    (entry,) = reader.recordings()
    out = Rrd(entry.application_id, entry.recording_id)
    parts: dict[str, list[dict[str, list[Any]]]] = defaultdict(list)
    for chunk in reader.stream():
        batch = chunk.to_record_batch()
        cols = {n: batch.column(n).to_pylist() for n in batch.schema.names if n != "rerun.controls.RowId"}
        if chunk.is_static:
            out.static.setdefault(chunk.entity_path, {}).update(cols)
            continue
        out.rows[chunk.entity_path] = out.rows.get(chunk.entity_path, 0) + chunk.num_rows
        out.timelines[chunk.entity_path] |= set(chunk.timeline_names)
        parts[chunk.entity_path].append(cols)
    for entity, chunks in parts.items():
        merged: dict[str, list[Any]] = defaultdict(list)
        for cols in chunks:
            for n, v in cols.items():
                merged[n] += v
        order = np.argsort(merged["step"], kind="stable")
        out.columns[entity] = {n: [v[i] for i in order] for n, v in merged.items()}
    for (bp,) in [reader.blueprints()]:
        for chunk in reader.stream(store=bp):
            batch = chunk.to_record_batch()
            names = batch.schema.names
            out.blueprint.setdefault(chunk.entity_path, {}).update(
                {n: batch.column(n).to_pylist() for n in names if not n.startswith(("rerun.", "log_"))}
            )
            if "ViewBlueprint:space_origin" in names:
                origin = batch.column("ViewBlueprint:space_origin").to_pylist()[-1][0]
                name = batch.column("ViewBlueprint:display_name").to_pylist()[-1][0]
                out.views[origin] = name
    return out


@pytest.fixture(scope="module", params=["HS1", "HS3"])
def run(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Run:
    tmp = tmp_path_factory.mktemp(request.param)
    config = RunConfig(run_id=f"view-{request.param}", system=request.param, duration=DURATION)
    res = launch(config, tmp, recorder=recorder_command)
    mcap = res.run_dir / "run.mcap"
    assert mcap.exists(), "the launcher recorded no run.mcap"
    rrd = tmp / "view.rrd"
    assert main(["view", str(mcap), "--save", str(rrd), "--scale", "20"]) == 0
    return Run(config, mcap, rrd)


def expected_entities(joints: tuple[str, ...]) -> dict[str, str]:
    """entity path -> grid ("samples", "steps", "norms") of every temporal entity the viewer shows."""
    grid = {f"/world/{p}": "samples" for p in ("ground", "cabin", "mast", "boom", "cable", "payload")}
    grid |= {f"/world/support/frame{j}": "samples" for j in range(1, 5)}
    grid |= {"/norms/WS/E_s": "norms", "/norms/WS/E_E": "norms"}
    for j in joints:
        for q in CHANNELS:
            grid |= {f"/interface/{j}/{q}": "samples", f"/norms/HI/{j}/{q}": "norms"}
            grid |= {f"/norms/HS/{j}/{q}": "norms", f"/actuator/{j}/{q}": "steps"}
            grid |= {f"/tracking/{j}/{q}": "steps", f"/sync/{j}/{q}/points": "steps"}
        grid |= {f"/forces/{j}/F": "steps", f"/forces/{j}/M_z": "steps"}
    return grid


def test_rrd_has_every_entity_on_both_timelines(run: Run) -> None:
    rrd = read_rrd(run.rrd)
    cfg = run.config
    joints = {"HS1": ("base",), "HS3": ("base", "boom")}[cfg.system]
    assert (rrd.application_id, rrd.recording_id) == ("hybridlab", cfg.run_id)
    samples = cfg.steps // cfg.state_every + 1
    want = {"samples": samples, "steps": cfg.steps + 1, "norms": samples - 1}  # E(0) is nan: left out
    grid = expected_entities(joints)
    assert set(rrd.rows) == set(grid)
    for entity, kind in grid.items():
        assert rrd.rows[entity] == want[kind], entity
        assert rrd.timelines[entity] == {"sim_time", "step"}, entity
        cols = rrd.columns[entity]
        step = np.array(cols["step"])
        sim = np.array([t.total_seconds() for t in cols["sim_time"]])  # durations
        assert np.allclose(sim, step * cfg.dt, atol=1e-9), entity
        assert step[-1] == cfg.steps, entity
    for static in ("/about", "/world", "/world/payload_path"):
        assert static in rrd.static
    assert "TextDocument:text" in rrd.static["/about"]
    for j in joints:
        for q in CHANNELS:
            assert f"/sync/{j}/{q}/ideal" in rrd.static
    # the blueprint lays out every group
    origins = set(rrd.views)
    assert {"/world", "/about", "/norms/WS", "/norms/HI", "/norms/HS"} <= origins
    for j in joints:
        assert {f"/forces/{j}/F", f"/forces/{j}/M_z"} <= origins
        for q in CHANNELS:
            assert {f"/{g}/{j}/{q}" for g in ("interface", "actuator", "sync", "tracking")} <= origins


def test_rrd_values_are_the_recordings(run: Run) -> None:
    rrd = read_rrd(run.rrd)
    rec = read_run(run.mcap)
    sol = trajectory_from_recording(rec).solution()
    geo = crane_geometry(sol, 20.0)
    payload = np.array([p[0] for p in rrd.columns["/world/payload"]["Points3D:positions"]])
    assert np.allclose(payload, geo.payload, atol=1e-5)  # float32 in Rerun
    boom = np.array([s[0] for s in rrd.columns["/world/boom"]["LineStrips3D:strips"]])
    assert np.allclose(boom[:, 2], geo.tip, atol=1e-5)
    joint = "base"
    commands = [m.message for t, ms in rec.messages.items() if t.endswith("/command") for m in ms]
    command_x = {c.step: c.values[list(c.joints).index(joint), 0] for c in commands if joint in c.joints}
    scalars = np.array(rrd.columns[f"/actuator/{joint}/x"]["Scalars:scalars"])
    steps = rrd.columns[f"/actuator/{joint}/x"]["step"]
    assert np.array_equal(scalars[:, 0], [command_x[k] for k in steps])  # float64: exact
    interface = np.array(rrd.columns[f"/interface/{joint}/delta"]["Scalars:scalars"])
    assert np.array_equal(interface[:, 0], sol.interface(joint, "C")[:, 2])
    assert np.array_equal(interface[:, 1], sol.interface(joint, "P")[:, 2])


@pytest.mark.skipif(
    shutil.which("rerun") is None and not (Path(sys.executable).parent / "rerun").exists(),
    reason="no rerun CLI",
)
def test_rrd_verifies(run: Run) -> None:
    exe = shutil.which("rerun") or str(Path(sys.executable).parent / "rerun")
    res = subprocess.run([exe, "rrd", "verify", str(run.rrd)], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0, res.stderr


def test_salvaged_recording_is_shown_up_to_its_end(run: Run, tmp_path: Path) -> None:
    data = run.mcap.read_bytes()
    torn = tmp_path / "torn.mcap"
    torn.write_bytes(data[: int(len(data) * 0.6)])
    if not read_run(torn).recovered:
        pytest.skip("cut landed in the summary")
    stats = save_rrd(torn, tmp_path / "torn.rrd")
    rrd = read_rrd(tmp_path / "torn.rrd")
    full = run.config.steps // run.config.state_every + 1
    assert 2 <= rrd.rows["/world/payload"] < full
    assert stats.rows["world/payload"] == rrd.rows["/world/payload"]
    assert "salvaged" in rrd.static["/about"]["TextDocument:text"][0][0]


def test_view_spawns_the_viewer_beside_the_interpreter(run: Run, monkeypatch: pytest.MonkeyPatch) -> None:
    """Without --save: rr.spawn of the `rerun` beside sys.executable (a venv's bin, not on PATH) with
    the blueprint, then the data to that recording."""
    import rerun as rr

    calls: list[dict[str, Any]] = []

    def fake_spawn(**kwargs: Any) -> None:
        calls.append(kwargs)
        kwargs["recording"].memory_recording()  # a sink that keeps the data in memory instead of a viewer

    monkeypatch.setattr(rr, "spawn", fake_spawn)
    monkeypatch.setenv("PATH", "/nonexistent")
    stats = spawn_viewer(run.mcap, 5.0)
    assert calls and calls[0]["default_blueprint"] is not None
    assert calls[0]["executable_path"] == str(Path(sys.executable).parent / "rerun")
    assert calls[0]["recording"].get_recording_id() == run.config.run_id
    assert stats.out is None and stats.rows["world/payload"] > 0


def test_without_a_viewer_view_says_how_to_get_one(
    run: Run, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """No `rerun` beside the interpreter nor on PATH: one line naming the cure, exit 2, nothing spawned."""
    monkeypatch.setattr(sys, "executable", str(tmp_path / "bin" / "python"))
    monkeypatch.setenv("PATH", str(tmp_path))
    with pytest.raises(ConfigError, match="pip install rerun-sdk"):
        viewer_executable()
    assert run_cli(["view", str(run.mcap)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no Rerun viewer" in err and "--save" in err, err


def test_bad_input_gives_one_line_errors(
    run: Run, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    not_mcap = tmp_path / "notes.mcap"
    not_mcap.write_text("not a recording\n")
    torn = tmp_path / "torn.mcap"
    torn.write_bytes(run.mcap.read_bytes()[:40])
    (tmp_path / "dir.rrd").mkdir()
    no_run = tmp_path / "empty.mcap"
    with open(no_run, "wb") as f:
        w = Writer(f)
        w.start()
        w.finish()
    cases = [
        ([str(tmp_path / "missing.mcap"), "--save", str(tmp_path / "a.rrd")], "missing.mcap"),
        ([str(not_mcap), "--save", str(tmp_path / "a.rrd")], "not an MCAP file"),
        ([str(torn), "--save", str(tmp_path / "a.rrd")], "torn.mcap"),
        ([str(no_run), "--save", str(tmp_path / "a.rrd")], "configuration"),
        ([str(run.mcap), "--save", str(tmp_path / "dir.rrd")], "is a directory"),
        ([str(run.mcap), "--save", str(tmp_path / "t.txt")], "ending in .rrd"),
        ([str(run.mcap), "--scale", "0", "--save", str(tmp_path / "a.rrd")], "--scale"),
        ([str(run.mcap), "--scale", "abc", "--save", str(tmp_path / "a.rrd")], "--scale"),
    ]
    for argv, needle in cases:
        assert run_cli(["view", *argv]) == 2, argv
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and err.startswith("hybridlab: error:"), err
        assert needle in err, err
    assert not (tmp_path / "a.rrd").exists()
    assert not list(tmp_path.glob("*.partial"))


def run_cli(argv: list[str]) -> int:
    """hybridlab's exit status (argparse's errors exit through SystemExit)."""
    try:
        return main(argv)
    except SystemExit as e:
        return int(e.code or 0)


# ---- geometry and the tracking indicator (no run needed) ----


@pytest.mark.parametrize("system", ["RS", "HS1", "HS2", "HS3"])
def test_geometry_matches_the_generated_potential(system: str) -> None:
    """Boom centre of mass and payload heights give the generated U exactly; the drawn pivot is the
    cabin's (the generated 'boom.upstream' pose); boom and cable have their lengths."""
    sol = simulate(system, duration=1.0)
    geo = crane_geometry(sol, 1.0)
    P = sol.params
    L, m, s = P.lengths, P.inertias, P.stiffness
    u = np.column_stack([sol.coordinate(f"u{i}") for i in range(1, 9)])
    K = np.array([[s.K[0], s.K[1]], [s.K[1], s.K[2]]])
    U = sum(
        0.5 * np.einsum("ni,ij,nj->n", u[:, 2 * j : 2 * j + 2], K, u[:, 2 * j : 2 * j + 2]) for j in range(4)
    )
    dR = sol.coordinate("R") - L.R_0
    U = U + m.m_r * P.g * (L.l_q + L.l_r) + m.m_b * P.g * geo.boom[:, 1, 2] + m.m_m * P.g * geo.payload[:, 2]
    U = U + s.k_m * dR**2 / 2 + s.k_b * sol.coordinate("gamma") ** 2 / 2
    assert np.allclose(U, sol.observable("U"), rtol=1e-12, atol=1e-9)
    pivot = np.column_stack([sol.observable("boom.upstream.x"), sol.observable("boom.upstream.y")])
    assert np.allclose(geo.mast[:, 2, :2], pivot, atol=1e-12)
    assert np.allclose(np.linalg.norm(geo.tip - geo.pivot, axis=1), L.l_b + L.l_t)
    assert np.allclose(np.linalg.norm(geo.payload - geo.tip, axis=1), sol.coordinate("R"))
    # with scale 1 the frames' tops carry the cabin base (Eq. 18): the mean of frames 1 and 3 is x_s
    tops = geo.frames[:, :, 5].mean(axis=2)  # (n, frame, xyz): middle of each top floor
    assert np.allclose(0.5 * (tops[:, 0, 0] + tops[:, 2, 0]), sol.observable("base.upstream.x"))
    assert np.allclose(0.5 * (tops[:, 1, 1] + tops[:, 3, 1]), sol.observable("base.upstream.y"))


def test_payload_velocity_matches_the_generated_kinetic_energy() -> None:
    """Swinging only (phi', theta' != 0): T of the cabin-boom body is m_m |v_m|^2 / 2, v_m from the
    drawn payload position differentiated numerically: the horizontal components are right too."""
    params = CraneParameters()
    p = load_system("HS1").parameter_vector(params)
    rng = np.random.default_rng(7)
    for _ in range(5):
        q = np.array([1.0, 0.05, 0.02, 1e-7, 1.2 + 0.5 * rng.random(), 1.3 + 0.5 * rng.random(), 1e-5])
        qd = np.zeros(7)
        qd[4], qd[5] = rng.normal(size=2)
        T, _ = body_cabin_boom.energy(q, qd, np.zeros(6), p)

        def x_m(y: np.ndarray) -> np.ndarray:
            R = params.lengths.R_0 + y[3]
            pivot, gamma, r, phi, theta = np.array([y[:3]]), y[6:7], np.array([R]), y[4:5], y[5:6]
            return boom_points(pivot, gamma, r, phi, theta, params)[3][0]

        eps = 1e-6
        v = (x_m(q + eps * qd) - x_m(q - eps * qd)) / (2 * eps)
        assert 0.5 * params.inertias.m_m * v @ v == pytest.approx(T, rel=1e-7)


def test_tracking_indicator_is_the_enclosed_area() -> None:
    t = np.linspace(0.0, 10 * 2 * np.pi, 100_001)  # ten cycles
    a, phi = 0.3, 0.05
    lag = tracking_indicator(a * np.sin(t), a * np.sin(t - phi))
    lead = tracking_indicator(a * np.sin(t), a * np.sin(t + phi))
    exact = 10 * np.pi * a**2 * np.sin(phi)
    assert lag[0] == 0.0 and lag[-1] == pytest.approx(exact, rel=1e-6)
    assert lead[-1] == pytest.approx(-exact, rel=1e-6)
    assert np.all(np.diff(lag[::1000]) > 0)  # it grows with every part of a cycle's lag
    same = tracking_indicator(np.sin(t), np.sin(t))
    assert np.max(np.abs(same)) < 1e-12
    with pytest.raises(ConfigError):
        tracking_indicator(np.zeros(3), np.zeros(4))


def test_default_scale_is_the_one_help_shows() -> None:
    from hybridlab.cli.view_command import DEFAULT_SCALE_TEXT
    from hybridlab.view.rerun_view import DEFAULT_SCALE

    assert float(DEFAULT_SCALE_TEXT) == DEFAULT_SCALE


def test_norm_entities() -> None:
    assert norm_entity("E_s^WS") == "norms/WS/E_s"
    assert norm_entity("E_E^WS") == "norms/WS/E_E"
    assert norm_entity("E^HI_delta[base]") == "norms/HI/base/delta"
    assert norm_entity("E^HS_y[boom]") == "norms/HS/boom/y"
    with pytest.raises(ConfigError):
        norm_entity("E^XX")


def test_bad_scale_is_a_config_error(run: Run) -> None:
    with pytest.raises(ConfigError, match="scale"):
        load_view(run.mcap, 0.0)


def test_a_run_streams_the_crane_to_rerun_as_it_goes(tmp_path: Path) -> None:
    """`hybridlab run --rerun FILE.rrd`: the live stream has the crane and the interface signals at
    every state sample, on the same timelines as `hybridlab view`."""
    rrd = tmp_path / "live.rrd"
    argv = [
        "run",
        "--system",
        "HS2",
        "--duration",
        "0.3",
        "--run-id",
        "live-hs2",
        "--rerun",
        str(rrd),
        "--out",
        str(tmp_path / "runs"),
    ]
    assert main(argv) == 0
    got = read_rrd(rrd)
    assert got.recording_id == "live-hs2"
    samples = round(0.3 / 0.01) + 1
    for entity in ("/world/cabin", "/world/boom", "/world/payload", "/interface/boom/x"):
        assert got.rows.get(entity) == samples, (entity, got.rows.get(entity))
        assert {"sim_time", "step"} <= got.timelines[entity]
    # what `hybridlab view` shows besides: every step of the actuator, sync subspace, TI and forces,
    # the running norms, the criteria table and the payload's path at the end, the run's properties
    steps = round(0.3 / 1e-3) + 1
    for entity in ("/actuator/boom/x", "/sync/boom/delta/points", "/tracking/boom/y", "/forces/boom/F"):
        assert got.rows.get(entity) == steps, (entity, got.rows.get(entity))
    for entity in ("/norms/WS/E_s", "/norms/HI/boom/x", "/norms/HS/boom/delta"):
        assert got.rows.get(entity) == samples - 1, (entity, got.rows.get(entity))  # E(0) is nan
    assert "| boom x |" in got.static["/criteria"]["TextDocument:text"][0][0]
    assert {"/world/payload_path", "/sync/boom/x/axes", "/about"} <= set(got.static)
    assert got.static["/__properties/run"]["run_id"][0][0] == "live-hs2"


# ---- what a person sees: framing, the sync subspace, names, order ----


def test_the_camera_frames_the_whole_crane(run: Run) -> None:
    """The blueprint's 3D eye looks at the centre of the crane's bounding box over the whole run, far
    enough that every corner of the box is within 27.5 degrees of the line of sight (half the viewer's
    default vertical field of view, 55 degrees), from above the box's middle; the title names the
    support's scale."""
    from hybridlab.view.rerun_geometry import bounds

    rrd = read_rrd(run.rrd)
    (eye,) = [c for c in rrd.blueprint.values() if "EyeControls3D:position" in c]
    position = np.array(eye["EyeControls3D:position"][-1][0])
    target = np.array(eye["EyeControls3D:look_target"][-1][0])
    lower, upper = bounds(crane_geometry(trajectory_from_recording(read_run(run.mcap)).solution(), 20.0))
    assert np.allclose(target, 0.5 * (lower + upper), atol=1e-5)
    sight = (target - position) / np.linalg.norm(target - position)
    for corner in np.array(np.meshgrid(*zip(lower, upper, strict=True))).T.reshape(-1, 3):
        ray = (corner - position) / np.linalg.norm(corner - position)
        assert np.degrees(np.arccos(np.clip(ray @ sight, -1, 1))) <= 27.5, corner
    assert position[2] > upper[2] * 0.5
    assert rrd.views["/world"] == "crane (support displacements x 20)"


def test_the_sync_subspace_rises_with_labelled_axes(run: Run) -> None:
    """Drawn at (command, -achieved) in a y-down 2D view: the ideal line rises on the screen, the
    points are the recorded motions minus the step-0 command, the tick labels name the true values at
    their places on both axes (equal scales: one tick list for both), and the bounds hold the square."""
    rrd = read_rrd(run.rrd)
    rec = read_run(run.mcap)
    from hybridlab.recorder.replay import signal_series

    series = signal_series(rec)
    joint = "base"
    cmd, ach = series["command", joint], series["achieved", joint]
    assert np.array_equal(cmd.steps, ach.steps)
    for i, q in enumerate(CHANNELS):
        ((x0, y0), (x1, y1)) = rrd.static[f"/sync/{joint}/{q}/ideal"]["LineStrips2D:strips"][0][0]
        assert x1 > x0 and y1 < y0 and np.isclose(x1 - x0, y0 - y1)  # up and to the right, slope 1
        points = rrd.columns[f"/sync/{joint}/{q}/points"]
        assert points["step"] == list(cmd.steps)
        xy = np.array([p[0] for p in points["Points2D:positions"]])
        origin = cmd.values[0, i]
        assert np.allclose(xy[:, 0], cmd.values[:, i] - origin, atol=1e-6)  # float32 in Rerun
        assert np.allclose(xy[:, 1], -(ach.values[:, i] - origin), atol=1e-6)
        axes = rrd.static[f"/sync/{joint}/{q}/axes/x_ticks"]
        values = [float(v) for v in axes["Points2D:labels"][0]]
        assert len(values) >= 2 and [p[0] for p in axes["Points2D:positions"][0]] == pytest.approx(
            values, rel=1e-3
        )
        yt = rrd.static[f"/sync/{joint}/{q}/axes/y_ticks"]
        assert [-p[1] for p in yt["Points2D:positions"][0]] == pytest.approx(
            [float(v) for v in yt["Points2D:labels"][0]], rel=1e-3
        )
        titles = rrd.static[f"/sync/{joint}/{q}/axes/titles"]["Points2D:labels"][0]
        assert any(t.startswith("command") for t in titles) and any("achieved" in t for t in titles)
    bounds = [c for c in rrd.blueprint.values() if "VisualBounds2D:range" in c]
    assert len(bounds) == 3 * len(run_joints(run))


def run_joints(run: Run) -> tuple[str, ...]:
    return {"HS1": ("base",), "HS3": ("base", "boom")}[run.config.system]


def test_titles_are_short_and_every_plot_has_units(run: Run) -> None:
    rrd = read_rrd(run.rrd)
    for origin, name in rrd.views.items():
        if origin.startswith(("/actuator", "/interface", "/sync", "/tracking", "/forces")):  # 3 a row
            assert len(name) <= 22 and name.endswith("]"), (origin, name)  # units last, short
        elif origin.startswith("/norms/"):
            assert len(name) <= 34 and name.endswith("[-]"), (origin, name)
    text = rrd.static["/criteria"]["TextDocument:text"][0][0]
    channels = [ln.split("|")[1].strip() for ln in text.splitlines() if ln.startswith("| b")]
    assert channels == [f"{j} {q}" for j in run_joints(run) for q in CHANNELS]  # cut order, as the plots
    assert max(len(ln) for ln in text.splitlines() if ln.startswith("|")) <= 72  # no horizontal scrolling


def test_the_recording_carries_its_name_and_properties(run: Run) -> None:
    rrd = read_rrd(run.rrd)
    cfg = run.config
    assert rrd.static["/__properties"]["RecordingInfo:name"][0][0] == recording_name(cfg)
    props = {k: v[0][0] for k, v in rrd.static["/__properties/run"].items()}
    assert props["run_id"] == cfg.run_id and props["system"] == cfg.system
    assert float(props["Omega [rad/s]"]) == cfg.params.excitation.Omega
    assert float(props["dt [s]"]) == cfg.dt and props["config_hash"] == cfg.hash()
    assert props["status"] == "complete"
    versions = {k: v[0][0] for k, v in rrd.static["/__properties/versions"].items()}
    assert {"hybridlab", "zenoh", "numpy", "rerun_sdk"} <= set(versions)


def test_nice_ticks() -> None:
    assert list(nice_ticks(-0.0011, 0.00085)) == pytest.approx([-0.001, -0.0005, 0.0, 0.0005])
    assert list(nice_ticks(0.0, 1.0)) == pytest.approx([0.0, 0.5, 1.0])
    assert list(nice_ticks(-0.23, 0.02)) == pytest.approx([-0.2, -0.1, 0.0])
    assert list(nice_ticks(3.0, 3.0)) == [3.0]


# ---- every recording hybridlab makes ----


def _status(rrd: Rrd) -> str:
    return str(rrd.static["/__properties/run"]["status"][0][0])


def test_a_run_aborted_by_an_interlock_is_shown_up_to_the_abort(tmp_path: Path) -> None:
    argv = ["run", "--system", "HS1", "--duration", "0.5", "--run-id", "view-abort", "--out", str(tmp_path)]
    assert run_cli([*argv, "--max-stroke", "1e-4,1e-3"]) == 3
    rrd_path = tmp_path / "abort.rrd"
    assert run_cli(["view", str(tmp_path / "view-abort" / "run.mcap"), "--save", str(rrd_path)]) == 0
    rrd = read_rrd(rrd_path)
    status = _status(rrd)
    assert "aborted at step" in status and "interlock" in status and "state samples to step" in status
    last = max(rrd.columns["/world/payload"]["step"])
    assert 0 < last < 500 and max(rrd.columns["/actuator/base/x"]["step"]) >= last
    assert "What is missing" in rrd.static["/about"]["TextDocument:text"][0][0]
    assert "/norms/WS/E_s" in rrd.rows


def test_a_killed_recorders_file_is_shown_raw_and_recovered(run: Run, tmp_path: Path) -> None:
    """The torn file as is (salvaged while read) and after `hybridlab recover` (a complete file
    without the recorder's "end" record) give the same view, and both say what is missing."""
    data = run.mcap.read_bytes()
    torn = tmp_path / "torn.mcap"
    torn.write_bytes(data[: int(len(data) * 0.6)])
    if not read_run(torn).recovered:
        pytest.skip("cut landed in the summary")
    fixed = tmp_path / "fixed.mcap"
    assert run_cli(["recover", str(torn), "--out", str(fixed)]) == 0
    assert not read_run(fixed).recovered
    rows = {}
    for name, f in (("torn", torn), ("fixed", fixed)):
        out = tmp_path / f"{name}.rrd"
        assert run_cli(["view", str(f), "--save", str(out)]) == 0
        rrd = read_rrd(out)
        rows[name] = rrd.rows
        assert "state samples to step" in _status(rrd)
        assert ("salvaged" in _status(rrd)) == (name == "torn")
    assert rows["torn"] == rows["fixed"]


def test_a_linear_run_is_viewed_and_streamed_live(tmp_path: Path) -> None:
    """The linear structure: no crane and no RS, the interface, actuator, sync subspace and forces."""
    live = tmp_path / "live.rrd"
    argv = ["run", "--system", "linear", "--duration", "0.2", "--run-id", "view-lin", "--out", str(tmp_path)]
    assert run_cli([*argv, "--rerun", str(live)]) == 0
    out = tmp_path / "lin.rrd"
    assert run_cli(["view", str(tmp_path / "view-lin" / "run.mcap"), "--save", str(out)]) == 0
    for path in (out, live):
        rrd = read_rrd(path)
        assert not any(e.startswith(("/world", "/norms")) for e in rrd.rows), path
        for entity in ("/interface/base/x", "/actuator/base/x", "/sync/base/x/points", "/forces/base/F"):
            assert rrd.rows.get(entity, 0) > 0, (path, entity)


# ---- Foxglove: each step at its own time ----

FOXGLOVE = Path(__file__).resolve().parents[1] / "foxglove"


@pytest.mark.skipif(
    shutil.which("node") is None or not (FOXGLOVE / "node_modules" / "@mcap" / "core").is_dir(),
    reason="needs node and `npm ci --prefix tests/foxglove` (@mcap/core, @mcap/support, protobufjs)",
)
def test_foxglove_plays_every_step_at_its_own_time(run: Run) -> None:
    """Read with Foxglove's libraries in log-time order (its player's): every message decodes from the
    embedded schema, its log time is its t_k, and every signal and state channel has one log time per
    message, rising with the step."""
    import json

    res = subprocess.run(
        ["node", str(FOXGLOVE / "playback.mjs"), str(run.mcap)], capture_output=True, text=True, timeout=120
    )
    assert res.returncode == 0, res.stderr
    got = json.loads(res.stdout)
    assert got["log_time_order"]
    cfg = run.config
    lockstep = {
        t: v
        for t, v in got["topics"].items()
        if v["kind"] in ("command", "achieved", "measured_force", "state")
    }
    assert lockstep
    for topic, v in got["topics"].items():
        assert v["worst_log_time_vs_t_ns"] <= 1, topic
    for topic, v in lockstep.items():
        assert v["distinct_log_times"] == v["messages"] and v["steps_rise"], topic
        assert v["last_log_time_ns"] - v["first_log_time_ns"] == round(cfg.duration * 1e9), topic
