"""A recorded run in Rerun: `hybridlab view FILE.mcap [--save OUT.rrd] [--scale S]`.

    load_view(path, scale) -> ViewData            everything the viewer shows, from the recording alone
    log_view(data, recording) -> dict[str, int]   send it (rows per entity), in bulk with send_columns
    save_rrd(path, out, scale) -> ViewStats       headless: write OUT.rrd
    spawn_viewer(path, scale) -> ViewStats        open the Rerun viewer and stream the run into it

Every recording hybridlab makes is shown: a complete run, one aborted by an interlock or a dead node, a
file salvaged from a killed recorder (read as is, or after `hybridlab recover`). The view shows what is
there, up to the last complete state sample, and says in its "run" panel and the recording's properties
what is missing (`ViewData.status`). The linear structure (paper-notes N15) has no crane to draw and no
RS to compare with: its view is the interface, the actuator and the forces.

Timelines: "sim_time" (a duration, t_k = k dt) and "step" (the lockstep step k) on every entity. The
crane, the interface poses and the error norms are on the state-sample grid (every dt_out); the
actuator's command and achieved motion, the synchronisation subspace, the tracking indicator and the
measured forces on every step.

Entity layout (JOINT is a cut joint, "base" or "boom"; Q is a channel, "x", "y" or "delta"):

    about                          TextDocument: the run, what is missing, the drawing's conventions
    world                          ViewCoordinates (Z up)
    world/ground                   LineStrips3D: the ground plate, moving with (u_g1, u_g2)
    world/support/frame1..frame4   LineStrips3D: the support frames, displacements u x scale
    world/cabin                    Boxes3D at the cabin's pose (rotated by alpha + delta)
    world/mast                     LineStrips3D: cabin base -> centre of mass -> boom pivot
    world/boom                     LineStrips3D: pivot -> boom centre of mass -> tip
    world/cable                    LineStrips3D: tip -> payload
    world/payload                  Points3D
    world/payload_path             LineStrips3D (static): the payload's whole path
    interface/JOINT/Q              Scalars [C, P]: the pose at the joint on each side (Solution.interface)
    actuator/JOINT/Q               Scalars [command, achieved] (Command and Achieved messages)
    sync/JOINT/Q/points            Points2D, one per step: (command, achieved) minus the step-0 command
    sync/JOINT/Q/ideal             LineStrips2D (static): perfect tracking, achieved = command
    sync/JOINT/Q/axes              LineStrips2D + Points2D labels (static): the plot's axes and ticks
    tracking/JOINT/Q               Scalars: the tracking indicator TI (analysis.criteria.tracking_indicator)
    criteria                       TextDocument (static): J1-J3 and the final TI of every channel
    forces/JOINT/F                 Scalars [F_x, F_y] (MeasuredForce messages)
    forces/JOINT/M_z               Scalars
    norms/WS/E_s, norms/WS/E_E     Scalars: running whole-system norms, Eq. (163), against RS
    norms/HI/JOINT/Q               Scalars: running hybrid-interface norms, Eq. (164)
    norms/HS/JOINT/Q               Scalars: running hybrid-system norms, Eq. (165)

The synchronisation subspace is a 2D spatial view, whose y axis points down: its points are drawn at
(command, -achieved), so that achieved motion rises on the screen, and the axes are drawn with it and
labelled in the true (achieved-up) values; both axes have the same scale.

The recording carries a name ("SYSTEM run RUN_ID") and the properties "run" (run id, system, Omega,
A, dt, dt_out, steps, config hash, status) and "versions" (the recorded software versions and this
Rerun SDK's), shown in the viewer's recording panel.

The norms compare the recorded run with a monolithic RS solve on the same output grid
(hybridlab.analysis.monolithic.simulate, a fraction of a second for t = 20). The 3D geometry and the
camera are in `hybridlab.view.rerun_geometry`. Errors are ConfigError (a file that is not a
readable recording of a run) or RunError (writing the .rrd failed, or no viewer to spawn).
"""

from __future__ import annotations

import dataclasses
import os
import re
import shutil
import sys
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from hybridlab.analysis.criteria import Tracking, joint_tracking, tracking_indicator
from hybridlab.analysis.monolithic import Solution, SolverOptions, simulate
from hybridlab.analysis.norms import ErrorNorms, error_norms
from hybridlab.config.run import RunConfig
from hybridlab.errors import ConfigError, RunError
from hybridlab.recorder.reader import Recording, read_run
from hybridlab.recorder.replay import SignalSeries, signal_series, step_signals, trajectory_from_recording
from hybridlab.view.rerun_geometry import Camera, CraneGeometry, camera_for, crane_geometry

APP_ID = "hybridlab"
SIM_TIME = "sim_time"
STEP = "step"
CHANNELS: tuple[str, ...] = ("x", "y", "delta")
UNITS = {"x": "m", "y": "m", "delta": "rad"}
DEFAULT_SCALE = 20.0
LINEAR = "linear"  # the system name of the linear structure (no crane, no RS)

