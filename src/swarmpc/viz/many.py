"""Drawing many series readably: one line each for a few, a summary for many.

With more than :data:`MANY` UAVs or links, a line per series is an unreadable tangle (and a
legend taller than the figure), so :func:`draw_series` draws the median, the envelope (min to
max at each time) and the few worst series highlighted and named instead. Legends go outside
the axes (:func:`legend_outside`), so they never cover a curve or the title.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from numpy.typing import NDArray

from swarmpc.viz.common import figure_of, proxy_line

__all__ = [
    "HIGHLIGHT_COLOURS",
    "MANY",
    "WORST",
    "deviation_score",
    "draw_series",
    "is_many",
    "legend_outside",
    "limit_handle",
    "worst_columns",
]

#: Up to this many series get a line each; beyond, the median, envelope and worst few.
MANY = 10
#: How many of the worst series are highlighted in a summary.
WORST = 3
HIGHLIGHT_COLOURS = ("#d62728", "#1f77b4", "#ff7f0e")
_SMALL_CHARS_PER_IN = 13.0  # characters of "small" legend text per inch, roughly
_ENVELOPE: dict[str, Any] = {"color": "0.55", "alpha": 0.3, "linewidth": 0}


def is_many(count: int) -> bool:
    """Whether ``count`` series are summarised rather than drawn one by one."""
    return count > MANY


def worst_columns(score: NDArray[np.float64], count: int = WORST) -> list[int]:
    """Indices of the ``count`` largest finite scores, largest first."""
    score = np.where(np.isfinite(score), score, -np.inf)
    order = np.argsort(-score, kind="stable")
    return [int(k) for k in order[:count] if np.isfinite(score[k])]


def deviation_score(values: NDArray[np.float64]) -> NDArray[np.float64]:
    """Mean absolute distance of each column of ``values (T, N)`` from the row median, ``(N,)``."""
    with np.errstate(all="ignore"):
        median = np.nanmedian(values, axis=1, keepdims=True)
        return np.asarray(np.nanmean(np.abs(values - median), axis=0))


def draw_series(
    ax: Axes,
    time: NDArray[np.float64],
    values: NDArray[np.float64],
    names: Sequence[str],
    colour: Callable[[int], str],
    *,
    score: NDArray[np.float64] | None = None,
    highlight: Sequence[int] | None = None,
    linewidth: float = 1.2,
    **style: Any,
) -> None:
    """Draw the columns of ``values (T, N)`` against ``time (T,)``, labelled by ``names``.

    With at most :data:`MANY` columns, a line each in ``colour(k)``. With more: the envelope
    (grey band, NaN ignored), the median (black) and the :data:`WORST` columns with the largest
    ``score`` (default: :func:`deviation_score`) or the given ``highlight`` columns, each
    named in the legend.
    """
    count = values.shape[1]
    if not is_many(count):
        for k in range(count):
            ax.plot(time, values[:, k], color=colour(k), linewidth=linewidth, label=names[k],
                    **style)  # fmt: skip
        return
    # Rows with no finite value at all (nobody solved) stay gaps instead of warnings.
    finite: NDArray[np.bool_] = np.asarray(np.isfinite(values).any(axis=1))
    filled = np.where(finite[:, None], values, 0.0)
    with np.errstate(all="ignore"):
        low, high, median = (np.nanmin(filled, axis=1), np.nanmax(filled, axis=1),
                             np.nanmedian(filled, axis=1))  # fmt: skip
    low, high, median = (np.where(finite, v, np.nan) for v in (low, high, median))
    ax.fill_between(time, low, high, label=f"min–max of {count}", **_ENVELOPE)
    ax.plot(time, median, color="black", linewidth=1.4, label="median", **style)
    if highlight is None:
        highlight = worst_columns(deviation_score(values) if score is None else score)
    for rank, k in enumerate(highlight):
        ax.plot(time, values[:, k], color=HIGHLIGHT_COLOURS[rank % len(HIGHLIGHT_COLOURS)],
                linewidth=1.1, label=names[k], **style)  # fmt: skip


def legend_outside(
    ax: Axes,
    handles: Sequence[Artist] | None = None,
    labels: Sequence[str] | None = None,
    *,
    where: str = "below",
    title: str | None = None,
) -> None:
    """A legend outside the axes: below them (the default), or on the right (``"right"``).

    A figure legend placed "outside" by constrained layout takes its own space, so it never
    covers a curve or the title; below, the plot keeps the figure's whole width, and the number
    of columns follows the longest label so the legend stays within the canvas. Entries come
    from ``ax`` unless given.
    """
    if handles is None:
        handles, labels = ax.get_legend_handles_labels()
    elif labels is None:
        labels = [str(h.get_label()) for h in handles]
    if not handles:
        return
    fig: Figure = figure_of(ax)
    labels = list(labels or [])
    if where == "below":
        longest = max(len(label) for label in labels) if labels else 10
        per_row = int(fig.get_figwidth() * _SMALL_CHARS_PER_IN / (longest + 5))
        ncols = max(1, min(len(handles), 6, per_row))
        fig.legend(handles, labels, loc="outside lower center", ncols=ncols, fontsize="small",
                   title=title)  # fmt: skip
    else:
        ncols = 1 if len(handles) <= 14 else 2
        fig.legend(handles, labels, loc="outside right upper", ncols=ncols, fontsize="small",
                   title=title)  # fmt: skip


def limit_handle() -> Artist:
    """Legend entry for dotted input limits."""
    return proxy_line(color="0.4", linestyle=":", label="limit")
