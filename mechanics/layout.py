"""The state vector y of a system or of one substructure's node: the generalized coordinates q (nq),
their velocities q_d (nq), then per interface joint the 9 states of its three actuator channels
(Eqs. 73-74): the achieved position u_p, its rate w and the PI integral z, each of the x, y and delta
channels (u_p|w|z major, channel minor):

    y = (q, q_d, u_p x y delta, w x y delta, z x y delta of joint 0, ... of joint 1, ...)

The generated equations (`hybridlab.mechanics.derive`), the systems' initial states, the lab roles and
the trajectory of a run all slice y through `StateLayout`.
"""

from __future__ import annotations

from dataclasses import dataclass

from hybridlab.interface.messages import CHANNELS

#: the states of one actuator channel: achieved position, its rate, the PI controller's integral
ACTUATOR_STATES: tuple[str, ...] = ("u_p", "w", "z")
#: states per interface joint: ACTUATOR_STATES of each of CHANNELS
JOINT_STATES = len(ACTUATOR_STATES) * len(CHANNELS)


@dataclass(frozen=True)
class StateLayout:
    """y of `nq` generalized coordinates and `joints` interface joints' actuators."""

    nq: int
    joints: int

    @property
    def size(self) -> int:
        """len(y) = 2 nq + 9 joints."""
        return 2 * self.nq + JOINT_STATES * self.joints

    @property
    def q(self) -> slice:
        return slice(0, self.nq)

    @property
    def q_d(self) -> slice:
        return slice(self.nq, 2 * self.nq)

    @property
    def actuators(self) -> slice:
        """The actuator states of every joint, joint after joint."""
        return slice(2 * self.nq, self.size)

    def actuator(self, k: int) -> slice:
        """The 9 actuator states of joint k (u_p, w, z of x, y, delta)."""
        start = 2 * self.nq + JOINT_STATES * k
        return slice(start, start + JOINT_STATES)


__all__ = ["ACTUATOR_STATES", "JOINT_STATES", "StateLayout"]