# colours (RGB)
C_SIDE, P_SIDE = (31, 119, 180), (255, 127, 14)
COMMAND, ACHIEVED = (150, 150, 150), (214, 39, 40)
AXES = (200, 200, 200)
FRAME_COLOURS = [(70, 130, 180), (95, 158, 160), (100, 149, 237), (72, 209, 204)]


@dataclass
class ViewData:
    """Everything `hybridlab view` shows, computed from one recording."""

    path: Path
    config: RunConfig
    solution: Solution  # the run on its state-sample grid (up to the last complete sample)
    sample_steps: np.ndarray  # (n,) the step of each state sample
    geometry: CraneGeometry | None  # None: the linear structure, no crane to draw
    scale: float
    joints: tuple[str, ...]  # the cut joints, in cut order
    signals: dict[tuple[str, str], SignalSeries] = field(default_factory=dict)  # (kind, joint)
    norms: ErrorNorms | None = None
    tracking: dict[tuple[str, str], Tracking] = field(default_factory=dict)  # (joint, Q): J1-J3, TI
    truncated: bool = False  # shown up to its last complete state sample, before the run's end
    recovered: bool = False  # salvaged from a file without summary
    status: list[str] = field(default_factory=list)  # what is missing, one sentence each
    versions: dict[str, str] = field(default_factory=dict)  # the software that recorded the run


@dataclass(frozen=True)
class ViewStats:
    """What was sent: rows per entity path, and how long loading and logging took."""

    out: Path | None
    rows: dict[str, int]
    load_seconds: float
    log_seconds: float
    status: tuple[str, ...] = ()

    def line(self) -> str:
        where = f"wrote {self.out}" if self.out is not None else "streamed to the viewer"
        text = (
            f"{where}: {len(self.rows)} entities, {sum(self.rows.values())} rows "
            f"(read and computed in {self.load_seconds:.2f} s, logged in {self.log_seconds:.2f} s)"
        )
        return text + "".join(f"\n  {s}" for s in self.status)


# ---- from the recording ----


def reference_of(config: RunConfig, duration: float) -> Solution | None:
    """The monolithic RS solve the norms compare with, on the run's output grid up to `duration`
    (None for RS itself and for the linear structure, which has no RS)."""
    if config.system in ("RS", LINEAR):
        return None
    return simulate("RS", config.params, duration=duration, options=SolverOptions(dt_out=config.dt_out))


def prefix(sol: Solution, n: int) -> Solution:
    """The first n samples of a solution."""
    return dataclasses.replace(sol, t=sol.t[:n], y=sol.y[:n], observed=sol.observed[:n])


def running_norms(reference: Solution | None, sol: Solution) -> ErrorNorms | None:
    """Running error norms of the run against the RS reference on its output grid (None without a
    reference or before two samples). The reference may run past the run: its prefix is used."""
    if reference is None or not sol.system.split.cuts or len(sol.t) < 2:
        return None
    if len(reference.t) < len(sol.t) or not np.allclose(reference.t[: len(sol.t)], sol.t):
        raise RunError(
            f"the RS reference has {len(reference.t)} samples, the run {len(sol.t)}: cannot compare"
        )
    return error_norms(prefix(reference, len(sol.t)), sol)


def _status(
    rec: Recording, config: RunConfig, n: int, series: dict[tuple[str, str], SignalSeries]
) -> list[str]:
    """What the recording lacks, one sentence each (empty for a complete run)."""
    out = []
    abort = rec.metadata.get("abort")
    if abort:
        out.append(
            f"aborted at step {abort.get('step', '?')}: {abort.get('node', '?')}: {abort.get('reason', '?')}"
        )
    if rec.recovered:
        out.append(
            "salvaged: the file has no summary (its recorder was killed); "
            f"{rec.dropped_bytes} bytes of a torn last chunk left out"
        )
    elif "end" not in rec.metadata:
        out.append("its recorder never finished the file (killed); `hybridlab recover` rewrote what it had")
    last = (n - 1) * config.state_every
    if last < config.steps:
        out.append(
            f"state samples to step {last} of {config.steps} "
            f"(t = {config.t(last):g} of {config.duration:g} s): the crane, interface and norms end there"
        )
    ends = {s.steps[-1] for s in series.values() if len(s.steps)}
    if ends and min(ends) < config.steps:
        out.append(f"per-step signals to step {max(ends)} of {config.steps}")
    return out


