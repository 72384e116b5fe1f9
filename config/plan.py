"""Who talks to whom in a distributed run: the lab roles of a split and the signals between them.

Pure data from `hybridlab.mechanics.splits`: a new split, or a configured structure's split (the
linear structure, paper-notes N15), needs no change here. For every cut joint the
commanding side sends its pose to the actuator ("command"), the actuator drives the following side
("achieved") and the following side's load cell goes back to the commanding side ("measured_force").
Signals with the same producer, consumer and kind travel as one message per step.

Lockstep rule (docs/architecture.md): within a step the roles run in a fixed sequence of *stages*: the
computational node, the actuator channels it commands, the physical node, then the actuator channels
the physical node commands (HS3's second interface). Advancing from t_k to t_{k+1}, a stage uses the
step-(k+1) message of every producer staged before it (known at both ends of the step: interpolated)
and the step-k message of every producer staged after it (known only at the start: extrapolated).
Stepping the second interface's actuator after the physical node keeps its command interpolated.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from hybridlab.mechanics.splits import Split, get_split

Role = Literal["computational", "actuator", "physical"]
Kind = Literal["command", "achieved", "measured_force"]
ORDER: tuple[Role, ...] = ("computational", "actuator", "physical")
SIDE_ROLE: dict[str, Role] = {"C": "computational", "P": "physical"}
WIDTH: dict[Kind, int] = {"command": 6, "achieved": 9, "measured_force": 3}


@dataclass(frozen=True)
class Stage:
    """One slot of the per-step sequence: `role` steps (for the actuator, only the channels of `joints`)."""

    role: Role
    joints: tuple[str, ...] = ()


@dataclass(frozen=True)
class Signal:
    """One message stream of a run: `producer` sends `kind` rows for `joints` to `consumer` every step,
    from the stage `producer_stage` to the stage `consumer_stage` of the plan."""

    producer: Role
    consumer: Role
    kind: Kind
    joints: tuple[str, ...]
    producer_stage: int = 0
    consumer_stage: int = 0
    # Signals key the nodes' per-step dicts: the hash is computed once, not per lookup
    _hash: int = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        fields = (self.producer, self.consumer, self.kind, self.joints, self.producer_stage)
        object.__setattr__(self, "_hash", hash((*fields, self.consumer_stage)))

    def __hash__(self) -> int:
        return self._hash

    @property
    def lagged(self) -> bool:
        """True if the consumer steps before the producer (it extrapolates the step-k message)."""
        return self.producer_stage > self.consumer_stage


@dataclass(frozen=True)
class Plan:
    system: str
    roles: tuple[Role, ...]
    signals: tuple[Signal, ...]
    stages: tuple[Stage, ...] = (Stage("computational"),)

    def inputs(self, role: str) -> tuple[Signal, ...]:
        return tuple(s for s in self.signals if s.consumer == role)

    def outputs(self, role: str) -> tuple[Signal, ...]:
        return tuple(s for s in self.signals if s.producer == role)

    def stages_of(self, role: str) -> tuple[int, ...]:
        return tuple(i for i, st in enumerate(self.stages) if st.role == role)


def cut_sides(split: Split) -> list[tuple[str, Role, Role]]:
    """(joint, commanding role, following role) of every cut of `split`, in cut order."""
    out: list[tuple[str, Role, Role]] = []
    for cut in split.cuts:
        j = split.joints.index(cut.joint)
        up, down = split.members[j], split.members[j + 1]
        follower, commander = (down, up) if cut.follower == "downstream" else (up, down)
        out.append((cut.joint, SIDE_ROLE[split.side(commander)], SIDE_ROLE[split.side(follower)]))
    return out


def _body_ports(split: Split) -> dict[str, tuple[str, ...]]:
    """For every cut joint, the cut joints of the body its follower member belongs to."""
    out: dict[str, tuple[str, ...]] = {}
    for cut in split.cuts:
        j = split.joints.index(cut.joint)
        follower = split.members[j + 1] if cut.follower == "downstream" else split.members[j]
        body = next(b for b in split.bodies() if follower in b)
        out[cut.joint] = tuple(
            c.joint
            for c in split.cuts
            if {split.members[split.joints.index(c.joint)], split.members[split.joints.index(c.joint) + 1]}
            & set(body)
        )
    return out


def _stages(split: Split) -> list[Stage]:
    """The per-step sequence: each substructure role, then the actuator channels it commands. A role that
    follows a joint whose actuator steps after the role's own stage, through a body with no other cut
    (HS3's computational boom, driven from the physical cabin), steps that body in a stage of its own
    after that actuator: its driven motion is then interpolated, and only forces are extrapolated."""
    sides = cut_sides(split)
    ports = _body_ports(split)
    late: dict[str, list[str]] = {}  # role -> joints it steps after their actuator
    for joint, commander, follower in sides:
        if follower == "computational" and commander == "physical" and ports[joint] == (joint,):
            late.setdefault(follower, []).append(joint)
    stages: list[Stage] = []
    for role in ("computational", "physical"):
        own = tuple(j for j, c, f in sides if role in (c, f) and j not in late.get(role, []))
        stages.append(Stage(role, own if role in late else ()))
        driven = tuple(j for j, commander, _ in sides if commander == role)
        if driven:
            stages.append(Stage("actuator", driven))
            for f_role, joints in late.items():
                after = tuple(j for j in joints if j in driven)
                if after:
                    stages.append(Stage(f_role, after))  # type: ignore[arg-type]
    return stages


def plan_of(system: str) -> Plan:
    """The roles and signals of `system` (ConfigError naming an unknown system)."""
    split = get_split(system)
    if not split.cuts:
        return Plan(split.name, ("computational",), ())
    sides = cut_sides(split)
    stages = _stages(split)

    def stage_of(role: str, joint: str) -> int:
        return next(
            i for i, st in enumerate(stages) if st.role == role and (not st.joints or joint in st.joints)
        )

    streams: dict[tuple[Role, Role, Kind], list[str]] = {}
    for joint, commander, follower in sides:
        for key in (
            (commander, "actuator", "command"),
            ("actuator", follower, "achieved"),
            (follower, commander, "measured_force"),
        ):
            streams.setdefault(key, []).append(joint)
    signals = []
    for (p, c, k), joints in streams.items():
        ps = {stage_of(p, j) for j in joints}
        cs = {stage_of(c, j) for j in joints}
        assert len(ps) == len(cs) == 1, "a message stream spans two stages"
        signals.append(Signal(p, c, k, tuple(joints), ps.pop(), cs.pop()))
    signals.sort(key=lambda s: (s.producer_stage, s.consumer_stage, s.kind))
    return Plan(split.name, ORDER, tuple(signals), tuple(stages))
