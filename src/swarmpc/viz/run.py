"""Figures of a single run (paper Figs. 14–19, 22–26, 35–37 for one case).

Each ``plot_*`` function takes the run (:class:`~swarmpc.io.read.RunData`), draws into the
given axes ``ax`` (or figure ``fig``) or, if omitted, a new figure, and returns the figure; the
caller owns it. Nothing here touches ``pyplot``.
"""

from __future__ import annotations

import numpy as np
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from swarmpc.core.schema import INPUT_LABELS, STATE_LABELS
from swarmpc.io.read import RunData
from swarmpc.viz.common import (
    REFERENCE_STYLE,
    THRESHOLD_STYLE,
    ZONE_COLOUR,
    draw_angle_band,
    figure_of,
    mark_phases,
    new_axes,
    prepare_figure,
    proxy_line,
    set_cost_scale,
    time_axis,
    uav_colour,
    unwrapped_heading_deg,
)
from swarmpc.viz.many import (
    deviation_score,
    draw_series,
    is_many,
    legend_outside,
    limit_handle,
    worst_columns,
)

__all__ = [
    "draw_ground_tracks",
    "plot_angles",
    "plot_centre_error",
    "plot_cost",
    "plot_distances",
    "plot_states",
    "plot_zone_clearance",
]

_ERROR_FLOOR_M = 1e-2  # log axes cannot show 0; errors below a centimetre are drawn at it


def snapshot_interval_s(run: RunData, count: int) -> float:
    """A round time interval giving about ``count`` formation snapshots over the run, s."""
    raw = max(float(run.time_s[-1] - run.time_s[0]), run.dt_s) / max(count - 1, 1)
    decade = 10.0 ** np.floor(np.log10(raw))
    nice = [m * decade for m in (1.0, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 7.5, 8.0, 10.0)]
    return max(value for value in nice if value <= raw * (1 + 1e-9))


def snapshot_steps(run: RunData, count: int) -> list[int]:
    """Steps at multiples of :func:`snapshot_interval_s` from the first step (none if count < 1)."""
    if count <= 0 or run.steps == 0:
        return []
    interval = snapshot_interval_s(run, count)
    wanted = np.arange(run.time_s[0], run.time_s[-1] + 1e-9, interval)
    return sorted({int(np.argmin(np.abs(run.time_s - t))) for t in wanted})


def track_bounds_km(run: RunData) -> tuple[np.ndarray, np.ndarray]:
    """Lower-left and upper-right corners ``(2,)`` of tracks, reference and safe rings, km."""
    points = [run.track.reshape(-1, 2), run.reference]
    for zone in run.zones:
        points.append(zone.centre + zone.safe_radius * np.array([[-1.0, -1.0], [1.0, 1.0]]))
    stacked = np.concatenate(points) * 1e-3
    return stacked.min(axis=0), stacked.max(axis=0)


def track_extent_km(run: RunData) -> tuple[float, float]:
    """Width and height of everything the ground-track plot shows, km."""
    low, high = track_bounds_km(run)
    return max(float(high[0] - low[0]), 1e-3), max(float(high[1] - low[1]), 1e-3)


def track_panel_size_in(run: RunData, longest_in: float = 6.0) -> tuple[float, float]:
    """Size of an equal-aspect ground-track panel whose longer side is ``longest_in``, inches.

    Sizing the figure to the data keeps equal-aspect axes from leaving wide empty margins (or
    squeezing an outside legend off the canvas).
    """
    width, height = track_extent_km(run)
    if width >= height:
        return longest_in, max(longest_in * height / width, 2.5)
    return max(longest_in * width / height, 3.0), longest_in


