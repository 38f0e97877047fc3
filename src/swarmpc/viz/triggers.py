"""Figures of the event-triggered strategy: triggered instants and solves per phase.

Paper Figs. 12, 27, 33, 38 (triggered instants) and Tables 5, 7, 11 (solve counts) as bars.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from swarmpc.io.read import Phase, RunData
from swarmpc.viz.common import (
    condition_colour,
    condition_legend_label,
    mark_phases,
    ordered_labels,
    prepare_figure,
    run_style,
    time_axis,
)
from swarmpc.viz.many import is_many

__all__ = ["phase_condition_counts", "plot_phase_solves", "plot_triggers",
           "plot_triggers_comparison"]  # fmt: skip

_SOLVE_ROW = "solve"
_CONDITION_STYLES = ("-", "--", "-.", ":")


def run_labels(run: RunData) -> list[str]:
    """Condition labels that fired anywhere in the run, in E1..E7 order."""
    return ordered_labels({label for row in run.triggers for cell in row for label in cell})


def plot_triggers(run: RunData, fig: Figure | None = None) -> Figure:
    """Triggered instants: per UAV, a raster row per condition and one for all solves.

    Returns
    -------
    Figure
    """
    labels = run_labels(run)
    if is_many(len(run.uavs)):
        return _plot_triggers_many(run, labels, fig)
    rows = [_SOLVE_ROW, *labels]
    height = 1.6 + len(run.uavs) * (0.45 + 0.22 * len(rows))
    fig = prepare_figure(fig, 10.0, height)
    axes = np.atleast_1d(fig.subplots(len(run.uavs), 1, sharex=True, squeeze=False)[:, 0])
    for a, (ax, uav) in enumerate(zip(axes, run.uavs, strict=True)):
        events = [run.time_s[run.solved[:, a]]]
        colours = ["black"]
        for label in labels:
            fired = np.array([label in run.triggers[t][a] for t in range(run.steps)], dtype=bool)
            events.append(run.time_s[fired])
            colours.append(condition_colour(label))
        # Top row first: the solve row sits above the conditions.
        offsets = list(range(len(rows) - 1, -1, -1))
        ax.eventplot(events, lineoffsets=offsets, linelengths=0.75, linewidths=0.9,
                     colors=colours)  # fmt: skip
        ax.set_yticks(offsets, rows)
        ax.set_ylim(-0.6, len(rows) - 0.4)
        time_axis(ax, run)
        mark_phases(ax, run, label=a == 0)
        ax.grid(False)
        ax.set_title(f"{uav}: {int(run.solved[:, a].sum())} solves in {run.steps} steps",
                     loc="left", fontsize="medium")  # fmt: skip
    for ax in axes[:-1]:
        ax.set_xlabel("")
    handles = [Patch(color="black", label="any solve")] + [
        Patch(color=condition_colour(label), label=condition_legend_label(label))
        for label in labels
    ]
    # Below the panels: beside them it would reach up into the title.
    fig.legend(handles=handles, loc="outside lower center", ncols=min(len(handles), 4),
               fontsize="small")  # fmt: skip
    rule = f" — rule {run.trigger_rule}" if run.trigger_rule else ""
    fig.suptitle(f"Triggered instants — {run.name}{rule}")
    return fig


def _fired(run: RunData, label: str) -> np.ndarray:
    """Whether ``label`` fired, ``(T, A)`` bool."""
    return np.array([[label in cell for cell in row] for row in run.triggers], dtype=bool)


def _plot_triggers_many(run: RunData, labels: list[str], fig: Figure | None) -> Figure:
    """Many UAVs: a solve raster with a row per UAV, and how many UAVs each condition fired for."""
    count = len(run.uavs)
    rows_in = min(max(0.06 * count, 1.4), 6.0)  # at least room for eight labelled rows
    fig = prepare_figure(fig, 10.0, 3.6 + rows_in)
    raster, counts = fig.subplots(2, 1, sharex=True, height_ratios=[rows_in + 1.0, 2.6])
    events = [run.time_s[run.solved[:, a]] for a in range(count)]
    raster.eventplot(events, lineoffsets=np.arange(count)[::-1], linelengths=0.8,
                     linewidths=0.6, colors="black")  # fmt: skip
    spacing = max(1, math.ceil(count / 8))  # at most eight or nine labels
    ticks = list(range(0, count, spacing))
    if count - 1 - ticks[-1] >= spacing:  # the last UAV too, unless its label would collide
        ticks.append(count - 1)
    raster.set_yticks([count - 1 - k for k in ticks], [run.uavs[k] for k in ticks],
                      fontsize="small")  # fmt: skip
    raster.set_ylim(-0.6, count - 0.4)
    raster.set_title(f"solves of {count} UAVs: {int(run.solved.sum())} in "
                     f"{run.steps * count} UAV-steps", loc="left", fontsize="medium")  # fmt: skip
    time_axis(raster, run)
    raster.set_xlabel("")
    raster.grid(False)
    mark_phases(raster, run)
    # "any solve" underneath as a shaded area with a thick edge: a condition that fired at
    # every solve (often E6) runs along it as a thin line inside the edge, not over it.
    solves = run.solved.sum(axis=1)
    counts.fill_between(run.time_s, 0, solves, color="0.85", linewidth=0, zorder=1)
    counts.plot(run.time_s, solves, color="black", linewidth=2.6, label="any solve", zorder=2)
    for k, label in enumerate(labels):
        counts.plot(run.time_s, _fired(run, label).sum(axis=1), color=condition_colour(label),
                    linewidth=1.0, linestyle=_CONDITION_STYLES[k % len(_CONDITION_STYLES)],
                    label=condition_legend_label(label), zorder=3)  # fmt: skip
    counts.set_ylabel("UAVs")
    counts.set_title("UAVs for which each condition fired, per step", loc="left",
                     fontsize="medium")  # fmt: skip
    time_axis(counts, run)
    mark_phases(counts, run, label=False)
    handles, names = counts.get_legend_handles_labels()
    fig.legend(handles, names, loc="outside lower center", ncols=min(len(handles), 4),
               fontsize="small")  # fmt: skip
    rule = f" — rule {run.trigger_rule}" if run.trigger_rule else ""
    fig.suptitle(f"Triggered instants — {run.name}{rule}")
    return fig


def phase_condition_counts(
    run: RunData,
) -> tuple[list[Phase], list[str], np.ndarray, np.ndarray, np.ndarray]:
    """Count steps, solves and conditions per UAV and phase.

    Returns
    -------
    phases
        The run's phases (a single ``"whole run"`` phase when it has none), ``(Q,)``.
    labels
        Condition labels that fired, ``(C,)``.
    steps
        Steps per phase, ``(Q,)``.
    solves
        Solves per UAV and phase, ``(A, Q)``.
    conditions
        Times each condition fired per UAV, phase and label, ``(A, Q, C)``.
    """
    end = float(run.time_s[-1]) + run.dt_s
    phases = list(run.phases) or [Phase("whole run", float(run.time_s[0]), end)]
    labels = run_labels(run)
    steps = np.zeros(len(phases), dtype=int)
    solves = np.zeros((len(run.uavs), len(phases)), dtype=int)
    conditions = np.zeros((len(run.uavs), len(phases), len(labels)), dtype=int)
    column = {label: c for c, label in enumerate(labels)}
    for q, phase in enumerate(phases):
        inside = np.flatnonzero((run.time_s >= phase.start_s) & (run.time_s < phase.end_s))
        steps[q] = inside.size
        solves[:, q] = run.solved[inside].sum(axis=0)
        for t in inside:
            for a in range(len(run.uavs)):
                for label in run.triggers[t][a]:
                    conditions[a, q, column[label]] += 1
    return phases, labels, steps, solves, conditions


def plot_phase_solves(run: RunData, fig: Figure | None = None) -> Figure:
    """Grouped bars per phase: steps (= solves without triggering), solves, and each condition.

    Returns
    -------
    Figure
    """
    phases, labels, steps, solves, conditions = phase_condition_counts(run)
    many = is_many(len(run.uavs))
    fig = prepare_figure(fig, 10.0, 1.6 + 2.4 * (1 if many else len(run.uavs)))
    rows = 1 if many else len(run.uavs)
    axes = fig.subplots(rows, 1, sharex=True, sharey=True, squeeze=False)[:, 0]
    every_step = np.broadcast_to(steps, solves.shape)
    series = [("steps (solves without triggering)", "0.85", every_step),
              ("solves with triggering", "0.3", solves)]  # fmt: skip
    series += [
        (condition_legend_label(label), condition_colour(label), conditions[:, :, c])
        for c, label in enumerate(labels)
    ]
    width = 0.8 / len(series)
    centres = np.arange(len(phases), dtype=float)
    if many:
        # One panel: the mean over the UAVs, whiskers from the fewest to the most.
        ax = axes[0]
        for s, (name, colour, values) in enumerate(series):
            values = np.asarray(values, dtype=float)
            mean = values.mean(axis=0)
            spread = np.stack([mean - values.min(axis=0), values.max(axis=0) - mean])
            ax.bar(centres - 0.4 + (s + 0.5) * width, mean, width, color=colour, label=name,
                   edgecolor="0.5" if s == 0 else None, linewidth=0.5, yerr=spread,
                   error_kw={"elinewidth": 0.8, "capsize": 2, "ecolor": "0.2"})  # fmt: skip
        ax.set_ylabel("count per UAV")
        ax.grid(True, axis="y", alpha=0.3)
        title = f"mean of {len(run.uavs)} UAVs (whiskers: min to max); {int(solves.sum())} solves"
        ax.set_title(title, loc="left", fontsize="medium")
    for a, ax in enumerate([] if many else axes):
        uav = run.uavs[a]
        for s, (name, colour, values) in enumerate(series):
            ax.bar(centres - 0.4 + (s + 0.5) * width, values[a], width, color=colour, label=name,
                   edgecolor="0.5" if s == 0 else None, linewidth=0.5)  # fmt: skip
        ax.set_ylabel("count")
        ax.grid(True, axis="y", alpha=0.3)
        ax.set_title(f"{uav}: {int(solves[a].sum())} solves in {int(steps.sum())} steps",
                     loc="left", fontsize="medium")  # fmt: skip
    axes[-1].set_xlabel("phase")
    axes[-1].set_xticks(
        centres, [f"{p.name}\n{p.start_s:g}–{p.end_s:g} s" for p in phases], fontsize="small"
    )
    handles, names = axes[0].get_legend_handles_labels()
    fig.legend(handles, names, loc="outside lower center", ncols=min(len(handles), 3),
               fontsize="small")  # fmt: skip
    fig.suptitle(f"Solves per phase and condition — {run.name}")
    return fig


def plot_triggers_comparison(runs: Mapping[str, RunData], fig: Figure | None = None) -> Figure:
    """Solve instants of several runs (e.g. Case A and Case B): per UAV, one row per run.

    Parameters
    ----------
    runs
        Label → run; the runs must have the same UAVs.

    Returns
    -------
    Figure
    """
    labelled = list(runs.items())
    first = labelled[0][1]
    fig = prepare_figure(fig, 10.0, 1.0 + len(first.uavs) * (0.6 + 0.35 * len(labelled)))
    axes = fig.subplots(len(first.uavs), 1, sharex=True, squeeze=False)[:, 0]
    for a, (ax, uav) in enumerate(zip(axes, first.uavs, strict=True)):
        offsets = list(range(len(labelled) - 1, -1, -1))
        events, colours, titles = [], [], []
        for k, (label, run) in enumerate(labelled):
            column = run.uavs.index(uav)
            events.append(run.time_s[run.solved[:, column]])
            colours.append(run_style(k)[0])
            titles.append(f"{label} {int(run.solved[:, column].sum())}")
        ax.eventplot(events, lineoffsets=offsets, linelengths=0.75, linewidths=0.9,
                     colors=colours)  # fmt: skip
        ax.set_yticks(offsets, [label for label, _ in labelled])
        ax.set_ylim(-0.6, len(labelled) - 0.4)
        time_axis(ax, first)
        mark_phases(ax, first, label=a == 0)
        ax.set_title(f"{uav} — solves: " + ", ".join(titles), loc="left", fontsize="medium")
    for ax in axes[:-1]:
        ax.set_xlabel("")
    fig.suptitle("Triggered instants — " + " vs ".join(label for label, _ in labelled))
    return fig