def load_view(path: Path | Recording, scale: float = DEFAULT_SCALE) -> ViewData:
    """Read a recording (or use one already read) and compute everything the viewer shows.

    ConfigError naming the file for a file that is not MCAP, holds no run configuration or not even
    the step-0 state of every role, or a bad scale. A partial recording is shown up to its last complete
    state sample, and `status` says what is missing.
    """
    if not (isinstance(scale, int | float) and np.isfinite(scale) and scale > 0):
        raise ConfigError(f"scale = {scale!r} must be a positive finite number")
    rec = path if isinstance(path, Recording) else read_run(Path(path))
    config = rec.config()
    traj = trajectory_from_recording(rec)  # a partial recording: up to the last step every role has
    sol = traj.solution()
    n = len(sol.t)
    finite = np.all(np.isfinite(sol.y), axis=1)
    if not finite.all():  # a run that diverged: show it up to its last finite sample
        n = int(np.argmin(finite))
        if n < 1:
            raise ConfigError(
                f"{rec.path}: the recorded states are not finite from the start (the run diverged)"
            )
        sol = prefix(sol, n)
    joints = tuple(c.joint for c in sol.system.split.cuts)
    series = signal_series(rec)
    pairs = step_signals(rec, series)
    tracking = {
        (joint, q): value
        for joint in joints
        if joint in pairs
        for q, value in joint_tracking(*pairs[joint], config.dt).items()
    }
    status = _status(rec, config, n, series)
    if n < len(traj.t):
        status.append(f"the states are not finite after t = {sol.t[-1]:g} s (the run diverged)")
    run = rec.metadata.get("run", {})
    versions = {k: run[k] for k in ("hybridlab", "zenoh", "numpy", "python", "mcap", "protobuf") if k in run}
    crane = config.system != LINEAR
    return ViewData(
        path=Path(rec.path),
        config=config,
        solution=sol,
        sample_steps=np.arange(n, dtype=np.int64) * config.state_every,
        geometry=crane_geometry(sol, scale) if crane else None,
        scale=float(scale),
        joints=joints,
        signals=series,
        norms=running_norms(reference_of(config, float(sol.t[-1])), sol) if n >= 2 else None,
        tracking=tracking,
        truncated=n * config.state_every <= config.steps,
        recovered=rec.recovered,
        status=status,
        versions=versions,
    )


# ---- to Rerun ----


def norm_entity(name: str) -> str:
    """The entity path of a norm of `hybridlab.analysis.norms.error_norms` ('E^HI_x[base]' ->
    'norms/HI/base/x'). ConfigError for a name it does not know."""
    if name in ("E_s^WS", "E_E^WS"):
        return f"norms/WS/{name[:3]}"
    match = re.fullmatch(r"E\^(HI|HS)_(\w+)\[(\w+)\]", name)
    if match is None:
        raise ConfigError(f"unknown error norm {name!r}")
    kind, q, joint = match.groups()
    return f"norms/{kind}/{joint}/{q}"


def recording_name(config: RunConfig) -> str:
    """The name the viewer lists the recording under."""
    return f"{config.system} run {config.run_id}"


def run_properties(config: RunConfig, status: Sequence[str] = ()) -> dict[str, str]:
    """The recording's property "run": what identifies the run (all strings, as the viewer shows them)."""
    ex = config.params.excitation
    return {
        "run_id": config.run_id,
        "system": config.system,
        "Omega [rad/s]": f"{ex.Omega:g}",
        "A [m]": f"{ex.A:g}",
        "dt [s]": f"{config.dt:g}",
        "dt_out [s]": f"{config.dt_out:g}",
        "steps": str(config.steps),
        "duration [s]": f"{config.duration:g}",
        "config_hash": config.hash(),
        "status": "; ".join(status) or "complete",
    }


def send_properties(
    stream: rr.RecordingStream,
    config: RunConfig,
    status: Sequence[str] = (),
    versions: dict[str, str] | None = None,
) -> None:
    """Name the recording and send its properties "run" and "versions" (the recording panel shows them)."""
    stream.send_recording_name(recording_name(config))
    stream.send_property("run", rr.AnyValues(True, **run_properties(config, status)))
    stream.send_property("versions", rr.AnyValues(True, **(versions or {}), rerun_sdk=rr.__version__))


def _about(data: ViewData) -> str:
    cfg, ex = data.config, data.config.params.excitation
    n = len(data.solution.t)
    lines = [
        f"# {recording_name(cfg)}",
        "",
        f"- source: `{data.path.name}`",
        f"- Omega = {ex.Omega} rad/s, A = {ex.A} m; dt = {cfg.dt:g} s, {cfg.steps} steps to t = "
        f"{cfg.duration:g} s; state samples every {cfg.dt_out:g} s ({n} shown)",
        f"- cut joints: {', '.join(data.joints) or 'none'}",
    ]
    if data.status:
        lines += ["", "## What is missing", ""] + [f"- {s}" for s in data.status]
    if data.geometry is not None:
        lines += [
            "",
            "## 3D view",
            f"- support frames: elastic displacements u1..u8 drawn x {data.scale:g}; the ground motion and "
            "the cabin, boom, cable and payload are at their true positions (so the frames' tops sit "
            f"({data.scale:g} - 1) u off the cabin base; `--scale 1` draws everything true).",
            "- the frames' layout (in-plane width, storey heights l_q/2 and l_q) and the cabin box size are "
            "a drawing; pivot, boom tip and payload are the exact kinematics of the model.",
        ]
    else:
        lines += ["", "- the linear structure (paper-notes N15): no crane to draw, no RS to compare with."]
    lines += [
        "",
        "## Actuator",
        "- sync: achieved (up) against command (right), both minus the step-0 command, one point a step; "
        "the grey diagonal is perfect tracking.",
        "- TI: the tracking indicator (A - TA) / 2 of Mercan & Ricles (2007), the area enclosed in the "
        "synchronisation subspace plot: > 0 and growing when the achieved motion lags the command.",
    ]
    if data.norms is not None:
        lines += ["", "## Error norms at the end (against a monolithic RS solve)", ""]
        lines += ["| norm | value |", "| --- | --- |"]
        lines += [f"| {k} | {v:.4g} |" for k, v in data.norms.final().items()]
    return "\n".join(lines) + "\n"


