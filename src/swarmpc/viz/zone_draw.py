"""Drawing no-fly zones: circles and polygons, filled, with their safe ring dotted; a moving zone
where it is at a given time (on a ground track: when the UAVs came closest to it), with faint
outlines of where it was over the run (its swept trace)."""

from __future__ import annotations

import numpy as np
from matplotlib import patheffects
from matplotlib.axes import Axes
from matplotlib.patches import Polygon

from swarmpc.io.read import Zone
from swarmpc.viz.common import ZONE_COLOUR

__all__ = ["ZonePatches", "closest_time_s", "draw_zone", "zone_bounds"]

TRACE_OUTLINES = 6
"""Faint outlines of a moving zone's earlier places on a ground track."""


class ZonePatches:
    """The patches of one zone (its area and its safe ring), movable to any time and origin
    (:meth:`place`): the animation moves them frame by frame."""

    def __init__(self, ax: Axes, zone: Zone, scale: float, label: bool) -> None:
        self.zone = zone
        self.scale = scale
        self.inner = Polygon(zone.outline(0.0) * scale, closed=True, facecolor=ZONE_COLOUR,
                             alpha=0.35, edgecolor=ZONE_COLOUR, linewidth=1.2, zorder=3,
                             label="no-fly zone" if label else None)  # fmt: skip
        self.outer = Polygon(self._ring(0.0) * scale, closed=True, fill=False,
                             edgecolor=ZONE_COLOUR, linestyle=":", linewidth=1.4, zorder=3,
                             label="safe ring" if label else None)  # fmt: skip
        ax.add_patch(self.inner)
        ax.add_patch(self.outer)

    def _ring(self, time_s: float) -> np.ndarray:
        return self.zone.outline(time_s, self.zone.safe_radius - self.zone.radius)

    def place(self, time_s: float, origin: np.ndarray | None = None) -> None:
        """Show the zone where it is at ``time_s``, in coordinates relative to ``origin`` (m)."""
        shift = np.zeros(2) if origin is None else origin
        self.inner.set_xy((self.zone.outline(time_s) - shift) * self.scale)
        self.outer.set_xy((self._ring(time_s) - shift) * self.scale)


def draw_zone(
    ax: Axes,
    zone: Zone,
    time_s: float,
    scale: float = 1.0,
    origin: np.ndarray | None = None,
    label: bool = False,
    trace: tuple[float, float] | None = None,
) -> ZonePatches:
    """Draw ``zone`` at ``time_s`` (scaled by ``scale``, relative to ``origin`` m). A moving
    zone with ``trace = (start_s, end_s)`` also gets faint outlines of where it was over that
    interval, the dashed path of its centre, an arrow of its motion and the time it is drawn
    at."""
    patches = ZonePatches(ax, zone, scale, label)
    patches.place(time_s, origin)
    if zone.moving and trace is not None and trace[1] > trace[0]:
        # The trace over a window around time_s: the zone's motion by 3 sizes either way
        # (a zone that drifts for the whole run would stretch the plot far beyond the tracks).
        half = (3.0 * zone.radius + zone.safe_radius) / float(np.hypot(*zone.velocity))
        trace = (max(trace[0], time_s - half), min(trace[1], time_s + half))
        shift = np.zeros(2) if origin is None else origin
        for t in np.linspace(trace[0], trace[1], TRACE_OUTLINES):
            ax.add_patch(Polygon((zone.outline(float(t)) - shift) * scale, closed=True,
                                 fill=False, edgecolor=ZONE_COLOUR, alpha=0.35, linewidth=0.8,
                                 linestyle="--"))  # fmt: skip
        path = np.stack([zone.centre + zone.shift(t) for t in trace]) - shift
        ax.plot(*(path * scale).T, color=ZONE_COLOUR, alpha=0.5, linewidth=0.9, linestyle="--")
        here = zone.centre + zone.shift(time_s) - shift
        step = zone.velocity / float(np.hypot(*zone.velocity)) * 1.5 * zone.radius
        arrow = {"arrowstyle": "-|>", "color": ZONE_COLOUR, "linewidth": 1.4}
        ax.annotate("", xy=tuple((here + step) * scale), xytext=tuple(here * scale),
                    arrowprops=arrow, annotation_clip=True)  # fmt: skip
        ax.annotate(f"zone at t = {time_s:.0f} s", tuple(here * scale), xytext=(-6, 8),
                    textcoords="offset points", fontsize="x-small", color="0.15", zorder=8,
                    ha="right", va="bottom",
                    path_effects=[patheffects.withStroke(linewidth=2.5, foreground="white")],
                    annotation_clip=True)  # fmt: skip
    return patches


def closest_time_s(zone: Zone, positions: np.ndarray, times: np.ndarray) -> float:
    """The time (s) at which any UAV came closest to (or deepest into) a moving zone, from
    positions ``(T, A, 2)`` m at ``times (T,)`` s (the start for a static zone)."""
    if not zone.moving or positions.shape[0] == 0:
        return float(times[0]) if len(times) else 0.0
    signed = zone.signed_distance(positions, times[:, None])  # (T, A)
    return float(times[int(np.argmax(signed.max(axis=1)))])


def zone_bounds(zone: Zone, start_s: float, end_s: float) -> np.ndarray:
    """Corners ``(2, 2)`` (m) of a box holding the zone's safe ring from ``start_s`` to
    ``end_s``."""
    ring = zone.safe_radius - zone.radius
    points = np.concatenate([zone.outline(start_s, ring), zone.outline(end_s, ring)])
    return np.stack((points.min(axis=0), points.max(axis=0)))
