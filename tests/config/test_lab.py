"""A lab's imperfections: transport delay, compensation, the servo-hydraulic actuator, sensors.

Each is checked against an exact answer: a delayed linear actuator is the undelayed one shifted in time;
Horiuchi's extrapolation and the ATS compensator undo a delay; the servo loop follows its closed-form
transfer function; the filter its bilinear design; noise is reproducible from its seed.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from hybridlab.config.lab import Adc, ChannelLab, Lab
from hybridlab.config.run import RunConfig
from hybridlab.errors import ConfigError, RunError
from hybridlab.mechanics import actuator as pi_smd
from hybridlab.mechanics import servo_hydraulic as servo
from hybridlab.nodes.roles.actuator import ActuatorNode
from hybridlab.nodes.roles.compensation import AdaptiveTimeSeries
from hybridlab.nodes.roles.sensors import Butterworth2, read
from hybridlab.nodes.runtime.inprocess import run_inprocess
from hybridlab.recorder.process import command as recorder_command

AMP, OMEGA, DT = 1e-3, 2.0, 1e-3


def drive(
    lab: Lab, duration: float = 4.0, seed_cmd: float = 0.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray, ActuatorNode]:
    """HS1's actuator node alone, its x channel commanded AMP sin(OMEGA t) about the installed pose:
    (t, achieved rows (n, 9), command rows (n, 6), the node)."""
    cfg = RunConfig(run_id="lab", system="HS1", dt=DT, duration=duration, lab=lab)
    node = ActuatorNode(cfg)
    cmd_sig = next(s for s in node.inputs if s.kind == "command")
    out = next(s for s in node.outputs if s.kind == "achieved")
    c0 = node.start["base"]["command"].copy()

    def command(t: float) -> np.ndarray:
        r = c0.copy()
        r[0] += AMP * np.sin(OMEGA * t) + seed_cmd
        r[3] += AMP * OMEGA * np.cos(OMEGA * t)
        return r[None, :]

    achieved = [node.initial({cmd_sig: command(0.0)})[out][0]]
    for k in range(cfg.steps):
        achieved.append(node.step(k, {cmd_sig: command((k + 1) * DT)})[out][0])
    t = np.arange(cfg.steps + 1) * DT
    return t, np.array(achieved), np.array([command(x)[0] for x in t]), node


def steady_phasor(t: np.ndarray, x: np.ndarray, omega: float, after: float) -> complex:
    """The complex amplitude of x's sinusoid at omega (least squares over t > after)."""
    m = t > after
    basis = np.stack([np.sin(omega * t[m]), np.cos(omega * t[m]), np.ones(m.sum())], axis=1)
    (s, c, _), *_ = np.linalg.lstsq(basis, x[m], rcond=None)
    return complex(s, c)  # x = Im((s + i c) e^{i omega t}) for x = s sin + c cos


@pytest.fixture(scope="module")
def undelayed() -> tuple[np.ndarray, np.ndarray, np.ndarray, ActuatorNode]:
    return drive(Lab())


@pytest.mark.parametrize("tau", [0.0025, 0.004])
def test_a_delayed_actuator_is_the_undelayed_one_shifted_by_the_delay(tau: float, undelayed: tuple) -> None:
    t, a0, _, _ = undelayed
    _, a1, _, _ = drive(Lab(default=ChannelLab(delay=tau)))
    m = t > 2.0  # the straight-line prehistory's transient has decayed
    shifted = np.interp(t[m] - tau, t, a0[:, 0])
    assert np.max(np.abs(a1[m, 0] - shifted)) < 1e-5 * AMP
    assert np.max(np.abs(a1[m, 0] - a0[m, 0])) > 0.5 * AMP * OMEGA * tau  # it really is late


@pytest.mark.parametrize("tau", [0.0025, 0.004])
def test_horiuchi_extrapolation_undoes_a_known_delay(tau: float, undelayed: tuple) -> None:
    t, a0, _, _ = undelayed
    _, late, _, _ = drive(Lab(default=ChannelLab(delay=tau)))
    _, comp, _, _ = drive(Lab(default=ChannelLab(delay=tau, compensation="horiuchi")))
    m = t > 2.0
    assert np.max(np.abs(comp[m, 0] - a0[m, 0])) < 1e-4 * np.max(np.abs(late[m, 0] - a0[m, 0]))


