"""The public Python API's functions that join layers (``swarmpc.write_run``).

:func:`swarmpc.io.write.write_run` writes a run folder and draws figures only through the
``figure_writer`` it is given (the io layer sits below viz); :func:`write_run` here is the same
call with the standard figures of :func:`swarmpc.viz.figures.write_run_figures` by default.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from swarmpc.io import write
from swarmpc.sim.loop import SimulationLog

__all__ = ["write_run"]


def write_run(
    log_: SimulationLog,
    out: Path,
    figures: bool = True,
    force: bool = False,
    figure_writer: Callable[[Path], object] | None = None,
) -> Path:
    """Write the run folder ``out`` atomically (with its figures) and return its path.

    As :func:`swarmpc.io.write.write_run`; without ``figure_writer`` the figures are drawn by
    :func:`swarmpc.viz.figures.write_run_figures` when ``figures`` is true (imported only then,
    so a run without figures never loads matplotlib).
    """
    from swarmpc.errors import check_argument

    check_argument("write_run", "figures", figures, bool, "True or False")
    check_argument("write_run", "force", force, bool, "True or False")
    if figures and figure_writer is None:
        from swarmpc.viz.figures import write_run_figures

        figure_writer = write_run_figures
    return write.write_run(log_, out, force=force, figure_writer=figure_writer if figures else None)
