"""A lab's sensors as pure, seeded signal processing: white noise, an ADC, and the measured-force filter.

Each works on one vector of channels per lockstep step (the controller's sampling rate 1/dt). Noise is
drawn from a generator seeded by (lab.seed, the node's role), so a noisy run is reproducible and two
roles never share a stream.
"""

from __future__ import annotations

import math

import numpy as np

from hybridlab.config.lab import Lab
from hybridlab.errors import RunError

ROLE_STREAM = {"computational": 1, "actuator": 2, "physical": 3}


def noise_source(seed: int, role: str) -> np.random.Generator:
    """The noise generator of `role` in a run seeded `seed`."""
    return np.random.default_rng(np.random.SeedSequence([seed, ROLE_STREAM[role]]))


def read(
    values: np.ndarray,
    noise_std: np.ndarray,
    adc_range: np.ndarray,
    adc_step: np.ndarray,
    rng: np.random.Generator,
    names: tuple[str, ...],
    unit: tuple[str, ...],
) -> np.ndarray:
    """What the sensors read of `values` (n,): plus white noise (std per channel), quantised to
    adc_step within +-adc_range (inf / 0: an ideal converter). A reading beyond full scale raises
    RunError naming the channel (the controller's over-range interlock)."""
    out = values + noise_std * rng.standard_normal(values.shape[0])
    over = np.nonzero(np.abs(out) > adc_range)[0]
    if over.size:
        i = over[0]
        raise RunError(
            f"interlock: sensor {names[i]} reads {out[i]:.4g} {unit[i]}, beyond its ADC range "
            f"+-{adc_range[i]:g} {unit[i]}"
        )
    q = adc_step > 0
    out[q] = adc_step[q] * np.round(out[q] / adc_step[q])
    return out


class Butterworth2:
    """Second-order Butterworth low-pass filters, one per channel (cutoff None: pass through), by the
    bilinear transform with the cutoff pre-warped, sampled every dt; it starts at rest on its first input."""

    def __init__(self, cutoff_hz: list[float | None], dt: float) -> None:
        n = len(cutoff_hz)
        self.on = np.array([c is not None for c in cutoff_hz])
        self.b = np.zeros((n, 3))
        self.a = np.zeros((n, 2))
        for i, fc in enumerate(cutoff_hz):
            if fc is None:
                continue
            k = math.tan(math.pi * fc * dt)  # pre-warped analog cutoff, times dt/2
            norm = 1.0 + math.sqrt(2.0) * k + k * k
            b0 = k * k / norm
            self.b[i] = (b0, 2.0 * b0, b0)
            self.a[i] = (2.0 * (k * k - 1.0) / norm, (1.0 - math.sqrt(2.0) * k + k * k) / norm)
        self.z: np.ndarray | None = None

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """Filter one sample per channel (n,) (direct form II transposed)."""
        b, a = self.b, self.a
        if self.z is None:  # at rest on the first sample: unit DC gain, no start-up transient
            self.z = np.stack([x * (1.0 - b[:, 0]), x * (b[:, 2] - a[:, 1])])
        y = b[:, 0] * x + self.z[0]
        self.z[0] = b[:, 1] * x - a[:, 0] * y + self.z[1]
        self.z[1] = b[:, 2] * x - a[:, 1] * y
        return np.where(self.on, y, x)


class LoadCells:
    """The load cells of a node's followed ports (F_x, F_y, M_z each): noise, ADC, then the lab's
    force filter, as configured per channel in `lab` (x -> F_x, y -> F_y, delta -> M_z)."""

    COMPONENTS = (("x", "F_x", "N"), ("y", "F_y", "N"), ("delta", "M_z", "N m"))

    def __init__(self, lab: Lab, joints: tuple[str, ...], role: str, dt: float) -> None:
        s = [lab.channel(j, c) for j in joints for c, _, _ in self.COMPONENTS]
        self.names = tuple(f"{j}.{f}" for j in joints for _, f, _ in self.COMPONENTS)
        self.units = tuple(u for _ in joints for _, _, u in self.COMPONENTS)
        self.noise = np.array([c.force_noise for c in s])
        self.adc_range = np.array([c.force_adc.range if c.force_adc else np.inf for c in s])
        self.adc_step = np.array([c.force_adc.step if c.force_adc else 0.0 for c in s])
        self.filter = Butterworth2([c.force_filter for c in s], dt)
        self.rng = noise_source(lab.seed, role)

    def __call__(self, force: np.ndarray) -> np.ndarray:
        """What the load cells report of the true reactions `force` (3 per port) this step."""
        reading = read(force, self.noise, self.adc_range, self.adc_step, self.rng, self.names, self.units)
        return self.filter(reading)