def _fmt(v: float, spec: str) -> str:
    return format(v, spec) if np.isfinite(v) else "n/a"


def criteria_table(tracking: dict[tuple[str, str], Tracking], note: str = "") -> str:
    """The benchmark criteria J1-J3 and the final TI per channel (in the order given: cut order) as a
    markdown table (hybridlab.analysis.criteria; the live run's summary also prints J4, J5 against RS)."""
    lines = [
        "| channel | J1 [ms] | J2 [%] | J3 [%] | TI [m², rad²] |",
        "| --- | --: | --: | --: | --: |",
    ]
    for (joint, q), c in tracking.items():  # the digits of `hybridlab run`'s summary
        lines.append(
            f"| {joint} {q} | {_fmt(c.J1, '.4g')} | {_fmt(c.J2, '.4g')} | {_fmt(c.J3, '.4g')} | "
            f"{_fmt(c.TI, '.3e')} |"
        )
    lines += [
        "",
        "J1: delay of the achieved motion behind the command; J2, J3: RMS and peak of achieved - command "
        "over the command's motion (Silva et al. 2020); TI > 0: the actuator lags. n/a: the channel barely "
        "moves." + (f" {note}" if note else ""),
    ]
    return "\n".join(lines)


class _Sender:
    """send_columns into one recording stream, counting rows per entity; static properties once."""

    def __init__(self, recording: rr.RecordingStream | None) -> None:
        self.recording = recording
        self.rows: dict[str, int] = {}
        self._named: set[str] = set()

    def columns(
        self, entity: str, steps: np.ndarray, t: np.ndarray, columns: Iterable[rr.ComponentColumn]
    ) -> None:
        rr.send_columns(
            entity,
            indexes=[
                rr.TimeColumn(STEP, sequence=np.asarray(steps, dtype=np.int64)),
                rr.TimeColumn(SIM_TIME, duration=np.asarray(t, dtype=float)),
            ],
            columns=columns,
            recording=self.recording,
            strict=True,
        )
        self.rows[entity] = self.rows.get(entity, 0) + len(steps)

    def static(self, entity: str, *archetypes: rr.AsComponents) -> None:
        for a in archetypes:
            rr.log(entity, a, static=True, recording=self.recording, strict=True)

    def once(self, entity: str, *archetypes: rr.AsComponents) -> None:
        """Static properties of an entity, sent the first time only (a live stream sends in pieces)."""
        if entity not in self._named:
            self._named.add(entity)
            self.static(entity, *archetypes)

    def series(
        self,
        entity: str,
        steps: np.ndarray,
        t: np.ndarray,
        values: np.ndarray,
        names: Sequence[str],
        colours: Sequence[tuple[int, int, int]] | None = None,
    ) -> None:
        """Scalars (n, k) with one named line per column; rows with a non-finite value are left out."""
        values = np.asarray(values, dtype=float).reshape(len(steps), -1)
        keep = np.all(np.isfinite(values), axis=1)
        self.once(entity, rr.SeriesLines(names=list(names), colors=colours))
        if keep.any():
            self.columns(entity, steps[keep], t[keep], rr.Scalars.columns(scalars=values[keep]))


