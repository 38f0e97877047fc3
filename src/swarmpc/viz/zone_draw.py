"""Drawing no-fly zones: circles and polygons, filled, with their safe ring dotted; a moving zone
where it is at a given time, with faint outlines where it was before (its swept trace)."""

from __future__ import annotations

import numpy as np
from matplotlib.axes import Axes
from matplotlib.patches import Polygon

from swarmpc.io.read import Zone
from swarmpc.viz.common import ZONE_COLOUR

__all__ = ["ZonePatches", "draw_zone", "zone_bounds"]

TRACE_OUTLINES = 6
"""Faint outlines of a moving zone's earlier places on a ground track."""


class ZonePatches:
    """The patches of one zone (its area and its safe ring), movable to any time and origin
    (:meth:`place`): the animation moves them frame by frame."""

    def __init__(self, ax: Axes, zone: Zone, scale: float, label: bool) -> None:
        self.zone = zone
        self.scale = scale
        self.inner = Polygon(zone.outline(0.0) * scale, closed=True, facecolor=ZONE_COLOUR,
                             alpha=0.35, edgecolor=ZONE_COLOUR, linewidth=1.2,
                             label="no-fly zone" if label else None)  # fmt: skip
        self.outer = Polygon(self._ring(0.0) * scale, closed=True, fill=False,
                             edgecolor=ZONE_COLOUR, linestyle=":", linewidth=1.4,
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
    trace_from_s: float | None = None,
) -> ZonePatches:
    """Draw ``zone`` at ``time_s`` (scaled by ``scale``, relative to ``origin`` m); a moving
    zone with ``trace_from_s`` also gets faint outlines of where it was between that time and
    ``time_s`` and an arrow of its motion."""
    patches = ZonePatches(ax, zone, scale, label)
    patches.place(time_s, origin)
    if zone.moving and trace_from_s is not None and time_s > trace_from_s:
        shift = np.zeros(2) if origin is None else origin
        for t in np.linspace(trace_from_s, time_s, TRACE_OUTLINES + 1)[:-1]:
            ax.add_patch(Polygon((zone.outline(float(t)) - shift) * scale, closed=True,
                                 fill=False, edgecolor=ZONE_COLOUR, alpha=0.35, linewidth=0.8,
                                 linestyle="--"))  # fmt: skip
        start = (zone.centre + zone.shift(trace_from_s) - shift) * scale
        end = (zone.centre + zone.shift(time_s) - shift) * scale
        arrow = {"arrowstyle": "->", "color": ZONE_COLOUR, "alpha": 0.8}
        ax.annotate("", xy=tuple(end), xytext=tuple(start), arrowprops=arrow)
    return patches


def zone_bounds(zone: Zone, start_s: float, end_s: float) -> np.ndarray:
    """Corners ``(2, 2)`` (m) of a box holding the zone's safe ring from ``start_s`` to
    ``end_s``."""
    ring = zone.safe_radius - zone.radius
    points = np.concatenate([zone.outline(start_s, ring), zone.outline(end_s, ring)])
    return np.stack((points.min(axis=0), points.max(axis=0)))
