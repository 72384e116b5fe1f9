"""sha256 of the solver's outputs (solution arrays and counters), to show that a change of the solver leaves
its results bit for bit as they were.

    python benchmarks/solver_hashes.py OUT.json    # then compare two such files

Solved: the stiff oscillator pair, a nonlinear and a van der Pol problem, y' = y^2 through its pole,
backward integration, max_steps and max_step_windows, with 3 and 5 stages and the solver's options
(analytic Jacobian, fd_scale, min_jac_age, second_order, newton_hold); and the crane's HS1, RS and HS2
with ``simulate`` (Omega = 1.75, t = 20, 5 and 3 stages).
"""

import hashlib
import json
import sys

import numpy as np
from numba import njit

from hybridlab.analysis.monolithic import SolverOptions, simulate
from hybridlab.mechanics.parameters import CraneParameters
from hybridlab.solver import solve_radau


@njit
def linear_fun(t, y, p, out):
    n = y.shape[0]
    for i in range(n):
        s = 0.0
        for j in range(n):
            s += p[i * n + j] * y[j]
        out[i] = s


@njit
def linear_jac(t, y, p, out):
    n = y.shape[0]
    for i in range(n):
        for j in range(n):
            out[i, j] = p[i * n + j]


@njit
def nonlinear_fun(t, y, p, out):
    out[0] = 2.0 * y[0] * (1.0 - y[0])
    out[1] = -p[0] * (y[1] * y[1] - 1.0)
    out[2] = -y[2] * y[2]


@njit
def vdp_fun(t, y, p, out):
    out[0] = y[1]
    out[1] = p[0] * (1.0 - y[0] * y[0]) * y[1] - y[0]


@njit
def vdp_jac(t, y, p, out):
    out[0, 0] = 0.0
    out[0, 1] = 1.0
    out[1, 0] = -2.0 * p[0] * y[0] * y[1] - 1.0
    out[1, 1] = p[0] * (1.0 - y[0] * y[0])


@njit
def square_fun(t, y, p, out):
    out[0] = y[0] * y[0]


@njit
def burst_fun(t, y, p, out):
    sigma = p[0] if p[1] <= t <= p[2] else p[3]
    out[0] = sigma * y[0] - p[4] * y[1]
    out[1] = p[4] * y[0] + sigma * y[1]
    out[2] = np.cos(t)


def h(*arrays):
    d = hashlib.sha256()
    for a in arrays:
        d.update(np.ascontiguousarray(a).tobytes())
    return d.hexdigest()[:16]


def res_key(r):
    return {
        "y": h(r.t, r.y),
        "status": r.status,
        "nfev": r.nfev,
        "njev": r.njev,
        "nlu": r.nlu,
        "nsteps": r.nsteps,
        "nrej": r.nrejected,
    }


OMEGA = np.array([7300.0, 1.8])
ZETA = np.array([0.03, 0.01])
PHI = np.array([[1.0, 0.4], [-0.3, 1.0]])
S = np.kron(np.eye(2), PHI)
am = np.zeros((4, 4))
for i, (w, z) in enumerate(zip(OMEGA, ZETA, strict=True)):
    am[np.ix_([i, i + 2], [i, i + 2])] = [[0.0, 1.0], [-w * w, -2.0 * z * w]]
A = S @ am @ np.linalg.inv(S)
y0p = np.array([1e-3, 1.0, 0.0, 0.0])
tp = np.concatenate([1e-4 * np.arange(500), 0.05 + 0.1 * np.arange(200)])
out = {}
for st in (3, 5):
    out[f"pair{st}"] = res_key(solve_radau(linear_fun, (0.0, 20.0), y0p, tp, params=A.ravel(), stages=st))
    out[f"pair{st}-jac"] = res_key(
        solve_radau(
            linear_fun,
            (0.0, 20.0),
            y0p,
            tp,
            params=A.ravel(),
            stages=st,
            jac=linear_jac,
            atol=np.array([1e-10, 1e-9, 1e-8, 1e-7]),
        )
    )
    out[f"pair{st}-tuned"] = res_key(
        solve_radau(
            linear_fun,
            (0.0, 20.0),
            y0p,
            tp,
            params=A.ravel(),
            stages=st,
            fd_scale=1e-2,
            min_jac_age=10,
            second_order=2,
            newton_hold=3,
        )
    )
    te = np.linspace(0.0, 3.0, 301)
    out[f"nonlin{st}"] = res_key(
        solve_radau(
            nonlinear_fun,
            (0.0, 3.0),
            np.array([0.1, 0.0, 1.0]),
            te,
            params=np.array([1e4]),
            rtol=1e-7,
            stages=st,
        )
    )
    tv = np.linspace(0.0, 20.0, 401)
    for hold in (0, 2):
        out[f"vdp{st}-h{hold}"] = res_key(
            solve_radau(
                vdp_fun,
                (0.0, 20.0),
                np.array([2.0, 0.0]),
                tv,
                params=np.array([1000.0]),
                stages=st,
                newton_hold=hold,
            )
        )
    out[f"vdp{st}-jac"] = res_key(
        solve_radau(
            vdp_fun,
            (0.0, 20.0),
            np.array([2.0, 0.0]),
            tv,
            params=np.array([1000.0]),
            stages=st,
            jac=vdp_jac,
            rtol=1e-6,
            first_step=1e-4,
            max_step=0.5,
        )
    )
    out[f"blowup{st}"] = res_key(
        solve_radau(square_fun, (0.0, 2.0), np.array([1.0]), np.linspace(0, 2, 21), stages=st)
    )
    out[f"back{st}"] = res_key(
        solve_radau(square_fun, (1.0, 0.0), np.array([1.0]), np.linspace(1, 0, 11), stages=st)
    )
    out[f"maxsteps{st}"] = res_key(
        solve_radau(
            vdp_fun, (0.0, 20.0), np.array([2.0, 0.0]), tv, params=np.array([1000.0]), stages=st, max_steps=50
        )
    )
    tb = np.linspace(0.0, 2.0, 2001)
    burst = np.array([60.0, 1.0, 1.3, -60.0, 2000.0])
    out[f"burst{st}-win"] = res_key(
        solve_radau(
            burst_fun,
            (0.0, 2.0),
            np.array([1e-6, 0.0, 0.0]),
            tb,
            params=burst,
            stages=st,
            rtol=1e-6,
            atol=1e-6,
            max_step_windows=[(0.9, 1.4, 2e-4), (1.2, 1.5, 1e-3)],
        )
    )
p = CraneParameters().with_excitation(Omega=1.75)
for system in ("HS1", "RS", "HS2"):
    for st in (5, 3):
        sol = simulate(system, p, duration=20.0, options=SolverOptions(stages=st))
        out[f"{system}-s{st}"] = {
            "y": h(sol.t, sol.y),
            "obs": h(sol.observed),
            **{k: sol.stats[k] for k in ("nsteps", "nfev", "njev", "nlu")},
        }
with open(sys.argv[1], "w") as fh:
    json.dump(out, fh, indent=1, sort_keys=True)
print(json.dumps(out, sort_keys=True)[:400])