def log_world(send: _Sender, g: CraneGeometry, steps: np.ndarray) -> None:
    """The crane at every state sample of `g` (steps: their step k)."""
    n = len(g.t)
    send.once("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP)

    def strips(entity: str, segs: np.ndarray, colour: tuple[int, int, int], radius: float) -> None:
        per_row = segs.shape[1]
        flat = segs.reshape(n * per_row, segs.shape[2], 3)
        send.once(entity, rr.LineStrips3D.from_fields(colors=[colour], radii=[radius]))
        send.columns(entity, steps, g.t, rr.LineStrips3D.columns(strips=flat).partition(np.full(n, per_row)))

    strips("world/ground", g.ground[:, None], (120, 110, 90), 0.01)
    for j in range(4):
        strips(f"world/support/frame{j + 1}", g.frames[:, j], FRAME_COLOURS[j], 0.015)
    strips("world/mast", g.mast[:, None], (230, 140, 40), 0.02)
    strips("world/boom", g.boom[:, None], (240, 200, 30), 0.03)
    strips("world/cable", g.cable[:, None], (230, 230, 230), 0.006)
    send.once(
        "world/cabin",
        rr.Boxes3D.from_fields(half_sizes=[g.cabin_half_size], colors=[(230, 140, 40)], fill_mode="solid"),
    )
    send.columns(
        "world/cabin", steps, g.t, rr.Boxes3D.columns(centers=g.cabin_center, quaternions=g.cabin_quaternion)
    )
    send.once("world/payload", rr.Points3D.from_fields(colors=[(200, 30, 30)], radii=[0.08]))
    send.columns("world/payload", steps, g.t, rr.Points3D.columns(positions=g.payload))


def log_payload_path(send: _Sender, payload: np.ndarray) -> None:
    """The payload's whole path (n, 3), static (the live view sends it at the end)."""
    send.static("world/payload_path", rr.LineStrips3D([payload], colors=[(200, 30, 30, 90)], radii=[0.004]))


def log_interface(send: _Sender, sol: Solution, steps: np.ndarray, joints: Sequence[str]) -> None:
    """The interface pose on both sides of every cut joint, at the samples of `sol`."""
    for joint in joints:
        c, p = sol.interface(joint, "C"), sol.interface(joint, "P")
        for i, q in enumerate(CHANNELS):
            send.series(
                f"interface/{joint}/{q}",
                steps,
                sol.t,
                np.column_stack([c[:, i], p[:, i]]),
                [f"C {q} [{UNITS[q]}]", f"P {q} [{UNITS[q]}]"],
                [C_SIDE, P_SIDE],
            )


def nice_ticks(lo: float, hi: float, count: int = 4) -> np.ndarray:
    """Round tick values (1, 2 or 5 times a power of ten apart) inside [lo, hi]."""
    span = hi - lo
    if not (np.isfinite(span) and span > 0):
        return np.array([lo])
    raw = span / count
    power = 10.0 ** np.floor(np.log10(raw))
    step = power * min((m for m in (1.0, 2.0, 5.0, 10.0) if m * power >= raw), default=10.0)
    first = np.ceil(lo / step) * step
    ticks = np.arange(first, hi + 1e-9 * span, step)
    ticks[np.abs(ticks) < 1e-9 * step] = 0.0
    return ticks


def sync_range(command: np.ndarray, achieved: np.ndarray) -> tuple[float, float]:
    """[lo, hi] of both motions about the first command, 5 % padded: the square of the sync plot."""
    o = float(command[0])
    both = np.concatenate([np.asarray(command, float) - o, np.asarray(achieved, float) - o])
    both = both[np.isfinite(both)]
    lo, hi = (float(both.min()), float(both.max())) if len(both) else (0.0, 0.0)
    if not hi > lo:
        lo, hi = lo - 1e-6, hi + 1e-6
    pad = 0.05 * (hi - lo)
    return lo - pad, hi + pad


def log_sync_axes(send: _Sender, joint: str, q: str, lo: float, hi: float) -> None:
    """The synchronisation subspace plot's frame (static): the ideal diagonal, both axes with ticks
    and their labels, in the drawing's coordinates (command, -achieved)."""
    base = f"sync/{joint}/{q}"
    unit = UNITS[q]
    tick = 0.02 * (hi - lo)
    ticks = nice_ticks(lo, hi)
    axes = [[[lo, -lo], [hi, -lo]], [[lo, -lo], [lo, -hi]]]  # x axis at achieved = lo, y axis at command = lo
    axes += [[[v, -lo], [v, -lo + tick]] for v in ticks]  # ticks below the x axis
    axes += [[[lo, -v], [lo - tick, -v]] for v in ticks]  # ticks left of the y axis
    send.static(f"{base}/axes", rr.LineStrips2D(axes, colors=[AXES], radii=[-0.75]))
    labels = [f"{v:.3g}" for v in ticks]
    send.static(
        f"{base}/axes/x_ticks",
        rr.Points2D(
            [[v, -lo + 3 * tick] for v in ticks], labels=labels, radii=[-0.1], colors=[AXES], show_labels=True
        ),
    )
    send.static(
        f"{base}/axes/y_ticks",
        rr.Points2D(
            [[lo - 5 * tick, -v] for v in ticks], labels=labels, radii=[-0.1], colors=[AXES], show_labels=True
        ),
    )
    send.static(
        f"{base}/axes/titles",
        rr.Points2D(
            [[0.5 * (lo + hi), -lo + 7 * tick], [lo + 2 * tick, -hi - 2 * tick]],
            labels=[f"command {q} [{unit}] →", f"↑ achieved {q} [{unit}]"],
            radii=[-0.1],
            colors=[AXES],
            show_labels=True,
        ),
    )
    send.static(f"{base}/ideal", rr.LineStrips2D([[[lo, -lo], [hi, -hi]]], colors=[COMMAND], radii=[-1.0]))
    send.static(f"{base}/points", rr.Points2D.from_fields(colors=[ACHIEVED], radii=[-1.5]))


def log_actuator(
    send: _Sender,
    joint: str,
    steps: np.ndarray,
    t: np.ndarray,
    command: np.ndarray,
    achieved: np.ndarray,
    origin: np.ndarray,
    ti_before: np.ndarray | None = None,
) -> np.ndarray:
    """Command against achieved, the sync subspace points and the tracking indicator of one joint at
    `steps` (command, achieved: (n, 3)); origin (3,): the step-0 command. A live stream sends a run in
    pieces: `ti_before` (3,) is TI at the step before `steps[0]` (that step's command and achieved are
    then the first rows). Returns TI at the last step (3,)."""
    first = 0 if ti_before is None else 1
    ti_end = np.zeros(3)
    for i, q in enumerate(CHANNELS):
        c, m = command[:, i], achieved[:, i]
        unit = UNITS[q]
        ti = tracking_indicator(c, m, origin=float(origin[i]))
        if ti_before is not None:
            ti = ti + ti_before[i]
        ti_end[i] = ti[-1] if len(ti) else (0.0 if ti_before is None else ti_before[i])
        s, tt = steps[first:], t[first:]
        if len(s) == 0:
            continue
        send.series(
            f"actuator/{joint}/{q}",
            s,
            tt,
            np.column_stack([c[first:], m[first:]]),
            [f"command {q} [{unit}]", f"achieved {q} [{unit}]"],
            [COMMAND, ACHIEVED],
        )
        send.series(f"tracking/{joint}/{q}", s, tt, ti[first:], [f"TI {q} [{unit}²]"], [ACHIEVED])
        xy = np.column_stack([c[first:] - origin[i], -(m[first:] - origin[i])])  # y down on screen
        send.columns(f"sync/{joint}/{q}/points", s, tt, rr.Points2D.columns(positions=xy))
    return ti_end


def log_forces(send: _Sender, joint: str, steps: np.ndarray, t: np.ndarray, values: np.ndarray) -> None:
    """The measured force (n, 3) = (F_x [N], F_y [N], M_z [N m]) at one joint."""
    send.series(f"forces/{joint}/F", steps, t, values[:, :2], ["F_x [N]", "F_y [N]"], [C_SIDE, P_SIDE])
    send.series(f"forces/{joint}/M_z", steps, t, values[:, 2], ["M_z [N m]"], [ACHIEVED])


def log_norms(send: _Sender, norms: ErrorNorms, steps: np.ndarray, start: int = 0) -> None:
    """The running norms from sample `start` on."""
    for name, values in norms.running.items():
        send.series(norm_entity(name), steps[start:], norms.t[start:], values[start:], [name])


def _common(cmd: SignalSeries, ach: SignalSeries) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    steps, ic, ia = np.intersect1d(cmd.steps, ach.steps, return_indices=True)
    return steps, ic, ia


def log_view(data: ViewData, recording: rr.RecordingStream | None) -> dict[str, int]:
    """Send everything of `data` to a Rerun recording stream; the rows sent per entity path.

    Bulk data goes through `rr.send_columns`; only static properties (names, colours, the layout
    document) are logged row by row. RunError if Rerun rejects the data.
    """
    send = _Sender(recording)
    try:
        send.static("about", rr.TextDocument(_about(data), media_type=rr.MediaType.MARKDOWN))
        if data.tracking:
            send.static(
                "criteria", rr.TextDocument(criteria_table(data.tracking), media_type=rr.MediaType.MARKDOWN)
            )
        if data.geometry is not None:
            log_world(send, data.geometry, data.sample_steps)
            log_payload_path(send, data.geometry.payload)
        log_interface(send, data.solution, data.sample_steps, data.joints)
        for joint in data.joints:
            cmd, ach = data.signals.get(("command", joint)), data.signals.get(("achieved", joint))
            if cmd is not None and ach is not None:
                steps, ic, ia = _common(cmd, ach)
                if len(steps):
                    c, m = cmd.values[ic, :3], ach.values[ia, :3]
                    for i, q in enumerate(CHANNELS):
                        log_sync_axes(send, joint, q, *sync_range(c[:, i], m[:, i]))
                    log_actuator(send, joint, steps, cmd.t[ic], c, m, c[0])
            f = data.signals.get(("measured_force", joint))
            if f is not None and len(f.steps):
                log_forces(send, joint, f.steps, f.t, f.values)
        if data.norms is not None:
            log_norms(send, data.norms, data.sample_steps)
    except (ValueError, TypeError, RuntimeError) as e:
        raise RunError(f"Rerun rejected the data: {e}") from None
    return send.rows


@dataclass(frozen=True)
class Layout:
    """What the blueprint needs to know of a run (the recorded view's and the live view's)."""

    joints: tuple[str, ...]
    scale: float
    camera: Camera | None  # None: no crane (the linear structure)
    norms: bool  # error norms against RS are shown
    criteria: bool  # the criteria table J1-J3, TI is shown
    sync: dict[tuple[str, str], tuple[float, float]] = field(default_factory=dict)  # (joint, Q): lo, hi
    criteria_name: str = "tracking criteria J1-J3, TI"


def layout_of(data: ViewData) -> Layout:
    """The blueprint's view of a recorded run."""
    sync = {}
    for joint in data.joints:
        cmd, ach = data.signals.get(("command", joint)), data.signals.get(("achieved", joint))
        if cmd is not None and ach is not None:
            _, ic, ia = _common(cmd, ach)
            if len(ic):
                for i, q in enumerate(CHANNELS):
                    sync[joint, q] = sync_range(cmd.values[ic, i], ach.values[ia, i])
    return Layout(
        joints=data.joints,
        scale=data.scale,
        camera=camera_for(data.geometry) if data.geometry is not None else None,
        norms=data.norms is not None,
        criteria=bool(data.tracking),
        sync=sync,
    )


def _sync_view(
    joint: str, q: str, bounds: tuple[float, float] | None, history: rrb.VisibleTimeRange
) -> rrb.View:
    name = f"{joint} {q} [{UNITS[q]}]"
    if bounds is None:
        return rrb.Spatial2DView(origin=f"/sync/{joint}/{q}", name=name, time_ranges=history)
    lo, hi = bounds
    span = hi - lo
    return rrb.Spatial2DView(
        origin=f"/sync/{joint}/{q}",
        name=name,
        time_ranges=history,
        visual_bounds=rrb.VisualBounds2D(
            x_range=[lo - 0.3 * span, hi + 0.1 * span], y_range=[-hi - 0.15 * span, -lo + 0.3 * span]
        ),
    )


def blueprint(layout: Layout) -> rrb.Blueprint:
    """The layout: the 3D crane with the run's description beside tabs of interface poses, command vs
    achieved with the criteria table, synchronisation subspace with the tracking indicator, forces and
    error norms. Titles are short ("base x [m]"): the tab names what is plotted."""
    joints = layout.joints

    def grid(views: Iterable[rrb.View | rrb.Container], name: str) -> rrb.Grid:
        views = list(views)
        return rrb.Grid(*views, name=name, grid_columns=min(3, max(1, len(views))))

    def per_channel(prefix: str, suffix: str = "", squared: bool = False) -> list[rrb.View]:
        return [
            rrb.TimeSeriesView(
                origin=f"/{prefix}/{j}/{q}", name=f"{j} {q}{suffix} [{UNITS[q]}{'²' if squared else ''}]"
            )
            for j in joints
            for q in CHANNELS
        ]

    history = rrb.VisibleTimeRange(
        SIM_TIME, start=rrb.TimeRangeBoundary.infinite(), end=rrb.TimeRangeBoundary.cursor_relative()
    )
    tabs: list[rrb.View | rrb.Container] = []
    if joints:
        tabs.append(grid(per_channel("interface"), "interface C vs P"))
        actuator = grid(per_channel("actuator"), "command vs achieved")
        if layout.criteria:
            tabs.append(
                rrb.Vertical(
                    actuator,
                    rrb.TextDocumentView(origin="/criteria", name=layout.criteria_name),
                    row_shares=[3, 1] if len(joints) == 1 else [2, 1],  # 3 or 6 table rows
                    name="command vs achieved",
                )
            )
        else:
            tabs.append(actuator)
        sync = [_sync_view(j, q, layout.sync.get((j, q)), history) for j in joints for q in CHANNELS]
        tabs.append(
            rrb.Vertical(
                grid(sync, "achieved (up) vs command (right)"),
                grid(per_channel("tracking", " TI", squared=True), "tracking indicator"),
                row_shares=[3, 2],
                name="sync subspace, TI",
            )
        )
        forces = []
        for j in joints:
            forces.append(rrb.TimeSeriesView(origin=f"/forces/{j}/F", name=f"{j} F_x, F_y [N]"))
            forces.append(rrb.TimeSeriesView(origin=f"/forces/{j}/M_z", name=f"{j} M_z [N m]"))
        tabs.append(rrb.Grid(*forces, name="forces", grid_columns=2))
    if layout.norms:
        tabs.append(
            rrb.Vertical(
                rrb.TimeSeriesView(origin="/norms/WS", name="whole system E_s^WS, E_E^WS [-]"),
                rrb.Horizontal(
                    rrb.TimeSeriesView(origin="/norms/HI", name="interface E^HI [-]"),
                    rrb.TimeSeriesView(origin="/norms/HS", name="hybrid system E^HS [-]"),
                ),
                name="error norms",
            )
        )
    if layout.camera is not None:
        cam = layout.camera
        top: rrb.View = rrb.Spatial3DView(
            origin="/world",
            name=f"crane (support displacements x {layout.scale:g})",
            eye_controls=rrb.EyeControls3D(
                position=cam.position, look_target=cam.target, eye_up=(0.0, 0.0, 1.0)
            ),
        )
        left = rrb.Vertical(top, rrb.TextDocumentView(origin="/about", name="run"), row_shares=[3, 1])
    else:
        left = rrb.Vertical(rrb.TextDocumentView(origin="/about", name="run"))
    main = rrb.Horizontal(left, rrb.Tabs(*tabs), column_shares=[2, 3]) if tabs else left
    return rrb.Blueprint(
        main,
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="expanded"),  # the recording's name and properties, until a click
        rrb.TimePanel(timeline=SIM_TIME, state="collapsed"),  # the time bar and its controls stay
    )


