"""Figures of a single run (paper Figs. 14–19, 22–26, 35–37 for one case).

Each ``plot_*`` function takes the run (:class:`~swarmpc.io.read.RunData`), draws into the
given axes ``ax`` (or figure ``fig``) or, if omitted, a new figure, and returns the figure; the
caller owns it. Nothing here touches ``pyplot``.
"""

from __future__ import annotations

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from swarmpc.core.schema import INPUT_LABELS, STATE_LABELS
from swarmpc.io.read import RunData
from swarmpc.viz.common import (
    THRESHOLD_STYLE,
    ZONE_COLOUR,
    draw_angle_band,
    figure_of,
    fit_title,
    log_floor,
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
    "plot_angles",
    "plot_centre_error",
    "plot_cost",
    "plot_distances",
    "plot_states",
    "plot_zone_clearance",
]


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
    # A log axis cannot show 0: an exact zero is drawn at half the smallest positive error.
    error = np.maximum(run.centre_error, log_floor(run.centre_error)) if log else run.centre_error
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
    fit_title(ax, f"Formation centre tracking error — {run.name}")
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
    fit_title(ax, f"{title} — {run.name}")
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
    fit_title(ax, f"Formation angle errors{count} — {run.name}")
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
    fit_title(ax, f"{title} ({run.algorithm}) — {run.name}")
    return figure_of(ax)


def plot_zone_clearance(run: RunData, ax: Axes | None = None) -> Figure:
    """Clearance of every UAV to the nearest no-fly zone's edge over time (``d − R`` for a
    circle; for a polygon the distance to its nearest edge; a moving zone where it was then).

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
        fit_title(ax, f"No-fly zone clearance — {run.name}")
        return figure_of(ax)
    # Minus the signed distance to each zone's edge (d − R for a circle), where the zone was.
    times = run.time_s[:, None]
    gaps = np.stack([-z.signed_distance(run.positions, times) for z in run.zones], axis=-1)
    nearest = gaps.min(axis=-1)  # (T, A)
    draw_series(ax, run.time_s, nearest, run.uavs, uav_colour, score=-nearest.min(axis=0),
                linewidth=1.3)  # fmt: skip
    ax.axhline(0.0, label="zone edge", **THRESHOLD_STYLE)
    margins = sorted({round(z.safe_radius - z.radius, 6) for z in run.zones})
    for k, margin in enumerate(margins):
        ax.axhline(margin, color=ZONE_COLOUR, linestyle=":", linewidth=1.6,
                   label="safe ring" if k == 0 else None)  # fmt: skip
    low = min(0.0, float(nearest.min()))
    ax.set_ylim(low - 0.1 * margins[-1], 5.0 * margins[-1])
    ax.set_ylabel("clearance to nearest zone edge (m)")
    time_axis(ax, run)
    mark_phases(ax, run)
    legend_outside(ax)
    fit_title(ax, f"No-fly zone clearance — {run.name}")
    return figure_of(ax)
