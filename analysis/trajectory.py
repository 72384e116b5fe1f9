"""A distributed run's sampled states, assembled into the monolithic system's layout so that the
paper's error norms and every analysis of `hybridlab.analysis` apply to it unchanged.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hybridlab.analysis.monolithic import Solution
from hybridlab.analysis.step_times import StepTimes
from hybridlab.config.run import RunConfig
from hybridlab.mechanics.systems import system_of


@dataclass(frozen=True)
class Trajectory:
    """States of every role at t = 0, dt_out, 2 dt_out, ...: states[role] has shape (len(t), n_role)."""

    config: RunConfig
    t: np.ndarray
    states: dict[str, np.ndarray]
    wall_time: float = 0.0
    overruns: int = 0  # steps that missed the wall clock in a --realtime run (0 otherwise)
    #: per cut joint, the command and achieved pose (n, 3) at steps 0..n-1 (JointSignals), for the
    #: criteria J1-J3 and TI; empty where the run's messages were not gathered (in process)
    signals: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)
    #: the distribution of the wall time of a step, from the first stage's publish times (None: not
    #: gathered, in process)
    step_times: StepTimes | None = None

    def solution(self) -> Solution:
        """The run as a `Solution` of its system (q, qd, actuator states) with every observable."""
        cfg = self.config
        sys_ = system_of(cfg.system, cfg.structure)
        p = sys_.parameter_vector(cfg.params)
        nq = sys_.nq
        y = np.zeros((len(self.t), sys_.n_state))
        sides = {"computational": "C", "physical": "P"}
        for role, side in sides.items():
            if role not in self.states:
                continue
            mod = sys_.node_module(side)
            idx = np.array(mod.SYSTEM_INDEX, dtype=int)
            s = self.states[role]
            y[:, idx] = s[:, : len(idx)]
            y[:, nq + idx] = s[:, len(idx) :]
        if "actuator" in self.states:
            n = len(sys_.split.cuts)
            # (time, u_p|w|z, joint, channel); a servo-hydraulic channel's own states follow
            x = self.states["actuator"][:, : 9 * n].reshape(len(self.t), 3, n, 3)
            for k in range(n):
                y[:, 2 * nq + 9 * k : 2 * nq + 9 * k + 9] = x[:, :, k, :].reshape(len(self.t), 9)
        observed = np.empty((len(self.t), len(sys_.observables)))
        sys_.module.observe_series(np.ascontiguousarray(self.t, dtype=float), y, p, False, True, observed)
        return Solution(sys_, cfg.params, self.t, y, observed, False, self.wall_time, {})
