"""The figures of what a run's WARNING lines report: the closest pair and the slot errors.

``separation.png`` draws the distance of the closest pair of UAVs at every step against
``[safety] min_separation_m`` and ``collision_m``, marks the steps below the minimum and names
the pair at each stretch of them; ``slot_error.png`` draws each UAV's distance from its formation
slot against ``[metrics] slot_m``. Both come from :mod:`swarmpc.io.proximity`, the functions the
run summary uses, so the figure shows the number the summary names. Both stay one readable line
(or a median, a band and the worst three named) at 50 UAVs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from swarmpc.io.proximity import closest_pairs, slot_error_series
from swarmpc.io.read import RunData
from swarmpc.io.summary import last_quarter_start
from swarmpc.viz.common import (
    THRESHOLD_STYLE,
    figure_of,
    fit_title,
    mark_phases,
    new_axes,
    time_axis,
    uav_colour,
)
from swarmpc.viz.many import MANY, WORST, draw_series, legend_outside, worst_columns

__all__ = [
    "COLLISION_M",
    "Approach",
    "approaches",
    "collision_m",
    "min_separation_m",
    "named_uavs",
    "plot_separation",
    "plot_slot_error",
    "slot_errors",
    "slot_tolerance_m",
]

#: Default of ``[safety] collision_m``: closer than this, two aircraft have collided.
COLLISION_M = 30.0
_MAX_NAMED_STRETCHES = 4
_VIOLATION_COLOUR = "#d62728"


def _safety(run: RunData) -> dict[str, object]:
    table = run.scenario.get("safety", {})
    return table if isinstance(table, dict) else {}


def min_separation_m(run: RunData) -> float:
    """``[safety] min_separation_m`` of the run (as the summary), m."""
    summary = run.summary.get("separation")
    if isinstance(summary, dict) and isinstance(summary.get("minimum_m"), int | float):
        return float(summary["minimum_m"])
    value = _safety(run).get("min_separation_m", 100.0)
    return float(value) if isinstance(value, int | float) else 100.0


def collision_m(run: RunData) -> float:
    """``[safety] collision_m`` of the run (default :data:`COLLISION_M`), m."""
    value = _safety(run).get("collision_m", COLLISION_M)
    return float(value) if isinstance(value, int | float) else COLLISION_M


def slot_tolerance_m(run: RunData) -> float:
    """``[metrics] slot_m``: the slot error the formation WARNING allows, m."""
    value = run.summary.get("slot_tolerance_m")
    if not isinstance(value, int | float):
        value = run.scenario.get("metrics", {}).get("slot_m", 20.0)
    return float(value)


def track_times(run: RunData) -> np.ndarray:
    """Times of :attr:`RunData.track`'s rows (every step and the final state), ``(T+1,)`` s."""
    return np.append(run.time_s, run.time_s[-1] + run.dt_s)


@dataclass(frozen=True)
class Approach:
    """A stretch of steps with some pair closer than the minimum: when, who, how close."""

    start_s: float
    end_s: float
    closest_m: float
    time_s: float
    pair: tuple[str, str]
    step: int


def approaches(run: RunData) -> list[Approach]:
    """The stretches of steps (of the track, final state included) below the minimum, in order.

    Each names the pair that came closest within it (the closest pair at its closest step).
    """
    closest = closest_pairs(run.track)
    if closest is None:
        return []
    below = closest.below(min_separation_m(run))
    times = track_times(run)
    found = []
    edges = np.flatnonzero(np.diff(np.r_[0, below.astype(int), 0]))
    for first, stop in zip(edges[::2], edges[1::2], strict=True):
        step = first + int(np.argmin(closest.distance[first:stop]))
        found.append(Approach(
            float(times[first]), float(times[stop - 1]), float(closest.distance[step]),
            float(times[step]),
            (run.uavs[int(closest.first[step])], run.uavs[int(closest.second[step])]), int(step),
        ))  # fmt: skip
    return found


