"""swarmpc: distributed MPC of multi-UAV formations with chaotic grey wolf optimization.

The method follows Wang, Zhang, Cai, Zhao and Wu, "Multi-UAV coordination control by chaotic
grey wolf optimization based distributed MPC with event-triggered strategy", Chinese Journal of
Aeronautics 33(11), 2020.

The entry points of the Python API are importable from the package itself::

    from swarmpc import RunData, Stepper, load_run, load_scenario, run_summary, simulate, write_run

They are imported on first use (module ``__getattr__``), so ``import swarmpc`` stays cheap.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

# The one place of the version: pyproject.toml reads it from here (setuptools' dynamic
# version), so that every run does not import importlib.metadata (45 ms) to look it up.
__version__ = "0.1.0"

if TYPE_CHECKING:
    from swarmpc.api import write_run
    from swarmpc.config.load import load_scenario
    from swarmpc.io.frames import load_run
    from swarmpc.io.read import RunData
    from swarmpc.io.write import run_summary
    from swarmpc.sim.loop import simulate
    from swarmpc.sim.stepper import Stepper

# Exported name -> module that defines it.
_LAZY = {
    "load_scenario": "swarmpc.config.load",
    "simulate": "swarmpc.sim.loop",
    "write_run": "swarmpc.api",
    "run_summary": "swarmpc.io.write",
    "RunData": "swarmpc.io.read",
    "Stepper": "swarmpc.sim.stepper",
    "load_run": "swarmpc.io.frames",
}

__all__ = [
    "RunData", "Stepper", "__version__", "load_run", "load_scenario", "run_summary", "simulate",
    "write_run",
]  # fmt: skip


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(import_module(_LAZY[name]), name)
        globals()[name] = value  # later look-ups skip this function
        return value
    raise AttributeError(f"module 'swarmpc' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
