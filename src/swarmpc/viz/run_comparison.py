"""Overlaid figures of any runs of the same swarm (``swarmpc compare``): centre error, closest
pair, slot error, solves, cost and solve time over time, one figure each.

Unlike :mod:`swarmpc.viz.compare` (the paper's comparisons, fixed pairs of examples), these take
any runs whose UAVs are the same (two optimizers, two seeds, two trigger rules, ...). Each run
is read from its folder alone; the per-step series are derived here from what the folder holds.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from swarmpc.core.formation import Formation
from swarmpc.errors import SwarmpcError
from swarmpc.io.read import RunData
from swarmpc.sim.schedule import formation_steps
from swarmpc.viz.common import (
    THRESHOLD_STYLE,
    figure_of,
    mark_phases,
    new_axes,
    run_style,
    save_figure,
    set_cost_scale,
    time_axis,
)
from swarmpc.viz.compare import plot_centre_error_comparison
from swarmpc.viz.many import legend_outside

__all__ = ["COMPARISON_FIGURES", "RunSeries", "check_same_swarm", "run_series",
           "save_comparison_figures"]  # fmt: skip


@dataclass(frozen=True)
class RunSeries:
    """Per-step series of one run, ``(T,)`` each: the closest pair's distance (m) and its
    names, the largest slot error over the UAVs (m), solves per step, the summed optimal cost of
    the step's solves (NaN without any) and their mean solve time (ms, NaN without any)."""

    closest_m: np.ndarray
    closest_pair: tuple[str, str]
    slot_error_m: np.ndarray
    solves: np.ndarray
    cost: np.ndarray
    solve_time_ms: np.ndarray


def check_same_swarm(runs: Mapping[str, RunData]) -> None:
    """Refuse runs whose UAVs differ (a SwarmpcError naming the difference)."""
    items = list(runs.items())
    first_label, first = items[0]
    for label, run in items[1:]:
        if run.uavs != first.uavs:
            only_a = sorted(set(first.uavs) - set(run.uavs))
            only_b = sorted(set(run.uavs) - set(first.uavs))
            what = []
            if only_a:
                what.append(f"{first_label} has {', '.join(only_a[:5])} that {label} lacks")
            if only_b:
                what.append(f"{label} has {', '.join(only_b[:5])} that {first_label} lacks")
            if not what:
                what.append("the same UAVs in another order")
            raise SwarmpcError(
                f"compare: runs of different swarms cannot be compared: {first_label} has "
                f"{len(first.uavs)} UAVs, {label} {len(run.uavs)}; {'; '.join(what)}"
            )


def run_series(run: RunData) -> RunSeries:
    """The :class:`RunSeries` of ``run``, from its folder's data."""
    pos = run.positions  # (T, A, 2)
    i, j = np.triu_indices(len(run.uavs), k=1)
    gaps = np.hypot(*(pos[:, i] - pos[:, j]).transpose(2, 0, 1))  # (T, pairs)
    worst = np.argmin(gaps.min(axis=0))
    schedule = _formations(run)
    slot_error = np.full(run.steps, np.nan)
    if schedule:
        which = formation_steps(schedule, run.steps)
        slots = np.empty_like(pos)
        for k, (_, formation) in enumerate(schedule):
            at = which == k
            slots[at] = formation.slot_positions(run.centre[at], run.reference_heading[at],
                                                 list(run.uavs))  # fmt: skip
        slot_error = np.hypot(*(pos - slots).transpose(2, 0, 1)).max(axis=1)
    solved = run.solved
    solves = solved.sum(axis=1)
    with np.errstate(invalid="ignore"):
        cost = np.where(solves > 0, np.nansum(np.where(solved, run.cost, 0.0), axis=1), np.nan)
        total_s = np.nansum(np.where(solved, run.solve_time_s, 0.0), axis=1)
        time_ms = np.where(solves > 0, 1e3 * total_s / np.maximum(solves, 1), np.nan)
    return RunSeries(gaps.min(axis=1), (run.uavs[i[worst]], run.uavs[j[worst]]), slot_error,
                     solves, cost, time_ms)  # fmt: skip


def _formations(run: RunData) -> list[tuple[int, Formation]]:
    """``(first step, Formation)`` of the formations the run's ``scenario.toml`` flies (its
    ``[formation]``, then each ``[[phase]]`` with one); empty when a UAV has no slot."""
    out: list[tuple[int, Formation]] = []
    tables = [(0.0, run.scenario.get("formation", {}))]
    tables += [(float(p.get("start_s", 0.0)), p["formation"]) for p in run.scenario.get("phase", [])
               if isinstance(p, dict) and isinstance(p.get("formation"), dict)]  # fmt: skip
    for start_s, table in tables:
        offsets = table.get("offsets_m", {}) if isinstance(table, dict) else {}
        if not isinstance(offsets, dict) or any(u not in offsets for u in run.uavs):
            return []
        step = round(start_s / run.dt_s)
        if out and out[-1][0] == step:
            out.pop()
        out.append((step, Formation({u: tuple(offsets[u]) for u in run.uavs})))
    return out


