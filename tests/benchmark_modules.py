"""Import a benchmark script as a module, the way it runs: with ``benchmarks/`` on the path.

Pool workers (spawned with the parent's ``sys.path``) then find the module and its records by
the same names. On exit the path entry goes and the modules are forgotten, so that another test
imports them afresh.
"""

from __future__ import annotations

import contextlib
import importlib
import sys
from collections.abc import Iterator
from pathlib import Path
from types import ModuleType

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"


@contextlib.contextmanager
def benchmark_module(name: str, *companions: str) -> Iterator[ModuleType]:
    """``benchmarks/<name>.py`` imported; ``companions``: modules it imports, forgotten too."""
    sys.path.insert(0, str(BENCH))
    try:
        yield importlib.import_module(name)
    finally:
        sys.path.remove(str(BENCH))
        for module in (name, *companions):
            sys.modules.pop(module, None)
