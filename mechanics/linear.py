"""A second structure with an exact answer: a linear chain split into a numerical part and a specimen
(paper-notes N15). Pure configuration: the same lab nodes run it as they run the crane.

The computational (C) side is a chain of n = 1 or 2 lumped masses m_C[i] [kg]; spring k_C[0] [N/m] and
damper c_C[0] [N s/m] join mass 0 to the ground, k_C[1], c_C[1] join mass 1 to mass 0. The last mass
carries the cut joint "base" (the specimen's base; the wire contract names joints base or boom): its
displacement x_C[n-1] [m] is the actuator's command. The
physical (P) side, the specimen, is a grounded spring k_P, damper c_P and mass m_P that the actuator
moves with the achieved motion x_P; its load cell reads F = m_P x_P'' + c_P x_P' + k_P x_P [N], which
acts on the last C mass as -F. The excitation is either a force amplitude cos(Omega t) [N] on mass
`force_at`, or a ground displacement amplitude cos(Omega t) [m] under spring and damper 0 (the
specimen's floor does not move). Monolithically (an ideal actuator) the interface mass obeys
(m_C + m_P) x'' + (c_C + c_P) x' + (k_C + k_P) x = force for n = 1.

Channel convention: the joint carries the crane's three pose channels (x, y, delta); the structure
uses x only, y and delta are commanded, achieved and measured as zeros (the actuator's y and delta
channels sit at rest at 0, the load cell reads F_y = M_z = 0).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from functools import cached_property
from typing import Any, Literal

import numpy as np

from hybridlab.errors import ConfigError
from hybridlab.mechanics.actuator import initial_state as actuator_initial_state
from hybridlab.mechanics.parameters import CONSTRAINT_RATE, CraneParameters
from hybridlab.mechanics.splits import LINEAR, Split

JOINT = "base"  # the specimen's base; the wire names interface rows base or boom (N15)
ACTUATOR = ("m_a", "c_a", "k_a", "k_p", "k_i")
# The parameter vector p of the linear equations (mechanics/linear_kernels.py reads it by position).
PARAMETERS: tuple[str, ...] = (
    "n",
    "m_1",
    "m_2",
    "c_1",
    "c_2",
    "k_1",
    "k_2",
    "m_P",
    "c_P",
    "k_P",
    "amplitude",
    "Omega",
    "ground",
    "force_at",
    *ACTUATOR,
    "omega_c",
)
POSE = ("x", "y", "delta")


def _number(v: Any) -> bool:
    return not isinstance(v, bool) and isinstance(v, int | float) and math.isfinite(v)


@dataclass(frozen=True)
class LinearStructure:
    """The linear structure and its split (module docstring). SI units: kg, N s/m, N/m, N or m, rad/s,
    m, m/s. Sequences are per C mass (length n = 1 or 2); x0, v0 default to rest (None = zeros); the
    specimen starts where the interface mass is."""

    m_C: tuple[float, ...] = (1.0,)
    c_C: tuple[float, ...] = (2.0,)
    k_C: tuple[float, ...] = (100.0,)
    k_P: float = 50.0
    c_P: float = 0.0
    m_P: float = 0.0
    excitation: Literal["force", "ground"] = "force"
    amplitude: float = 1.0
    Omega: float = 10.0
    force_at: int = 0
    x0: tuple[float, ...] | None = None
    v0: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        problems: list[str] = []
        for name in ("m_C", "c_C", "k_C", "x0", "v0"):
            v = getattr(self, name)
            if v is None and name in ("x0", "v0"):
                continue
            if isinstance(v, list | tuple) and all(_number(e) for e in v):
                object.__setattr__(self, name, tuple(float(e) for e in v))
            else:
                problems.append(f"structure.{name} = {v!r} must be a list of finite numbers")
        n = len(self.m_C) if isinstance(self.m_C, tuple) else 0
        if isinstance(self.m_C, tuple) and n not in (1, 2):
            problems.append(f"structure.m_C = {list(self.m_C)!r} must have 1 or 2 masses")
        for name in ("c_C", "k_C", "x0", "v0"):
            v = getattr(self, name)
            if isinstance(v, tuple) and n in (1, 2) and len(v) != n:
                problems.append(f"structure.{name} = {list(v)!r} must have {n} entries, one per mass of m_C")
        for name, lo in (("m_C", "positive"), ("c_C", "non-negative"), ("k_C", "non-negative")):
            v = getattr(self, name)
            if isinstance(v, tuple) and any(e <= 0 if lo == "positive" else e < 0 for e in v):
                problems.append(f"structure.{name} = {list(v)!r} must be {lo}")
        for name in ("k_P", "c_P", "m_P", "Omega"):
            v = getattr(self, name)
            if not _number(v) or v < 0:
                problems.append(f"structure.{name} = {v!r} must be a non-negative finite number")
        if not _number(self.amplitude):
            problems.append(f"structure.amplitude = {self.amplitude!r} must be a finite number")
        if self.excitation not in ("force", "ground"):
            problems.append(f"structure.excitation = {self.excitation!r} must be 'force' or 'ground'")
        f = self.force_at
        if isinstance(f, bool) or not isinstance(f, int) or not 0 <= f < max(n, 1):
            problems.append(f"structure.force_at = {self.force_at!r} must be a mass index 0..{max(n, 1) - 1}")
        if problems:
            raise ConfigError(problems)

    @property
    def n(self) -> int:
        """Number of C masses (1 or 2)."""
        return len(self.m_C)

    def with_changes(self, **changes: Any) -> LinearStructure:
        return replace(self, **changes)

    def matrices(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(M, C, K) of the C chain alone, each (n, n) [kg, N s/m, N/m]."""
        n = self.n
        M = np.diag(self.m_C)
        C, K = np.zeros((n, n)), np.zeros((n, n))
        for A, v in ((C, self.c_C), (K, self.k_C)):
            A[0, 0] += v[0]
            if n == 2:
                A[0, 0] += v[1]
                A[1, 1] += v[1]
                A[0, 1] -= v[1]
                A[1, 0] -= v[1]
        return M, C, K

    def initial_positions(self) -> tuple[np.ndarray, np.ndarray]:
        """(x0, v0) of the C masses, each (n,) [m, m/s]."""
        z = (0.0,) * self.n
        return np.array(self.x0 or z, dtype=float), np.array(self.v0 or z, dtype=float)


