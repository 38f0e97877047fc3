"""The CLI process's start: a light parser, and numba's start without its BLAS probe.

Each check runs in a fresh interpreter (what is imported is the point); none times anything.
"""

from __future__ import annotations

import gc
import importlib.util
import subprocess
import sys
import textwrap

import pytest

needs_numba = pytest.mark.skipif(
    importlib.util.find_spec("numba") is None, reason="numba not installed"
)


def _run(code: str) -> list[str]:
    done = subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True,
                          text=True, timeout=120, check=True)  # fmt: skip
    return done.stdout.split()


def test_import_of_the_cli_leaves_the_heavy_layers_out() -> None:
    heavy = ("numba", "scipy", "matplotlib", "swarmpc.report.sweep_backends", "swarmpc.sim.loop")
    code = f"""
        import sys, swarmpc.cli
        print(*[m in sys.modules for m in {heavy!r}])
    """
    assert _run(code) == ["False"] * len(heavy)


@needs_numba
def test_numba_starts_without_scipy_linalg_and_keeps_blas_for_what_uses_it() -> None:
    code = """
        import sys
        from swarmpc.cli.numba_start import skip_numba_blas_probe
        print(skip_numba_blas_probe())
        import numba, numpy as np

        @numba.njit(cache=False)
        def total(a):
            return a.sum()

        print(total(np.ones(3)) == 3.0, "scipy.linalg" in sys.modules)
        print(any(type(f).__name__ == "_BlasProbeFinder" for f in sys.meta_path))

        @numba.njit(cache=False)
        def dot(a, b):
            return np.dot(a, b)  # numba imports scipy's BLAS itself for this

        print(dot(np.ones(3), np.arange(3.0)) == 3.0, "scipy.linalg" in sys.modules)
        import scipy.linalg  # and anyone else may import it
        print(skip_numba_blas_probe())  # the target is loaded: nothing to skip any more
    """
    assert _run(code) == ["True", "True", "False", "False", "True", "True", "False"]


def test_the_console_entry_point_skips_the_probe_and_freezes_after_the_start() -> None:
    code = """
        import atexit, sys
        def report():
            from swarmpc.cli import run_commands
            print(any(type(f).__name__ == "_BlasProbeFinder" for f in sys.meta_path))
            print(run_commands.FREEZE_AFTER_START)
        atexit.register(report)
        sys.argv = ["swarmpc", "--version"]
        from swarmpc.cli import entry_point
        entry_point()
    """
    assert _run(code)[-2:] == ["True", "True"]


class _Bar:
    def __init__(self) -> None:
        self.steps = 0

    def update(self, n: int) -> None:
        self.steps += n


@pytest.mark.parametrize("own_process", [False, True])
def test_progress_freezes_the_start_only_in_the_entry_points_process(
    own_process: bool, monkeypatch: pytest.MonkeyPatch
) -> None:
    from swarmpc.cli import run_commands

    monkeypatch.setattr(run_commands, "FREEZE_AFTER_START", own_process)
    before = gc.get_freeze_count()
    bar = _Bar()
    progress = run_commands._progress_freezing(bar)
    try:
        progress(1, 3)
        after_first = gc.get_freeze_count()
        progress(2, 3)
        assert gc.get_freeze_count() == after_first  # once, after the first step
    finally:
        gc.unfreeze()  # this test's process is pytest's
    assert bar.steps == 2
    assert (after_first > before) == own_process