@pytest.mark.parametrize("tau", [0.0, 0.01])
def test_the_ats_compensator_learns_the_actuators_lag_and_removes_the_tracking_error(tau: float) -> None:
    lab = Lab(default=ChannelLab(delay=tau, compensation="ats"), ats_drift=None)  # unlimited: learns fully
    t, comp, cmd, node = drive(lab, duration=6.0)
    _, late, _, _ = drive(Lab(default=ChannelLab(delay=tau)), duration=6.0)
    m = t > 4.0
    assert node.lab is not None
    (group,) = node.lab.groups.values()
    a0, a1, _ = group.ats[1].a[0]
    lag = -np.angle(pi_smd.transfer_function(node.params.actuator, OMEGA)) / OMEGA
    assert a0 == pytest.approx(1.0 / abs(pi_smd.transfer_function(node.params.actuator, OMEGA)), rel=0.02)
    assert a1 == pytest.approx(lag + tau, rel=0.15)
    err = np.max(np.abs(comp[m, 0] - cmd[m, 0]))
    assert err < 0.01 * np.max(np.abs(late[m, 0] - cmd[m, 0]))


def test_the_servo_hydraulic_actuator_follows_its_transfer_function() -> None:
    t, ach, cmd, node = drive(Lab(default=ChannelLab(actuator="servo-hydraulic")), duration=3.0)
    x0 = node.start["base"]["command"][0]
    got = steady_phasor(t, ach[:, 0] - x0, OMEGA, 1.5) / steady_phasor(t, cmd[:, 0] - x0, OMEGA, 1.5)
    want = complex(servo.transfer_function(servo.ServoHydraulic(), OMEGA))
    assert abs(got - want) < 1e-5
    assert abs(want) < 0.99 and np.angle(want) < -0.02  # not the ideal actuator: it lags and loses
    # the untouched channels stay at their installed pose
    assert np.allclose(ach[:, 1:3], node.start["base"]["command"][1:3], atol=1e-12)


def test_rest_on_a_ramp_is_the_forced_response() -> None:
    """Started on rest_on_ramp, the servo loop follows a ramp command with no transient."""
    A, B, C = servo.state_space(servo.ServoHydraulic())
    u0, v0, dt = 0.3, -0.02, 1e-3
    x = servo.rest_on_ramp(A, B, u0, v0)[:, None].copy()
    out = np.empty((3, 1))
    for k in range(200):
        coef = np.zeros((1, 6))
        coef[0, :2] = u0 + v0 * k * dt, v0
        servo.advance(dt, 8, x, coef, A, B, C, out)
    want = servo.rest_on_ramp(A, B, u0 + v0 * 200 * dt, v0)
    assert np.allclose(x[:, 0], want, rtol=1e-9, atol=1e-12 * np.abs(want).max())
    gain = abs(servo.transfer_function(servo.ServoHydraulic(), 0.0))  # a P loop's DC gain, below 1
    assert out[1, 0] == pytest.approx(gain * v0, rel=1e-9) and out[2, 0] == pytest.approx(0.0, abs=1e-9)


def test_an_unstable_servo_gain_is_refused_naming_it() -> None:
    with pytest.raises(ConfigError, match=r"servo.gain = 50"):
        servo.ServoHydraulic(gain=50)


def test_the_force_filter_is_a_unit_gain_butterworth() -> None:
    fc, dt = 20.0, 1e-3
    f = Butterworth2([fc, None], dt)
    t = np.arange(4000) * dt
    x = np.stack([3.0 + np.sin(2 * np.pi * fc * t), np.cos(t)], axis=1)
    y = np.array([f(row) for row in x])
    assert y[0, 0] == pytest.approx(3.0)  # at rest on its first input: no start-up step
    assert np.array_equal(y[:, 1], x[:, 1])  # a channel without a filter passes through
    amp = abs(steady_phasor(t, y[:, 0], 2 * np.pi * fc, 1.0))
    assert amp == pytest.approx(1 / np.sqrt(2), rel=1e-6)  # -3 dB at the (pre-warped) cutoff