def _overlay(
    runs: Mapping[str, RunData],
    series: Mapping[str, RunSeries],
    value: Callable[[RunSeries], np.ndarray],
    ylabel: str,
    title: str,
    ax: Axes | None = None,
    log: bool = False,
) -> Axes:
    ax = new_axes(ax)
    for k, (label, run) in enumerate(runs.items()):
        colour, style = run_style(k)
        ax.plot(run.time_s, value(series[label]), color=colour, linestyle=style, linewidth=1.2,
                label=label)  # fmt: skip
    if log:
        set_cost_scale(ax)
    ax.set_ylabel(ylabel)
    time_axis(ax, max(runs.values(), key=lambda r: r.steps))
    mark_phases(ax, next(iter(runs.values())))
    ax.set_title(title)
    return ax


def _closest(runs: Mapping[str, RunData], series: Mapping[str, RunSeries]) -> Figure:
    ax = _overlay(runs, series, lambda s: s.closest_m, "closest pair distance (m)",
                  "Closest pair of UAVs")  # fmt: skip
    minimum = {float(r.scenario.get("safety", {}).get("min_separation_m", 0.0))
               for r in runs.values()}  # fmt: skip
    for m in sorted(minimum):
        if m > 0:
            ax.axhline(m, label=f"min_separation_m {m:g}", **THRESHOLD_STYLE)
    for k, (label, s) in enumerate(series.items()):
        t = int(np.argmin(s.closest_m))
        colour, _ = run_style(k)
        ax.plot(runs[label].time_s[t], s.closest_m[t], "o", color=colour, markersize=5,
                label=f"{label}: {s.closest_m[t]:.0f} m, {'-'.join(s.closest_pair)}")  # fmt: skip
    legend_outside(ax)
    return figure_of(ax)


def _simple(
    value: Callable[[RunSeries], np.ndarray], ylabel: str, title: str, log: bool = False
) -> Callable[[Mapping[str, RunData], Mapping[str, RunSeries]], Figure]:
    def draw(runs: Mapping[str, RunData], series: Mapping[str, RunSeries]) -> Figure:
        ax = _overlay(runs, series, value, ylabel, title, log=log)
        legend_outside(ax)
        return figure_of(ax)

    return draw


def _solves(runs: Mapping[str, RunData], series: Mapping[str, RunSeries]) -> Figure:
    ax = _overlay(runs, series, lambda s: s.solves, "UAVs solving",
                  "Local problems solved per step")  # fmt: skip
    ax.set_ylim(0, max(len(r.uavs) for r in runs.values()) * 1.05)  # from 0 up to every UAV
    ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    legend_outside(ax)
    return figure_of(ax)


def _centre(runs: Mapping[str, RunData], series: Mapping[str, RunSeries]) -> Figure:
    return plot_centre_error_comparison(runs)


COMPARISON_FIGURES: dict[str, Callable[[Mapping[str, RunData], Mapping[str, RunSeries]], Figure]]
COMPARISON_FIGURES = {
    "compare_centre_error": _centre,
    "compare_closest_pair": _closest,
    "compare_slot_error": _simple(lambda s: s.slot_error_m, "largest slot error (m)",
                                  "Largest distance of a UAV from its slot", log=True),
    "compare_solves": _solves,
    "compare_cost": _simple(lambda s: s.cost, "summed optimal cost",
                            "Optimal cost of the step's solves (summed over UAVs)", log=True),
    "compare_solve_time": _simple(lambda s: s.solve_time_ms, "mean solve time (ms)",
                                  "Solve time per UAV-solve", log=True),
}  # fmt: skip
"""File stem → figure function of the comparison figures."""


def save_comparison_figures(
    runs: Mapping[str, RunData], out: Path, series: Mapping[str, RunSeries] | None = None
) -> list[Path]:
    """Draw every comparison figure of ``runs`` (label → run) into ``out`` as PNG."""
    check_same_swarm(runs)
    series = series or {label: run_series(run) for label, run in runs.items()}
    return [save_figure(draw(runs, series), Path(out) / f"{stem}.png")
            for stem, draw in COMPARISON_FIGURES.items()]  # fmt: skip
