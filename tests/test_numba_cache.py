"""The compiled-code cache is always somewhere writable: numba's in-tree cache where the source tree
is writable, else the user's cache folder, else a temporary one; the user's NUMBA_CACHE_DIR stands."""

from __future__ import annotations

from pathlib import Path

import pytest

from hybridlab import numba_cache


def _read_only_sources(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Source folders whose __pycache__ no one, root included, can create: a plain file stands there."""
    blocked = tmp_path / "site-packages"
    for d in numba_cache.KERNEL_DIRS:
        (blocked / d).mkdir(parents=True, exist_ok=True)
        (blocked / d / "__pycache__").write_text("not a folder")
    monkeypatch.setattr(numba_cache, "source_dir", lambda name: blocked / name)


def test_a_writable_source_tree_keeps_numbas_own_choice(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(numba_cache, "source_dir", lambda name: tmp_path / name)
    for d in numba_cache.KERNEL_DIRS:
        (tmp_path / d).mkdir(parents=True, exist_ok=True)
    env: dict[str, str] = {"XDG_CACHE_HOME": str(tmp_path / "xdg")}
    assert numba_cache.choose_cache_dir(env) is None
    assert "NUMBA_CACHE_DIR" not in env


def test_a_read_only_install_caches_in_the_users_cache_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    _read_only_sources(tmp_path, monkeypatch)
    env = {"XDG_CACHE_HOME": str(tmp_path / "xdg")}
    chosen = numba_cache.choose_cache_dir(env)
    assert chosen == tmp_path / "xdg" / "hybridlab" / "numba"
    assert env["NUMBA_CACHE_DIR"] == str(chosen) and chosen.is_dir()
    assert numba_cache.cache_root(env) == chosen


def test_with_no_writable_home_either_it_falls_back_to_the_temporary_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    _read_only_sources(tmp_path, monkeypatch)
    (tmp_path / "home").write_text("a file, so nothing can be made under it")
    monkeypatch.setattr(numba_cache.tempfile, "gettempdir", lambda: str(tmp_path / "tmp"))
    env = {"XDG_CACHE_HOME": str(tmp_path / "home" / "cache")}
    chosen = numba_cache.choose_cache_dir(env)
    assert chosen is not None and chosen.parent == tmp_path / "tmp" and chosen.is_dir()


def test_the_users_numba_cache_dir_is_never_overridden(tmp_path: Path) -> None:
    env = {"NUMBA_CACHE_DIR": str(tmp_path / "mine")}
    assert numba_cache.choose_cache_dir(env) is None
    assert env["NUMBA_CACHE_DIR"] == str(tmp_path / "mine")
    assert numba_cache.cache_root(env) == tmp_path / "mine"