@dataclass(frozen=True)
class LinearEquations:
    """The module-like part of the handle (what `System.module` is for the crane): layout, parameter
    names and the observables. y = (q, qd, actuator u_p[3], w[3], z[3]), q = (x_1..x_n, x_P)."""

    n: int

    @property
    def COORDINATES(self) -> tuple[str, ...]:
        return (*(f"x_{i + 1}" for i in range(self.n)), "x_P")

    @property
    def NQ(self) -> int:
        return self.n + 1

    @property
    def N_STATE(self) -> int:
        return 2 * self.NQ + 9

    @property
    def PARAMETERS(self) -> tuple[str, ...]:
        return PARAMETERS

    @property
    def OBSERVABLES(self) -> tuple[str, ...]:
        pose = (*POSE, *(f"{c}_d" for c in POSE))
        obs = [f"{JOINT}.{side}.{c}" for side in ("upstream", "downstream") for c in pose]
        return (*obs, f"{JOINT}.F_x", f"{JOINT}.F_y", f"{JOINT}.M_z", "T", "U")

    def observe(self, t: float, y: np.ndarray, p: np.ndarray, ideal: bool, out: np.ndarray) -> None:
        """Writes out[len(OBSERVABLES)]: the interface pose on both sides, the load cell, T and U.

        The load cell needs the specimen's acceleration, which the state does not hold: out gives the
        static and damping part k_P x_P + c_P x_P' (exact for m_P = 0)."""
        n, nq = self.n, self.NQ
        out[:] = 0.0
        x_c, v_c = y[n - 1], y[nq + n - 1]
        x_p, v_p = (x_c, v_c) if ideal else (y[n], y[nq + n])
        out[0], out[3] = x_c, v_c
        out[6], out[9] = x_p, v_p
        out[12] = p[9] * x_p + p[8] * v_p
        from hybridlab.mechanics import linear_kernels as lk  # lazy: numba kernels, for linear runs only

        tc, uc = lk.energy_C(y[:n], y[nq : nq + n], p)
        tp, up = lk.energy_P(x_p, v_p, p)
        out[15], out[16] = tc + tp, uc + up

    def observe_series(
        self, t: np.ndarray, y: np.ndarray, p: np.ndarray, ideal: bool, forces: bool, out: np.ndarray
    ) -> None:
        """`observe` at every row: out[k] at (t[k], y[k]); t (m,), y (m, N_STATE), out (m, n_obs).

        forces = False leaves the load cell NaN, as the generated systems' observe_series does."""
        for k in range(t.shape[0]):
            self.observe(float(t[k]), y[k], p, ideal, out[k])
        if not forces:
            first = self.OBSERVABLES.index(f"{JOINT}.F_x")
            out[:, first : first + 3] = np.nan