def test_sensors_quantise_and_stop_beyond_full_scale() -> None:
    adc = Adc(range=10.0, bits=8)
    rng = np.random.default_rng(0)
    got = read(
        np.array([1.234, -7.0]),
        np.zeros(2),
        np.full(2, 10.0),
        np.full(2, adc.step),
        rng,
        ("a", "b"),
        ("N", "N"),
    )
    assert np.allclose(got / adc.step, np.round(got / adc.step)) and np.allclose(
        got, [1.234, -7.0], atol=adc.step
    )
    with pytest.raises(RunError, match=r"sensor b reads -12 N, beyond its ADC range \+-10 N"):
        read(np.array([1.0, -12.0]), np.zeros(2), np.full(2, 10.0), np.zeros(2), rng, ("a", "b"), ("N", "N"))


def test_displacement_noise_is_reproducible_from_its_seed() -> None:
    noisy = ChannelLab(displacement_noise=1e-5)
    runs = [drive(Lab(default=noisy, seed=s), duration=0.3)[1] for s in (1, 1, 2)]
    assert np.array_equal(runs[0], runs[1])
    assert not np.array_equal(runs[0], runs[2])
    _, clean, _, _ = drive(Lab(), duration=0.3)
    assert 0 < np.max(np.abs(runs[0][:, 0] - clean[:, 0])) < 1e-4  # the loop low-passes the noise


def test_load_cells_read_through_their_adc_on_the_physical_node() -> None:
    step = Adc(range=1e5, bits=16).step
    lab = Lab(default=ChannelLab(force_adc=Adc(range=1e5, bits=16)))
    cfg = RunConfig(run_id="cells", system="HS1", duration=0.02, lab=lab)
    from hybridlab.nodes.roles.substructure import SubstructureNode

    node = SubstructureNode(cfg, "physical")
    out = node.initial({s: np.asarray(node.start[s.joints[0]]["achieved"])[None, :] for s in node.inputs})
    (force,) = out.values()
    assert np.allclose(force / step, np.round(force / step), atol=1e-9)
    assert np.allclose(force[0], node.lam, atol=step)


def test_the_lab_configuration_lists_every_problem() -> None:
    with pytest.raises(ConfigError) as e:
        RunConfig.from_dict(
            {
                "run_id": "x",
                "lab": {
                    "default": {"delay": -1, "actuator": "magic", "force_adc": {"range": 0}},
                    "channels": {"boom.x": {"compensation": "psychic"}, "base.q": {}},
                    "seed": -3,
                },
            }
        )
    msg = str(e.value)
    for part in (
        "lab.default.delay = -1",
        "'magic'",
        "force_adc.range = 0",
        "'psychic'",
        "'base.q'",
        "lab.seed = -3",
    ):
        assert part in msg, part
    with pytest.raises(ConfigError, match="HS1 has no cut joint 'boom'"):
        RunConfig(run_id="x", system="HS1", lab=Lab(channels=(("boom.x", ChannelLab()),)))
    with pytest.raises(ConfigError, match="below the Nyquist frequency 500 Hz"):
        RunConfig(run_id="x", lab=Lab(default=ChannelLab(force_filter=600.0)))
    cfg = RunConfig(
        run_id="x",
        lab=Lab(default=ChannelLab(delay=0.003), channels=(("base.y", ChannelLab(force_filter=20.0)),)),
    )
    assert RunConfig.from_dict(cfg.to_dict()) == cfg


def test_an_ideal_lab_is_the_paper_to_rounding() -> None:
    """The lab path with nothing switched on reproduces the ideal run (it works in strokes, so only
    to rounding)."""
    cfg = RunConfig(run_id="ideal", system="HS1", duration=0.5)
    ideal = run_inprocess(cfg)
    lab = run_inprocess(cfg.with_changes(lab=Lab(seed=7)))
    for role, x in ideal.states.items():
        assert np.allclose(lab.states[role], x, rtol=1e-10, atol=1e-12), role


def test_hs1_with_a_pure_delay_needs_the_labs_force_filter() -> None:
    """paper-notes N16: with the paper's actuator, 2 ms of delay makes HS1 unstable within a tenth of a
    second; a 20 Hz filter on the load cell keeps it stable."""
    cfg = RunConfig(run_id="unstable", system="HS1", duration=0.3)
    with pytest.raises(RunError, match="non-finite"):
        run_inprocess(cfg.with_changes(lab=Lab(default=ChannelLab(delay=0.002))))
    filtered = run_inprocess(cfg.with_changes(lab=Lab(default=ChannelLab(delay=0.002, force_filter=20.0))))
    ideal = run_inprocess(cfg)
    for role, x in ideal.states.items():
        assert np.all(np.isfinite(filtered.states[role]))
        assert np.linalg.norm(filtered.states[role] - x) < 0.1 * np.linalg.norm(x), role


