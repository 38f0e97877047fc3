"""Geometry of no-fly zones: circles and simple polygons, static or moving at constant velocity.

A zone's **signed distance** s(p) is the distance from a point p to the zone's boundary,
positive inside and negative outside (a circle of centre c and radius R: ``s = R − |p − c|``;
a polygon: the distance to its nearest edge, positive when the point is inside by the even-odd
rule; a point on an edge has s = 0 and counts as inside). A moving zone translates at its
velocity v from t = 0: at time t it is the zone of t = 0 shifted by ``v t``, so
``s(p, t) = s₀(p − v t)``.

These functions are the numpy reference used by the configuration checks, the metrics and the
figures; the cost (:mod:`swarmpc.cost.no_fly`), its compiled kernel and its symbolic form
compute the same signed distance.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

__all__ = [
    "bounding_circle",
    "circle_signed_distance",
    "equivalent_radius",
    "polygon_area",
    "polygon_problem",
    "polygon_signed_distance",
    "segments_cross",
]


def polygon_area(vertices: np.ndarray) -> float:
    """Signed area (m², positive counter-clockwise) of a closed polygon ``vertices (V, 2)``."""
    x, y = vertices[:, 0], vertices[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def _orient(a: Sequence[float], b: Sequence[float], c: Sequence[float]) -> float:
    return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])


def _on_segment(a: Sequence[float], b: Sequence[float], c: Sequence[float]) -> bool:
    """Whether c, collinear with a-b, lies within the segment's bounding box."""
    return min(a[0], b[0]) <= c[0] <= max(a[0], b[0]) and min(a[1], b[1]) <= c[1] <= max(a[1], b[1])


def segments_cross(
    a: Sequence[float], b: Sequence[float], c: Sequence[float], d: Sequence[float]
) -> bool:
    """Whether the closed segments a-b and c-d share a point (touching and overlap count)."""
    o1, o2, o3, o4 = _orient(a, b, c), _orient(a, b, d), _orient(c, d, a), _orient(c, d, b)
    if ((o1 > 0 > o2) or (o1 < 0 < o2)) and ((o3 > 0 > o4) or (o3 < 0 < o4)):
        return True
    return (
        (o1 == 0 and _on_segment(a, b, c))
        or (o2 == 0 and _on_segment(a, b, d))
        or (o3 == 0 and _on_segment(c, d, a))
        or (o4 == 0 and _on_segment(c, d, b))
    )


def polygon_problem(vertices: Sequence[Sequence[float]]) -> tuple[int | None, str] | None:
    """What is wrong with a polygon given as its vertices in order (the last joined to the
    first), or None for a simple polygon of non-zero area.

    Returns
    -------
    tuple or None
        ``(index, expected)``: the index of the first offending vertex (None: the whole
        polygon) and what was expected, for an error message.
    """
    points = [tuple(map(float, p)) for p in vertices]
    n = len(points)
    if n < 3:
        return None, "at least 3 vertices [x, y]"
    for k in range(n):
        if points[k] in points[:k]:
            return k, f"a vertex not repeated (it is vertex {points.index(points[k])})"
    edges = [(points[k], points[(k + 1) % n]) for k in range(n)]
    for k in range(n):
        for m in range(k + 1, n):
            if m == k + 1 or (k == 0 and m == n - 1):
                # Neighbouring edges share a vertex; they must not fold back over each other.
                shared = points[m] if m == k + 1 else points[0]
                far_a = edges[k][0] if m == k + 1 else edges[m][0]
                far_b = edges[m][1] if m == k + 1 else edges[k][1]
                if _orient(far_a, shared, far_b) == 0 and (
                    _on_segment(shared, far_a, far_b) or _on_segment(shared, far_b, far_a)
                ):
                    return m, "edges that do not fold back over each other"
                continue
            if segments_cross(*edges[k], *edges[m]):
                return None, (f"a simple polygon (edges do not cross; edge {k} meets edge {m})")
    area = abs(polygon_area(np.asarray(points)))
    scale = max(max(abs(c) for p in points for c in p), 1.0)
    if not area > 1e-9 * scale * scale:
        return None, "a polygon of non-zero area"
    return None


def circle_signed_distance(points: np.ndarray, center: np.ndarray, radius: float) -> np.ndarray:
    """``R − |p − c|`` of points ``(..., 2)`` (m): positive inside, shape ``(...)``."""
    return radius - np.hypot(points[..., 0] - center[0], points[..., 1] - center[1])


def polygon_signed_distance(
    points: np.ndarray, vertices: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Signed distance of points to a simple polygon, and the nearest boundary point.

    Parameters
    ----------
    points
        Shape ``(..., 2)``, m.
    vertices
        The polygon, ``(V, 2)`` m, in order (either orientation).

    Returns
    -------
    signed, nearest
        ``(...)``: the distance to the nearest edge, positive inside (even-odd rule) and 0 on
        an edge; ``(..., 2)``: the nearest point of the boundary (of the first nearest edge in
        vertex order when several are equally near).
    """
    a = np.asarray(vertices, dtype=float)
    b = np.roll(a, -1, axis=0)
    px = points[..., None, 0]
    py = points[..., None, 1]
    ex, ey = b[:, 0] - a[:, 0], b[:, 1] - a[:, 1]
    rx, ry = px - a[:, 0], py - a[:, 1]
    t = np.clip((rx * ex + ry * ey) / (ex * ex + ey * ey), 0.0, 1.0)
    qx, qy = a[:, 0] + t * ex, a[:, 1] + t * ey
    dx, dy = qx - px, qy - py
    d2 = dx * dx + dy * dy  # (..., V)
    best = np.argmin(d2, axis=-1)[..., None]
    dist = np.sqrt(np.take_along_axis(d2, best, -1)[..., 0])
    nearest = np.stack(
        (np.take_along_axis(qx, best, -1)[..., 0], np.take_along_axis(qy, best, -1)[..., 0]),
        axis=-1,
    )
    # Even-odd rule: edges whose y-range holds py (half-open) and cross to the right of px.
    straddle = (a[:, 1] > py) != (b[:, 1] > py)
    safe_ey = np.where(straddle, ey, 1.0)
    cross_x = a[:, 0] + (py - a[:, 1]) * ex / safe_ey
    crossings = (straddle & (px < cross_x)).sum(axis=-1)
    inside = crossings % 2 == 1
    return np.where(inside, dist, -dist), nearest


def bounding_circle(vertices: np.ndarray) -> tuple[np.ndarray, float]:
    """A circle holding the polygon: the centre of its bounding box and the largest vertex
    distance from it (m)."""
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    centre = 0.5 * (lo + hi)
    return centre, float(np.hypot(*(vertices - centre).T).max())


def equivalent_radius(vertices: np.ndarray) -> float:
    """``sqrt(|A| / π)`` (m): the radius of the circle of the polygon's area, its size scale."""
    return math.sqrt(abs(polygon_area(np.asarray(vertices, dtype=float))) / math.pi)
