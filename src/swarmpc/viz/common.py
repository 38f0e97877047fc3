"""Shared pieces of the figure modules: colours, condition names, figure and axes helpers.

Figures are built with :class:`matplotlib.figure.Figure` directly, never through ``pyplot``, so
no global figure state exists, nothing leaks between calls and no GUI backend is needed.
"""

from __future__ import annotations

import os
import secrets
import textwrap
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure, SubFigure
from matplotlib.lines import Line2D
from numpy.typing import NDArray

from swarmpc.io.read import RunData

__all__ = [
    "CONDITION_NAMES",
    "REFERENCE_STYLE",
    "THRESHOLD_STYLE",
    "ZONE_COLOUR",
    "condition_colour",
    "condition_legend_label",
    "draw_angle_band",
    "figure_of",
    "fit_title",
    "log_floor",
    "mark_phases",
    "new_axes",
    "new_figure",
    "ordered_labels",
    "prepare_figure",
    "proxy_line",
    "run_style",
    "save_figure",
    "set_cost_scale",
    "temporary_sibling",
    "time_axis",
    "uav_colour",
    "uav_marker",
    "unwrapped_heading_deg",
]

#: Event-triggered conditions (docs/method.md): label → descriptive name.
CONDITION_NAMES: Mapping[str, str] = {
    "E1": "no_fly",
    "E2": "tracking",
    "E3": "neighbour_state",
    "E4": "distance",
    "E5": "angle",
    "E6": "cost_change",
    "E7": "max_interval",
}

_CONDITION_COLOURS = {
    "E1": "#d62728",
    "E2": "#1f77b4",
    "E3": "#9467bd",
    "E4": "#2ca02c",
    "E5": "#ff7f0e",
    "E6": "#8c564b",
    "E7": "#7f7f7f",
}
_EXTRA_COLOURS = ("#e377c2", "#bcbd22", "#17becf", "#393b79", "#637939")
_UAV_COLOURS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#17becf",
                "#bcbd22", "#7f7f7f", "#d62728",
                # Ten more, darker, so 20 UAVs get 20 distinct colours (markers beyond that).
                "#393b79", "#637939", "#8c6d31", "#843c39", "#7b4173", "#5254a3", "#8ca252",
                "#bd9e39", "#ad494a", "#17606e")  # fmt: skip
_UAV_MARKERS = ("o", "^", "s", "D", "v", "P", "X")
_RUN_COLOURS = ("#000000", "#d95f02", "#1b9e77", "#7570b3", "#e7298a", "#66a61e")
_RUN_LINESTYLES = ("-", "--", ":", "-.")

ZONE_COLOUR = "#17becf"
REFERENCE_STYLE: dict[str, Any] = {"color": "0.25", "linestyle": (0, (6, 3)), "linewidth": 1.2}
THRESHOLD_STYLE: dict[str, Any] = {"color": "#d62728", "linestyle": "--", "linewidth": 1.0}


def uav_colour(index: int) -> str:
    """Colour of the UAV at position ``index`` of the scenario (20 distinct, then repeated)."""
    return _UAV_COLOURS[index % len(_UAV_COLOURS)]


