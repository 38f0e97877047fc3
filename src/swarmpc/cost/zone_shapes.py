"""Signed distance to a polygonal zone in the cost's two scalar forms: plain Python on floats
(inlined into the compiled kernel) and CasADi expressions (the symbolic cost); and the zones'
arrays as the kernel takes them (:class:`ZoneArrays`).

Both compute exactly what :func:`swarmpc.core.zones.polygon_signed_distance` (the numpy
reference) computes: the distance to the nearest edge (the first of equally near ones in vertex
order), the nearest point of the boundary, and the sign by the even-odd rule (positive inside).
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

__all__ = ["ZoneArrays", "polygon_distance_scalar", "polygon_distance_symbolic", "zone_arrays"]


def polygon_distance_scalar(
    px: float, py: float, vertices: np.ndarray, z: int, count: int
) -> tuple[float, float, float]:
    """``(s, qx, qy)``: signed distance (m, positive inside) of ``(px, py)`` to the polygon of
    the first ``count`` vertices of ``vertices[z]`` (``(Z, V, 2)``), and its nearest boundary
    point."""
    best = math.inf
    qx = qy = 0.0
    crossings = 0
    for e in range(count):
        ax = vertices[z, e, 0]
        ay = vertices[z, e, 1]
        nxt = e + 1 if e + 1 < count else 0
        bx = vertices[z, nxt, 0]
        by = vertices[z, nxt, 1]
        ex = bx - ax
        ey = by - ay
        t = ((px - ax) * ex + (py - ay) * ey) / (ex * ex + ey * ey)
        t = min(max(t, 0.0), 1.0)
        cx = ax + t * ex
        cy = ay + t * ey
        dx = cx - px
        dy = cy - py
        d2 = dx * dx + dy * dy
        if d2 < best:
            best = d2
            qx = cx
            qy = cy
        if (ay > py) != (by > py) and px < ax + (py - ay) * ex / ey:
            crossings += 1
    dist = math.sqrt(best)
    return (dist if crossings % 2 == 1 else -dist), qx, qy


def polygon_distance_symbolic(px: Any, py: Any, vertices: np.ndarray) -> tuple[Any, Any, Any]:
    """:func:`polygon_distance_scalar` on CasADi expressions ``px, py`` and a polygon
    ``vertices (V, 2)`` of numbers: ``(s, qx, qy)`` as expressions."""
    import casadi as ca

    best: Any = None
    qx: Any = 0.0
    qy: Any = 0.0
    crossings: Any = 0.0
    pts = np.asarray(vertices, dtype=float).tolist()
    for e, (ax, ay) in enumerate(pts):
        bx, by = pts[(e + 1) % len(pts)]
        ex, ey = bx - ax, by - ay
        t = ca.fmin(ca.fmax(((px - ax) * ex + (py - ay) * ey) / (ex * ex + ey * ey), 0.0), 1.0)
        cx, cy = ax + t * ex, ay + t * ey
        d2 = (cx - px) ** 2 + (cy - py) ** 2
        if best is None:
            best, qx, qy = d2, cx, cy
        else:
            closer = d2 < best
            qx = ca.if_else(closer, cx, qx)
            qy = ca.if_else(closer, cy, qy)
            best = ca.if_else(closer, d2, best)
        if ay != by:  # a horizontal edge never straddles
            straddle = ca.logic_and(py < max(ay, by), py >= min(ay, by))
            crossing = ca.logic_and(straddle, px < ax + (py - ay) * ex / ey)
            crossings = crossings + ca.if_else(crossing, 1.0, 0.0)
    # Floored far below rounding: on the edge itself the square root's derivative is infinite
    # (IPOPT would meet a NaN gradient); the value differs only below 1e-15 m.
    dist = ca.sqrt(ca.fmax(best, 1e-30))
    inside = ca.fmod(crossings, 2.0) == 1.0
    return ca.if_else(inside, dist, -dist), qx, qy


class ZoneArrays(NamedTuple):
    """The zones in the compiled kernel's form (:class:`swarmpc.cost.kernel.KernelData`)."""

    zc: np.ndarray  # (Z, 2) centres at t = 0 (a polygon's bounding-box centre)
    zr: np.ndarray  # (Z,) radii R (a polygon's size, its equivalent radius)
    zs: np.ndarray  # (Z,) safe radii (R + the safe ring's width)
    zv: np.ndarray  # (Z, 2) velocities (zeros: static)
    pv: np.ndarray  # (Z, V, 2) polygon vertices, padded with zeros (a circle's unused)
    pn: np.ndarray  # (Z,) int64 vertex counts (0: a circle)
    zb: np.ndarray  # (Z,) radius around zc that holds the zone (a circle's R)
    zt: np.ndarray  # (A, H) time of each predicted step of each problem (set per call)


def zone_arrays(zones: Any) -> ZoneArrays:
    """:class:`ZoneArrays` of ``zones`` (a :class:`~swarmpc.cost.no_fly.NoFlyZones`; None or
    empty: no zones), ``zt`` empty ``(0, 0)``."""
    n = 0 if zones is None else len(zones)
    velocities = np.zeros((n, 2))
    counts = np.zeros(n, dtype=np.int64)
    outer = np.zeros(n)
    polygons: list[np.ndarray | None] = []
    for z in range(n):
        assert zones is not None
        velocities[z] = zones.velocity(z)
        vertices = zones.polygon(z)
        polygons.append(vertices)
        if vertices is None:
            outer[z] = zones.radii[z]
        else:
            counts[z] = vertices.shape[0]
            outer[z] = float(np.hypot(*(vertices - zones.centers[z]).T).max())
    padded = np.zeros((n, int(counts.max(initial=0)), 2))
    for z, vertices in enumerate(polygons):
        if vertices is not None:
            padded[z, : vertices.shape[0]] = vertices

    def plain(values: np.ndarray | None, shape: tuple[int, ...]) -> np.ndarray:
        return np.zeros(shape) if values is None or n == 0 else np.ascontiguousarray(values, float)

    return ZoneArrays(
        zc=plain(None if zones is None else zones.centers, (0, 2)),
        zr=plain(None if zones is None else zones.radii, (0,)),
        zs=plain(None if zones is None else zones.safe_radii, (0,)),
        zv=velocities,
        pv=padded,
        pn=counts,
        zb=outer,
        zt=np.zeros((0, 0)),
    )
