"""Compile a run's equations once, in one process, before its roles start.

Every lab role loads its numba kernels from the cache when it starts. On a first run the cache is empty,
and three roles compiling the same kernels at once on two cores is the slowest way to fill it. The
launcher therefore steps the run's own configuration a few steps in process first (`compile_run`: the
same constructors and step functions as the distributed nodes, so every kernel and every specialisation
a step needs is compiled), then starts the roles, which only load.

A stamp in the cache folder remembers that this was done for this code, this numba and this CPU, so a
warm start skips it at the cost of a few file stats (`is_compiled`). A stale stamp (the cache was
emptied by hand) is harmless: the roles then compile for themselves, and report themselves as starting
(alive, no Hello yet) until they are done, so nothing times out.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import time
from pathlib import Path

import llvmlite.binding as llvm
import numba

from hybridlab.config.run import RunConfig
from hybridlab.numba_cache import KERNEL_DIRS, cache_root, source_dir

STEPS = 10  # steps of the in-process warm-up run: enough to reach every stage's steady code path
_STAMPS = "hybridlab-compiled"


def _sources() -> list[Path]:
    """Every module of the folders that hold numba code (in a clone they sit beside `hybridlab/`)."""
    dirs = [source_dir(d) for d in KERNEL_DIRS]
    return sorted(p for d in dirs if d.is_dir() for p in d.glob("*.py"))


def _machine() -> str:
    """numba's version and the CPU it compiles for (its cache is kept per CPU name and features)."""
    return f"{numba.__version__} {llvm.get_host_cpu_name()} {llvm.get_host_cpu_features().flatten()}"


def kernel_key(config: RunConfig) -> str:
    """What decides which kernels a run compiles: the system, the structure, the lab's channels, the
    code (each module's size and modification time, as numba stamps its own cache) and the machine."""
    parts = [
        config.system,
        json.dumps(config.to_dict().get("structure"), sort_keys=True, default=str),
        json.dumps(config.lab.to_dict(), sort_keys=True, default=str),
        _machine(),
    ]
    for p in _sources():
        st = p.stat()
        parts.append(f"{p.name}:{st.st_size}:{st.st_mtime_ns}")
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()[:24]


def stamp_path(config: RunConfig) -> Path:
    return cache_root() / _STAMPS / kernel_key(config)


def is_compiled(config: RunConfig) -> bool:
    """True if `compile_run` has already filled the cache for this run's kernels on this machine."""
    return stamp_path(config).exists()


def prepare(config: RunConfig) -> None:
    """Before a role builds its node: compile every specialisation of the interface polynomials
    (rows of decoded messages are read-only arrays, which an in-process run never passes) unless
    `compile_run` already did for this run kind."""
    if not is_compiled(config):
        from hybridlab.nodes.roles import inputs  # lazy: see compile_run

        inputs.warm_up()


def compile_run(config: RunConfig) -> float:
    """Step `config` STEPS steps in this process (compiling, or loading, every kernel its roles use)
    and stamp the cache; returns the seconds it took. The stamp is skipped if the cache folder is not
    writable (numba then keeps nothing either, and every role compiles for itself)."""
    # lazy: a warm run's launcher needs only the stamp; the roles' kernels load in the roles
    from hybridlab.nodes.roles import inputs
    from hybridlab.nodes.runtime.inprocess import run_inprocess

    started = time.perf_counter()
    inputs.warm_up()
    short = dataclasses.replace(
        config, run_id=f"{config.run_id}-warmup", duration=STEPS * config.dt, dt_out=config.dt, realtime=False
    )
    run_inprocess(short)
    stamp = stamp_path(config)
    try:
        stamp.parent.mkdir(parents=True, exist_ok=True)
        stamp.write_text(f"{config.system}\n")
    except OSError:
        pass
    return time.perf_counter() - started