def slot_errors(run: RunData) -> np.ndarray | None:
    """Each UAV's distance from its slot at each step, ``(T, A)`` m (None without offsets), the
    slot of the formation flown at that step."""
    offsets = run.scenario.get("formation", {}).get("offsets_m", {})
    if not isinstance(offsets, dict) or any(uav not in offsets for uav in run.uavs):
        return None
    table = np.array([offsets[uav] for uav in run.uavs], dtype=float).reshape(-1, 2)
    errors = slot_error_series(run.positions, run.reference_heading, table)
    # A [[phase]] with a formation changes the slots from the step its start_s rounds to (as
    # the summary's slots and desired_slots judge them).
    for phase in run.scenario.get("phase", []):
        changed = phase.get("formation", {}).get("offsets_m") if isinstance(phase, dict) else None
        if not isinstance(changed, dict) or any(uav not in changed for uav in run.uavs):
            continue
        start = round(float(phase.get("start_s", 0.0)) / run.dt_s)
        table = np.array([changed[uav] for uav in run.uavs], dtype=float).reshape(-1, 2)
        errors[start:] = slot_error_series(run.positions, run.reference_heading, table)[start:]
    return errors


def _last_quarter_max(run: RunData, errors: np.ndarray) -> np.ndarray:
    return np.asarray(errors[last_quarter_start(run.steps) :].max(axis=0))


def named_uavs(run: RunData) -> dict[str, str]:
    """The UAVs a run's WARNING lines would name, with why: the pairs that came closer than the
    minimum (or the closest pair) and the three furthest from their slots in the last quarter.

    Figures with too many UAVs for a colour each label these by name, so a UAV named in the
    terminal summary can be found on them.
    """
    named: dict[str, str] = {}
    for approach in approaches(run)[:2]:
        for uav in approach.pair:
            named.setdefault(uav, f"{'–'.join(approach.pair)} {approach.closest_m:.0f} m apart")
    if not named:
        closest = closest_pairs(run.track)
        if closest is not None:
            step = int(np.argmin(closest.distance))
            pair = (run.uavs[int(closest.first[step])], run.uavs[int(closest.second[step])])
            for uav in pair:
                named[uav] = f"closest pair {'–'.join(pair)} {closest.distance[step]:.0f} m"
    errors = slot_errors(run)
    if errors is not None:
        worst = _last_quarter_max(run, errors)
        for k in worst_columns(worst, WORST):
            named.setdefault(run.uavs[k], f"{worst[k]:.0f} m from its slot")
    return named


