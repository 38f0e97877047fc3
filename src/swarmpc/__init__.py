"""swarmpc: distributed MPC of multi-UAV formations with chaotic grey wolf optimization.

The method follows Wang, Zhang, Cai, Zhao and Wu, "Multi-UAV coordination control by chaotic
grey wolf optimization based distributed MPC with event-triggered strategy", Chinese Journal of
Aeronautics 33(11), 2020.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("swarmpc")
except PackageNotFoundError:  # running from a source tree that was not installed
    __version__ = "0.0.0+unknown"

__all__ = ["__version__"]
