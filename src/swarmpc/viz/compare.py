"""Figures that compare runs: CGWO vs PSO (paper Figs. 14–19), Case A vs B, C vs D (Figs. 22–32).

Every function takes ``runs``, a mapping from a short label (``"CGWO"``, ``"Case A"``) to a
:class:`~swarmpc.io.read.RunData`, in the order to draw them. Runs are told apart by colour (and
line style where UAVs already use colour).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from swarmpc.errors import SwarmpcError
from swarmpc.io.read import RunData
from swarmpc.viz.common import (
    THRESHOLD_STYLE,
    draw_angle_band,
    figure_of,
    fit_title,
    log_floor,
    mark_phases,
    new_axes,
    prepare_figure,
    proxy_line,
    run_style,
    set_cost_scale,
    time_axis,
    uav_colour,
    unwrapped_heading_deg,
)
from swarmpc.viz.many import HIGHLIGHT_COLOURS, is_many, legend_outside, worst_columns
from swarmpc.viz.track_draw import draw_ground_tracks, track_panel_size_in

__all__ = [
    "plot_angles_comparison",
    "plot_centre_error_comparison",
    "plot_centre_error_spread",
    "plot_convergence",
    "plot_cost_comparison",
    "plot_distances_comparison",
    "plot_ground_tracks_comparison",
    "plot_states_comparison",
]


_CONVERGENCE_COLUMNS = 4


def _items(runs: Mapping[str, RunData]) -> list[tuple[str, RunData]]:
    items = list(runs.items())
    if not items:
        raise SwarmpcError("a comparison figure needs at least one run")
    return items


def _title(items: list[tuple[str, RunData]]) -> str:
    return " vs ".join(label for label, _ in items)


def plot_ground_tracks_comparison(
    runs: Mapping[str, RunData], fig: Figure | None = None, snapshots: int = 5
) -> Figure:
    """Ground tracks of each run side by side on shared axes (km).

    Returns
    -------
    Figure
    """
    items = _items(runs)
    sizes = [track_panel_size_in(run, longest_in=5.0) for _, run in items]
    width = max(w for w, _ in sizes)
    height = max(h for _, h in sizes)
    fig = prepare_figure(fig, width * len(items) + 2.3, height + 1.1)
    axes = fig.subplots(1, len(items), sharex=True, sharey=True, squeeze=False)[0]
    handles = []
    for k, (ax, (label, run)) in enumerate(zip(axes, items, strict=True)):
        handles = draw_ground_tracks(ax, run, snapshots)
        ax.set_title(label)
        if k:
            ax.set_ylabel("")
    fig.legend(handles=handles, loc="outside right upper", fontsize="small")
    fig.suptitle(f"Ground tracks — {_title(items)}")
    return fig


def plot_centre_error_comparison(
    runs: Mapping[str, RunData], ax: Axes | None = None, log: bool = True
) -> Figure:
    """Centre tracking error of several runs on one axes, with the convergence tolerance.

    Returns
    -------
    Figure
    """
    items = _items(runs)
    ax = new_axes(ax, 9.0, 4.8)
    thresholds = set()
    for k, (label, run) in enumerate(items):
        colour, style = run_style(k)
        floor = log_floor(*(r.centre_error for _, r in items))
        error = np.maximum(run.centre_error, floor) if log else run.centre_error
        converged = run.convergence_time_s
        suffix = f" (converged {converged:g} s)" if converged is not None else " (not converged)"
        ax.plot(run.time_s, error, color=colour, linestyle=style, linewidth=1.3,
                label=label + suffix)  # fmt: skip
        thresholds.add(run.tracking_threshold_m)
    for threshold in sorted(thresholds):
        ax.axhline(threshold, label=f"convergence\ntolerance {threshold:g} m", **THRESHOLD_STYLE)
    if log:
        ax.set_yscale("log")
    ax.set_ylabel("centre tracking error (m)")
    time_axis(ax, max((run for _, run in items), key=lambda r: r.steps))
    mark_phases(ax, items[0][1])
    legend_outside(ax)
    fit_title(ax, f"Formation centre tracking error — {_title(items)}")
    return figure_of(ax)


def _per_link(
    runs: Mapping[str, RunData], fig: Figure | None, angles: bool
) -> tuple[Figure, list[tuple[str, RunData]]]:
    items = _items(runs)
    links = items[0][1].links
    fig = prepare_figure(fig, 8.0, 1.2 + 2.3 * len(links))
    axes = fig.subplots(len(links), 1, sharex=True, squeeze=False)[:, 0]
    for row, (ax, link) in enumerate(zip(axes, links, strict=True)):
        for k, (label, run) in enumerate(items):
            if link not in run.links:
                continue
            column = run.links.index(link)
            colour, style = run_style(k)
            values = run.angle_error[:, column] if angles else run.distance[:, column]
            ax.plot(run.time_s, np.degrees(values) if angles else values, color=colour,
                    linestyle=style, linewidth=1.3, label=label)  # fmt: skip
        first = items[0][1]
        if angles:
            if any(run.trigger_enabled for _, run in items):  # ε_β is a trigger threshold
                draw_angle_band(ax, first.angle_threshold_rad)
            ax.set_ylabel(f"{link}\nbearing error (deg)")
        else:
            column = first.links.index(link)
            ax.plot(first.time_s, first.desired_distance_series[:, column], color="0.3",
                    linestyle=(0, (6, 3)), linewidth=1.0, label="desired")  # fmt: skip
            ax.set_ylabel(f"{link}\ndistance (m)")
        time_axis(ax, first)
        mark_phases(ax, first, label=row == 0)
        if row < len(links) - 1:
            ax.set_xlabel("")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=len(labels))
    return fig, items


def plot_distances_comparison(runs: Mapping[str, RunData], fig: Figure | None = None) -> Figure:
    """Per link, the distance in each run against the desired distance (dashed).

    Returns
    -------
    Figure
    """
    fig, items = _per_link(runs, fig, angles=False)
    fig.suptitle(f"Distances between linked UAVs — {_title(items)}")
    return fig


def plot_angles_comparison(runs: Mapping[str, RunData], fig: Figure | None = None) -> Figure:
    """Per link, the bearing error (deg) in each run, with ±ε_β when a run is event-triggered.

    Returns
    -------
    Figure
    """
    fig, items = _per_link(runs, fig, angles=True)
    fig.suptitle(f"Formation angle errors — {_title(items)}")
    return fig


def plot_states_comparison(runs: Mapping[str, RunData], fig: Figure | None = None) -> Figure:
    """Speed, acceleration, yaw and yaw rate (2×2): colour per UAV, line style per run.

    Returns
    -------
    Figure
    """
    items = _items(runs)
    fig = prepare_figure(fig, 10.0, 7.5)
    axes = fig.subplots(2, 2, sharex=True)
    fields = ((axes[0, 0], "speed (m/s)"), (axes[0, 1], "acceleration (m/s²)"),
              (axes[1, 0], "yaw angle (deg)"), (axes[1, 1], "yaw rate (rad/s)"))  # fmt: skip
    for k, (_, run) in enumerate(items):
        style = run_style(k)[1]
        series = (run.speed, run.accel, unwrapped_heading_deg(run), run.yaw_rate)
        for (ax, _), values in zip(fields, series, strict=True):
            for a in range(len(run.uavs)):
                ax.plot(run.time_s, values[:, a], color=uav_colour(a), linestyle=style,
                        linewidth=1.1)  # fmt: skip
    first = items[0][1]
    for ax, ylabel in fields:
        ax.set_ylabel(ylabel)
        time_axis(ax, first)
        mark_phases(ax, first, label=ax in axes[0])
    for ax in axes[0]:
        ax.set_xlabel("")
    handles = [proxy_line(color=uav_colour(a), label=uav) for a, uav in enumerate(first.uavs)]
    handles += [
        proxy_line(color="0.2", linestyle=run_style(k)[1], label=label)
        for k, (label, _) in enumerate(items)
    ]
    fig.legend(handles=handles, loc="outside lower center", ncols=len(handles))
    fig.suptitle(f"States and control inputs — {_title(items)}")
    return fig


def plot_cost_comparison(runs: Mapping[str, RunData], fig: Figure | None = None) -> Figure:
    """Optimal cost per step of each UAV (paper Fig. 19): one panel per UAV, log y if wide.

    Returns
    -------
    Figure
    """
    items = _items(runs)
    uavs = items[0][1].uavs
    fig = prepare_figure(fig, 8.0, 1.2 + 2.2 * len(uavs))
    axes = fig.subplots(len(uavs), 1, sharex=True, squeeze=False)[:, 0]
    for row, (ax, uav) in enumerate(zip(axes, uavs, strict=True)):
        for k, (label, run) in enumerate(items):
            if uav not in run.uavs:
                continue
            a = run.uavs.index(uav)
            mask = run.solved[:, a] & np.isfinite(run.cost[:, a])
            colour, style = run_style(k)
            ax.plot(run.time_s[mask], run.cost[mask, a], color=colour, linestyle=style,
                    linewidth=1.1, label=label)  # fmt: skip
        set_cost_scale(ax)
        ax.set_ylabel(f"{uav}\noptimal cost J (-)")
        time_axis(ax, items[0][1])
        if row < len(uavs) - 1:
            ax.set_xlabel("")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=len(labels))
    fig.suptitle(f"Optimal cost per step — {_title(items)}")
    return fig


def plot_convergence(runs: Mapping[str, RunData], fig: Figure | None = None) -> Figure:
    """Best-so-far cost against optimizer iteration for the solve at step 0, per UAV.

    Returns
    -------
    Figure
    """
    items = _items(runs)
    uavs = items[0][1].uavs
    if is_many(len(uavs)):
        return _convergence_many(items, fig)
    # A grid of at most four panels a row, so 8 UAVs do not make one 3000-pixel-wide strip.
    columns = min(len(uavs), _CONVERGENCE_COLUMNS)
    rows = -(-len(uavs) // columns)
    fig = prepare_figure(fig, 3.0 * columns + 1.0, 2.6 * rows + 1.2)
    grid = fig.subplots(rows, columns, squeeze=False)
    axes = grid.ravel()[: len(uavs)]
    for spare in grid.ravel()[len(uavs) :]:
        spare.set_axis_off()
    for ax, uav in zip(axes, uavs, strict=True):
        drawn = False
        for k, (label, run) in enumerate(items):
            trace = run.traces.get(uav)
            if trace is None or trace.size == 0:
                continue
            colour, style = run_style(k)
            name = label if label.lower() == run.algorithm.lower() else f"{label} ({run.algorithm})"
            ax.plot(np.arange(trace.size), trace, color=colour, linestyle=style, linewidth=1.4,
                    marker=".", markersize=4, label=name)  # fmt: skip
            drawn = True
        if drawn:
            set_cost_scale(ax)
        else:
            ax.text(0.5, 0.5, "no trace recorded", transform=ax.transAxes, ha="center")
        ax.set_title(uav)
        ax.set_xlabel("iteration")
        ax.set_ylabel("best cost so far J (-)")
        ax.grid(True, alpha=0.3)
    for ax in grid[:-1].ravel():  # x labels only on the bottom row of panels
        if ax.axison and len(uavs) > columns:
            ax.set_xlabel("")
    for ax in grid[:, 1:].ravel():
        ax.set_ylabel("")
    handles, labels = axes[0].get_legend_handles_labels()
    if handles:
        fig.legend(handles, labels, loc="outside lower center", ncols=len(labels))
    fig.suptitle(f"Optimizer convergence at step 0 — {_title(items)}")
    return fig


def _convergence_many(items: list[tuple[str, RunData]], fig: Figure | None) -> Figure:
    """Many UAVs: per run, median and envelope of the traces relative to their first value.

    The UAVs' costs differ by orders of magnitude, so each trace is divided by its own value
    at iteration 0: the figure shows how much of the cost each optimizer run removed.
    """
    fig = prepare_figure(fig, 8.0, 4.5)
    ax = fig.add_subplot()
    for k, (label, run) in enumerate(items):
        names = [u for u in run.uavs if u in run.traces and run.traces[u].size]
        if not names:
            continue
        traces = [run.traces[u] for u in names]
        length = max(t.size for t in traces)
        # A shorter trace (an early stop) keeps its last value.
        table = np.stack([np.pad(t, (0, length - t.size), mode="edge") for t in traces], axis=1)
        start = np.where(np.abs(table[0]) > 0, table[0], 1.0)
        relative = table / start
        colour, style = run_style(k)
        name = label if label.lower() == run.algorithm.lower() else f"{label} ({run.algorithm})"
        iterations = np.arange(length)
        envelope = f"{name}: min–max of {len(traces)} UAVs"
        ax.fill_between(iterations, relative.min(axis=1), relative.max(axis=1), color=colour,
                        alpha=0.2, linewidth=0, label=envelope)  # fmt: skip
        ax.plot(iterations, np.median(relative, axis=1), color=colour, linestyle=style,
                linewidth=1.5, label=f"{name}: median")  # fmt: skip
        if len(items) == 1:  # the UAVs whose solve improved least, named
            for rank, column in enumerate(worst_columns(relative[-1])):
                ax.plot(iterations, relative[:, column], linewidth=1.0,
                        color=HIGHLIGHT_COLOURS[rank], label=names[column])  # fmt: skip
    ax.set_xlabel("iteration")
    ax.set_ylabel("best cost so far / at iteration 0 (-)")
    ax.grid(True, alpha=0.3)
    legend_outside(ax)
    fit_title(ax, f"Optimizer convergence at step 0 — {_title(items)}")
    return fig


def plot_centre_error_spread(
    groups: Mapping[str, Sequence[RunData]], ax: Axes | None = None
) -> Figure:
    """Centre tracking error over seeds: the median per step and the inter-quartile band.

    ``groups``: label → the runs of that label, one per seed (same steps). The legend gives
    the number of seeds and the median convergence time (never-converged seeds rank last).

    Returns
    -------
    Figure
    """
    if not groups:
        raise SwarmpcError("a spread figure needs at least one group of runs")
    ax = new_axes(ax, 9.0, 4.8)
    thresholds: set[float] = set()
    longest = None
    for k, (label, runs) in enumerate(groups.items()):
        colour, style = run_style(k)
        steps = min(r.steps for r in runs)
        stacked = np.stack([r.centre_error[:steps] for r in runs])
        errors = np.maximum(stacked, log_floor(stacked))  # (K, T)
        low, median, high = np.percentile(errors, [25, 50, 75], axis=0)
        time = runs[0].time_s[:steps]
        conv = [np.inf if r.convergence_time_s is None else r.convergence_time_s for r in runs]
        mid = float(np.median(conv))
        text = "not converged" if np.isinf(mid) else f"median convergence {mid:g} s"
        ax.plot(time, median, color=colour, linestyle=style, linewidth=1.3,
                label=f"{label}, {len(runs)} seeds ({text})")  # fmt: skip
        ax.fill_between(time, low, high, color=colour, alpha=0.2, linewidth=0)
        thresholds.update(r.tracking_threshold_m for r in runs)
        longest = runs[0] if longest is None or runs[0].steps > longest.steps else longest
    for threshold in sorted(thresholds):
        ax.axhline(threshold, label=rf"$\varepsilon_p$ = {threshold:g} m", **THRESHOLD_STYLE)
    ax.set_yscale("log")
    ax.set_ylabel("centre tracking error (m)")
    assert longest is not None
    time_axis(ax, longest)
    legend_outside(ax)
    fit_title(ax, "Centre tracking error over seeds: median and inter-quartile band")
    return figure_of(ax)