def draw_ground_tracks(ax: Axes, run: RunData, snapshots: int = 5) -> list[Artist]:
    """Draw tracks, reference, zones and formation snapshots of ``run`` into ``ax`` (km).

    Tracks end at the final state (after the last input). With more than ten UAVs the tracks
    are drawn thin and share one legend entry.

    Parameters
    ----------
    ax
        Target axes.
    run
        The run.
    snapshots
        About how many instants the formation is drawn at (lines along the links), at a round
        interval.

    Returns
    -------
    list of Artist
        Legend handles (the caller places the legend: equal-aspect axes and an outside axes
        legend defeat constrained layout, a figure legend does not).
    """
    km = 1e-3
    for zone_index, zone in enumerate(run.zones):
        first = zone_index == 0
        ax.add_patch(Circle(tuple(zone.centre * km), zone.radius * km, facecolor=ZONE_COLOUR,
                            alpha=0.35, edgecolor=ZONE_COLOUR, linewidth=1.2,
                            label="no-fly zone" if first else None))  # fmt: skip
        ax.add_patch(Circle(tuple(zone.centre * km), zone.safe_radius * km, fill=False,
                            edgecolor=ZONE_COLOUR, linestyle=":", linewidth=1.4,
                            label="safe ring" if first else None))  # fmt: skip
    ax.plot(run.reference[:, 0] * km, run.reference[:, 1] * km, label="reference",
            **REFERENCE_STYLE)  # fmt: skip
    index = {uav: a for a, uav in enumerate(run.uavs)}
    steps = snapshot_steps(run, snapshots)
    pairs = np.array([[index[i], index[j]] for i, j in run.link_pairs], dtype=int).reshape(-1, 2)
    track_all = run.track * km  # (T+1, A, 2)
    for step in steps:
        # One collection per instant: a plot call per link is slow with hundreds of links.
        segments = track_all[step][pairs]  # (L, 2, 2)
        ax.add_collection(LineCollection(segments, colors="0.45", linewidths=0.9, zorder=3))
        ax.plot(track_all[step, :, 0], track_all[step, :, 1], linestyle="none", marker=".",
                color="0.3", markersize=4, zorder=3)  # fmt: skip
    many = is_many(len(run.uavs))
    for a, uav in enumerate(run.uavs):
        track = track_all[:, a]
        colour = uav_colour(a)
        ax.plot(track[:, 0], track[:, 1], color=colour, linewidth=0.7 if many else 1.5,
                label=None if many else uav, zorder=2)  # fmt: skip
    size = 3 if many else 6
    colours = [uav_colour(a) for a in range(len(run.uavs))]
    for column, marker in ((0, "o"), (-1, "s")):  # one scatter each: fast for 100 UAVs
        ax.scatter(track_all[column, :, 0], track_all[column, :, 1], s=size**2, c=colours,
                   marker=marker, zorder=4)  # fmt: skip
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x (km)")
    ax.set_ylabel("y (km)")
    ax.grid(True, alpha=0.3)
    handles: list[Artist] = list(ax.get_legend_handles_labels()[0])
    if many:
        handles.append(proxy_line(color=uav_colour(0), linewidth=0.7,
                                  label=f"tracks of {len(run.uavs)} UAVs"))  # fmt: skip
    handles += [
        proxy_line(color="0.2", marker="o", linestyle="none", label="start"),
        proxy_line(color="0.2", marker="s", linestyle="none", label="end"),
    ]
    if steps:
        interval = snapshot_interval_s(run, snapshots)
        handles.append(proxy_line(color="0.45", marker=".", linewidth=0.9,
                                  label=f"formation every {interval:g} s"))  # fmt: skip
    return handles


def plot_centre_error(run: RunData, ax: Axes | None = None, log: bool = True) -> Figure:
    """Distance of the formation centre from the reference, with the convergence tolerance.

    The tolerance is ``[metrics] convergence_m`` (summary ``tracking.threshold_m``); the
    convergence time is when the error stays within it from then on. ``log``: logarithmic
    y axis (errors span metres to kilometres).

    Returns
    -------
    Figure
    """
    ax = new_axes(ax, 8.0, 4.5)
    error = np.maximum(run.centre_error, _ERROR_FLOOR_M) if log else run.centre_error
    ax.plot(run.time_s, error, color="black", linewidth=1.3, label="centre error")
    threshold = run.tracking_threshold_m
    ax.axhline(threshold, label=f"convergence\ntolerance {threshold:g} m", **THRESHOLD_STYLE)
    converged = run.convergence_time_s
    if converged is not None:
        ax.axvline(converged, color="#2ca02c", linestyle="-.", linewidth=1.0,
                   label=f"converged at {converged:g} s")  # fmt: skip
    else:
        ax.plot([], [], linestyle="none", label="did not converge")
    if log:
        ax.set_yscale("log")
    ax.set_ylabel("centre tracking error (m)")
    time_axis(ax, run)
    mark_phases(ax, run)
    legend_outside(ax)
    ax.set_title(f"Formation centre tracking error — {run.name}")
    return figure_of(ax)


