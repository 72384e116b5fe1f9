"""The frequency sweep of the paper's Section 4 on Dask: RS, HS1, HS2 and HS3 at every Omega of the grid.

For each Omega of u_g2 = A cos(Omega t) (Eq. 162) the reference RS is solved once, together with its
sensitivity to a 1e-9 change of the start (`hybridlab.studies.chaos`), and each hybrid system is solved
and compared with that RS run by the norms of Eqs. (163)-(165). The unforced free vibration of all four
systems (Sec. 4.3, Fig. 16) is four more tasks.

Every finished run is written at once, by the client, as one small JSON file under `<out>/runs/`
(`runs/HS1/Omega=1.75.json`; failures as `...failed.json`). A sweep started again with the same
settings skips the runs already on disk and retries the failed ones. The in-memory reference data is
bounded: at most `window` (4 per worker + 2) values of Omega are in flight at once, and an RS result
(its full time series, ~45 MB at t = 1000) is released as soon as the hybrid runs that need it are done.

`run_sweep` works on any `distributed.Client`; the command line (`hybridlab.cli.sweep_command`) makes a
local cluster or connects to one.
"""

from __future__ import annotations

import json
import math
import os
import time
import uuid
from collections import deque
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from hybridlab.analysis.instability import InstabilityReport, compare_with_reference, monitor
from hybridlab.analysis.modes import free_vibration_spectrum
from hybridlab.analysis.monolithic import (
    Solution,
    SolverOptions,
    simulate,
    stages_problems,
    tolerance_problems,
)
from hybridlab.analysis.norms import error_norms
from hybridlab.errors import ConfigError
from hybridlab.mechanics.parameters import CraneParameters
from hybridlab.mechanics.systems import load_system
from hybridlab.studies.chaos import reference_with_twin

PAPER_GRID = "0.1:10:0.05"  # Sec. 4: Omega from 0.1 to 10 with a step of 0.05
QUICK_GRID = "0.5:9.5:1.5"
QUICK_DURATION = 30.0
ALL_SYSTEMS = ("RS", "HS1", "HS2", "HS3")
MAX_GRID = 100_000


def omega_key(omega: float) -> str:
    """The file-name form of an Omega (10 significant digits: 0.1 -> '0.1', 1.75 -> '1.75')."""
    return format(omega, ".10g")


def parse_omega_spec(text: str, name: str = "the Omega grid") -> tuple[float, ...]:
    """Omega values from comma-separated items, each 'START:STOP:STEP' (STOP included) or one number.

    '0.1:10:0.05' is the paper's grid (199 values); '0.1:10:0.5,1.6:1.9:0.05' adds a dense patch.
    Values come sorted, without repeats. Raises ConfigError naming the value (and `name`, where it came
    from): every Omega must be a finite number >= 0, STEP > 0, STOP >= START.
    """
    where = f"{name} {text!r}"
    items = [p.strip() for p in text.split(",")]
    if not text.strip() or any(not p for p in items):
        raise ConfigError(f"{where}: empty item (expected START:STOP:STEP or numbers, comma-separated)")
    values: set[float] = set()
    for item in items:
        values.update(_range(where, item) if ":" in item else (_omega(where, item),))
    if len(values) > MAX_GRID:
        raise ConfigError(f"{where}: {len(values)} values (at most {MAX_GRID})")
    return tuple(sorted(values))


def _range(where: str, item: str) -> tuple[float, ...]:
    parts = item.split(":")
    if len(parts) != 3:
        raise ConfigError(f"{where}: {item!r} is not START:STOP:STEP (three numbers)")
    start, stop, step = (_number(where, p) for p in parts)
    problems = []
    if start < 0:
        problems.append(f"START = {parts[0].strip()} must be >= 0")
    if step <= 0:
        problems.append(f"STEP = {parts[2].strip()} must be > 0")
    if stop < start:
        problems.append(f"STOP = {parts[1].strip()} must be >= START = {parts[0].strip()}")
    if problems:
        raise ConfigError(f"{where}: " + ", ".join(problems))
    n = math.floor((stop - start) / step + 1e-9) + 1
    if n > MAX_GRID:
        raise ConfigError(f"{where}: {item!r} has {n} values (at most {MAX_GRID})")
    return tuple(round(start + i * step, 10) for i in range(n))


