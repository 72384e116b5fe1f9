"""`hybridlab run --rerun`: the run streamed to Rerun as it goes, with what `hybridlab view` shows.

Two feeds from the coordinator (in the launching process, off the critical path):

- the nodes' sampled states (NodeState, every dt_out; `on_samples`): the crane, the interface poses
  and the running error norms against a monolithic RS solve made before the run starts;
- every node's Batch of the messages it sent (`on_batch`, what the recorder gets, one put per 50
  steps, decoded once by the coordinator, which also gathers the criteria's signals from it): the
  actuator's command and achieved motion, the synchronisation subspace, the tracking indicator and the
  measured forces, on every step.

`on_batch` only keeps the Batch (zenoh's thread); decoding its messages and logging happen in `push`,
which the coordinator calls on its own thread between its checks (at most every 0.1 s; what it hands
over is sent every SEND_PERIOD), with the same logging code as `hybridlab view`
(`recorder.rerun_view`) and send_columns. The running norms, which need the
whole run so far, are recomputed at most once a second (NORMS_PERIOD). `close` sends the last of it,
the criteria table J1-J3 and TI, and the payload's path. The cost on the lockstep rate is measured by
`benchmarks/bench_rerun.py --live` (benchmarks/README.md).
"""

from __future__ import annotations

import socket
import time
from pathlib import Path
from urllib.parse import urlsplit

import numpy as np
import rerun as rr

from hybridlab.analysis.criteria import Tracking, joint_tracking
from hybridlab.analysis.monolithic import SolverOptions, simulate
from hybridlab.analysis.trajectory import Trajectory
from hybridlab.config.run import RunConfig
from hybridlab.errors import ConfigError
from hybridlab.interface import keys
from hybridlab.interface import messages as msg
from hybridlab.mechanics.splits import get_split
from hybridlab.nodes.runtime.signals import batch_messages
from hybridlab.recorder.replay import SIGNAL_KINDS
from hybridlab.view.rerun_geometry import camera_for, crane_geometry
from hybridlab.view.rerun_view import (
    APP_ID,
    CHANNELS,
    DEFAULT_SCALE,
    LINEAR,
    Layout,
    _Sender,
    blueprint,
    criteria_table,
    log_actuator,
    log_forces,
    log_interface,
    log_norms,
    log_payload_path,
    log_sync_axes,
    log_world,
    recording_name,
    reference_of,
    running_norms,
    send_properties,
    sync_range,
    viewer_executable,
)

NORMS_PERIOD = 1.0  # s between recomputations of the running norms
#: s between sends: every send has a fixed cost (a Solution of the new samples, ~40 send_columns
#: calls), so the coordinator's pushes (every 0.1 s) are gathered and sent twice a second
SEND_PERIOD = 0.5


class _Signals:
    """The per-step signals of one (kind, joint) received so far: step -> (t, values (3,))."""

    def __init__(self) -> None:
        self.rows: dict[int, tuple[float, np.ndarray]] = {}