def test_a_noisy_distributed_run_is_reproducible_from_its_seed(tmp_path: Path) -> None:
    """Recorded twice with one seed the noisy runs carry identical bytes; another seed differs."""
    from hybridlab.nodes.runtime.launcher import launch
    from hybridlab.recorder.reader import read_run

    lab = Lab(default=ChannelLab(displacement_noise=1e-6, force_noise=0.5, force_filter=50.0))
    payloads = []
    for i, seed in enumerate((11, 11, 12)):  # one run id: the runs follow each other
        cfg = RunConfig(
            run_id=f"noise-{os.getpid()}", system="HS1", duration=0.1, lab=replace(lab, seed=seed)
        )
        res = launch(cfg, tmp_path / str(i), recorder=recorder_command)
        assert set(res.exit_codes.values()) == {0}
        rec = read_run(res.run_dir / "run.mcap")
        payloads.append(
            {
                topic: [m.data for m in sorted(ms, key=lambda m: m.step)]
                for topic, ms in rec.messages.items()
                if "/sig/" in topic
            }
        )
    assert len(payloads[0]) == 3 and payloads[0].keys() == payloads[1].keys() == payloads[2].keys()
    assert payloads[0] == payloads[1]
    differ = {k.rsplit("/", 1)[1] for k in payloads[0] if payloads[0][k] != payloads[2][k]}
    assert {"achieved", "measured_force"} <= differ  # where the noise enters


CLI = [sys.executable, "-m", "hybridlab.cli"]