def viewer_executable() -> str:
    """The Rerun viewer to spawn: the `rerun` beside this Python (a venv's bin, which need not be on
    PATH), else the first on PATH. ConfigError saying how to get one (a set-up problem: exit 2)."""
    beside = Path(sys.executable).parent / "rerun"
    if beside.is_file() and os.access(beside, os.X_OK):
        return str(beside)
    found = shutil.which("rerun")
    if found:
        return found
    raise ConfigError(
        f"no Rerun viewer: no `rerun` beside {sys.executable} or on PATH "
        f"(pip install rerun-sdk=={rr.__version__} into this environment, or use --save OUT.rrd)"
    )


def _timed_load(path: Path, scale: float) -> tuple[ViewData, float]:
    started = time.perf_counter()
    data = load_view(path, scale)
    return data, time.perf_counter() - started


def _stream(data: ViewData) -> rr.RecordingStream:
    return rr.RecordingStream(APP_ID, recording_id=data.config.run_id, send_properties=False)


def save_rrd(path: Path, out: Path, scale: float = DEFAULT_SCALE) -> ViewStats:
    """Write the view of recording `path` to `out` (.rrd) without a viewer; the file appears whole
    (written beside it, then renamed). ConfigError for a bad recording or an `out` that is a
    directory, RunError if writing fails."""
    out = Path(out)
    if out.is_dir():
        raise ConfigError(f"--save {out}: is a directory (expected the .rrd file to write)")
    data, load_seconds = _timed_load(Path(path), scale)
    started = time.perf_counter()
    tmp = out.with_name(out.name + ".partial")
    try:  # before any Rerun stream exists: a stream that cannot write warns about dropped data
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp.open("wb").close()
    except OSError as e:
        raise RunError(f"cannot write {out}: {e.strerror or e}") from None
    stream = _stream(data)
    try:
        try:
            stream.save(tmp, default_blueprint=blueprint(layout_of(data)))
        except RuntimeError as e:
            raise RunError(f"cannot write {out}: {e}") from None
        send_properties(stream, data.config, data.status, data.versions)
        rows = log_view(data, stream)
        stream.flush()
        stream.disconnect()
        if not tmp.exists():
            raise RunError(f"cannot write {out}: Rerun wrote nothing")
        try:
            os.replace(tmp, out)
        except OSError as e:
            raise RunError(f"cannot write {out}: {e.strerror or e}") from None
    finally:
        stream.disconnect()
        tmp.unlink(missing_ok=True)
    return ViewStats(out, rows, load_seconds, time.perf_counter() - started, tuple(data.status))