def _omega(where: str, item: str) -> float:
    v = _number(where, item)
    if v < 0:
        raise ConfigError(f"{where}: Omega = {item} must be >= 0")
    return v


def _number(where: str, text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise ConfigError(f"{where}: {text.strip()!r} is not a number") from None
    if not math.isfinite(v):
        raise ConfigError(f"{where}: {text.strip()!r} is not a finite number")
    return v


def parse_systems(text: str, name: str = "systems") -> tuple[str, ...]:
    """'RS,HS1,...' -> names in the order of ALL_SYSTEMS, RS always included (it is the reference).

    ConfigError listing every unknown name (and `name`, where they came from).
    """
    names = [s.strip() for s in text.split(",") if s.strip()]
    bad = [s for s in names if s not in ALL_SYSTEMS]
    if bad or not names:
        got = ", ".join(repr(b) for b in bad) if bad else "nothing"
        raise ConfigError(f"{name}: unknown system {got} (expected some of {', '.join(ALL_SYSTEMS)})")
    return tuple(s for s in ALL_SYSTEMS if s in names or s == "RS")


# How RS's twin is solved for the chaos test: 1, apart from RS (also what a stored run without this
# field holds); 2, paired with RS in one ODE (chaos.reference_with_twin). A resume must not mix the two
# kinds of sensitivity.
SENSITIVITY_METHOD = 2


@dataclass(frozen=True)
class RunSettings:
    """What every run of one sweep shares (stored in <out>/sweep.json; a resume must match it)."""

    amplitude: float = 0.1
    duration: float = 1000.0
    # The norms at rtol 1e-5 hold to 1e-4 of rtol 1e-7 where the runs are not chaotic (the full grid's
    # accuracy check, docs/sweep/report.md), and the full grid takes under 10 minutes on 2 cores.
    rtol: float = 1e-5
    atol: float = 1e-7
    dt_out: float = 0.01
    perturbation: float = 1e-9
    spectrum_duration: float = 1000.0
    stages: int = 5  # of the Radau IIA method (monolithic.SolverOptions)
    # every hybrid's growth windows solved again with a step limit (monolithic.resolve_growth, N19)
    resolve_growth: bool = False

    def __post_init__(self) -> None:
        problems = [
            f"{k} = {v!r} must be a positive finite number"
            for k, v in asdict(self).items()
            if k not in ("stages", "resolve_growth")
            and not (math.isfinite(v) and (v > 0 or (k == "amplitude" and v == 0)))
        ]
        if not isinstance(self.resolve_growth, bool):
            problems.append(f"resolve_growth = {self.resolve_growth!r} must be true or false")

        problems += tolerance_problems(self.rtol, self.atol)
        problems += stages_problems(self.stages)
        if problems:
            raise ConfigError(problems)


@dataclass(frozen=True)
class SweepConfig:
    """One sweep: the systems (RS is always solved, as the reference), the Omega grid, the settings."""

    out: Path
    omegas: tuple[float, ...]
    systems: tuple[str, ...] = ALL_SYSTEMS
    settings: RunSettings = field(default_factory=RunSettings)

    @property
    def hybrids(self) -> tuple[str, ...]:
        return tuple(s for s in self.systems if s != "RS")


# --- per-run storage -----------------------------------------------------------------------------------


class RunStore:
    """The per-run JSON files of one sweep directory."""

    def __init__(self, out: Path) -> None:
        self.out = Path(out)
        self.runs = self.out / "runs"

    def path(self, system: str, omega: float, *, failed: bool = False) -> Path:
        suffix = ".failed.json" if failed else ".json"
        return self.runs / system / f"Omega={omega_key(omega)}{suffix}"

    def spectrum_path(self, system: str) -> Path:
        return self.runs / "spectrum" / f"{system}.json"

    def load(self, system: str, omega: float) -> dict[str, Any] | None:
        return _read_json(self.path(system, omega))

    def load_failure(self, system: str, omega: float) -> dict[str, Any] | None:
        return _read_json(self.path(system, omega, failed=True))

    def done(self, system: str, omega: float) -> bool:
        return self.load(system, omega) is not None

    def save(self, record: dict[str, Any]) -> None:
        system, omega = record["system"], record["Omega"]
        _write_json(self.path(system, omega), record)
        self.path(system, omega, failed=True).unlink(missing_ok=True)

    def save_failure(self, record: dict[str, Any]) -> None:
        _write_json(self.path(record["system"], record["Omega"], failed=True), record)

    def save_spectrum(self, record: dict[str, Any]) -> None:
        _write_json(self.spectrum_path(record["system"]), record)

    def load_spectrum(self, system: str) -> dict[str, Any] | None:
        return _read_json(self.spectrum_path(system))

    def check_manifest(self, settings: RunSettings) -> None:
        """Write <out>/sweep.json, or check that the one there has the same settings (ConfigError)."""
        path = self.out / "sweep.json"
        mine = asdict(settings) | {"sensitivity_method": SENSITIVITY_METHOD}
        old = _read_json(path)
        if old is not None:
            old.setdefault("stages", 3)  # a sweep from before the 5-stage method was solved with 3
            old.setdefault("sensitivity_method", 1)  # and its twin apart from RS
            old.setdefault("resolve_growth", False)  # and its growth windows not solved again
            differ = [
                f"{k} = {old.get(k)!r} there, {v!r} asked"
                for k, v in mine.items()
                if not (isinstance(old.get(k), int | float) and math.isclose(old[k], v, rel_tol=1e-12))
            ]
            if differ:
                raise ConfigError(
                    f"{self.out} holds a sweep with other settings ({'; '.join(differ)}):"
                    " use another --out or the same settings"
                )
            return
        _write_json(path, mine)


def _read_json(path: Path) -> dict[str, Any] | None:
    try:
        with path.open() as f:
            data = json.load(f)
    except (OSError, ValueError):
        return None  # missing, or cut short by an interruption: recomputed
    return data if isinstance(data, dict) else None


def _write_json(path: Path, data: dict[str, Any]) -> None:
    """Atomic: a reader (or a resumed sweep) never sees half a file."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(data, indent=1, allow_nan=True))
    os.replace(tmp, path)


# --- the tasks (run on the workers) --------------------------------------------------------------------


@dataclass(frozen=True)
class ReferenceRun:
    """An RS run as it travels between workers: the record and the arrays to rebuild its Solution."""

    record: dict[str, Any]
    t: np.ndarray
    y: np.ndarray
    observed: np.ndarray


def _params(settings: RunSettings, omega: float) -> Any:

    return CraneParameters().with_excitation(A=settings.amplitude, Omega=omega)


def _options(settings: RunSettings) -> Any:

    return SolverOptions(
        rtol=settings.rtol,
        atol=settings.atol,
        dt_out=settings.dt_out,
        stages=settings.stages,
        resolve_growth=settings.resolve_growth,
    )


def _record(system: str, omega: float, settings: RunSettings) -> dict[str, Any]:
    return {
        "system": system,
        "Omega": omega,
        "A": settings.amplitude,
        "duration": settings.duration,
        "rtol": settings.rtol,
        "atol": settings.atol,
        "dt_out": settings.dt_out,
    }


def reference_task(settings: RunSettings, omega: float, with_chaos: bool) -> ReferenceRun:
    """Solve RS at `omega`; with `with_chaos`, together with its twin for the sensitivity (one paired
    solve, chaos.reference_with_twin)."""

    start = time.perf_counter()
    params, options = _params(settings, omega), _options(settings)
    if with_chaos:
        sol, sens = reference_with_twin(
            params, duration=settings.duration, options=options, perturbation=settings.perturbation
        )
    else:
        sol = simulate("RS", params, duration=settings.duration, options=options)

    rec = _record("RS", omega, settings) | {"status": "ok", "solver": sol.stats}
    rec["growth"] = monitor(sol).as_dict()  # the structure's own growing modes (instability)
    if with_chaos:
        rec["sensitivity"] = sens.as_dict()
    rec["wall_time_s"] = time.perf_counter() - start
    return ReferenceRun(rec, sol.t, sol.y, sol.observed)


def reference_record(ref: ReferenceRun) -> dict[str, Any]:
    """The small part of a ReferenceRun that goes back to the client."""
    return ref.record


def hybrid_task(settings: RunSettings, system: str, omega: float, ref: ReferenceRun) -> dict[str, Any]:
    """Solve `system` at `omega` and its norms of Eqs. (163)-(165) against the RS run `ref`."""

    start = time.perf_counter()
    params = _params(settings, omega)
    hyb = simulate(system, params, duration=settings.duration, options=_options(settings), forces=False)
    rs = Solution(load_system("RS"), params, ref.t, ref.y, ref.observed, False, 0.0, {})
    norms = error_norms(rs, hyb).final()
    stored = ref.record.get("growth")
    rs_growth = InstabilityReport.from_dict(stored) if stored is not None else monitor(rs)
    growth = compare_with_reference(hyb.growth or monitor(hyb), rs_growth)
    return _record(system, omega, settings) | {
        "status": "ok",
        "norms": norms,
        "solver": hyb.stats,
        "growth": growth.as_dict(),
        "wall_time_s": time.perf_counter() - start,
    }


def spectrum_task(settings: RunSettings, system: str) -> dict[str, Any]:
    """The unforced free-vibration spectrum of `system` (Sec. 4.3, Fig. 16; modes.free_vibration_spectrum)."""

    start = time.perf_counter()
    opts = replace(_options(settings), dt_out=0.05)
    omega, S = free_vibration_spectrum(system, duration=settings.spectrum_duration, options=opts)
    keep = omega <= 12.0
    return {
        "system": system,
        "duration": settings.spectrum_duration,
        "omega": omega[keep].tolist(),
        "S": S[keep].tolist(),
        "wall_time_s": time.perf_counter() - start,
    }


def warm_up(systems: tuple[str, ...]) -> float:
    """Load (or compile) the numba code of `systems` and the solver in this process; seconds taken."""

    start = time.perf_counter()
    for s in systems:
        simulate(s, duration=0.01, options=SolverOptions(dt_out=0.01))
    return time.perf_counter() - start


@dataclass(frozen=True)
class Tasks:
    """The functions the sweep submits (replaceable, e.g. by a test that makes one run fail)."""

    reference: Callable[..., ReferenceRun] = reference_task
    hybrid: Callable[..., dict[str, Any]] = hybrid_task
    spectrum: Callable[..., dict[str, Any]] = spectrum_task


# --- the client loop -----------------------------------------------------------------------------------


@dataclass(frozen=True)
class Progress:
    """One progress event: runs done (this session and stored before), total, seconds left (or None)."""

    done: int
    total: int
    failed: int
    elapsed: float
    eta: float | None
    last: str


@dataclass
class SweepOutcome:
    """What one call of run_sweep did."""

    total: int = 0
    stored_before: int = 0
    computed: int = 0
    failures: list[dict[str, Any]] = field(default_factory=list)
    wall_time: float = 0.0
    worker_time: float = 0.0  # sum of the runs' own wall times on the workers


class _Eta:
    """Time left = (estimated worker-seconds left) / (worker-seconds done per second so far).

    A run's cost is modelled as c_kind (1 + Omega): the solver's step count grows about in proportion
    to the number of forcing periods. c_kind is the mean of wall / (1 + Omega) over the finished runs
    of that kind (RS with or without the chaos pair, HS1, HS2, HS3, spectrum).
    """

    def __init__(self) -> None:
        self.start = time.perf_counter()
        self.rate: dict[str, list[float]] = {}
        self.busy = 0.0

    @staticmethod
    def _weight(omega: float) -> float:
        return 1.0 if not omega >= 0 else 1.0 + omega  # spectra (no Omega): 1

    def add(self, kind: str, omega: float, seconds: float) -> None:
        self.rate.setdefault(kind, []).append(seconds / self._weight(omega))
        self.busy += seconds

    def left(self, remaining: list[tuple[str, float]]) -> float | None:
        elapsed = time.perf_counter() - self.start
        done = [r for v in self.rate.values() for r in v]
        if not done or elapsed <= 0 or self.busy <= 0:
            return None
        overall = sum(done) / len(done)
        work = sum(_mean(self.rate.get(k), overall) * self._weight(w) for k, w in remaining)
        return work / (self.busy / elapsed)


def _mean(v: list[float] | None, default: float) -> float:
    return sum(v) / len(v) if v else default


def run_sweep(
    config: SweepConfig,
    client: Any,
    *,
    progress: Callable[[Progress], None] | None = None,
    tasks: Tasks | None = None,
    window: int | None = None,
) -> SweepOutcome:
    """Run every missing run of `config` on the Dask `client`, storing each as it finishes.

    Runs already stored are skipped; failed runs are stored as failures (with their parameters and the
    error) and do not stop the others. Returns the counts and the failures of this call.
    """
    from distributed import as_completed

    tasks = tasks or Tasks()
    store = RunStore(config.out)
    store.check_manifest(config.settings)
    s = config.settings
    outcome = SweepOutcome()
    todo: deque[tuple[float, bool, list[str]]] = deque()
    remaining: dict[tuple[str, float], str] = {}  # (system, Omega) of every run not done -> its kind
    for omega in config.omegas:
        need_rs = not store.done("RS", omega)
        need_hs = [h for h in config.hybrids if not store.done(h, omega)]
        outcome.total += 1 + len(config.hybrids)
        outcome.stored_before += (not need_rs) + len(config.hybrids) - len(need_hs)
        if need_rs or need_hs:
            todo.append((omega, need_rs, need_hs))
            remaining["RS", omega] = "RS+chaos" if need_rs else "RS"
            remaining.update({(h, omega): h for h in need_hs})
    spectra = [sys_ for sys_ in config.systems if store.load_spectrum(sys_) is None]
    outcome.total += len(config.systems)
    outcome.stored_before += len(config.systems) - len(spectra)
    remaining.update({(f"spectrum {x}", -1.0): "spectrum" for x in spectra})

    n_workers = max(1, len(client.scheduler_info().get("workers", {})) or 1)
    # Dask runs a hybrid task where its RS data is, so an Omega's runs gather on one worker; enough
    # Omega in flight keep the other workers fed (RS tasks have no inputs and go anywhere).
    window = window or 4 * n_workers + 2
    tag = uuid.uuid4().hex[:8]
    ac = as_completed()
    meta: dict[str, tuple[str, str, float, Any]] = {}  # key -> (kind, system, omega, ref future)
    open_count: dict[float, int] = {}
    refs: dict[float, Any] = {}
    eta = _Eta()
    done_now = failed_now = 0
    start = time.perf_counter()

    def launch(omega: float, need_rs: bool, need_hs: list[str]) -> None:
        prio = -config.omegas.index(omega)
        key = f"RS-{omega_key(omega)}-{tag}"
        ref = client.submit(tasks.reference, s, omega, need_rs, key=key, priority=prio, pure=False)
        refs[omega] = ref
        futures = []
        if need_rs:
            futures.append(("RS+chaos", "RS", client.submit(reference_record, ref, key=f"rec-{key}")))
        for h in need_hs:
            f = client.submit(
                tasks.hybrid, s, h, omega, ref, key=f"{h}-{omega_key(omega)}-{tag}", priority=prio
            )
            futures.append((h, h, f))
        if not need_rs:  # the reference is only an input here: still count its run time
            futures.append(("RS", "RS-input", client.submit(reference_record, ref, key=f"rec-{key}")))
        open_count[omega] = len(futures)
        for kind, system, f in futures:
            meta[f.key] = (kind, system, omega, ref)
            ac.add(f)

    for sys_ in spectra:
        f = client.submit(tasks.spectrum, s, sys_, key=f"spectrum-{sys_}-{tag}", priority=-len(config.omegas))
        meta[f.key] = ("spectrum", sys_, math.nan, None)
        ac.add(f)
    while todo and len(open_count) < window:
        launch(*todo.popleft())

    for fut in ac:
        kind, system, omega, ref = meta.pop(fut.key)
        base = "RS" if system == "RS-input" else system
        remaining.pop((f"spectrum {system}", -1.0) if kind == "spectrum" else (base, omega))
        shown = "RS (reference of a hybrid run)" if system == "RS-input" else system
        label = f"{shown} Omega={omega_key(omega)}" if kind != "spectrum" else f"spectrum {system}"
        if fut.status == "finished":
            rec = fut.result()
            eta.add(kind, omega, float(rec.get("wall_time_s", 0.0)))
            outcome.worker_time += float(rec.get("wall_time_s", 0.0))
            if kind == "spectrum":
                store.save_spectrum(rec)
            elif system != "RS-input":
                store.save(rec)
        else:
            label += " FAILED"
            failure = _failure(system, omega, s, fut, ref)
            if system != "RS-input":
                failed_now += 1
                outcome.failures.append(failure)
                if kind != "spectrum":
                    store.save_failure(failure)
        if system != "RS-input":
            done_now += 1
        fut.release()
        if kind != "spectrum":
            open_count[omega] -= 1
            if open_count[omega] == 0:
                del open_count[omega]
                refs.pop(omega).release()
                if todo:
                    launch(*todo.popleft())
        if progress is not None:
            progress(
                Progress(
                    outcome.stored_before + done_now,
                    outcome.total,
                    failed_now,
                    time.perf_counter() - start,
                    eta.left([(k, w) for (_, w), k in remaining.items()]),
                    label,
                )
            )
    outcome.computed = done_now - failed_now
    outcome.wall_time = time.perf_counter() - start
    return outcome


def _failure(system: str, omega: float, s: RunSettings, fut: Any, ref: Any) -> dict[str, Any]:
    """A failed run's record: its parameters and the error (the reference's, if that is what failed)."""
    exc = fut.exception()
    error = f"{type(exc).__name__}: {exc}"
    if system != "RS" and ref is not None and ref.status == "error":
        error = f"reference RS failed: {error}"
    if system == "RS-input":
        system = "RS"
    rec = _record(system, omega, s) if not math.isnan(omega) else {"system": system}
    return rec | {"status": "failed", "error": error.splitlines()[0] if error else "unknown error"}


# --- the table of norms --------------------------------------------------------------------------------

# The cut whose (x_s, y_s, delta) the paper's Figs. 10-15 show: the cabin base, and for HS2 the boom
# pivot (paper-notes N8). HS3's second cut is kept in extra columns.
PAPER_JOINT = {"HS1": "base", "HS2": "boom", "HS3": "base"}
NORMS = ("E_s^WS", "E_E^WS", "E^HI_delta", "E^HI_x", "E^HI_y", "E^HS_delta", "E^HS_x", "E^HS_y")
EXTRA = tuple(f"{n}[boom]" for n in NORMS[2:])
# The instability monitor's windows of a hybrid run (growth_*: all; loop_windows: those RS has not) and
# of its RS run (rs_growth_windows); empty for a run stored before the monitor.
GROWTH_COLUMNS = (
    "growth_windows",
    "loop_windows",
    "growth_max_rate",
    "growth_max_integral",
    "rs_growth_windows",
)
CHAOS_COLUMNS = ("rs_regime", "rs_growth", "rs_lyapunov", "rs_floor_E_s", "rs_min_abs_sin_phi")
COLUMNS = (
    "Omega", "system", "status", "interface", *NORMS, *EXTRA, "chaotic", *CHAOS_COLUMNS,
    "min_abs_sin_phi", *GROWTH_COLUMNS, "wall_time_s", "error",
)  # fmt: skip


def collect_rows(config: SweepConfig) -> list[dict[str, Any]]:
    """One row per (Omega, hybrid system) from the stored runs (plus one per RS run if RS alone)."""
    store = RunStore(config.out)
    rows: list[dict[str, Any]] = []
    systems = config.hybrids or ("RS",)
    for omega in config.omegas:
        rs = store.load("RS", omega)
        sens = (rs or {}).get("sensitivity", {})
        chaos = {
            "chaotic": sens.get("regime") == "chaotic" if sens else None,
            "rs_regime": sens.get("regime"),
            "rs_growth": sens.get("growth"),
            "rs_lyapunov": sens.get("lyapunov"),
            "rs_floor_E_s": sens.get("floor_E_s"),
            "rs_min_abs_sin_phi": (rs or {}).get("solver", {}).get("min_abs_sin_phi"),
            "rs_growth_windows": _window_count((rs or {}).get("growth")),
        }
        for system in systems:
            rec = store.load(system, omega) if system != "RS" else rs
            row: dict[str, Any] = {"Omega": omega, "system": system} | chaos
            if rec is None:
                fail = store.load_failure(system, omega)
                row |= {"status": "failed" if fail else "missing", "error": (fail or {}).get("error")}
            else:
                joint = PAPER_JOINT.get(system)
                norms = rec.get("norms", {})
                row |= {
                    "status": "ok",
                    "interface": joint,
                    "min_abs_sin_phi": rec.get("solver", {}).get("min_abs_sin_phi"),
                    "wall_time_s": rec.get("wall_time_s"),
                } | growth_columns(rec.get("growth"))
                for n in NORMS:
                    row[n] = norms.get(n if n.endswith("^WS") else f"{n}[{joint}]")
                for n in EXTRA if system == "HS3" else ():
                    row[n] = norms.get(n)
            rows.append(row)
    return rows


def _window_count(growth: dict[str, Any] | None) -> int | None:
    return None if growth is None else len(growth["windows"])


def growth_columns(growth: dict[str, Any] | None) -> dict[str, Any]:
    """The GROWTH_COLUMNS of a hybrid run's stored growth report (None: stored before the monitor)."""
    if growth is None:
        return {}
    windows = growth["windows"]
    return {
        "growth_windows": len(windows),
        "loop_windows": sum(w.get("origin") == "loop" for w in windows),
        "growth_max_rate": max((w["growth_rate"] for w in windows), default=None),
        "growth_max_integral": max((w["growth_integral"] for w in windows), default=None),
    }


def write_table(rows: list[dict[str, Any]], path: Path) -> Path:
    """`rows` as CSV with the COLUMNS (empty cells for what a row does not have)."""
    import csv

    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    with tmp.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS, extrasaction="ignore")
        w.writeheader()
        for r in rows:
            w.writerow({k: _cell(r.get(k)) for k in COLUMNS})
    os.replace(tmp, path)
    return path


def _cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    return str(v)


def read_table(path: Path) -> list[dict[str, Any]]:
    """norms.csv back as rows with numbers, booleans and None (the inverse of write_table)."""
    import csv

    def parse(k: str, v: str) -> Any:
        if v == "":
            return None
        if k == "chaotic":
            return v == "true"
        if k in ("system", "status", "interface", "rs_regime", "error"):
            return v
        return float(v)

    with Path(path).open(newline="") as f:
        return [{k: parse(k, v) for k, v in r.items()} for r in csv.DictReader(f)]
