"""Where numba keeps the compiled equations, chosen before numba is first imported.

numba caches a compiled function next to its source (`__pycache__`, the in-tree locator), else in the
user's cache directory, else nowhere: with no writable place, `@njit(cache=True)` raises at import. A
package installed read-only (a system site-packages, an image run as another user) under a home that
is read-only too then could not even start. `choose_cache_dir` runs when `hybridlab` is imported, before
any module imports numba, and sets NUMBA_CACHE_DIR only when the source tree is not writable: to the
user's cache directory if that is writable, else to a directory in the system's temporary folder. The
child processes of a run inherit the variable, so every role reads the one cache the launcher filled.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import MutableMapping
from pathlib import Path

CACHE_ENV = "NUMBA_CACHE_DIR"
#: the folders whose modules hold numba kernels, the generated equations (the bulk of it) first; numba
#: writes each one's compiled code into the folder's `__pycache__`
KERNEL_DIRS = ("mechanics/generated", "mechanics", "solver", "analysis", "nodes/roles", "studies")


def package_root() -> Path:
    """The folder holding the `hybridlab` package's modules (the clone, or site-packages/hybridlab)."""
    return Path(__file__).resolve().parent


def source_dir(name: str) -> Path:
    """A subpackage's folder: beside `hybridlab/` in a clone (editable install), inside it when installed."""
    root = package_root()
    inside = root / name
    return inside if inside.is_dir() else root.parent / name


def writable(folder: Path) -> bool:
    """True if a file can be created in `folder` (made if absent), as numba checks it."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=folder).close()
    except OSError:
        return False
    return True


def user_cache_dir(env: MutableMapping[str, str]) -> Path:
    """$XDG_CACHE_HOME/hybridlab/numba, or ~/.cache/hybridlab/numba."""
    base = env.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "hybridlab" / "numba"


def choose_cache_dir(env: MutableMapping[str, str] = os.environ) -> Path | None:
    """Set env[NUMBA_CACHE_DIR] if numba's in-tree cache is not writable and the user did not choose;
    returns the folder set (None: numba's own choice stands)."""
    if env.get(CACHE_ENV):
        return None
    sources = [source_dir(d) for d in KERNEL_DIRS if source_dir(d).is_dir()]
    if sources and all(writable(d / "__pycache__") for d in sources):
        return None
    for folder in (user_cache_dir(env), Path(tempfile.gettempdir()) / f"hybridlab-numba-{os.getuid()}"):
        if writable(folder):
            env[CACHE_ENV] = str(folder)
            return folder
    return None


def cache_root(env: MutableMapping[str, str] = os.environ) -> Path:
    """The folder that holds (or would hold) this installation's compiled code: NUMBA_CACHE_DIR if set,
    else the generated equations' `__pycache__`."""
    chosen = env.get(CACHE_ENV)
    return Path(chosen) if chosen else source_dir("mechanics/generated") / "__pycache__"