def plot_separation(run: RunData, ax: Axes | None = None) -> Figure:
    """Distance of the closest pair of UAVs over time, against the minimum and collision_m.

    Steps below ``[safety] min_separation_m`` are shaded and each stretch of them is labelled
    with the pair that came closest in it and how close; with no violation the overall closest
    pair is named.

    Returns
    -------
    Figure
    """
    ax = new_axes(ax, 8.0, 4.5)
    closest = closest_pairs(run.track)
    if closest is None:
        ax.text(0.5, 0.5, "a single UAV: no pairs", transform=ax.transAxes, ha="center",
                va="center")  # fmt: skip
        ax.set_axis_off()
        fit_title(ax, f"Closest pair — {run.name}")
        return figure_of(ax)
    times = track_times(run)
    minimum, collide = min_separation_m(run), collision_m(run)
    ax.plot(times, closest.distance, color="black", linewidth=1.3,
            label=f"closest pair of {len(run.uavs)} UAVs")  # fmt: skip
    ax.axhline(minimum, label=f"min_separation_m = {minimum:g} m", **THRESHOLD_STYLE)
    ax.axhline(collide, color="#7f0000", linestyle=":", linewidth=1.4,
               label=f"collision_m = {collide:g} m")  # fmt: skip
    found = approaches(run)
    below = closest.below(minimum)
    if found:
        count = int(below.sum())
        ax.plot(times[below], closest.distance[below], linestyle="none", marker="o",
                markersize=3.5, color=_VIOLATION_COLOUR,
                label=f"{count} step{'' if count == 1 else 's'} below the minimum")  # fmt: skip
        for approach in found:
            ax.axvspan(approach.start_s - 0.5 * run.dt_s, approach.end_s + 0.5 * run.dt_s,
                       color=_VIOLATION_COLOUR, alpha=0.12, linewidth=0)  # fmt: skip
    top = max(float(np.percentile(closest.distance, 98)) * 1.1, 1.6 * minimum, 1.6 * collide)
    ax.set_ylim(0.0, top)
    marks = sorted(found, key=lambda a: a.closest_m)[:_MAX_NAMED_STRETCHES]
    if not marks:
        step = int(np.argmin(closest.distance))
        pair = (run.uavs[int(closest.first[step])], run.uavs[int(closest.second[step])])
        at = float(times[step])
        marks = [Approach(at, at, float(closest.distance[step]), at, pair, step)]
    for k, mark in enumerate(sorted(marks, key=lambda a: a.time_s)):
        ax.plot([mark.time_s], [mark.closest_m], marker="v", color=_VIOLATION_COLOUR if found
                else "0.2", markersize=7, linestyle="none")  # fmt: skip
        ax.annotate(f"{mark.pair[0]}–{mark.pair[1]}\n{mark.closest_m:.1f} m, t = {mark.time_s:g} s",
                    (mark.time_s, mark.closest_m), xytext=(6, 10 + 22 * (k % 2)),
                    textcoords="offset points", fontsize="small",
                    bbox={"boxstyle": "round,pad=0.2", "facecolor": "white", "alpha": 0.85,
                          "edgecolor": "0.7"})  # fmt: skip
    hidden = len(found) - len(marks)
    if hidden > 0:
        ax.plot([], [], linestyle="none", label=f"({hidden} more stretches below, not named)")
    ax.set_ylabel("distance of the closest pair (m)")
    time_axis(ax, times.tolist())
    mark_phases(ax, run)
    legend_outside(ax)
    verdict = (f"{len(found)} stretch{'es' if len(found) != 1 else ''} below the minimum"
               if found else "never below the minimum")  # fmt: skip
    fit_title(ax, f"Closest pair of UAVs — {run.name}: {verdict}", fontsize="medium")
    return figure_of(ax)


def plot_slot_error(run: RunData, ax: Axes | None = None) -> Figure:
    """Each UAV's distance from its formation slot over time, against ``[metrics] slot_m``.

    The slot is the formation centre plus the UAV's offset turned to the reference heading (as
    the summary's ``slots``). With more than ten UAVs: median, min–max band and the three UAVs
    furthest from their slots over the last quarter (the ones the WARNING names). Log y axis.

    Returns
    -------
    Figure
    """
    ax = new_axes(ax, 8.0, 4.5)
    errors = slot_errors(run)
    if errors is None:
        ax.text(0.5, 0.5, "the scenario lists no slot offsets", transform=ax.transAxes,
                ha="center", va="center")  # fmt: skip
        ax.set_axis_off()
        fit_title(ax, f"Slot errors — {run.name}")
        return figure_of(ax)
    worst = _last_quarter_max(run, errors)
    draw_series(ax, run.time_s, errors, run.uavs, uav_colour, score=worst, linewidth=1.1)
    tolerance = slot_tolerance_m(run)
    ax.axhline(tolerance, label=f"metrics.slot_m = {tolerance:g} m", **THRESHOLD_STYLE)
    start = float(run.time_s[last_quarter_start(run.steps)])
    ax.axvspan(start, float(run.time_s[-1]), color="0.85", alpha=0.5, linewidth=0,
               label="last quarter (checked)")  # fmt: skip
    positive = errors[errors > 0]
    if positive.size:
        ax.set_yscale("log")
        ax.set_ylim(max(float(positive.min()) * 0.7, 1e-3), float(errors.max()) * 1.5)
    ax.set_ylabel("distance from its slot (m)")
    time_axis(ax, run)
    mark_phases(ax, run)
    legend_outside(ax)
    beyond = int((worst > tolerance).sum())
    many = len(run.uavs) > MANY
    count = f" of {len(run.uavs)} UAVs" if many else ""
    fit_title(ax, f"Slot errors{count} — {run.name}: {beyond} beyond slot_m in the last quarter",
                 fontsize="medium")  # fmt: skip
    return figure_of(ax)
