"""The launcher's compile-once step: a stamp per code, machine and run kind, made by compile_run."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from hybridlab.config.lab import ChannelLab, Lab
from hybridlab.config.run import RunConfig
from hybridlab.nodes.runtime import warmup


def test_compile_run_stamps_the_cache_and_the_stamp_follows_the_run_kind(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))  # the stamps only: numba's folder is fixed at import
    hs1 = RunConfig(run_id=f"warm-{os.getpid()}", system="HS1", duration=1.0)
    assert not warmup.is_compiled(hs1)
    assert warmup.compile_run(hs1) > 0
    assert warmup.is_compiled(hs1)
    assert warmup.stamp_path(hs1).parent.parent == tmp_path
    omega = hs1.params.with_excitation(Omega=3.0)
    other_omega = RunConfig(run_id="x", system="HS1", duration=5.0, params=omega)
    assert warmup.is_compiled(other_omega)  # the same kernels
    assert not warmup.is_compiled(RunConfig(run_id="y", system="HS2", duration=1.0))
    servo = RunConfig(run_id="z", system="HS1", lab=Lab(default=ChannelLab(actuator="servo-hydraulic")))
    assert not warmup.is_compiled(servo)