def cli(*args: str, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    return subprocess.run([*CLI, *args], capture_output=True, text=True, timeout=timeout, check=False)


def test_lab_flags_give_one_line_errors_naming_the_flag(tmp_path: Path) -> None:
    for args, want in (
        (["--delay", "-0.001"], "--delay = -0.001 must be a non-negative"),
        (["--force-filter", "900"], "force_filter = 900.0 Hz must be below the Nyquist"),
        (["--lab", str(tmp_path / "none.json")], "--lab"),
        (["--noise-seed", "-1"], "lab.seed = -1"),
        (["--ats-drift", "-1"], "--ats-drift = -1.0 must be a positive"),
        (["--structure", str(tmp_path / "s.json")], "only for --system linear"),
    ):
        r = cli("run", "--duration", "0.01", "--no-record", "--out", str(tmp_path), *args, timeout=60)
        assert r.returncode == 2, (args, r.stderr)
        assert want in r.stderr and len(r.stderr.strip().splitlines()) == 1, (args, r.stderr)


def test_the_delay_study_command_writes_its_table_and_figure(tmp_path: Path) -> None:
    out = tmp_path / "delay"
    r = cli(
        "delays", "--duration", "0.5", "--delays", "0,2", "--compensations", "none,horiuchi",
        "--force-filter", "20", "--workers", "1", "--out", str(out),
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    assert "| delay [ms] | E_s^WS (none) | E_s^WS (horiuchi) |" in r.stdout
    rows = [ln for ln in r.stdout.splitlines() if ln.startswith("| 0 |") or ln.startswith("| 2 |")]
    assert len(rows) == 2 and "diverges" not in r.stdout
    for ext in (".csv", ".png", ".svg"):
        assert out.with_suffix(ext).stat().st_size > 0
    lines = out.with_suffix(".csv").read_text().splitlines()
    assert len(lines) == 1 + 4 and lines[0].startswith("delay_s,compensation,diverged,")


def test_a_linear_structure_runs_from_the_command_line_against_its_closed_form(tmp_path: Path) -> None:
    spec = tmp_path / "sdof.json"
    spec.write_text('{"m_C": [1.0], "c_C": [6.0], "k_C": [100.0], "k_P": 50.0, "Omega": 12.0}')
    r = cli("run", "--system", "linear", "--structure", str(spec), "--duration", "5", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    line = next(ln for ln in r.stdout.splitlines() if "run vs closed form" in ln)
    amp = float(line.split("amplitude")[1].split()[0])
    assert abs(amp) < 1e-3, line
    assert "critical delay of the actuator loop" in r.stdout


@pytest.mark.parametrize("tau", [0.0037, 0.012])
def test_j1_recovers_a_configured_delay_to_within_one_sample(tau: float, undelayed: tuple) -> None:
    """The benchmark's J1 on the actuator node's own command and achieved motion: the configured delay
    adds tau to the actuator's lag, to within one sample."""
    from hybridlab.analysis.criteria import delay as j1

    t, a0, cmd, _ = undelayed
    _, a1, _, _ = drive(Lab(default=ChannelLab(delay=tau)))
    m = t > 1.0
    lag0 = j1(cmd[m, 0], a0[m, 0], DT)
    lag1 = j1(cmd[m, 0], a1[m, 0], DT)
    assert abs((lag1 - lag0) - tau) < DT, (lag0, lag1)


def _ats_against_a_lagging_actuator(
    targets: np.ndarray, tau: float, lag: float, drift: float | None = None
) -> tuple[AdaptiveTimeSeries, float]:
    """Drive an ATS with `targets` (steps, n) through an actuator model, a pure delay of tau then a
    first-order lag `lag` [s]; returns the compensator and the largest per-step move of the command that
    adapting made, |da0 u| + |da1 v| (summed over channels)."""
    steps, n = targets.shape
    rates = np.gradient(targets, DT, axis=0)
    ats = AdaptiveTimeSeries(np.full(n, tau), DT, 0.5, None, None if drift is None else np.full(n, drift))
    delay = round(tau / DT)
    sent, x, moved = [targets[0]] * (delay + 1), targets[0].copy(), 0.0  # at rest on the start
    for k in range(steps):
        before = ats.a.copy()
        ats.measured(x)
        change = ats.a - before
        if k:  # the limit holds for the target the command was last computed for
            u, v = targets[k - 1], rates[k - 1]
            moved = max(moved, float(np.sum(np.abs(change[:, 0] * u) + np.abs(change[:, 1] * v))))
        uh, _ = ats(targets[k], rates[k])
        sent.append(uh)
        x = x + DT / lag * (sent[-1 - delay] - x)  # explicit first-order lag, dt << lag
    return ats, moved


def test_the_ats_adapts_only_what_the_motion_determines_and_leaves_still_channels_alone() -> None:
    """A sine (channel 0), a sine 1e-9 as large (1), a channel held at an offset (2) and one at rest
    (3). The fit of the sine recovers the actuator's inverse at its frequency; x'' of a sine is -w^2 x,
    so a2 stays at its start (a fitted a2 multiplied the crane's fast modes by a2 w^2, paper-notes N17);
    the channels without rate keep the delay's inverse."""
    tau, lag, w = 0.004, 0.02, 3.0
    t = np.arange(8000) * DT
    s = np.sin(w * t)
    ats, _ = _ats_against_a_lagging_actuator(
        np.stack([s, 1e-9 * s, np.full_like(t, 0.2), 0 * t], 1), tau, lag
    )
    # the inverse at w of the model as sampled: x_k+1 = x_k + dt/lag (u_k-d - x_k), x_k paired with u_k-1
    z, alpha = np.exp(1j * w * DT), DT / lag
    want = (z - 1 + alpha) * z ** (round(tau / DT) - 1) / alpha
    for i in (0, 1):  # the fit is scale free: a tiny motion is as good as a large one
        a0, a1, a2 = ats.a[i]
        assert a0 - a2 * w * w == pytest.approx(want.real, abs=2e-3), i
        assert a1 == pytest.approx(want.imag / w, rel=0.02), i
        assert a2 == 0.5 * tau**2, i
        fast = abs(a0 - a2 * 600.0**2 + 1j * a1 * 600.0)  # its gain on a 600 rad/s mode stays that of
        assert fast < 1.2 * abs(1 + 1j * 600.0 * (lag + tau)), i  # the lag: no a2 w^2 blow-up
    assert np.array_equal(ats.a[2:], ats.prior[2:])


def test_the_ats_drift_limit_bounds_what_adapting_moves_the_command_by() -> None:
    t = np.arange(4000) * DT
    targets = 0.2 * np.sin(1.75 * t)[:, None]
    free, moved_free = _ats_against_a_lagging_actuator(targets, 0.003, 0.016)
    slow, moved = _ats_against_a_lagging_actuator(targets, 0.003, 0.016, drift=3e-5)
    assert moved_free > 100 * 3e-5 * DT  # unlimited, the first update moves the command a lot
    assert moved <= 3e-5 * DT * (1 + 1e-9)
    assert abs(slow.a[0, 1] - slow.prior[0, 1]) < abs(free.a[0, 1] - free.prior[0, 1])


def test_ats_on_hs1_with_a_delay_follows_the_horiuchi_run() -> None:
    """HS1, 3 ms and the 20 Hz load-cell filter: the old ATS left Horiuchi's interface motion within 0.3
    s (y by 100 %, delta by 20x) and diverged after 2-8 s. With its drift limit (paper-notes N17) the
    ATS run's y stroke stays within 2 % of Horiuchi's, delta within half its range."""
    base = RunConfig(run_id="ats-hs1", system="HS1", duration=4.0, dt_out=0.01)
    runs = {}
    for comp in ("horiuchi", "ats"):
        ch = ChannelLab(delay=0.003, force_filter=20.0, compensation=comp)
        runs[comp] = run_inprocess(base.with_changes(lab=Lab(default=ch))).states["actuator"]
    h, a = (x[:, :3] - x[0, :3] for x in (runs["horiuchi"], runs["ats"]))
    assert np.all(np.isfinite(a))
    off = np.max(np.abs(a - h), axis=0) / np.max(np.abs(h), axis=0)  # x, y, delta
    assert off[1] < 0.02 and off[2] < 0.5, off  # ATS also undoes the actuator's lag: not equal


def test_the_ats_drift_flag_sets_the_lab_limit() -> None:
    import argparse

    from hybridlab.cli.lab_args import add_lab_args, lab_from_args

    ap = argparse.ArgumentParser()
    add_lab_args(ap)
    assert lab_from_args(ap.parse_args(["--ats-drift", "1e-4"])).ats_drift == 1e-4
    assert lab_from_args(ap.parse_args(["--ats-drift", "none"])).ats_drift is None
    assert lab_from_args(ap.parse_args([])).ats_drift == Lab().ats_drift == 3e-5


def _readme_lab_example() -> str:
    """The `--lab FILE` example of the README, as it is written there."""
    text = " ".join((Path(__file__).parents[2] / "README.md").read_text().split())
    start = text.index("`--lab FILE` sets them per channel")
    start = text.index('`{"default"', start) + 1
    return text[start : text.index("`", start)]


def test_a_channel_entry_overrides_only_the_keys_it_names() -> None:
    lab = Lab.from_dict(
        {
            "default": {"force_filter": 20},
            "channels": {"base.x": {"delay": 0.003, "force_adc": {"range": 2e5}}},
        }
    )
    x, y = lab.channel("base", "x"), lab.channel("base", "y")
    assert (x.delay, x.force_filter, x.force_adc) == (0.003, 20, Adc(2e5, 16))
    assert (y.delay, y.force_filter, y.force_adc) == (0.0, 20, None)
    assert Lab.from_dict(lab.to_dict()) == lab  # config.json keeps what the channel names, no more
    assert lab.to_dict()["channels"] == {"base.x": {"delay": 0.003, "force_adc": {"range": 2e5, "bits": 16}}}


def test_the_readmes_lab_example_runs_distributed(tmp_path: Path) -> None:
    """The README's --lab example, a real `hybridlab run` of HS1 well past step 111, where a channel
    entry that replaced the default (and so lost its 20 Hz force filter) tripped the ADC's range."""
    example = _readme_lab_example()
    lab_file = tmp_path / "lab.json"
    lab_file.write_text(example)
    assert json.loads(example)["channels"]["base.x"]["delay"] == 0.003
    r = cli("run", "--system", "HS1", "--duration", "0.4", "--lab", str(lab_file), "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    assert "steps            400" in r.stdout
    saved = json.loads(next(tmp_path.glob("HS1-*/config.json")).read_text())["lab"]
    assert saved["default"]["force_filter"] == 20 and saved["channels"]["base.x"]["delay"] == 0.003
