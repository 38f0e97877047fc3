"""The ground-track figure of one run: the whole flight, and the formation zoomed in.

On a long straight track an equal-aspect plot of the whole flight is a thin strip in which a
1 km formation is a dot, so a row of panels below it shows the formation itself, centred on its
centre, at the instants the main panel marks: the UAVs, their links and the slots they should
hold (reference point plus the formation offsets turned to the reference heading) and the
reference point itself, also in the final panel. With a pair closer than the minimum, one panel
shows its closest instant, the pair ringed in red.
"""

from __future__ import annotations

import numpy as np
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure

from swarmpc.io.read import RunData
from swarmpc.viz.common import prepare_figure, proxy_line, uav_colour
from swarmpc.viz.many import is_many
from swarmpc.viz.safety import approaches, named_uavs
from swarmpc.viz.track_draw import (
    LABEL_OUTLINE,
    VIOLATION_STYLE,
    desired_slots,
    draw_ground_tracks,
    reference_at,
    track_extent_km,
)
from swarmpc.viz.zone_draw import draw_zone

__all__ = ["desired_slots", "plot_ground_tracks", "zoom_steps"]

_MAX_ZOOMS = 5


def zoom_steps(run: RunData) -> list[int]:
    """Instants zoomed on: evenly spread from the start to the final state (step T); with a
    pair closer than the minimum, its closest instant replaces the evenly spread one nearest it
    (never the first or the final one)."""
    count = min(_MAX_ZOOMS, run.steps + 1)
    steps = sorted(set(np.linspace(0, run.steps, count).round().astype(int).tolist()))
    found = approaches(run)
    if found and len(steps) > 2:
        worst = min(found, key=lambda a: a.closest_m).step
        if worst not in steps:
            inner = steps[1:-1]
            nearest = min(inner, key=lambda s: abs(s - worst))
            steps = sorted({*steps[:1], *(s for s in inner if s != nearest), worst, steps[-1]})
    return steps


def _draw_zoom(
    ax: Axes, run: RunData, step: int, half_m: float, pairs: np.ndarray, named: dict[str, str]
) -> None:
    positions = run.track[step]
    centre = positions.mean(axis=0)
    rel = positions - centre
    if len(pairs):
        ax.add_collection(LineCollection(rel[pairs], colors="0.45", linewidths=0.9, zorder=2))
    slots = desired_slots(run, step)
    many = is_many(len(run.uavs))
    if slots is not None:
        ax.plot(*(slots - centre).T, linestyle="none", marker="o", markersize=4.5 if many else 7,
                markerfacecolor="none", markeredgecolor="0.35", zorder=3)  # fmt: skip
    size = 3.5 if many else 6
    colours = [uav_colour(a) for a in range(len(run.uavs))]
    ax.scatter(rel[:, 0], rel[:, 1], s=size**2, c=colours, zorder=4)
    point, _ = reference_at(run, step)
    ax.plot(*(point - centre), marker="x", color="0.1", markersize=8, markeredgewidth=1.6,
            zorder=5)  # fmt: skip
    for zone in run.zones:  # where it is at this snapshot
        draw_zone(ax, zone, float(run.time_s[0] + step * run.dt_s), origin=centre)
    index = {uav: a for a, uav in enumerate(run.uavs)}
    closest = [a for a in approaches(run) if a.step == step]
    for approach in closest:
        pair = rel[[index[approach.pair[0]], index[approach.pair[1]]]]
        ax.plot(*pair.mean(axis=0), zorder=6, **VIOLATION_STYLE)  # type: ignore[arg-type]
    if step == run.steps or closest:
        for uav in named:
            ax.annotate(uav, tuple(rel[index[uav]]), xytext=(3, 3), textcoords="offset points",
                        fontsize="x-small", color=uav_colour(index[uav]), fontweight="bold",
                        zorder=7, path_effects=LABEL_OUTLINE)  # fmt: skip
    ax.set_xlim(-half_m, half_m)
    ax.set_ylim(-half_m, half_m)
    ax.set_aspect("equal", adjustable="box")
    time_s = run.time_s[step] if step < run.steps else run.time_s[-1] + run.dt_s
    final = " (final)" if step == run.steps else " (closest pair)" if closest else ""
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
    zooms = zoom_steps(run)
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
        named = named_uavs(run) if is_many(len(run.uavs)) else dict.fromkeys(run.uavs, "")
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
            _draw_zoom(zoom_ax, run, step, half, pairs, named)
            zoom_ax.set_xlabel("m from centre", fontsize="small")
        handles += [
            proxy_line(color="0.35", marker="o", markerfacecolor="none", linestyle="none",
                       label="desired slot (zoom)"),
            proxy_line(color="0.1", marker="x", linestyle="none", label="reference point (zoom)"),
        ]  # fmt: skip
    # As many columns as fit the figure's width at the small font (about 12 characters an
    # inch, the marker included): long labels (a pair named in a WARNING) take fewer.
    longest = max(len(str(h.get_label())) for h in handles) + 5
    columns = max(1, min(len(handles), 5, int(fig.get_figwidth() * 12 // longest)))
    fig.legend(handles=handles, loc="outside lower center", ncols=columns,
               fontsize="small")  # fmt: skip
    return fig
