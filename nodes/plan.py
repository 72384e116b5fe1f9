"""Who talks to whom in a distributed run: the lab roles of a split and the signals between them.

Pure data from `hybridlab.mechanics.splits`: a new split needs no change here. For every cut joint the
commanding side sends its pose to the actuator ("command"), the actuator drives the following side
("achieved") and the following side's load cell goes back to the commanding side ("measured_force").
Signals with the same producer, consumer and kind travel as one message per step.

Lockstep rule (DESIGN.md): the roles step in ORDER. Advancing from t_k to t_{k+1}, a role uses the
step-(k+1) message of every producer before it in ORDER (known at both ends of the step: interpolated)
and the step-k message of every producer after it (known only at the start: extrapolated).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from hybridlab.mechanics.splits import JOINTS, MEMBERS, Split, get_split

Role = Literal["computational", "actuator", "physical"]
Kind = Literal["command", "achieved", "measured_force"]
ORDER: tuple[Role, ...] = ("computational", "actuator", "physical")
SIDE_ROLE: dict[str, Role] = {"C": "computational", "P": "physical"}
WIDTH: dict[Kind, int] = {"command": 6, "achieved": 9, "measured_force": 3}


@dataclass(frozen=True)
class Signal:
    """One message stream of a run: `producer` sends `kind` rows for `joints` to `consumer` every step."""

    producer: Role
    consumer: Role
    kind: Kind
    joints: tuple[str, ...]

    @property
    def lagged(self) -> bool:
        """True if the consumer steps before the producer (it extrapolates the step-k message)."""
        return ORDER.index(self.producer) > ORDER.index(self.consumer)


@dataclass(frozen=True)
class Plan:
    system: str
    roles: tuple[Role, ...]
    signals: tuple[Signal, ...]

    def inputs(self, role: str) -> tuple[Signal, ...]:
        return tuple(s for s in self.signals if s.consumer == role)

    def outputs(self, role: str) -> tuple[Signal, ...]:
        return tuple(s for s in self.signals if s.producer == role)


def cut_sides(split: Split) -> list[tuple[str, Role, Role]]:
    """(joint, commanding role, following role) of every cut of `split`, in cut order."""
    out: list[tuple[str, Role, Role]] = []
    for cut in split.cuts:
        j = JOINTS.index(cut.joint)
        up, down = MEMBERS[j], MEMBERS[j + 1]
        follower, commander = (down, up) if cut.follower == "downstream" else (up, down)
        out.append((cut.joint, SIDE_ROLE[split.side(commander)], SIDE_ROLE[split.side(follower)]))
    return out


def plan_of(system: str) -> Plan:
    """The roles and signals of `system` (ConfigError naming an unknown system)."""
    split = get_split(system)
    if not split.cuts:
        return Plan(split.name, ("computational",), ())
    streams: dict[tuple[Role, Role, Kind], list[str]] = {}
    for joint, commander, follower in cut_sides(split):
        for key in (
            (commander, "actuator", "command"),
            ("actuator", follower, "achieved"),
            (follower, commander, "measured_force"),
        ):
            streams.setdefault(key, []).append(joint)  # type: ignore[arg-type]
    signals = tuple(Signal(p, c, k, tuple(j)) for (p, c, k), j in streams.items())
    order = {r: i for i, r in enumerate(ORDER)}
    signals = tuple(sorted(signals, key=lambda s: (order[s.producer], order[s.consumer], s.kind)))
    return Plan(split.name, ORDER, signals)
