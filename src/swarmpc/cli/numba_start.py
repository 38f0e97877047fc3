"""numba's start in a CLI process without its BLAS probe (``scipy.linalg``, 0.15-0.25 s).

When numba loads its CPU target (the first compiled function a process calls, cached or not),
``numba.np.arraymath`` runs ``_check_blas()`` at import: it imports ``scipy.linalg.cython_blas``
to learn whether BLAS is there. Importing ``scipy.linalg`` imports most of scipy's array-API
layer, which clones numpy's namespace and so imports ``numpy.f2py`` and ``numpy.testing``: a
third of numba's whole start-up, for an answer the CLI never uses. The probe's answer decides
one thing only: whether ``np.correlate`` and ``np.convolve``, when compiled in this process, take
their inner products with BLAS's ``dot`` or with a plain loop. swarmpc compiles neither; numba's
``np.dot``, ``@`` and ``np.linalg`` do not read it (each imports and checks scipy itself when a
function using it is compiled, which still works).

:func:`skip_numba_blas_probe` makes that one import fail, inside that one probe, in this
process; every other import of scipy (before, during or after) is left alone. The console entry
point calls it: the CLI owns its process. Library users (``import swarmpc``) keep numba's
default.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from types import FrameType, ModuleType
from typing import Any

__all__ = ["skip_numba_blas_probe"]

_PROBE_MODULE = "numba.np.arraymath"
_PROBE_FUNCTION = "_check_blas"
_PROBE_RESULT = "_HAVE_BLAS"  # the module's flag, set from the probe's answer
_FRAMES = 40  # the probe is a few import frames above the finder; look no further


def _in_probe(frame: FrameType | None) -> bool:
    """Whether ``frame`` or one of its callers (at most :data:`_FRAMES`) is numba's probe."""
    for _ in range(_FRAMES):
        if frame is None:
            return False
        code = frame.f_code
        if code.co_name == _PROBE_FUNCTION and frame.f_globals.get("__name__") == _PROBE_MODULE:
            return True
        frame = frame.f_back
    return False


class _BlasProbeFinder:
    """A meta-path finder that refuses ``scipy.linalg`` to numba's BLAS probe only; it leaves
    ``sys.meta_path`` once the probe has run (or was run before it came)."""

    def find_spec(
        self, name: str, path: Sequence[str] | None = None, target: ModuleType | None = None
    ) -> Any:
        if name != "scipy.linalg" and not name.startswith("scipy.linalg."):
            if hasattr(sys.modules.get(_PROBE_MODULE), _PROBE_RESULT):
                _remove(self)  # the probe has run: nothing left to do
            return None
        if _in_probe(sys._getframe(1)):
            raise ImportError(f"{name}: not imported for numba's BLAS probe (swarmpc CLI)")
        return None


def _remove(finder: object) -> None:
    try:
        sys.meta_path.remove(finder)  # type: ignore[arg-type]
    except ValueError:
        pass


def skip_numba_blas_probe() -> bool:
    """Install the finder (once); False when numba's CPU target is loaded already (the probe has
    run) or scipy is already imported (the probe then costs nothing)."""
    if _PROBE_MODULE in sys.modules or "scipy.linalg" in sys.modules:
        return False
    if any(isinstance(f, _BlasProbeFinder) for f in sys.meta_path):
        return True
    sys.meta_path.insert(0, _BlasProbeFinder())
    return True
