"""`hybridlab sweep` end to end: a real local Dask cluster on 127.0.0.1, interruption and resume, a failing
run, bad grids, and the chaos measure on cases whose behaviour was checked by hand (Omega = 0.5 is
regular: a 1e-9 change of phi(0) stays ~1e-9; at Omega = 5.0 the payload swings out towards the pole and
the change reaches ~0.2 by t = 100)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

import psutil
import pytest

from hybridlab.errors import ConfigError, RunError
from hybridlab.studies.sweep import (
    RunSettings,
    RunStore,
    SweepConfig,
    Tasks,
    collect_rows,
    hybrid_task,
    parse_omega_spec,
    read_table,
    run_sweep,
    write_table,
)

CLI = [sys.executable, "-m", "hybridlab.cli"]
QUICK = ["sweep", "--quick", "--omega", "0.5,2,3.5,5", "--duration", "20", "--workers", "2"]


def _descendants(pid: int) -> list[psutil.Process]:
    try:
        return psutil.Process(pid).children(recursive=True)
    except psutil.NoSuchProcess:
        return []


def _assert_gone(procs: list[psutil.Process]) -> None:
    _, alive = psutil.wait_procs(procs, timeout=10)
    assert not alive, f"left-over processes: {[p.pid for p in alive]}"


def _run_files(out: Path) -> dict[str, int]:
    return {str(p.relative_to(out)): p.stat().st_mtime_ns for p in (out / "runs").rglob("*.json")}


def test_quick_sweep_interrupted_then_resumed(tmp_path: Path) -> None:
    out = tmp_path / "sweep"
    env = os.environ | {"PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen([*CLI, *QUICK, "--out", str(out)], env=env, text=True, stderr=subprocess.PIPE)
    children: list[psutil.Process] = []
    deadline = time.monotonic() + 60
    while not list((out / "runs").rglob("*.json")):  # interrupt as soon as the first run is stored
        assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
        assert time.monotonic() < deadline, "no run stored within 60 s"
        children = _descendants(proc.pid) or children
        time.sleep(0.05)
    children += _descendants(proc.pid)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "hybridlab: interrupted" in err
    _assert_gone(children)
    before = _run_files(out)
    assert 0 < len(before) < 4 * 4 + 4  # some, not all, of the 16 runs and 4 spectra

    r = subprocess.Popen([*CLI, *QUICK, "--out", str(out)], text=True, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE)  # fmt: skip
    time.sleep(1.0)
    children = _descendants(r.pid)
    stdout, err = r.communicate(timeout=120)
    assert r.returncode == 0, err
    _assert_gone(children)
    assert f"{len(before)} already stored" in stdout
    after = _run_files(out)
    assert all(after[k] == v for k, v in before.items()), "a stored run was recomputed"
    assert len(after) == 4 * 4 + 4
    assert "left (" in err  # the progress line with its estimate of the time left

    rows = read_table(out / "norms.csv")
    assert len(rows) == 4 * 3 and all(r["status"] == "ok" for r in rows)
    assert {r["interface"] for r in rows if r["system"] == "HS2"} == {"boom"}
    assert all(r["rs_regime"] in ("regular", "sensitive", "chaotic") for r in rows)
    assert all(0 < r["E_s^WS"] < 10 and r["E^HS_y"] > 0 for r in rows)
    for n in range(8, 17):
        for ext in ("png", "svg"):
            assert len(list((out / "figures").glob(f"fig{n:02d}_*.{ext}"))) == 1
    report = (out / "report.md").read_text()
    assert "HS1 never go above 0.4" in report and "**reproduced**" in report
    assert "chaotic" in report and "paper-notes N3" in report


def _failing_hybrid(settings: RunSettings, system: str, omega: float, ref: Any) -> dict[str, Any]:
    if system == "HS2" and omega == 2.0:
        raise RunError("HS2 solver stopped at t <= 5: injected failure")
    return hybrid_task(settings, system, omega, ref)


def test_a_failed_run_is_reported_and_does_not_stop_the_others(tmp_path: Path) -> None:
    from distributed import Client, LocalCluster

    settings = RunSettings(duration=5.0, spectrum_duration=5.0)
    config = SweepConfig(tmp_path, (1.0, 2.0), ("RS", "HS1", "HS2"), settings)
    with (
        LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as cluster,
        Client(cluster) as client,
    ):
        outcome = run_sweep(config, client, tasks=Tasks(hybrid=_failing_hybrid))
        assert [(f["system"], f["Omega"]) for f in outcome.failures] == [("HS2", 2.0)]
        fail = outcome.failures[0]
        assert fail["error"] == "RunError: HS2 solver stopped at t <= 5: injected failure"
        assert fail["duration"] == 5.0 and fail["A"] == 0.1
        store = RunStore(tmp_path)
        assert store.load_failure("HS2", 2.0) is not None
        assert all(store.done(s, w) for s in ("RS", "HS1") for w in (1.0, 2.0)) and store.done("HS2", 1.0)
        rows = {(r["system"], r["Omega"]): r for r in collect_rows(config)}
        assert rows["HS2", 2.0]["status"] == "failed" and "injected" in rows["HS2", 2.0]["error"]
        assert rows["HS1", 2.0]["status"] == "ok"
        write_table(list(rows.values()), tmp_path / "norms.csv")
        assert read_table(tmp_path / "norms.csv")[3]["error"] == fail["error"]

        again = run_sweep(config, client)  # the resume retries the failed run only
        assert again.computed == 1 and not again.failures and again.stored_before == again.total - 1
        assert store.done("HS2", 2.0) and store.load_failure("HS2", 2.0) is None


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("1:0:0.1", "--omega '1:0:0.1': STOP = 0 must be >= START = 1"),
        ("0.1:10", "--omega '0.1:10': '0.1:10' is not START:STOP:STEP (three numbers)"),
        ("0.1:10:0", "--omega '0.1:10:0': STEP = 0 must be > 0"),
        ("abc", "--omega 'abc': 'abc' is not a number"),
        ("1.5,-2", "--omega '1.5,-2': Omega = -2 must be >= 0"),
        ("inf", "--omega 'inf': 'inf' is not a finite number"),
    ],
)
def test_bad_omega_is_a_one_line_error(tmp_path: Path, spec: str, message: str) -> None:
    r = subprocess.run([*CLI, "sweep", "--omega", spec], capture_output=True, text=True, timeout=60,
                       cwd=tmp_path, check=False)  # fmt: skip
    assert r.returncode == 2
    assert r.stderr == f"hybridlab: error: {message}\n"
    assert not (tmp_path / "sweep").exists()


def test_every_bad_setting_is_listed_at_once(tmp_path: Path) -> None:
    r = subprocess.run([*CLI, "sweep", "--omega", "x", "--systems", "RS,HS9", "--scheduler", "localhost"],
                       capture_output=True, text=True, timeout=60, cwd=tmp_path, check=False)  # fmt: skip
    assert r.returncode == 2 and len(r.stderr.splitlines()) == 1
    for part in ("'x' is not a number", "unknown system 'HS9'", "expected tcp://HOST:PORT"):
        assert part in r.stderr


def test_the_paper_grid_has_199_values() -> None:
    grid = parse_omega_spec("0.1:10:0.05")
    assert len(grid) == 199 and grid[0] == 0.1 and grid[-1] == 10.0 and 1.75 in grid and 5.4 in grid
    assert parse_omega_spec("2,1:1.5:0.25,2") == (1.0, 1.25, 1.5, 2.0)


def test_a_resume_with_other_settings_is_refused(tmp_path: Path) -> None:
    RunStore(tmp_path).check_manifest(RunSettings(duration=30.0))
    with pytest.raises(ConfigError, match=r"duration = 30.0 there, 1000.0 asked"):
        RunStore(tmp_path).check_manifest(RunSettings(duration=1000.0))


def test_a_sweep_from_older_solvers_is_not_resumed_with_the_new_ones(tmp_path: Path) -> None:
    """A manifest from the 3-stage solver has neither `stages` nor `sensitivity_method`; one from the
    5-stage solver with its twin solved apart from RS lacks `sensitivity_method`."""
    old = {k: v for k, v in asdict(RunSettings(duration=30.0)).items() if k != "stages"}
    (tmp_path / "sweep.json").write_text(json.dumps(old))
    with pytest.raises(ConfigError, match=r"stages = 3 there, 5 asked; sensitivity_method = 1 there, 2"):
        RunStore(tmp_path).check_manifest(RunSettings(duration=30.0))
    (tmp_path / "sweep.json").write_text(json.dumps(old | {"stages": 5}))
    with pytest.raises(ConfigError, match=r"\(sensitivity_method = 1 there, 2 asked\)"):
        RunStore(tmp_path).check_manifest(RunSettings(duration=30.0))
    (tmp_path / "sweep.json").write_text(json.dumps(old | {"stages": 5, "sensitivity_method": 2}))
    RunStore(tmp_path).check_manifest(RunSettings(duration=30.0))
    with pytest.raises(ConfigError, match=r"stages = 4 \(expected 3 or 5\)"):
        RunSettings(stages=4)


def test_the_accuracy_check_solves_sampled_omega_again_at_tighter_tolerances(tmp_path: Path) -> None:
    """`--verify 2` re-solves two grid values at rtol / 100 and reports how far the sweep's norms are;
    at a deliberately loose rtol the check sees the difference, at the default it is tiny."""
    from hybridlab.studies.verify import sample

    assert sample((0.5, 2.0, 3.5, 5.0), 2) == [0.5, 5.0]
    assert sample((0.5, 2.0), 5) == [0.5, 2.0] and sample((1.0,), 0) == []
    worst = {}
    for rtol, atol in (("1e-8", "1e-10"), ("1e-4", "1e-6")):
        out = tmp_path / rtol
        r = subprocess.run(
            [*CLI, *QUICK, "--verify", "2", "--rtol", rtol, "--atol", atol, "--out", str(out)],
            capture_output=True, text=True, timeout=600, check=False,
        )  # fmt: skip
        assert r.returncode == 0, r.stderr
        rows = (out / "verification.csv").read_text().splitlines()
        assert rows[0].startswith("Omega,system,worst_norm,worst_relative_difference,rs_chaotic")
        assert len(rows) == 1 + 2 * 3  # two Omega x HS1, HS2, HS3
        worst[rtol] = max(float(row.split(",")[3]) for row in rows[1:] if row.split(",")[4] == "False")
        assert "## Accuracy check" in (out / "report.md").read_text()
        assert "accuracy check: 2 values of Omega at rtol / 100" in r.stdout
    assert worst["1e-8"] < 1e-5 < worst["1e-4"], worst


def test_the_accuracy_check_tells_a_hybrid_near_the_pole_from_a_solver_error() -> None:
    """A sample where RS is regular but the hybrid's payload swung to the pole (HS3 at Omega = 5.1 in the
    full sweep: |sin phi| 0.007, a norm 34 % apart) is reported apart, not as the sweep's accuracy."""
    from hybridlab.studies.verify import NEAR_POLE, kinds, report_section

    def row(system: str, omega: float, diff: float, pole: float, chaotic: bool = False) -> dict[str, Any]:
        return {"Omega": omega, "system": system, "worst_norm": "E_s^WS", "worst_relative_difference": diff,
                "rs_chaotic": chaotic, "min_abs_sin_phi": pole, "rtol": 1e-7, "atol": 1e-9}  # fmt: skip

    rows = [row("HS1", 5.1, 1.3e-6, 0.08), row("HS3", 5.1, 0.34, 0.007), row("HS1", 5.0, 0.9, 0.002, True)]
    regular, swung, chaotic = kinds(rows)
    assert [r["system"] for r in regular] == ["HS1"] and regular[0]["Omega"] == 5.1
    assert [r["system"] for r in swung] == ["HS3"] and len(chaotic) == 1 and 0.007 < NEAR_POLE < 0.08
    text = report_section(rows, RunSettings(rtol=1e-5, atol=1e-7), 100.0)
    assert "hold to 1.3e-06 relative or better" in text
    assert "HS3 at Omega = 5.1 (|sin phi| >= 0.007, E_s^WS 3.4e-01 apart)" in text
    assert "Where RS is chaotic, no tolerance reproduces the norms" in text
    assert "Where RS is chaotic" not in report_section(rows[:2], RunSettings(), 100.0)