def spawn_viewer(path: Path, scale: float = DEFAULT_SCALE) -> ViewStats:
    """Open the Rerun viewer (`viewer_executable`) and stream the view of recording `path` to it."""
    data, load_seconds = _timed_load(Path(path), scale)
    executable = viewer_executable()
    started = time.perf_counter()
    stream = _stream(data)
    try:
        rr.spawn(executable_path=executable, default_blueprint=blueprint(layout_of(data)), recording=stream)
    except RuntimeError as e:
        raise RunError(f"cannot start the Rerun viewer {executable}: {str(e).splitlines()[0]}") from None
    send_properties(stream, data.config, data.status, data.versions)
    rows = log_view(data, stream)
    stream.flush()
    return ViewStats(None, rows, load_seconds, time.perf_counter() - started, tuple(data.status))


__all__ = [
    "APP_ID",
    "CHANNELS",
    "DEFAULT_SCALE",
    "SIM_TIME",
    "STEP",
    "Layout",
    "SignalSeries",
    "ViewData",
    "ViewStats",
    "blueprint",
    "criteria_table",
    "layout_of",
    "load_view",
    "log_view",
    "norm_entity",
    "recording_name",
    "run_properties",
    "save_rrd",
    "send_properties",
    "signal_series",
    "spawn_viewer",
    "tracking_indicator",
    "viewer_executable",
]
