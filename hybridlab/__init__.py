"""hybridlab: a distributed hybrid-test emulator of the station boom crane."""

from hybridlab.numba_cache import choose_cache_dir

__version__ = "0.1.0"

# Before any subpackage imports numba: a read-only installation still finds a writable cache.
choose_cache_dir()
