"""The actuator node's channels as a lab has them: command -> compensator -> transport delay
-> controller, with a displacement sensor in the loop, driving the channel's actuator, of whichever
kind the lab names for it (`hybridlab.nodes.roles.actuator_kinds`).

Everything here works in the actuator's stroke, the channel's pose less the pose it was installed at
(the initial command), as a lab zeroes its actuators with the specimen in place (paper-notes N16).
The sensor reads the stroke at the start of each step, with noise and ADC; the controller acts on that
reading held over the step, so the reading's error enters as an offset of the command polynomial.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hybridlab.interface import messages as msg
from hybridlab.interface.messages import CHANNELS
from hybridlab.nodes.roles import inputs as poly
from hybridlab.nodes.roles.actuator_kinds import Bench
from hybridlab.nodes.roles.compensation import AdaptiveTimeSeries, DelayLine, Horiuchi
from hybridlab.nodes.roles.sensors import noise_source, read


@dataclass
class _Group:
    """The chain state of one actuator stage's columns: which of them each compensator serves."""

    horiuchi: tuple[np.ndarray, Horiuchi]
    ats: tuple[np.ndarray, AdaptiveTimeSeries]
    delay: DelayLine
    last: tuple[np.ndarray, np.ndarray] | None = None  # the last compensated command and rate


class LabChannels:
    """The lab's chain for every channel (column) of the actuator node (`bench`: the node's channels,
    3 columns per cut joint; `in_stroke` (columns,): which of them have an actuator that follows its
    stroke). Column groups (one per actuator stage) keep their own compensator and delay state.
    """

    def __init__(self, bench: Bench, in_stroke: np.ndarray):
        self.lab, self.dt = bench.lab, bench.dt
        self.settings, self.names = bench.settings, bench.names
        self.units = tuple(msg.UNITS[c] for c in CHANNELS) * (len(self.names) // len(CHANNELS))
        self.offset, self.start_v = bench.offset, bench.start_v
        self.in_stroke = in_stroke
        s = self.settings
        self.noise = np.array([c.displacement_noise for c in s])
        self.adc_range = np.array([c.displacement_adc.range if c.displacement_adc else np.inf for c in s])
        self.adc_step = np.array([c.displacement_adc.step if c.displacement_adc else 0.0 for c in s])
        self.rng = noise_source(self.lab.seed, "actuator")
        self.groups: dict[tuple[int, ...], _Group] = {}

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
        A column whose actuator is in_stroke gets its stroke, any other its pose.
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
        pose = ~self.in_stroke[cols]
        coef[pose, 0] += self.offset[cols][pose]
        return np.ascontiguousarray(coef)