def test_hybrid_runs_at_the_pole_are_listed_and_marked_where_rs_is_regular() -> None:
    """HS3 swings to the pole at Omega = 5.1 while RS is regular: the report lists it, Fig. 9 marks it
    with an x; a run at the pole inside RS's chaotic window is left to the chaos shading."""
    from hybridlab.studies.figures import norm_figure
    from hybridlab.studies.report import _own_pole_lines

    def row(system: str, omega: float, pole: float, rs_regime: str, rs_pole: float) -> dict[str, Any]:
        return {"Omega": omega, "system": system, "E_s^WS": 0.5 if pole < 0.05 else 0.01,
                "min_abs_sin_phi": pole, "rs_regime": rs_regime, "rs_min_abs_sin_phi": rs_pole}  # fmt: skip

    rows = [row(s, w, 0.9, "regular", 0.9) for s in ("HS1", "HS2", "HS3") for w in (4.0, 4.5)]
    rows += [row("HS1", 5.1, 0.9, "regular", 0.9), row("HS3", 5.1, 0.007, "regular", 0.9)]
    rows += [row("HS3", 5.0, 0.003, "chaotic", 0.009), row("HS1", 5.0, 0.8, "chaotic", 0.009)]
    text = " ".join(_own_pole_lines(rows))
    assert "1 hybrid runs swung their own payload" in text and "HS3 at Omega = 5.1." in text
    assert "1 of the 1 RS runs that came as close are chaotic" in text
    assert _own_pole_lines([r for r in rows if r["Omega"] != 5.1]) == []
    fig = norm_figure(rows, 9, "E_s^WS", "The Whole System Error of the states")
    crosses = [ln for ln in fig.axes[0].lines if ln.get_marker() == "x" and len(ln.get_xdata())]
    assert len(crosses) == 1 and list(crosses[0].get_xdata()) == [5.1]
