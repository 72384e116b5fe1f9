"""Faults on the wire: a message injected on a run's keys (out of step, repeated, or not a message at
all) is detected from the step index or by the codec and aborts the run naming it; two runs at once on
one zenoh network never see each other's messages."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
import zenoh

from hybridlab.config.run import RunConfig
from hybridlab.interface import codec, keys
from hybridlab.interface import messages as msg
from hybridlab.interface.transport import declare_publisher, zenoh_config
from hybridlab.nodes.runtime.inprocess import run_inprocess
from hybridlab.nodes.runtime.launcher import launch
from hybridlab.recorder.process import command as recorder_command


@pytest.mark.parametrize("fault", ["repeated", "garbage"])
def test_an_injected_message_is_detected_and_aborts_the_run(fault: str, router: str, tmp_path: Path) -> None:
    endpoint = router
    run = f"inject-{fault}-{os.getpid()}"
    cmd = [
        sys.executable,
        "-m",
        "hybridlab.cli",
        "run",
        "--system",
        "HS1",
        "--duration",
        "60",
        "--run-id",
        run,
        "--connect",
        endpoint,
        "--out",
        str(tmp_path),
        "--no-record",
    ]
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True
    )
    try:
        with zenoh.open(zenoh_config(mode="client", connect=[endpoint])) as session:
            seen = threading.Event()
            sub = session.declare_subscriber(keys.state(run, "physical"), lambda s: seen.set())
            assert seen.wait(60), "the run never started"
            time.sleep(0.5)
            key = keys.signal(run, "physical", "computational", "measured_force")
            pub = declare_publisher(session, key)
            if fault == "repeated":  # a well-formed message of a step long past
                pub.put(codec.encode(msg.MeasuredForce(run, 1, 0.001, ("base",), np.zeros((1, 3)))))
            else:
                pub.put(b"\x07not a message\xff")
            _out, err = proc.communicate(timeout=30)
            sub.undeclare()
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(10)
    assert proc.returncode == 3, err
    last = err.strip().splitlines()[-1]
    if fault == "repeated":
        assert "physical: measured_force step 1 received" in last and "duplicated or reordered" in last, last
    else:
        assert "bad message from physical" in last, last


def test_two_runs_at_once_never_see_each_other(tmp_path: Path) -> None:
    """Two HS1 runs side by side (separate run ids, so separate key spaces, on one machine): both end
    and each equals its own in-process run bit for bit, so neither consumed the other's messages."""
    configs = [RunConfig(run_id=f"side-{i}-{os.getpid()}", system="HS1", duration=0.3) for i in range(2)]
    configs[1] = configs[1].with_changes(params=configs[1].params.with_excitation(Omega=1.0))
    results: dict[int, object] = {}

    def go(i: int) -> None:
        try:
            results[i] = launch(configs[i], tmp_path / str(i), recorder=recorder_command)
        except BaseException as e:  # reported below
            results[i] = e

    threads = [threading.Thread(target=go, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(180)
    for i, cfg in enumerate(configs):
        res = results[i]
        assert not isinstance(res, BaseException), res
        ref = run_inprocess(cfg)
        for role, states in ref.states.items():
            assert np.array_equal(res.trajectory.states[role], states), (i, role)  # type: ignore[attr-defined]


def test_a_lab_interlock_stops_the_run_with_its_reason_recorded(tmp_path: Path) -> None:
    from hybridlab.config.run import Limits
    from hybridlab.errors import AbortError
    from hybridlab.recorder.reader import read_run

    cfg = RunConfig(run_id=f"limit-{os.getpid()}", system="HS1", duration=5.0, limits=Limits(stroke_m=0.002))
    with pytest.raises(AbortError) as e:
        launch(cfg, tmp_path, recorder=recorder_command)
    assert e.value.node == "actuator" and "interlock: stroke of base." in e.value.reason
    rec = read_run(tmp_path / cfg.run_id / "run.mcap")
    abort = rec.metadata["abort"]
    assert abort["node"] == "actuator" and abort["reason"] == e.value.reason
    # the file holds every step up to the fault
    steps = [m.step for m in rec.messages[keys.signal(cfg.run_id, "actuator", "physical", "achieved")]]
    assert steps == list(range(len(steps))) and len(steps) >= int(abort["step"])


@pytest.mark.parametrize(
    ("limits", "needle"),
    [({"force_N": 5.0}, "interlock: load cell base.F_x"), ({"kinetic_energy_J": 1e-3}, "kinetic energy")],
)
def test_load_cell_and_divergence_interlocks(limits: dict[str, float], needle: str) -> None:
    from hybridlab.config.run import Limits
    from hybridlab.errors import RunError

    cfg = RunConfig(run_id="lim", system="HS1", duration=1.0, limits=Limits(**limits))
    with pytest.raises(RunError, match=needle):
        run_inprocess(cfg)


def test_bad_limits_are_one_line_errors() -> None:
    done = subprocess.run(
        [sys.executable, "-m", "hybridlab.cli", "run", "--max-stroke", "0.1,-2"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert (
        done.returncode == 2 and "--max-stroke" in done.stderr and len(done.stderr.strip().splitlines()) == 1
    )