def _link_score(run: RunData, values: np.ndarray) -> np.ndarray:
    """Worst links: largest absolute value over the second half of the run."""
    half = values[run.steps // 2 :]
    return np.asarray(np.abs(half).max(axis=0)) if half.size else np.zeros(values.shape[1])


def plot_distances(run: RunData, ax: Axes | None = None) -> Figure:
    """Distance of each communication link against its desired distance (dashed).

    With more than ten links: the distance error (distance − desired) as median, envelope and
    the three links with the largest error over the second half.

    Returns
    -------
    Figure
    """
    ax = new_axes(ax, 8.0, 4.5)
    if is_many(len(run.links)):
        error = run.distance - run.desired_distance_series
        draw_series(ax, run.time_s, error, run.links, uav_colour, score=_link_score(run, error))
        ax.axhline(0.0, color="0.3", linestyle="--", linewidth=1.0, label="desired")
        ax.set_ylabel("distance − desired (m)")
        title = f"Distance errors of {len(run.links)} links"
        handles, labels = ax.get_legend_handles_labels()
    else:
        for k, link in enumerate(run.links):
            colour = uav_colour(k + 3)
            ax.plot(run.time_s, run.distance[:, k], color=colour, linewidth=1.4, label=link)
            ax.plot(run.time_s, run.desired_distance_series[:, k], color=colour,
                    linestyle="--", linewidth=1.0)  # fmt: skip
        handles, labels = ax.get_legend_handles_labels()
        handles.append(proxy_line(color="0.3", linestyle="--", label="desired"))
        labels.append("desired")
        ax.set_ylabel("distance (m)")
        title = "Distances between linked UAVs"
    legend_outside(ax, handles, labels)
    time_axis(ax, run)
    mark_phases(ax, run)
    ax.set_title(f"{title} — {run.name}")
    return figure_of(ax)


def plot_angles(run: RunData, ax: Axes | None = None, zoom: bool = False) -> Figure:
    """Bearing error of each link relative to the reference heading, in degrees.

    The band ±ε_β of trigger condition E5 is shaded only when triggering is on. With more than
    ten links: median, envelope and the three worst links. ``zoom``: limit the y axis to ten
    times the threshold, to show the settled part.

    Returns
    -------
    Figure
    """
    ax = new_axes(ax, 8.0, 4.5)
    degrees = np.degrees(run.angle_error)
    draw_series(ax, run.time_s, degrees, run.links, lambda k: uav_colour(k + 3),
                score=_link_score(run, degrees), linewidth=1.3)  # fmt: skip
    threshold = float(np.degrees(run.angle_threshold_rad))
    if run.trigger_enabled:
        draw_angle_band(ax, run.angle_threshold_rad)
    if zoom:
        ax.set_ylim(-10 * threshold, 10 * threshold)
    ax.set_ylabel("bearing error (deg)")
    time_axis(ax, run)
    mark_phases(ax, run)
    legend_outside(ax)
    count = f" of {len(run.links)} links" if is_many(len(run.links)) else ""
    ax.set_title(f"Formation angle errors{count} — {run.name}")
    return figure_of(ax)


def _limits(run: RunData, field: str) -> tuple[float, ...] | None:
    value = run.scenario.get("limits", {}).get(field)
    if isinstance(value, list) and len(value) == 2:
        return float(value[0]), float(value[1])
    return None


def _near(values: np.ndarray, limits: tuple[float, ...] | None) -> tuple[float, ...] | None:
    """The limits that lie close to the data (so a far-off speed bound does not squash it)."""
    if limits is None:
        return None
    low, high = float(values.min()), float(values.max())
    pad = 0.25 * max(high - low, 1e-9)
    return tuple(bound for bound in limits if low - pad <= bound <= high + pad)


def plot_states(run: RunData, fig: Figure | None = None) -> Figure:
    """Speed, acceleration, yaw angle and yaw rate of every UAV (2×2 panels).

    Input limits from the scenario are drawn dotted, and so are speed limits the speed comes
    near. Thin, slightly transparent lines keep every UAV visible; with more than ten UAVs each
    panel shows the median, the envelope and the same three UAVs that stray furthest from the
    median over all four panels.

    Returns
    -------
    Figure
    """
    fig = prepare_figure(fig, 10.0, 7.0)
    axes = fig.subplots(2, 2, sharex=True)
    yaw = unwrapped_heading_deg(run)
    panels = (
        (axes[0, 0], run.speed, STATE_LABELS["speed_mps"],
         _near(run.speed, _limits(run, "speed_mps"))),
        (axes[0, 1], run.accel, INPUT_LABELS["accel_mps2"], _limits(run, "accel_mps2")),
        (axes[1, 0], yaw, "yaw angle (deg)", None),
        (axes[1, 1], run.yaw_rate, INPUT_LABELS["yaw_rate_radps"], _limits(run, "yaw_rate_radps")),
    )
    highlight = None
    if is_many(len(run.uavs)):
        # The same UAVs in every panel: deviation from the median, each panel scaled by its own.
        scores = [deviation_score(values) for _, values, _, _ in panels]
        total = sum(s / max(float(np.median(s)), 1e-12) for s in scores)
        highlight = worst_columns(np.asarray(total))
    width = 1.2 if len(run.uavs) <= 3 else 0.9
    for ax, values, ylabel, limits in panels:
        draw_series(ax, run.time_s, values, run.uavs, uav_colour, highlight=highlight,
                    linewidth=width, alpha=1.0 if len(run.uavs) <= 3 else 0.8)  # fmt: skip
        if limits is not None:
            for bound in limits:
                ax.axhline(bound, color="0.4", linestyle=":", linewidth=1.0)
        ax.set_ylabel(ylabel)
        time_axis(ax, run)
        mark_phases(ax, run, label=ax in axes[0])
    for ax in axes[0]:
        ax.set_xlabel("")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    if _limits(run, "accel_mps2") or _limits(run, "yaw_rate_radps"):
        handles.append(limit_handle())
        labels.append("limit")
    fig.legend(handles, labels, loc="outside lower center", ncols=min(len(labels), 6))
    fig.suptitle(f"States and control inputs — {run.name}")
    return fig


def plot_cost(run: RunData, ax: Axes | None = None) -> Figure:
    """Optimal cost of each solve per UAV (log y if wide); steps without a solve are skipped.

    With more than ten UAVs: median and envelope over the UAVs that solved at each step, and
    the three UAVs of largest mean cost.

    Returns
    -------
    Figure
    """
    ax = new_axes(ax, 8.0, 4.5)
    sparse = not bool(run.solved.all())
    if is_many(len(run.uavs)):
        cost = np.where(run.solved, run.cost, np.nan)
        with np.errstate(all="ignore"):
            mean_cost = np.nanmean(cost, axis=0)
        solved_any = run.solved.any(axis=1)
        draw_series(ax, run.time_s[solved_any], cost[solved_any], run.uavs, uav_colour,
                    score=mean_cost, marker="." if sparse else None, markersize=3)  # fmt: skip
    else:
        for a, uav in enumerate(run.uavs):
            mask = run.solved[:, a] & np.isfinite(run.cost[:, a])
            ax.plot(run.time_s[mask], run.cost[mask, a], color=uav_colour(a), linewidth=1.0,
                    marker="." if sparse else None, markersize=3, label=uav)  # fmt: skip
    set_cost_scale(ax)
    ax.set_ylabel("optimal cost J (-)")
    time_axis(ax, run)
    mark_phases(ax, run)
    legend_outside(ax)
    title = "Optimal cost per solve" if sparse else "Optimal cost per step"
    ax.set_title(f"{title} ({run.algorithm}) — {run.name}")
    return figure_of(ax)


def plot_zone_clearance(run: RunData, ax: Axes | None = None) -> Figure:
    """Clearance ``d − R`` of every UAV to the nearest no-fly zone over time.

    The y axis is cut at five safe-ring widths: far from the zones the value only grows. With
    more than ten UAVs: median, envelope and the three UAVs that came closest.

    Returns
    -------
    Figure
    """
    ax = new_axes(ax, 8.0, 4.5)
    if not run.zones:
        ax.text(0.5, 0.5, "no no-fly zones in this run", transform=ax.transAxes,
                ha="center", va="center")  # fmt: skip
        ax.set_axis_off()
        ax.set_title(f"No-fly zone clearance — {run.name}")
        return figure_of(ax)
    centres = np.stack([zone.centre for zone in run.zones])  # (Z, 2)
    radii = np.array([zone.radius for zone in run.zones])
    gaps = np.linalg.norm(run.positions[:, :, None, :] - centres, axis=-1) - radii  # (T, A, Z)
    nearest = gaps.min(axis=-1)
    draw_series(ax, run.time_s, nearest, run.uavs, uav_colour, score=-nearest.min(axis=0),
                linewidth=1.3)  # fmt: skip
    ax.axhline(0.0, label="zone boundary (d = R)", **THRESHOLD_STYLE)
    margins = sorted({round(z.safe_radius - z.radius, 6) for z in run.zones})
    for k, margin in enumerate(margins):
        ax.axhline(margin, color=ZONE_COLOUR, linestyle=":", linewidth=1.6,
                   label="safe ring (d = d_safe)" if k == 0 else None)  # fmt: skip
    low = min(0.0, float(nearest.min()))
    ax.set_ylim(low - 0.1 * margins[-1], 5.0 * margins[-1])
    ax.set_ylabel("clearance to nearest zone d − R (m)")
    time_axis(ax, run)
    mark_phases(ax, run)
    legend_outside(ax)
    ax.set_title(f"No-fly zone clearance — {run.name}")
    return figure_of(ax)
