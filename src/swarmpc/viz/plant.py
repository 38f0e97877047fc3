"""What the plant did with the controller's commands, for one UAV (runs with a plant's columns).

:func:`plot_plant_tracking` draws, for one UAV, the commanded against the achieved yaw rate and
acceleration (the achieved input is the change of the true heading or speed over the step,
divided by the step), the speed the controller's model expected at the end of each step against
the true one (and the measured one when the sensors add noise), and the aircraft's altitude and
bank angle (a flight-dynamics plant) or the position measurement error (noisy sensing).
Names come from :mod:`swarmpc.core.schema`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from swarmpc.core.schema import (
    INPUT_LABELS,
    INPUT_NAMES,
    STATE_LABELS,
    achieved,
    measured,
)
from swarmpc.io.read import RunData
from swarmpc.viz.common import prepare_figure, save_figure, time_axis

__all__ = ["has_plant_tracking", "plot_plant_tracking", "save_plant_tracking"]

_COMMANDED = {"color": "0.2", "linewidth": 1.0, "drawstyle": "steps-post", "label": "commanded"}
_ACHIEVED = {"color": "tab:red", "linewidth": 1.2, "label": "achieved"}


def has_plant_tracking(run: RunData) -> bool:
    """Whether the run has the achieved inputs (another plant than the model, or wind)."""
    return all(achieved(n) in run.plant_columns for n in INPUT_NAMES)


def plot_plant_tracking(run: RunData, uav: str | None = None, fig: Figure | None = None) -> Figure:
    """Commanded against achieved inputs and speed of ``uav`` (default: the first), 2×2 panels.

    Returns
    -------
    Figure
    """
    if not has_plant_tracking(run):
        raise ValueError(f"run {run.name!r} has no achieved inputs (the prediction plant)")
    name = uav or run.uavs[0]
    a = run.uavs.index(name)
    cols = run.plant_columns
    fig = prepare_figure(fig, 10.0, 7.0)
    axes = fig.subplots(2, 2, sharex=True)
    t = run.time_s
    command = {"accel_mps2": run.accel[:, a], "yaw_rate_radps": run.yaw_rate[:, a]}
    for ax, key in ((axes[0, 0], "yaw_rate_radps"), (axes[0, 1], "accel_mps2")):
        ax.plot(t, command[key], **_COMMANDED)
        ax.plot(t + run.dt_s / 2, cols[achieved(key)][:, a], **_ACHIEVED)
        ax.set_ylabel(INPUT_LABELS[key])
    # The speed the controller's model expected after each step (from what it measured).
    seen = cols.get(measured("speed_mps"), run.speed)[:, a]
    ax = axes[1, 0]
    ax.plot(t + run.dt_s, seen + run.dt_s * run.accel[:, a], **{**_COMMANDED, "label":
            "expected by the model"})  # fmt: skip
    true_speed = np.append(run.speed[1:, a], run.final_speed[a])
    ax.plot(t + run.dt_s, true_speed, **{**_ACHIEVED, "label": "true"})
    if measured("speed_mps") in cols:
        ax.plot(t, seen, color="tab:blue", linewidth=0.6, alpha=0.7, label="measured")
    ax.set_ylabel(STATE_LABELS["speed_mps"])
    ax = axes[1, 1]
    if "altitude_m" in cols:
        ax.plot(t, cols["altitude_m"][:, a], color="tab:green", linewidth=1.2, label="altitude")
        ax.set_ylabel("altitude (m)")
        twin = ax.twinx()
        twin.plot(t, cols["bank_deg"][:, a], color="tab:purple", linewidth=0.8, label="bank")
        twin.set_ylabel("bank angle (deg)")
        ax.legend(handles=[*ax.get_lines(), *twin.get_lines()], loc="best", fontsize=8)
    elif measured("x_m") in cols:
        error = np.hypot(cols[measured("x_m")][:, a] - run.positions[:, a, 0],
                         cols[measured("y_m")][:, a] - run.positions[:, a, 1])  # fmt: skip
        ax.plot(t, error, color="tab:blue", linewidth=0.8)
        ax.set_ylabel("position measurement error (m)")
    else:
        heading = np.degrees(np.unwrap(run.heading[:, a]))
        ax.plot(t, heading, color="tab:red", linewidth=1.2)
        ax.set_ylabel("course over ground (deg)")
    for ax in axes.ravel():
        time_axis(ax, run)
    for ax in axes[0]:
        ax.set_xlabel("")
    for ax in (axes[0, 0], axes[0, 1], axes[1, 0]):
        ax.legend(loc="best", fontsize=8)
    plant = run.scenario.get("plant", {}).get("model", "prediction")
    fig.suptitle(f"{run.name}: {name} on the {plant} plant, commanded and achieved")
    return fig


def save_plant_tracking(folder: Path) -> Path:
    """Draw :func:`plot_plant_tracking` of the run folder ``folder`` into its ``figures/``."""
    fig = plot_plant_tracking(RunData.load(folder))
    return save_figure(fig, Path(folder) / "figures" / "plant_tracking.png")
