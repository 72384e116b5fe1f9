"""The actuator node's channels as a lab has them: command -> compensator -> transport delay
-> controller, with a displacement sensor in the loop and the paper's, a servo-hydraulic or an FMU's
actuator (a co-simulation FMU of one channel's plant, stroke command in, achieved stroke,
rate and acceleration out; `hybridlab.nodes.roles.fmu`).

Everything here works in the actuator's stroke, the channel's pose less the pose it was installed at
(the initial command), as a lab zeroes its actuators with the specimen in place (paper-notes N16).
The sensor reads the stroke at the start of each step, with noise and ADC; the controller acts on that
reading held over the step, so the reading's error enters as an offset of the command polynomial.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hybridlab.config.fmu_mapping import ACTUATOR_OUTPUTS
from hybridlab.config.lab import ChannelLab, Lab
from hybridlab.mechanics import servo_hydraulic as servo
from hybridlab.nodes.roles import inputs as poly
from hybridlab.nodes.roles.compensation import AdaptiveTimeSeries, DelayLine, Horiuchi
from hybridlab.nodes.roles.fmu import FmuUnit
from hybridlab.nodes.roles.sensors import noise_source, read

CHANNELS = ("x", "y", "delta")


@dataclass
class _Group:
    """The chain state of one actuator stage's columns: which of them each compensator serves."""

    horiuchi: tuple[np.ndarray, Horiuchi]
    ats: tuple[np.ndarray, AdaptiveTimeSeries]
    delay: DelayLine
    last: tuple[np.ndarray, np.ndarray] | None = None  # the last compensated command and rate


