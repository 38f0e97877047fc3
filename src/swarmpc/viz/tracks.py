"""The ground-track figure of one run: the whole flight, and the formation zoomed in.

On a long straight track an equal-aspect plot of the whole flight is a thin strip in which a
1 km formation is a dot, so a row of panels below it shows the formation itself, centred on its
centre, at the instants the main panel marks: the UAVs, their links and the slots they should
hold (reference point plus the formation offsets turned to the reference heading).
"""

from __future__ import annotations

import math

import numpy as np
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from swarmpc.io.read import RunData
from swarmpc.viz.common import ZONE_COLOUR, prepare_figure, proxy_line, uav_colour
from swarmpc.viz.many import is_many
from swarmpc.viz.run import draw_ground_tracks, track_extent_km

__all__ = ["desired_slots", "plot_ground_tracks"]

_MAX_ZOOMS = 5


def desired_slots(run: RunData, step: int) -> np.ndarray | None:
    """Where each UAV should be at ``step``: reference + turned offset, ``(A, 2)`` m.

    The offsets are those of the formation flown at ``step`` (a ``[[phase]]`` with a formation
    changes them from the step its ``start_s`` rounds to). ``None`` when the scenario lists no
    offset for some UAV, or for the final state.
    """
    offsets = run.scenario.get("formation", {}).get("offsets_m", {})
    for phase in run.scenario.get("phase", []):
        changed = phase.get("formation", {}).get("offsets_m") if isinstance(phase, dict) else None
        if changed is not None and round(float(phase.get("start_s", 0.0)) / run.dt_s) <= step:
            offsets = changed
    if not isinstance(offsets, dict) or any(uav not in offsets for uav in run.uavs):
        return None
    if step >= run.steps:  # the final state: reference.csv ends one step earlier
        return None
    along_left = np.array([offsets[uav] for uav in run.uavs], dtype=float)  # (A, 2)
    heading = float(run.reference_heading[step])
    c, s = math.cos(heading), math.sin(heading)
    turned = along_left @ np.array([[c, s], [-s, c]])
    return np.asarray(run.reference[step] + turned)


def _zoom_steps(run: RunData) -> list[int]:
    """Instants zoomed on: evenly spread from the start to the final state (step T)."""
    count = min(_MAX_ZOOMS, run.steps + 1)
    return sorted(set(np.linspace(0, run.steps, count).round().astype(int).tolist()))


def _draw_zoom(ax: Axes, run: RunData, step: int, half_m: float, pairs: np.ndarray) -> None:
    positions = run.track[step]
    centre = positions.mean(axis=0)
    rel = positions - centre
    if len(pairs):
        ax.add_collection(LineCollection(rel[pairs], colors="0.45", linewidths=0.9, zorder=2))
    slots = desired_slots(run, step)
    if slots is not None:
        ax.plot(*(slots - centre).T, linestyle="none", marker="o", markersize=7,
                markerfacecolor="none", markeredgecolor="0.35", zorder=3)  # fmt: skip
    size = 3.5 if is_many(len(run.uavs)) else 6
    colours = [uav_colour(a) for a in range(len(run.uavs))]
    ax.scatter(rel[:, 0], rel[:, 1], s=size**2, c=colours, zorder=4)
    if step < run.steps:
        ax.plot(*(run.reference[step] - centre), marker="x", color="0.1", markersize=8, zorder=5)
    for zone in run.zones:
        ax.add_patch(Circle(tuple(zone.centre - centre), zone.radius, facecolor=ZONE_COLOUR,
                            alpha=0.35, edgecolor=ZONE_COLOUR))  # fmt: skip
    ax.set_xlim(-half_m, half_m)
    ax.set_ylim(-half_m, half_m)
    ax.set_aspect("equal", adjustable="box")
    time_s = run.time_s[step] if step < run.steps else run.time_s[-1] + run.dt_s
    final = " (final)" if step == run.steps else ""
    ax.set_title(f"t = {time_s:g} s{final}", fontsize="medium")
    ax.tick_params(labelsize="small")
    ax.grid(True, alpha=0.3)


def plot_ground_tracks(run: RunData, fig: Figure | None = None, snapshots: int = 5) -> Figure:
    """Ground tracks with the reference, no-fly zones and formation snapshots, and below them
    the formation zoomed in at the snapshot instants.

    Parameters
    ----------
    run
        The run.
    fig
        Figure to draw into; a new one sized to the track if omitted.
    snapshots
        About how many instants the formation shape is drawn at in the main panel. Five
        instants from the start to the final state are zoomed on below it.

    Returns
    -------
    Figure
    """
    zooms = _zoom_steps(run)
    width_km, height_km = track_extent_km(run)
    main_w = 9.0
    main_h = float(np.clip(main_w * height_km / width_km, 2.0, 5.5))
    zoom_h = 2.3 if zooms else 0.0
    fig = prepare_figure(fig, 10.0, main_h + zoom_h + 1.9)
    columns = max(len(zooms), 1)
    grid = fig.add_gridspec(2 if zooms else 1, columns,
                            height_ratios=[main_h, zoom_h] if zooms else [1.0])  # fmt: skip
    ax = fig.add_subplot(grid[0, :])
    handles: list[Artist] = draw_ground_tracks(ax, run, snapshots)
    # Fill the panel (the data limits grow instead of the box shrinking into a thin strip).
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title(f"Ground tracks — {run.name}")
    if zooms:
        index = {uav: a for a, uav in enumerate(run.uavs)}
        pairs = np.array([[index[i], index[j]] for i, j in run.link_pairs], dtype=int)
        pairs = pairs.reshape(-1, 2)
        spread = []
        for step in zooms:
            points = [run.track[step]]
            slots = desired_slots(run, step)
            if slots is not None:
                points.append(slots)
            stacked = np.concatenate(points)
            spread.append(np.abs(stacked - run.track[step].mean(axis=0)).max())
        half = 1.15 * max(max(spread), 50.0)
        for k, step in enumerate(zooms):
            zoom_ax = fig.add_subplot(grid[1, k])
            _draw_zoom(zoom_ax, run, step, half, pairs)
            zoom_ax.set_xlabel("m from centre", fontsize="small")
        handles += [
            proxy_line(color="0.35", marker="o", markerfacecolor="none", linestyle="none",
                       label="desired slot (zoom)"),
            proxy_line(color="0.1", marker="x", linestyle="none", label="reference point (zoom)"),
        ]  # fmt: skip
    fig.legend(handles=handles, loc="outside lower center", ncols=min(len(handles), 5),
               fontsize="small")  # fmt: skip
    return fig