class LiveView:
    """A Rerun recording stream fed with the run as it goes.

    target: "spawn" (start a viewer), a running viewer's URL ("rerun+http://HOST:PORT/proxy"), or a path
    ending in .rrd (stream into a file, e.g. for a headless machine). The view never ends a run: a viewer
    that cannot be reached, or goes away, or a file that cannot be written, sets `lost` (why, one line)
    and the samples after it are dropped."""

    def __init__(self, config: RunConfig, target: str, scale: float = DEFAULT_SCALE) -> None:
        self.config, self.scale, self.target = config, scale, target
        self.lost: str | None = None
        self.joints = tuple(c.joint for c in get_split(config.system).cuts)
        crane = config.system != LINEAR
        # one RS solve before the run: the norms' reference, the camera and the sync plots' squares
        self.reference = reference_of(config, config.duration)
        shape = self.reference
        if crane and shape is None:  # RS itself
            shape = simulate(
                "RS", config.params, duration=config.duration, options=SolverOptions(dt_out=config.dt_out)
            )
        sync = {}
        if self.reference is not None:
            for j in self.joints:
                pose = self.reference.interface(j, "C")
                for i, q in enumerate(CHANNELS):
                    sync[j, q] = sync_range(pose[:, i], pose[:, i])
        self.sync = sync
        layout = blueprint(
            Layout(
                joints=self.joints,
                scale=scale,
                camera=camera_for(crane_geometry(shape, scale)) if shape is not None else None,
                norms=self.reference is not None and bool(self.joints),
                criteria=bool(self.joints),
                sync=sync,
                criteria_name="tracking criteria J1-J3, TI (at the end of the run)",
            )
        )
        self.stream = rr.RecordingStream(APP_ID, recording_id=config.run_id, send_properties=False)
        try:
            if target == "spawn":
                rr.spawn(executable_path=viewer_executable(), default_blueprint=layout, recording=self.stream)
            elif target.endswith(".rrd"):
                Path(target).parent.mkdir(parents=True, exist_ok=True)
                self.stream.save(target, default_blueprint=layout)
            elif not _accepts(target):
                self.lost = f"no viewer accepts connections at {target}"
            else:
                self.stream.connect_grpc(target, default_blueprint=layout)
            send_properties(self.stream, config, ("live: streamed as the run went",))
        except (RuntimeError, OSError) as e:
            self._lose(e)
        self.send = _Sender(self.stream)
        ex = config.params.excitation
        about = [
            f"# {recording_name(config)} (live)",
            "",
            f"- Omega = {ex.Omega} rad/s, A = {ex.A} m; dt = {config.dt:g} s, {config.steps} steps to "
            f"t = {config.duration:g} s; state samples every {config.dt_out:g} s",
            f"- cut joints: {', '.join(self.joints) or 'none'}",
            "- streamed as the run goes: the crane and the interface every state sample, the actuator, sync "
            "subspace, TI and forces every step, the norms against RS once a second; the criteria table and "
            "the payload's path at the end. `hybridlab view` of the recording shows the same.",
        ]
        self.send.static("about", rr.TextDocument("\n".join(about) + "\n", media_type=rr.MediaType.MARKDOWN))
        self.sent = 0  # state samples sent
        self.busy = 0.0  # s spent decoding and logging (push and close), this process's share of the cost
        self._batches: list[msg.Batch] = []
        self._kinds: dict[str, str | None] = {}  # key -> signal kind, None for any other message
        self._signals: dict[tuple[str, str], _Signals] = {}
        self._next: dict[tuple[str, str], int] = {}  # (kind, joint) -> first step not yet logged
        self._last: dict[str, tuple[int, float, np.ndarray, np.ndarray, np.ndarray]] = {}  # joint -> row, TI
        self._origin: dict[str, np.ndarray] = {}
        self._samples: list[int] = []
        self._states: dict[str, list[np.ndarray]] = {}
        self._norms_sent = 0
        self._norms_at = 0.0
        self._payload: list[np.ndarray] = []
        self._pending_steps: list[int] = []  # state samples pushed but not yet sent
        self._pending_states: dict[str, list[np.ndarray]] = {}
        self._sent_at = 0.0
        self._collected: dict[
            str, tuple[list[np.ndarray], list[np.ndarray]]
        ] = {}  # joint -> command, achieved

    # ---- feeds ----

    def on_batch(self, batch: msg.Batch) -> None:
        """A node's Batch as it arrived (the coordinator decodes it, in zenoh's thread): kept for `push`."""
        self._batches.append(batch)

    def feed(self, steps: list[int], states: dict[str, list[np.ndarray]]) -> None:
        """`push`, unless the view is lost; a failure to send loses it instead of ending the run."""
        if self.lost is not None:
            return
        try:
            self.push(steps, states)
        except (RuntimeError, OSError) as e:
            self._lose(e)

    def push(self, steps: list[int], states: dict[str, list[np.ndarray]]) -> None:
        """Log the samples at `steps` (states[role][i] is role's state at steps[i]) and the signals
        of the batches received since the last push."""
        started = time.perf_counter()
        self._pending_steps += steps
        for r, v in states.items():
            self._pending_states.setdefault(r, []).extend(v)
        if started - self._sent_at >= SEND_PERIOD:
            self._send()
        self.busy += time.perf_counter() - started

    def _send(self) -> None:
        """Send what has gathered since the last send."""
        self._sent_at = time.perf_counter()
        steps, states = self._pending_steps, self._pending_states
        self._pending_steps, self._pending_states = [], {}
        if steps:
            self._push_states(steps, states)
        self._push_signals()
        if self.reference is not None and time.monotonic() - self._norms_at > NORMS_PERIOD:
            self._push_norms()

    def _push_states(self, steps: list[int], states: dict[str, list[np.ndarray]]) -> None:
        t = np.asarray(steps, dtype=float) * self.config.dt
        traj = Trajectory(self.config, t, {r: np.asarray(v) for r, v in states.items()})
        sol = traj.solution()
        k = np.asarray(steps, dtype=np.int64)
        if self.config.system != LINEAR:
            g = crane_geometry(sol, self.scale)
            log_world(self.send, g, k)
            self._payload.append(g.payload)
        log_interface(self.send, sol, k, self.joints)
        self._samples += steps
        for r, v in states.items():
            self._states.setdefault(r, []).extend(v)
        self.sent += len(steps)

    def _push_norms(self) -> None:
        self._norms_at = time.monotonic()
        n = len(self._samples)
        if n < 2 or n == self._norms_sent:
            return
        t = np.asarray(self._samples, dtype=float) * self.config.dt
        traj = Trajectory(self.config, t, {r: np.asarray(v) for r, v in self._states.items()})
        norms = running_norms(self.reference, traj.solution())
        if norms is not None:
            log_norms(self.send, norms, np.asarray(self._samples, dtype=np.int64), start=self._norms_sent)
            self._norms_sent = n

    def _kind_of(self, key: str) -> str | None:
        """The signal kind of `key` (None: not a signal), parsed once per key."""
        if key not in self._kinds:
            try:
                parsed = keys.parse(key)
                ok = parsed.category == "sig" and parsed.kind in SIGNAL_KINDS
                self._kinds[key] = parsed.kind if ok else None
            except ConfigError:
                self._kinds[key] = None
        return self._kinds[key]

    def _decode(self) -> None:
        batches, self._batches = self._batches, []
        run = self.config.run_id
        for batch in batches:
            for _key, kind, m, _sent in batch_messages(batch, self._kind_of):
                if m.run_id != run:
                    continue
                values = np.asarray(m.values)
                for i, joint in enumerate(m.joints):
                    self._signals.setdefault((kind, joint), _Signals()).rows.setdefault(
                        m.step, (m.t, values[i])
                    )

    def _take(self, kind: str, joint: str, upto: int | None = None) -> list[int]:
        """The steps of (kind, joint) from its first unlogged one on, while they are contiguous."""
        rows = self._signals.get((kind, joint))
        if rows is None:
            return []
        k = self._next.get((kind, joint), 0)
        out = []
        while k in rows.rows and (upto is None or k <= upto):
            out.append(k)
            k += 1
        return out

    def _push_signals(self) -> None:
        self._decode()
        for joint in self.joints:
            cmd = self._signals.get(("command", joint))
            ach = self._signals.get(("achieved", joint))
            if cmd is not None and ach is not None:
                both = [k for k in self._take("command", joint) if k in ach.rows]
                both = [k for i, k in enumerate(both) if k == both[0] + i]  # contiguous
                if both:
                    self._log_actuator(joint, both, cmd, ach)
            f = self._take("measured_force", joint)
            if f:
                rows = self._signals[("measured_force", joint)].rows
                log_forces(
                    self.send,
                    joint,
                    np.asarray(f, dtype=np.int64),
                    np.array([rows[k][0] for k in f]),
                    np.array([rows[k][1] for k in f]),
                )
                self._next["measured_force", joint] = f[-1] + 1
                for k in f:
                    del rows[k]

    def _log_actuator(self, joint: str, steps: list[int], cmd: _Signals, ach: _Signals) -> None:
        t = [cmd.rows[k][0] for k in steps]
        c = [cmd.rows[k][1][:3] for k in steps]
        m = [ach.rows[k][1][:3] for k in steps]
        if joint not in self._origin:
            self._origin[joint] = np.asarray(c[0], dtype=float)
            if not self.sync:  # no reference (the linear structure): the plot's square from the start
                for i, q in enumerate(CHANNELS):
                    lo, hi = sync_range(np.array([x[i] for x in c]), np.array([x[i] for x in m]))
                    log_sync_axes(self.send, joint, q, 2 * lo, 2 * hi)
            else:
                for q in CHANNELS:
                    log_sync_axes(self.send, joint, q, *self.sync[joint, q])
        last = self._last.get(joint)
        ti_before = None
        if last is not None:  # the previous piece's last row starts this one (its TI continues)
            step0, t0, c0, m0, ti_before = last
            steps, t, c, m = [step0, *steps], [t0, *t], [c0, *c], [m0, *m]
        k = np.asarray(steps, dtype=np.int64)
        ca, ma = np.asarray(c, dtype=float), np.asarray(m, dtype=float)
        ti = log_actuator(self.send, joint, k, np.asarray(t), ca, ma, self._origin[joint], ti_before)
        self._last[joint] = (int(k[-1]), float(t[-1]), ca[-1], ma[-1], ti)
        self._collected.setdefault(joint, ([], []))
        start = 1 if last is not None else 0
        self._collected[joint][0].extend(ca[start:])
        self._collected[joint][1].extend(ma[start:])
        self._next["command", joint] = int(k[-1]) + 1
        for s in k[start:]:
            del cmd.rows[int(s)]
            del ach.rows[int(s)]

    def close(self) -> None:
        """Send what is left (signals, norms, the payload's path, the criteria table) and end the stream."""
        started = time.perf_counter()
        try:
            if self.lost is None:
                self._send()
                if self.reference is not None:
                    self._push_norms()
                if self._payload:
                    log_payload_path(self.send, np.concatenate(self._payload))
                self._send_criteria()
                self.stream.flush(timeout_sec=FLUSH_TIMEOUT)
        except (RuntimeError, OSError) as e:
            self._lose(e)
        finally:
            self.stream.disconnect()
            self.busy += time.perf_counter() - started

    def _lose(self, e: Exception) -> None:
        """The view is lost (the viewer went away, the file cannot be written): say why, send no more."""
        if self.lost is None:
            self.lost = f"{self.target}: {' '.join(str(e).split())}"

    def _send_criteria(self) -> None:
        tracking: dict[tuple[str, str], Tracking] = {}
        for joint in self.joints:
            got = self._collected.get(joint)
            if got and len(got[0]) >= 2:
                crit = joint_tracking(np.asarray(got[0]), np.asarray(got[1]), self.config.dt)
                tracking |= {(joint, q): crit[q] for q in CHANNELS}
        if tracking:
            text = criteria_table(tracking, "Over the steps streamed live.")
            self.send.static("criteria", rr.TextDocument(text, media_type=rr.MediaType.MARKDOWN))


#: how long closing the live view waits for its last samples to reach the viewer or file [s]
FLUSH_TIMEOUT = 5.0


def _accepts(url: str, timeout: float = 1.0) -> bool:
    """Whether something accepts TCP connections at the host and port of a viewer's `url`."""
    parsed = urlsplit(url)
    try:
        with socket.create_connection((parsed.hostname or "", parsed.port or 9876), timeout=timeout):
            return True
    except (OSError, ValueError):
        return False