class LabChannels:
    """The lab's chain for every channel (column) of the actuator node.

    joints: the node's cut joints, 3 columns each; start_u, start_v (3n,): the command and its rate at
    t = 0. Column groups (one per actuator stage) keep their own compensator and delay state.
    """

    def __init__(
        self, lab: Lab, joints: tuple[str, ...], start_u: np.ndarray, start_v: np.ndarray, dt: float
    ):
        self.lab, self.dt = lab, dt
        self.settings = [lab.channel(j, c) for j in joints for c in CHANNELS]
        self.names = tuple(f"{j}.{c}" for j in joints for c in CHANNELS)
        self.units = tuple(u for _ in joints for u in ("m", "m", "rad"))
        self.offset = np.asarray(start_u, float).copy()
        self.start_v = np.asarray(start_v, float).copy()
        s = self.settings
        self.noise = np.array([c.displacement_noise for c in s])
        self.adc_range = np.array([c.displacement_adc.range if c.displacement_adc else np.inf for c in s])
        self.adc_step = np.array([c.displacement_adc.step if c.displacement_adc else 0.0 for c in s])
        self.servo_cols = np.array([i for i, c in enumerate(s) if c.actuator == "servo-hydraulic"], dtype=int)
        self.A, self.B, self.C = servo.state_space(lab.servo)
        self.xs = np.zeros((servo.N_STATE, len(self.servo_cols)))
        for n, col in enumerate(self.servo_cols):  # at rest on its command (relative: at 0, moving at v0)
            self.xs[:, n] = servo.rest_on_ramp(self.A, self.B, 0.0, self.start_v[col])
        self.fmu_cols = np.array([i for i, c in enumerate(s) if c.actuator == "fmu"], dtype=int)
        self.fmus = [_FmuChannel(s[c], self.names[c], CHANNELS[c % 3]) for c in self.fmu_cols]
        # The channels driven in their stroke (servo-hydraulic and FMU), their outputs (stroke, rate,
        # acceleration) at t = 0
        self.stroke_cols = np.sort(np.concatenate([self.servo_cols, self.fmu_cols]))
        self.stroke_out = np.zeros((3, len(self.stroke_cols)))
        self.stroke_out[:, np.searchsorted(self.stroke_cols, self.servo_cols)] = self.C @ self.xs
        for col, f in zip(self.fmu_cols, self.fmus, strict=True):
            self.stroke_out[:, np.searchsorted(self.stroke_cols, col)] = f.start()
        self.rng = noise_source(lab.seed, "actuator")
        self.groups: dict[tuple[int, ...], _Group] = {}

    @property
    def servo_state_names(self) -> tuple[str, ...]:
        return tuple(f"{self.names[c]}.servo_{v}" for v in servo.STATE_NAMES for c in self.servo_cols)

    def is_stroke(self, cols: np.ndarray) -> np.ndarray:
        """Which of `cols` are driven in their stroke (servo-hydraulic or FMU), not by the PI loop."""
        return np.isin(cols, self.stroke_cols)

    def _group(self, cols: np.ndarray) -> _Group:
        key = tuple(int(c) for c in cols)
        if key not in self.groups:
            s = [self.settings[c] for c in cols]
            tau = np.array([c.delay for c in s])
            assumed = np.array([c.assumed_delay for c in s])
            h = np.array([i for i, c in enumerate(s) if c.compensation == "horiuchi"], dtype=int)
            a = np.array([i for i, c in enumerate(s) if c.compensation == "ats"], dtype=int)
            lab = self.lab
            drift = np.full(len(cols), np.inf if lab.ats_drift is None else lab.ats_drift)
            self.groups[key] = _Group(
                (h, Horiuchi(assumed[h], self.dt, self.lab.horiuchi_order)),
                (a, AdaptiveTimeSeries(assumed[a], self.dt, lab.ats_window, lab.ats_cutoff, drift[a])),
                DelayLine(tau, self.dt, np.zeros(len(cols)), self.start_v[cols]),
            )
        return self.groups[key]

    def _compensate(self, g: _Group, u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        uh, vh = u.copy(), v.copy()
        for idx, comp in (g.horiuchi, g.ats):
            if len(idx):
                uh[idx], vh[idx] = comp(u[idx], v[idx])
        return uh, vh

    def initial(self, cols: np.ndarray, u: np.ndarray, v: np.ndarray) -> None:
        """The step-0 command (pose u, rate v per column of `cols`) starts each chain."""
        g = self._group(cols)
        g.last = self._compensate(g, u - self.offset[cols], v)

    def command(
        self, k: int, cols: np.ndarray, u: np.ndarray, v: np.ndarray, lagged: bool, x_p: np.ndarray
    ) -> np.ndarray:
        """The polynomial (len(cols), 6) the controllers of `cols` follow over step k -> k+1.

        u, v: the newest command sample (at t_k+1, or at t_k if `lagged`); x_p: the achieved poses at t_k.
        Servo-hydraulic and FMU columns get their stroke, the paper's actuator its absolute pose.
        """
        g = self._group(cols)
        stroke = x_p - self.offset[cols]
        reading = read(
            stroke, self.noise[cols], self.adc_range[cols], self.adc_step[cols], self.rng,
            tuple(self.names[c] for c in cols), tuple(self.units[c] for c in cols),
        )  # fmt: skip
        idx, ats = g.ats
        if len(idx):
            ats.measured(reading[idx])
        uh, vh = self._compensate(g, u - self.offset[cols], v)
        last = g.last
        if lagged or last is None:
            coef = poly.taylor_command(uh, vh, None if last is None else last[1], self.dt)
        else:
            coef = poly.hermite3(last[0], last[1], uh, vh, self.dt)
        g.last = (uh, vh)
        coef = g.delay(k, coef)
        coef[:, 0] -= reading - stroke  # the controller acts on what its sensor reads
        pi = ~self.is_stroke(cols)
        coef[pi, 0] += self.offset[cols][pi]
        return np.ascontiguousarray(coef)

    def advance_strokes(
        self, k: int, cols: np.ndarray, coef: np.ndarray, m: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """Step the servo-hydraulic and FMU columns among `cols` over step k (coef: the stroke
        polynomials of `cols`); their (pose, rate, acceleration) (3, n) and which of `cols` they are."""
        sel = self.is_stroke(cols)
        mine = cols[sel]
        out = np.empty((3, len(mine)))
        hydraulic = np.isin(mine, self.servo_cols)
        if hydraulic.any():
            where = np.searchsorted(self.servo_cols, mine[hydraulic])
            x = np.ascontiguousarray(self.xs[:, where])
            o = np.empty((3, len(where)))
            rows = np.ascontiguousarray(coef[sel][hydraulic])
            servo.advance(self.dt, m, x, rows, self.A, self.B, self.C, o)
            self.xs[:, where] = x
            out[:, hydraulic] = o
        for n in np.nonzero(~hydraulic)[0]:
            f = self.fmus[int(np.searchsorted(self.fmu_cols, mine[n]))]
            out[:, n] = f.step(k * self.dt, self.dt, coef[sel][n])
        out[0] += self.offset[mine]
        return out, sel


class _FmuChannel:
    """One channel's plant as an FMU: the stroke command's polynomial in, (stroke, rate, acceleration)
    out, in the channel's unit."""

    def __init__(self, setting: ChannelLab, name: str, channel: str) -> None:
        assert setting.fmu is not None
        self.unit = FmuUnit(setting.fmu, "actuator", (channel,), f"lab channel {name}", name)
        ports = setting.fmu.outputs
        self.order = [next(i for i, p in enumerate(ports) if p.interface == q) for q in ACTUATOR_OUTPUTS]

    def start(self) -> np.ndarray:
        """(stroke, rate, acceleration) at t = 0, the FMU resting on a zero stroke command."""
        self.unit.set_inputs(np.zeros(1), 0.0)
        return self.unit.outputs(0.0)[self.order]

    def step(self, t: float, dt: float, coef: np.ndarray) -> np.ndarray:
        self.unit.set_polynomials(coef[None, :], t)
        self.unit.do_step(t, dt)
        self.unit.set_inputs(np.array([poly.value(coef[None, :], dt)[0]]), t + dt)
        return self.unit.outputs(t + dt)[self.order]


def warm_up(lab: LabChannels) -> None:
    """Compile (or load from numba's cache) the servo kernel before the run (the paper's actuator's
    kernel the node warms up itself)."""
    x = np.zeros((servo.N_STATE, 1))
    servo.advance(1e-3, 1, x, np.zeros((1, poly.N_COEF)), lab.A, lab.B, lab.C, np.empty((3, 1)))
