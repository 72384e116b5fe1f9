"""Hybrid splits as data: which joints of the crane are cut, which side follows, which side is physical.

The crane is a chain of three substructures (paper, Sec. 3.1):

    ground -> support structure (u1..u8) --[joint "base"]--> cabin --[joint "boom"]--> boom with payload

The pose carried by a joint is planar: (x, y, delta) = E1 position, E2 position and rotation about E3.
Joint "base" is the cabin base x_s, y_s, delta (Eq. 18); joint "boom" is the boom pivot x_a, y_a, delta
(Eq. 90). A *cut* splits a joint into a commanding side and a following side joined by an actuator with
its PI controller (Eqs. 71-74): the commanding side's pose is the command u_c, the following side's pose
is driven to the achieved motion u_p, and the following side's reaction F_p (the load cell) is applied to
the commanding side as F_c = -F_p (Eqs. 70, 112, 155-156).

A new split is a new entry of SPLITS; `hybridlab derive` turns it into equations.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from hybridlab.errors import ConfigError

MEMBERS: tuple[str, ...] = ("support", "cabin", "boom")
JOINTS: tuple[str, ...] = ("base", "boom")  # JOINTS[i] joins MEMBERS[i] (upstream) to MEMBERS[i+1]
MEMBER_DOF = {"support": 8, "cabin": 0, "boom": 4}  # own dof, not counting a free base pose
POSE_DOF = 3


@dataclass(frozen=True)
class Cut:
    """One split joint. `follower` is the side that the actuator drives ("downstream" or "upstream")."""

    joint: str
    follower: Literal["downstream", "upstream"]


@dataclass(frozen=True)
class Split:
    """A hybrid system: the cut joints and the set of physical members (the rest is computational)."""

    name: str
    cuts: tuple[Cut, ...]
    physical: frozenset[str]
    description: str
    # The chain the split cuts: members[i] (upstream) and members[i + 1] meet at joints[i]. The crane's
    # by default; a configured structure (mechanics/linear.py) brings its own (paper-notes N15).
    members: tuple[str, ...] = MEMBERS
    joints: tuple[str, ...] = JOINTS

    def bodies(self) -> list[tuple[str, ...]]:
        """Connected groups of members after the cuts, upstream first: each is solved as one body."""
        cut = {c.joint for c in self.cuts}
        groups: list[list[str]] = [[self.members[0]]]
        for joint, member in zip(self.joints, self.members[1:], strict=True):
            if joint in cut:
                groups.append([member])
            else:
                groups[-1].append(member)
        return [tuple(g) for g in groups]

    def side(self, member: str) -> Literal["C", "P"]:
        return "P" if member in self.physical else "C"


def body_name(members: tuple[str, ...]) -> str:
    return "_".join(members)


def _validate(split: Split) -> None:
    problems: list[str] = []
    joints = [c.joint for c in split.cuts]
    for j in joints:
        if j not in JOINTS:
            problems.append(f"split {split.name}: unknown joint {j!r} (expected one of {', '.join(JOINTS)})")
    if len(set(joints)) != len(joints):
        problems.append(f"split {split.name}: a joint is cut twice")
    for m in split.physical:
        if m not in MEMBERS:
            problems.append(
                f"split {split.name}: unknown member {m!r} (expected one of {', '.join(MEMBERS)})"
            )
    if problems:
        raise ConfigError(problems)
    # Every body can be driven at no more pose channels than it has degrees of freedom: a rigid cabin
    # driven at both of its joints (6 prescribed channels on 3 dof) is over-constrained (paper-notes N7).
    for body in split.bodies():
        driven = 0
        for c in split.cuts:
            i = JOINTS.index(c.joint)
            follower = MEMBERS[i + 1] if c.follower == "downstream" else MEMBERS[i]
            if follower in body:
                driven += POSE_DOF
        free_base = POSE_DOF if body[0] != MEMBERS[0] else 0
        dof = sum(MEMBER_DOF[m] for m in body) + free_base
        if driven > dof:
            problems.append(
                f"split {split.name}: body {body_name(body)} has {dof} dof but {driven} driven channels"
            )
        if len({split.side(m) for m in body}) > 1:
            problems.append(f"split {split.name}: body {body_name(body)} mixes physical and computational")
    if problems:
        raise ConfigError(problems)


SPLITS: dict[str, Split] = {
    s.name: s
    for s in (
        Split("RS", (), frozenset(), "reference system, no split (Sec. 3.1)"),
        Split(
            "HS1",
            (Cut("base", "downstream"),),
            frozenset({"cabin", "boom"}),
            "split support | cabin; support computational (Sec. 3.2)",
        ),
        Split(
            "HS2",
            (Cut("boom", "upstream"),),
            frozenset({"support", "cabin"}),
            "split cabin | boom; boom computational (Sec. 3.3)",
        ),
        Split(
            "HS3",
            (Cut("base", "downstream"), Cut("boom", "downstream")),
            frozenset({"cabin"}),
            "both splits; cabin physical, driven at its base, boom driven from the measured cabin (Sec. 3.4)",
        ),
    )
}
for _s in SPLITS.values():
    _validate(_s)


# The split of a configured linear structure (`hybridlab.mechanics.linear`, paper-notes N15): the
# numerical chain commands one actuated joint that drives the specimen's base. The joint is named
# "base" because the wire contract names interface rows base or boom (interface/messages.JOINTS).
# Its equations come from the run configuration (RunConfig.structure), not from `hybridlab derive`.
LINEAR = Split(
    "linear",
    (Cut("base", "downstream"),),
    frozenset({"specimen"}),
    "linear structure: numerical chain | specimen, one actuated joint (paper-notes N15)",
    members=("numerical", "specimen"),
    joints=("base",),
)
STRUCTURE_SPLITS: dict[str, Split] = {LINEAR.name: LINEAR}


def get_split(name: str) -> Split:
    """The split called `name` (a crane system or a configured structure's), or a ConfigError naming
    the bad value and the choices."""
    try:
        return SPLITS[name] if name in SPLITS else STRUCTURE_SPLITS[name]
    except (KeyError, TypeError):
        raise ConfigError(f"unknown system {name!r} (expected one of {', '.join(SPLITS)})") from None