@dataclass(frozen=True)
class LinearSystem:
    """The System-like handle of a linear structure (as `hybridlab.mechanics.systems.System` is for the
    crane): its split, layout, parameter vector and consistent initial state, and its node models."""

    structure: LinearStructure

    @property
    def split(self) -> Split:
        return LINEAR

    @property
    def name(self) -> str:
        return LINEAR.name

    @cached_property
    def module(self) -> LinearEquations:
        return LinearEquations(self.structure.n)

    @property
    def coordinates(self) -> tuple[str, ...]:
        return self.module.COORDINATES

    @property
    def nq(self) -> int:
        return self.module.NQ

    @property
    def n_state(self) -> int:
        return self.module.N_STATE

    @property
    def observables(self) -> tuple[str, ...]:
        return self.module.OBSERVABLES

    def parameter_vector(self, params: CraneParameters, *, A: float | None = None) -> np.ndarray:
        """p in the order of PARAMETERS: the structure, then the actuator of `params` (Table A.4) and
        the constraint rate of a driven port (paper-notes N9). `A` overrides the excitation amplitude."""
        s = self.structure
        pad = (0.0,) * (2 - s.n)
        a = params.actuator
        values = (
            s.n,
            *s.m_C,
            *pad,
            *s.c_C,
            *pad,
            *s.k_C,
            *pad,
            s.m_P,
            s.c_P,
            s.k_P,
            s.amplitude if A is None else A,
            s.Omega,
            1.0 if s.excitation == "ground" else 0.0,
            s.force_at,
            *(getattr(a, n) for n in ACTUATOR),
            CONSTRAINT_RATE,
        )
        return np.array(values, dtype=float)

    def sides(self, joint: str) -> dict[str, str]:
        if joint != JOINT:
            raise ConfigError(f"unknown joint {joint!r} of the linear structure (expected {JOINT!r})")
        return {"C": "upstream", "P": "downstream"}

    def initial_state(self, params: CraneParameters, *, A: float | None = None) -> np.ndarray:
        """y0: the structure's x0, v0, the specimen where the interface mass is, the actuator at rest on
        its command (paper-notes N5); y and delta channels at 0 (N15)."""
        s = self.structure
        x0, v0 = s.initial_positions()
        nq = self.nq
        y0 = np.zeros(self.n_state)
        y0[: s.n], y0[nq : nq + s.n] = x0, v0
        y0[s.n], y0[nq + s.n] = x0[-1], v0[-1]
        u_c, v_c = np.array([x0[-1], 0.0, 0.0]), np.array([v0[-1], 0.0, 0.0])
        y0[2 * nq :] = actuator_initial_state(params.actuator, u_c, v_c)
        return y0

    def observe(self, t: float, y: np.ndarray, p: np.ndarray, *, ideal: bool = False) -> np.ndarray:
        out = np.empty(len(self.observables))
        self.module.observe(t, y, p, ideal, out)
        return out

    def node_module(self, side: str) -> Any:
        """The node equations of side "C" or "P" (`hybridlab.mechanics.linear_kernels.LinearNode`)."""
        from hybridlab.mechanics.linear_kernels import LinearNode  # lazy: numba kernels, for linear runs only

        return LinearNode(side, self.structure.n)

    def interface_mass(self, joint: str) -> np.ndarray:
        """The specimen's instantaneous interface mass dF/du_p'' (3, 3) [kg]: m_P on the x channel
        (the interface model of paper-notes N13)."""
        self.sides(joint)
        out = np.zeros((3, 3))
        out[0, 0] = self.structure.m_P
        return out