def uav_marker(index: int) -> str:
    """Marker of the UAV at ``index``: with :func:`uav_colour`, distinct for 140 UAVs."""
    return _UAV_MARKERS[(index // len(_UAV_COLOURS)) % len(_UAV_MARKERS)]


def run_style(index: int) -> tuple[str, str | tuple[int, tuple[int, ...]]]:
    """Colour and line style that tell the ``index``-th of several compared runs apart."""
    return _RUN_COLOURS[index % len(_RUN_COLOURS)], _RUN_LINESTYLES[index % len(_RUN_LINESTYLES)]


def condition_colour(label: str) -> str:
    """Colour of a trigger condition label (``"E1"``..``"E7"``; others get a stable colour)."""
    if label in _CONDITION_COLOURS:
        return _CONDITION_COLOURS[label]
    return _EXTRA_COLOURS[sum(map(ord, label)) % len(_EXTRA_COLOURS)]


def condition_legend_label(label: str) -> str:
    """``"E2 tracking"`` for a known label, the label itself otherwise."""
    name = CONDITION_NAMES.get(label)
    return f"{label} {name}" if name else label


def ordered_labels(labels: set[str]) -> list[str]:
    """Known labels in E1..E7 order, then the others alphabetically."""
    known = [label for label in CONDITION_NAMES if label in labels]
    return known + sorted(labels - set(CONDITION_NAMES))


def new_figure(width_in: float, height_in: float) -> Figure:
    """A free-standing figure with constrained layout (no pyplot involved)."""
    return Figure(figsize=(width_in, height_in), layout="constrained")


def new_axes(ax: Axes | None, width_in: float = 7.0, height_in: float = 4.5) -> Axes:
    """``ax`` itself, or the single axes of a new figure."""
    if ax is not None:
        return ax
    return new_figure(width_in, height_in).add_subplot()


def prepare_figure(fig: Figure | None, width_in: float, height_in: float) -> Figure:
    """``fig`` (switched to constrained layout if it has none) or a new figure."""
    if fig is None:
        return new_figure(width_in, height_in)
    if fig.get_layout_engine() is None:
        fig.set_layout_engine("constrained")
    return fig


_TITLE_CHARS_PER_IN = 9.5  # characters of a "large" title per inch, roughly


def fit_title(ax: Axes, text: str, **style: Any) -> None:
    """Set a title on ``ax`` that stays inside the canvas: a title wider than the axes is
    broken after its " — " (and wrapped), so constrained layout can make room for it."""
    fig = figure_of(ax)
    size = style.get("fontsize", "large")
    scale = 1.2 if size == "medium" else 1.0
    per_line = max(20, int(0.85 * fig.get_figwidth() * _TITLE_CHARS_PER_IN * scale))
    if len(text) > per_line:
        parts = text.split(" — ", 1)
        text = "\n".join(textwrap.fill(part, per_line) for part in parts)
    ax.set_title(text, **style)


def figure_of(ax: Axes) -> Figure:
    """The top-level figure holding ``ax`` (also when ``ax`` sits in a sub-figure)."""
    holder: Figure | SubFigure | None = ax.get_figure()
    while isinstance(holder, SubFigure):
        holder = holder.get_figure()
    if not isinstance(holder, Figure):
        raise ValueError("the axes do not belong to a figure")
    return holder


def unwrapped_heading_deg(run: RunData) -> NDArray[np.float64]:
    """Yaw angle ``(T, A)`` in degrees, unwrapped over time so a turn shows no 360° jumps."""
    return np.degrees(np.unwrap(run.heading, axis=0))


def mark_phases(ax: Axes, run: RunData, label: bool = True) -> None:
    """Mark phase boundaries on a time axis; with ``label``, name the phases above the axes.

    Names go on a secondary x axis at the top, so they never collide with the data or title.
    """
    if not run.phases:
        return
    for phase in run.phases[1:]:
        ax.axvline(phase.start_s, color="0.6", linestyle=":", linewidth=0.9, zorder=0)
    if label:
        top = ax.secondary_xaxis("top")
        top.set_xticks(
            [0.5 * (p.start_s + p.end_s) for p in run.phases], [p.name for p in run.phases]
        )
        top.tick_params(axis="x", length=0, labelsize="small", colors="0.35")


def draw_angle_band(ax: Axes, threshold_rad: float) -> float:
    """Shade the band ±ε_β (degrees) on a bearing-error axes; return ε_β in degrees."""
    threshold = float(np.degrees(threshold_rad))
    ax.axhspan(-threshold, threshold, color=THRESHOLD_STYLE["color"], alpha=0.15, linewidth=0,
               label=rf"$\pm\varepsilon_\beta$ = ±{threshold:.2g}°")  # fmt: skip
    ax.axhline(threshold, **THRESHOLD_STYLE)
    ax.axhline(-threshold, **THRESHOLD_STYLE)
    return threshold


def set_cost_scale(ax: Axes, decades: float = 1.0) -> None:
    """Log y axis if the plotted positive values span more than ``decades`` decades, else linear.

    A log axis over a narrow range only shows awkward minor labels such as 2.6×10².
    """
    parts = [np.asarray(line.get_ydata(), dtype=float).ravel() for line in ax.get_lines()]
    values = np.concatenate(parts) if parts else np.zeros(0)
    values = values[np.isfinite(values)]
    if values.size and values.min() > 0 and values.max() / values.min() > 10.0**decades:
        ax.set_yscale("log")


def log_floor(*series: NDArray[np.float64]) -> float:
    """The value a log axis draws zeros at: half the smallest positive value of ``series``.

    The axis then reaches down to the data's own minimum (a centre error of 4e-4 m is shown,
    not cut at a fixed centimetre); 1e-9 when nothing is positive.
    """
    values = np.concatenate([np.asarray(s, dtype=float).ravel() for s in series])
    positive = values[np.isfinite(values) & (values > 0)]
    return 0.5 * float(positive.min()) if positive.size else 1e-9


def proxy_line(**style: Any) -> Line2D:
    """An invisible line used only as a legend entry."""
    return Line2D([], [], **style)


def time_axis(ax: Axes, run_or_time: RunData | Sequence[float]) -> None:
    """Label a time axis and fit its limits to the run."""
    time = run_or_time.time_s if isinstance(run_or_time, RunData) else np.asarray(run_or_time)
    ax.set_xlabel("time (s)")
    if len(time) > 1:
        ax.set_xlim(float(time[0]), float(time[-1]))
    ax.grid(True, alpha=0.3)


def temporary_sibling(path: Path) -> Path:
    """An unused hidden name next to ``path`` with the same suffix, for an atomic write.

    Unlike :func:`tempfile.mkstemp` the file is created by the writer, so it gets the usual
    permissions (umask) rather than owner-only ones.
    """
    while True:
        candidate = path.with_name(f".{path.stem}.{secrets.token_hex(4)}.tmp{path.suffix}")
        if not candidate.exists():
            return candidate


def save_figure(fig: Figure, path: Path, dpi: int = 120) -> Path:
    """Write ``fig`` as PNG atomically: a temporary file in the same folder, then a rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = temporary_sibling(path)
    try:
        fig.savefig(temporary, dpi=dpi, format="png")
        os.replace(temporary, path)
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise
    return path
