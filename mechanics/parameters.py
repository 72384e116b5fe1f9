"""Parameters of the crane and of the hybrid-test hardware (paper, Appendix A), as typed frozen objects.

Every value is dimensionless, as in the paper (Appendix A: "considered dimensionless"), with g = 9.8.
Defaults are the paper's values; `validate()` reports every problem at once as a `ConfigError`.
Symbols the paper uses but never gives a value for (l_q, l_c, the actuator's initial state) are settled
in docs/paper-notes.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from typing import Any

from hybridlab.errors import ConfigError

# Rate of the constraint stabilisation (Baumgarte) of driven ports, rad/s. It acts only on the
# drift of pose(q) - u_p, which is zero in exact arithmetic; paper-notes N9.
CONSTRAINT_RATE = 20.0


@dataclass(frozen=True)
class Lengths:
    """Table A.1, plus the cabin base height l_q (not in the paper's tables: taken as l_s, see notes)."""

    l_x: float = 0.25  # half-spacing used in delta = 0.25((u1-u5)/l_x + (u3-u7)/l_y), Eq. (18)
    l_y: float = 0.25
    l_s: float = 3.0  # height of the support structure (the only use: l_q defaults to it)
    l_r: float = 0.75  # cabin base -> cabin centre of mass, along E3, Eq. (12); also the paper's l_c
    l_ax: float = 0.05  # cabin centre of mass -> boom pivot, along r1, Eq. (13)
    l_az: float = 0.05  # ... and along E3
    l_b: float = 1.0  # boom pivot -> boom centre of mass, along b1, Eq. (14)
    l_t: float = 1.0  # boom centre of mass -> boom tip, along b1, Eq. (15)
    R_0: float = 3.0  # unstretched cable length, Eq. (8)
    l_q: float = 3.0  # height of the cabin base above the ground, Eq. (11); paper-notes N3


@dataclass(frozen=True)
class Inertias:
    """Table A.2. The support frame mass matrix M_j = diag(M_top, M_bottom) is the same for j = 1..4."""

    M_top: float = 9.36  # first DOF of each frame (u1, u3, u5, u7): the cabin sits on it
    M_bottom: float = 18.72
    m_r: float = 19.5  # cabin
    m_b: float = 3.9  # boom
    m_m: float = 0.78  # payload
    J_r: tuple[float, float, float] = (4.0625, 4.0625, 0.8125)  # cabin, principal, in the r_i basis
    J_b: tuple[float, float, float] = (0.0016, 1.308, 1.308)  # boom, principal, in the b_i basis


@dataclass(frozen=True)
class Stiffness:
    """Table A.3: stiffness and damping. K_j and C_j (the same for j = 1..4) as (11, 12, 22) entries."""

    K: tuple[float, float, float] = (2023.3, -2201.5, 4562.5)
    C: tuple[float, float, float] = (39.96, -0.02, 79.93)
    k_b: float = 2.6e6  # boom bending (angle gamma)
    k_m: float = 4.19e7  # cable axial (length R)
    c_b: float = 191.21
    c_m: float = 342.96

    def undamped(self) -> Stiffness:
        """The same structure with every damping constant set to zero (energy-conservation checks)."""
        return replace(self, C=(0.0, 0.0, 0.0), c_b=0.0, c_m=0.0)


@dataclass(frozen=True)
class Actuator:
    """Table A.4: the spring-mass-damper actuator and its PI controller (Eqs. 73-74), per channel."""

    m_a: float = 1.0
    c_a: float = 156.5
    k_a: float = 245.25
    k_p: float = 10.0
    k_i: float = 55.0


@dataclass(frozen=True)
class InitialState:
    """Table A.5: the non-zero initial conditions. Every other coordinate and every velocity starts at 0.

    alpha and beta are the prescribed slew and luff angles, held constant (paper-notes N6); u_gx is the
    constant ground displacement along E1 (paper-notes N4).
    """

    R: float = 3.0
    phi: float = 1.47
    theta: float = 1.47
    alpha: float = 0.25
    beta: float = 0.5
    u_gx: float = 1.0


@dataclass(frozen=True)
class Excitation:
    """Ground motion u_g2 = A cos(Omega t) along E2, Eq. (162); u_g1 = u_gx is constant."""

    A: float = 0.1
    Omega: float = 1.75


@dataclass(frozen=True)
class CraneParameters:
    """Everything that defines one run of the crane, the paper's values by default."""

    lengths: Lengths = field(default_factory=Lengths)
    inertias: Inertias = field(default_factory=Inertias)
    stiffness: Stiffness = field(default_factory=Stiffness)
    actuator: Actuator = field(default_factory=Actuator)
    initial: InitialState = field(default_factory=InitialState)
    excitation: Excitation = field(default_factory=Excitation)
    g: float = 9.8

    def __post_init__(self) -> None:
        validate(self)

    def with_excitation(self, *, A: float | None = None, Omega: float | None = None) -> CraneParameters:
        ex = self.excitation
        return replace(
            self,
            excitation=Excitation(A=ex.A if A is None else A, Omega=ex.Omega if Omega is None else Omega),
        )

    def symbol_values(self) -> dict[str, float]:
        """Values by the symbol names the generated code uses (see its PARAMETERS tuple)."""
        L, m, s, a, ic, ex = (
            self.lengths,
            self.inertias,
            self.stiffness,
            self.actuator,
            self.initial,
            self.excitation,
        )
        return {
            "l_x": L.l_x,
            "l_y": L.l_y,
            "l_r": L.l_r,
            "l_ax": L.l_ax,
            "l_az": L.l_az,
            "l_b": L.l_b,
            "l_t": L.l_t,
            "R_0": L.R_0,
            "l_q": L.l_q,
            "M_1": m.M_top,
            "M_2": m.M_bottom,
            "m_r": m.m_r,
            "m_b": m.m_b,
            "m_m": m.m_m,
            "J_r3": m.J_r[2],
            "J_b1": m.J_b[0],
            "J_b2": m.J_b[1],
            "J_b3": m.J_b[2],
            "K_11": s.K[0],
            "K_12": s.K[1],
            "K_22": s.K[2],
            "C_11": s.C[0],
            "C_12": s.C[1],
            "C_22": s.C[2],
            "k_b": s.k_b,
            "k_m": s.k_m,
            "c_b": s.c_b,
            "c_m": s.c_m,
            "g": self.g,
            "alpha": ic.alpha,
            "beta": ic.beta,
            "u_gx": ic.u_gx,
            "A": ex.A,
            "Omega": ex.Omega,
            "m_a": a.m_a,
            "c_a": a.c_a,
            "k_a": a.k_a,
            "k_p": a.k_p,
            "k_i": a.k_i,
        }


# Quantities that must be strictly positive (name in the error message -> accessor).
_POSITIVE = {
    "inertias.M_top",
    "inertias.M_bottom",
    "inertias.m_r",
    "inertias.m_b",
    "inertias.m_m",
    "stiffness.k_b",
    "stiffness.k_m",
    "actuator.m_a",
    "actuator.k_a",
    "actuator.k_i",
    "lengths.l_x",
    "lengths.l_y",
    "lengths.R_0",
    "initial.R",
    "g",
}
_NON_NEGATIVE = {
    "stiffness.c_b",
    "stiffness.c_m",
    "actuator.c_a",
    "actuator.k_p",
    "excitation.Omega",
    "lengths.l_r",
    "lengths.l_b",
    "lengths.l_t",
    "lengths.l_ax",
    "lengths.l_az",
}


def _flatten(obj: Any, prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for f in fields(obj):
        value = getattr(obj, f.name)
        name = f"{prefix}{f.name}"
        if hasattr(value, "__dataclass_fields__"):
            out.update(_flatten(value, name + "."))
        else:
            out[name] = value
    return out


def validate(params: CraneParameters) -> None:
    """Raise one ConfigError listing every invalid value of `params` (NaN, inf, wrong sign, not PD)."""
    problems: list[str] = []
    flat = _flatten(params)
    for name, value in flat.items():
        values = value if isinstance(value, tuple) else (value,)
        for v in values:
            if not isinstance(v, int | float) or isinstance(v, bool):
                problems.append(f"{name} = {value!r} is not a number")
                break
            if not math.isfinite(v):
                problems.append(f"{name} = {value!r} must be finite")
                break
        else:
            if name in _POSITIVE and not all(v > 0 for v in values):
                problems.append(f"{name} = {value!r} must be > 0")
            if name in _NON_NEGATIVE and not all(v >= 0 for v in values):
                problems.append(f"{name} = {value!r} must be >= 0")
    for name in ("inertias.J_r", "inertias.J_b"):
        v = flat[name]
        if len(v) != 3 or not all(isinstance(x, int | float) and math.isfinite(x) and x > 0 for x in v):
            problems.append(f"{name} = {v!r} must be three positive finite principal inertias")
    for name in ("stiffness.K", "stiffness.C"):
        v = flat[name]
        if len(v) != 3:
            problems.append(f"{name} = {v!r} must be the three entries (11, 12, 22)")
            continue
        if all(isinstance(x, int | float) and math.isfinite(x) for x in v):
            a, b, d = v
            semidefinite = name == "stiffness.C"
            ok = (a >= 0 and d >= 0 and a * d - b * b >= 0) if semidefinite else (a > 0 and a * d - b * b > 0)
            if not ok:
                kind = "positive semi-definite" if semidefinite else "positive definite"
                problems.append(f"{name} = {v!r} must be {kind}")
    if problems:
        raise ConfigError(problems)
