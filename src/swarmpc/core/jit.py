"""numba compilation with an on-disk cache that knows every source file the code comes from.

numba keys a function's cached machine code on the hash of the one file that defines it. Code
that inlines or calls functions of other modules, or freezes their constants, would then run
stale after those modules change (say, after an upgrade that rewrote only them) until the
cache is deleted by hand. :func:`njit` here adds the hash of each module the function depends
on to the cache's stamp, so any change to any of them recompiles it. :func:`numba_available`
is the one test of whether numba is installed, for every layer.
"""

from __future__ import annotations

import hashlib
import importlib.util
import inspect
from collections.abc import Callable, Sequence
from pathlib import Path
from types import ModuleType
from typing import Any

__all__ = ["njit", "numba_available", "source_stamp"]


def numba_available() -> bool:
    """Whether numba can be imported (without importing it)."""
    return importlib.util.find_spec("numba") is not None


def source_stamp(modules: Sequence[ModuleType]) -> bytes:
    """SHA-256 over the source files of ``modules`` (in a fixed order, each named)."""
    digest = hashlib.sha256()
    for path in sorted({inspect.getfile(m) for m in modules}):
        digest.update(Path(path).name.encode())
        digest.update(hashlib.sha256(Path(path).read_bytes()).digest())
    return digest.digest()


def njit(
    function: Callable[..., Any], depends_on: Sequence[ModuleType] = (), **options: Any
) -> Any:
    """``numba.njit(cache=True, nogil=True, error_model="numpy", **options)(function)``,
    whose cache is valid only while ``function``'s own file and each module of
    ``depends_on`` are unchanged.

    error_model "numpy" gives IEEE division (x/0 is inf or nan, no branch out to a Python
    exception), so loops with divisions vectorise.
    """
    import numba

    options = {"cache": True, "nogil": True, "error_model": "numpy", **options}
    dispatcher = numba.njit(**options)(function)
    if depends_on:
        # numba compares the stamp stored in a cache index with this one before loading
        # anything from it; a mismatch counts as no cache, and the next save rewrites it.
        cache_file = getattr(getattr(dispatcher, "_cache", None), "_cache_file", None)
        if cache_file is None or not hasattr(cache_file, "_source_stamp"):
            # A numba that keeps its cache otherwise: compile in each process rather than
            # risk running stale code (tests/test_jit.py fails on such a numba).
            return numba.njit(**{**options, "cache": False})(function)
        cache_file._source_stamp = (cache_file._source_stamp, source_stamp(depends_on))
    return dispatcher
