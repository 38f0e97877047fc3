"""The paper's figures, drawn from a run folder (see :class:`~swarmpc.io.read.RunData`).

Every ``plot_*`` function returns a :class:`matplotlib.figure.Figure` built without ``pyplot``;
the caller owns it (a figure made here holds no global state and is freed with its last
reference). Functions drawing a single panel accept ``ax``, multi-panel ones ``fig``.

Single run (:mod:`swarmpc.viz.run`, :mod:`swarmpc.viz.tracks`, :mod:`swarmpc.viz.triggers`):
:func:`plot_ground_tracks`, :func:`plot_centre_error`, :func:`plot_distances`,
:func:`plot_angles`, :func:`plot_states`, :func:`plot_cost`, :func:`plot_zone_clearance`,
:func:`plot_triggers`, :func:`plot_phase_solves`; the closest pair and the slot errors
(:mod:`swarmpc.viz.safety`): :func:`plot_separation`, :func:`plot_slot_error`.

Comparisons of several runs, ``runs: Mapping[label, RunData]`` (:mod:`swarmpc.viz.compare`):
:func:`plot_ground_tracks_comparison`, :func:`plot_centre_error_comparison`,
:func:`plot_distances_comparison`, :func:`plot_angles_comparison`,
:func:`plot_states_comparison`, :func:`plot_cost_comparison`, :func:`plot_convergence`,
:func:`plot_triggers_comparison`.

:func:`save_run_figures` writes the set that applies to one run into its ``figures/`` folder.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from pathlib import Path

from matplotlib.figure import Figure

from swarmpc import interrupts
from swarmpc.io.read import RunData
from swarmpc.viz.common import save_figure
from swarmpc.viz.compare import (
    plot_angles_comparison,
    plot_centre_error_comparison,
    plot_convergence,
    plot_cost_comparison,
    plot_distances_comparison,
    plot_ground_tracks_comparison,
    plot_states_comparison,
)
from swarmpc.viz.plant import has_plant_tracking, plot_plant_tracking
from swarmpc.viz.run import (
    plot_angles,
    plot_centre_error,
    plot_cost,
    plot_distances,
    plot_states,
    plot_zone_clearance,
)
from swarmpc.viz.safety import plot_separation, plot_slot_error, slot_errors
from swarmpc.viz.tracks import plot_ground_tracks
from swarmpc.viz.triggers import plot_phase_solves, plot_triggers, plot_triggers_comparison

__all__ = [
    "plot_angles",
    "plot_angles_comparison",
    "plot_centre_error",
    "plot_centre_error_comparison",
    "plot_convergence",
    "plot_cost",
    "plot_cost_comparison",
    "plot_distances",
    "plot_distances_comparison",
    "plot_ground_tracks",
    "plot_ground_tracks_comparison",
    "plot_phase_solves",
    "plot_plant_tracking",
    "plot_separation",
    "plot_slot_error",
    "plot_states",
    "plot_states_comparison",
    "plot_triggers",
    "plot_triggers_comparison",
    "plot_zone_clearance",
    "run_figure_names",
    "save_figure",
    "save_run_figures",
    "write_run_figures",
]

_log = logging.getLogger(__name__)


def _figure_makers(run: RunData) -> dict[str, Callable[[RunData], Figure]]:
    makers: dict[str, Callable[[RunData], Figure]] = {
        "ground_tracks": plot_ground_tracks,
        "centre_error": plot_centre_error,
        "distances": plot_distances,
        "angles": plot_angles,
        "states": plot_states,
        "cost": plot_cost,
    }
    if len(run.uavs) > 1:
        makers["separation"] = plot_separation
    if slot_errors(run) is not None:
        makers["slot_error"] = plot_slot_error
    if run.traces:
        makers["convergence"] = lambda r: plot_convergence({r.algorithm.upper(): r})
    if run.zones:
        makers["zone_clearance"] = plot_zone_clearance
    if run.trigger_enabled:
        makers["triggers"] = plot_triggers
    if run.phases:
        makers["phase_solves"] = plot_phase_solves
    if has_plant_tracking(run):
        makers["plant_tracking"] = plot_plant_tracking
    return makers


def run_figure_names(run: RunData) -> list[str]:
    """Stems of the PNG files :func:`save_run_figures` writes for ``run``, in order.

    Always ``ground_tracks``, ``centre_error``, ``distances``, ``angles``, ``states``, ``cost``;
    ``separation`` with two UAVs or more, ``slot_error`` when the scenario lists slot offsets;
    ``convergence`` if step-0 traces exist, ``zone_clearance`` if the run has no-fly zones,
    ``triggers`` if triggering is enabled, ``phase_solves`` if phases are defined,
    ``plant_tracking`` if the run has the plant's achieved inputs (another plant, or wind).
    """
    return list(_figure_makers(run))


def write_run_figures(folder: Path) -> list[Path]:
    """Draw the figures of the run folder ``folder`` from its files (a ``figure_writer``)."""
    return save_run_figures(RunData.load(folder), folder)


def save_run_figures(run: RunData, folder: str | Path | None = None, dpi: int = 120) -> list[Path]:
    """Write the figures that apply to ``run`` as ``folder/figures/<name>.png``.

    Each file is written atomically (temporary name, then rename).

    Parameters
    ----------
    run
        The run.
    folder
        Run folder to write into; defaults to the folder the run was loaded from.
    dpi
        Resolution of the PNG files.

    Returns
    -------
    list of Path
        The files written, in the order of :func:`run_figure_names`.
    """
    target = Path(folder if folder is not None else run.folder) / "figures"
    written = []
    for name, make in _figure_makers(run).items():
        interrupts.check()  # a recorded Ctrl-C/SIGTERM stops between figures
        fig = make(run)
        written.append(save_figure(fig, target / f"{name}.png", dpi=dpi))
        fig.clear()
        _log.debug("wrote %s", written[-1])
    return written
