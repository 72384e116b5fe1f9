"""The RTHS benchmark's evaluation criteria (hybridlab.analysis.criteria) on signals with exact answers:
known delays of a sine, a multi-sine and a chirp (whole and fractional samples, offsets, lead and lag), the
actuator model's own phase delay, J2 of a pure delay, J3/J5 of a scaled signal, the tracking indicator's
area and sign, and undefined values on channels that do not move. Pure numpy, no processes.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from hybridlab.analysis import criteria as cr
from hybridlab.errors import ConfigError
from hybridlab.mechanics.actuator import transfer_function
from hybridlab.mechanics.parameters import CraneParameters

DT = 1e-3
T = np.arange(20_001) * DT  # 20 s at 1 kHz


def sine(t: np.ndarray) -> np.ndarray:
    return 0.3 * np.sin(1.75 * t)


def multisine(t: np.ndarray) -> np.ndarray:
    return 0.2 * np.sin(1.3 * t + 0.4) + 0.1 * np.sin(4.1 * t + 1.0) + 0.05 * np.sin(11.7 * t + 2.0)


def chirp(t: np.ndarray) -> np.ndarray:
    return 0.1 * np.sin(2 * np.pi * (0.1 * t + 0.05 * t**2))  # 0.1 Hz to 2.1 Hz over 20 s


@pytest.mark.parametrize("signal", [sine, multisine, chirp])
@pytest.mark.parametrize("samples", [0, 1, 7, 16.3, 42.5, 300.0, -12.25])
def test_j1_recovers_a_known_delay(signal: object, samples: float) -> None:
    assert callable(signal)
    tau = samples * DT
    target = 1.0 + signal(T)  # a pose at 1 m, like the cabin base's x
    measured = 1.02 + signal(T - tau)  # and a constant offset of its own
    got = cr.delay(target, measured, DT)
    assert abs(got - tau) < 0.1 * DT, (got, tau)


def test_j1_search_window_is_a_parameter() -> None:
    tau = 0.7  # beyond the default window of 0.5 s
    target, measured = chirp(T), chirp(T - tau)
    assert cr.delay(target, measured, DT, max_delay=1.0) == pytest.approx(tau, abs=0.1 * DT)
    assert cr.tracking_criteria(target, measured, DT, max_delay=1.0).J1 == pytest.approx(1e3 * tau, abs=0.1)
    short = T[:501]  # 0.5 s: the window is at most half the record
    assert cr.delay(chirp(short), chirp(short - 0.2), DT) == pytest.approx(0.2, abs=DT)
    assert math.isnan(cr.delay(chirp(short), chirp(short - 0.26), DT))  # beyond 0.25 s: not reported


def test_j1_of_the_actuator_model_is_its_phase_delay() -> None:
    act = CraneParameters().actuator
    omega = 1.75
    h = transfer_function(act, omega)
    achieved = 0.3 * abs(h) * np.sin(omega * T + np.angle(h))  # the steady state of U_p/U_c
    expected = -np.angle(h) / omega  # about 16.3 ms
    assert 0.015 < expected < 0.018
    assert cr.delay(sine(T), achieved, DT) == pytest.approx(expected, abs=0.1 * DT)


def test_j2_of_a_pure_delay() -> None:
    omega, tau = 1.75, 0.016
    t = np.arange(round(10 * 2 * np.pi / omega / DT) + 1) * DT  # ten whole cycles
    target = 1.0 + 0.3 * np.sin(omega * t)  # the pose at t = 0 is the origin
    measured = 1.0 + 0.3 * np.sin(omega * (t - tau))
    exact = 100 * 2 * abs(math.sin(omega * tau / 2))  # about 2.8 %
    assert cr.normalised_rms_error(target, measured) == pytest.approx(exact, rel=1e-3)
    assert cr.tracking_criteria(target, measured, DT).J2 == pytest.approx(exact, rel=1e-3)


def test_j3_and_j5_of_a_scaled_signal() -> None:
    target = 1.0 + multisine(T) - multisine(T[:1])  # starts at the pose 1 m
    scaled = 1.0 + 1.1 * (target - 1.0)  # 10 % more motion about the same pose
    assert cr.normalised_peak_error(target, scaled) == pytest.approx(10.0, rel=1e-9)
    assert cr.normalised_rms_error(target, scaled) == pytest.approx(10.0, rel=1e-9)
    j4, j5 = cr.response_criteria(target, scaled)
    assert (j4, j5) == (pytest.approx(10.0, rel=1e-9), pytest.approx(10.0, rel=1e-9))
    offset = target + 0.01  # a constant tracking offset is an error, not hidden by the origin
    assert cr.normalised_peak_error(target, offset) == pytest.approx(
        100 * 0.01 / np.max(np.abs(target - 1.0)), rel=1e-9
    )


def test_j4_j5_are_zero_for_identical_responses() -> None:
    x = 1.0 + chirp(T)
    assert cr.response_criteria(x, x.copy()) == (0.0, 0.0)
    c = cr.tracking_criteria(x, x.copy(), DT)
    assert c.J2 == 0.0 and c.J3 == 0.0 and abs(c.J1) < 0.1 and c.TI == 0.0


def test_tracking_indicator_sign_and_area_do_not_depend_on_the_pose() -> None:
    t = np.linspace(0.0, 10 * 2 * np.pi, 100_001)  # ten cycles
    a, phi = 0.3, 0.05
    exact = 10 * np.pi * a**2 * np.sin(phi)
    for pose in (0.0, 1.0, -3.0):  # the origin is the first command: the pose does not matter
        lag = cr.tracking_indicator(pose + a * np.sin(t), pose + a * np.sin(t - phi))
        lead = cr.tracking_indicator(pose + a * np.sin(t), pose + a * np.sin(t + phi))
        assert lag[0] == 0.0 and lag[-1] == pytest.approx(exact, rel=1e-6)
        assert lead[-1] == pytest.approx(-exact, rel=1e-6)
    delayed = cr.tracking_criteria(1.0 + sine(T), 1.0 + sine(T - 0.016), DT)
    assert delayed.TI > 0 and delayed.J1 == pytest.approx(16.0, abs=0.1)
    ahead = cr.tracking_criteria(1.0 + sine(T), 1.0 + sine(T + 0.016), DT)
    assert ahead.TI < 0 and ahead.J1 == pytest.approx(-16.0, abs=0.1)


def test_the_viewer_uses_the_one_tracking_indicator() -> None:
    from hybridlab.view import rerun_view

    assert rerun_view.tracking_indicator is cr.tracking_indicator


@pytest.mark.parametrize("still", [np.full(T.shape, 1.0), 1.0 + 1e-14 * np.sin(T), np.zeros(T.shape)])
def test_a_channel_that_does_not_move_is_undefined(still: np.ndarray) -> None:
    moving = 1.0 + sine(T)
    c = cr.tracking_criteria(still, moving, DT)
    assert math.isnan(c.J1) and math.isnan(c.J2) and math.isnan(c.J3) and math.isfinite(c.TI)
    assert math.isnan(cr.delay(moving, still, DT))  # an achieved motion that never moves: no delay
    assert all(math.isnan(v) for v in cr.response_criteria(still, moving))
    assert math.isnan(cr.delay(moving[:4], moving[:4], DT))  # too short to say


def test_joint_tracking_covers_every_channel() -> None:
    command = np.column_stack([1.0 + sine(T), 0.1 + multisine(T), chirp(T)])
    achieved = np.column_stack([1.0 + sine(T - 0.01), 0.1 + multisine(T - 0.02), np.zeros(len(T))])
    got = cr.joint_tracking(command, achieved, DT)
    assert list(got) == ["x", "y", "delta"]
    assert got["x"].J1 == pytest.approx(10.0, abs=0.1) and got["y"].J1 == pytest.approx(20.0, abs=0.1)
    assert math.isnan(got["delta"].J1) and got["delta"].J2 == pytest.approx(100.0)


def test_bad_input_is_a_config_error() -> None:
    x = sine(T)
    cases = [
        (lambda: cr.delay(x, x[:-1], DT), "must be equal"),
        (lambda: cr.delay(x, x, 0.0), "dt"),
        (lambda: cr.delay(x, x, DT, max_delay=-1.0), "max_delay"),
        (lambda: cr.delay(x, x, DT, max_fraction=1.5), "max_fraction"),
        (lambda: cr.normalised_rms_error(np.where(T > 1, np.nan, x), x), "non-finite"),
        (lambda: cr.tracking_indicator(x.reshape(-1, 1), x.reshape(-1, 1)), "1-D"),
        (lambda: cr.joint_tracking(x, x, DT), "(n, 3)"),
    ]
    for call, needle in cases:
        with pytest.raises(ConfigError, match=None) as e:
            call()
        assert needle in str(e.value) and "\n" not in str(e.value)
