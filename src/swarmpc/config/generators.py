"""Formation shapes and communication topologies generated from a few numbers (docs/method.md).

Pure functions: a shape gives the slot offsets ``(along, left)`` in m of ``n`` UAVs (centred:
they average to zero), a topology gives the links between UAV indices (``i < j``), from the
slots where it needs them. Slot ``k`` belongs to the ``k``-th ``[[uav]]`` entry.

Frame: ``along`` is along the reference heading (positive ahead), ``left`` is across it
(positive to the left).

Shapes (``spacing_m`` = s):

- ``line``   line abreast, UAV 1 leftmost, neighbours s apart;
- ``column`` in trail, UAV 1 in front, s apart;
- ``vee``    a V pointing ahead, slots left to right (UAV 1 at the left wing tip, the apex in
  the middle, at index ``(n - 1) // 2``); neighbours along a wing s apart, each wing swept
  back ``vee_angle_deg`` from line abreast (0: a line; towards 90 the wings close into two
  trails, and the two rank-r slots are ``2 r s cos α`` apart);
- ``box``    a hollow rectangle on an s lattice, as square as possible, slots clockwise from
  the front-left corner; for odd n the last perimeter slot (left side, next to the front-left
  corner) stays empty;
- ``grid``   a filled lattice of ``ceil(sqrt(n))`` columns, rows from the front, left to right,
  the last row (if short) centred;
- ``circle`` a ring with neighbouring slots s apart (radius ``s / (2 sin(π / n))``), UAV 1 in
  front, then counter-clockwise (towards the left).

Topologies: ``chain`` (k — k+1 in UAV order), ``ring`` (chain closed), ``star`` (UAV 1 to all),
``complete`` (every pair), ``grid`` (lattice neighbours by index, ``ceil(sqrt(n))`` columns, the
links of the ``grid`` shape), ``nearest`` (each UAV to its ``neighbours`` nearest slots), and
range links (every pair of slots at most ``range_m`` apart).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

from swarmpc.core.topology import components
from swarmpc.errors import ScenarioError

__all__ = [
    "SHAPES",
    "TOPOLOGIES",
    "closest_pair",
    "shape_offsets",
    "topology_links",
]

Offsets = list[tuple[float, float]]
Links = list[tuple[int, int]]


def _centred(points: Offsets) -> Offsets:
    n = max(len(points), 1)
    ma = math.fsum(p[0] for p in points) / n
    ml = math.fsum(p[1] for p in points) / n
    # Rounded at the nanometre so that a symmetric shape has exact zeros, not 1e-13 residue.
    return [(round(a - ma, 9) + 0.0, round(b - ml, 9) + 0.0) for a, b in points]


def _line(n: int, s: float, angle: float) -> Offsets:
    return [(0.0, -k * s) for k in range(n)]


def _column(n: int, s: float, angle: float) -> Offsets:
    return [(-k * s, 0.0) for k in range(n)]


def _vee(n: int, s: float, angle: float) -> Offsets:
    apex = (n - 1) // 2
    back, side = math.sin(math.radians(angle)), math.cos(math.radians(angle))
    # Rank r from the apex, left of it for k < apex: along −r·s·sin α, left ±r·s·cos α.
    return [(-abs(k - apex) * s * back, (apex - k) * s * side) for k in range(n)]


def _lattice_columns(n: int) -> int:
    return max(1, math.ceil(math.sqrt(n)))


def _grid(n: int, s: float, angle: float) -> Offsets:
    cols = _lattice_columns(n)
    out: Offsets = []
    for k in range(n):
        row, col = divmod(k, cols)
        in_row = min(cols, n - row * cols)
        # A short last row is centred under the full ones.
        shift = (cols - in_row) / 2.0
        out.append((-row * s, -(col + shift) * s))
    return out


def _box_size(n: int) -> tuple[int, int]:
    """Rows and columns (both ≥ 2) of the most square rectangle with ≥ n perimeter slots."""
    slots = max(4, n + n % 2)
    half = slots // 2 + 2  # rows + cols, from 2 (rows + cols) − 4 = slots
    cols = math.ceil(half / 2)
    return half - cols, cols


def _box(n: int, s: float, angle: float) -> Offsets:
    rows, cols = _box_size(n)
    ring: list[tuple[int, int]] = [(0, c) for c in range(cols)]
    ring += [(r, cols - 1) for r in range(1, rows)]
    ring += [(rows - 1, c) for c in range(cols - 2, -1, -1)]
    ring += [(r, 0) for r in range(rows - 2, 0, -1)]
    return [(-r * s, -c * s) for r, c in ring[:n]]


def _circle(n: int, s: float, angle: float) -> Offsets:
    if n == 1:
        return [(0.0, 0.0)]
    radius = s / (2.0 * math.sin(math.pi / n))
    return [
        (radius * math.cos(2 * math.pi * k / n), radius * math.sin(2 * math.pi * k / n))
        for k in range(n)
    ]


_SHAPE_FUNCTIONS: dict[str, Callable[[int, float, float], Offsets]] = {
    "line": _line,
    "vee": _vee,
    "column": _column,
    "box": _box,
    "grid": _grid,
    "circle": _circle,
}
SHAPES = tuple(_SHAPE_FUNCTIONS)
"""Names of the formation shapes."""


def shape_offsets(shape: str, n: int, spacing_m: float, vee_angle_deg: float = 45.0) -> Offsets:
    """Centred slot offsets of ``n`` UAVs in formation ``shape``.

    Parameters
    ----------
    shape
        One of :data:`SHAPES`.
    n
        Number of UAVs (≥ 1).
    spacing_m
        Distance between neighbouring slots s in m (> 0).
    vee_angle_deg
        Sweep of each wing of a ``vee`` behind line abreast, in degrees (0 ≤ α < 90).

    Returns
    -------
    list of (along, left)
        ``n`` offsets in m, averaging to zero, slot ``k`` for the ``k``-th UAV.
    """
    if shape not in _SHAPE_FUNCTIONS:
        raise ValueError(f"unknown shape {shape!r}; expected one of {', '.join(SHAPES)}")
    if n < 1 or not spacing_m > 0:
        raise ValueError(f"need n >= 1 and spacing_m > 0, got n={n}, spacing_m={spacing_m}")
    return _centred(_SHAPE_FUNCTIONS[shape](n, float(spacing_m), float(vee_angle_deg)))


# --- topologies --------------------------------------------------------------------------------


def _chain(n: int) -> Links:
    return [(k, k + 1) for k in range(n - 1)]


def _ring(n: int) -> Links:
    return _chain(n) + ([(0, n - 1)] if n >= 3 else [])


def _star(n: int) -> Links:
    return [(0, k) for k in range(1, n)]


def _complete(n: int) -> Links:
    return [(i, j) for i in range(n) for j in range(i + 1, n)]


def _grid_links(n: int) -> Links:
    cols = _lattice_columns(n)
    links = [(k, k + 1) for k in range(n - 1) if (k + 1) % cols]
    return links + [(k, k + cols) for k in range(n - cols)]


def _nearest(slots: Offsets, k: int) -> Links:
    links: set[tuple[int, int]] = set()
    for i, p in enumerate(slots):
        # Ties broken by UAV order, so the result does not depend on float noise alone.
        others = sorted(
            (j for j in range(len(slots)) if j != i), key=lambda j: (_d(p, slots[j]), j)
        )
        links.update((min(i, j), max(i, j)) for j in others[:k])
    return sorted(links)


def _within(slots: Offsets, range_m: float) -> Links:
    n = len(slots)
    return [(i, j) for i in range(n) for j in range(i + 1, n) if _d(slots[i], slots[j]) <= range_m]


def _d(p: tuple[float, float], q: tuple[float, float]) -> float:
    return math.hypot(p[0] - q[0], p[1] - q[1])


TOPOLOGIES = ("chain", "ring", "star", "complete", "grid", "nearest")
"""Names of the generated topologies (range links are asked for with ``range_m`` instead)."""


def topology_links(
    topology: str | None,
    slots: Sequence[tuple[float, float]],
    *,
    neighbours: int = 2,
    range_m: float | None = None,
) -> Links:
    """Links ``(i, j)``, ``i < j``, between the UAVs of ``slots`` (their offsets, in UAV order).

    Parameters
    ----------
    topology
        One of :data:`TOPOLOGIES`, or ``None`` for range links.
    slots
        Offsets ``(along, left)`` in m of the UAVs.
    neighbours
        k of ``nearest``.
    range_m
        With ``topology=None``: link every pair of slots at most this far apart (m).

    Returns
    -------
    list of (i, j)
        Sorted, without duplicates; not checked for connectivity (see :func:`components`).
    """
    points = [(float(a), float(b)) for a, b in slots]
    n = len(points)
    if topology is None:
        if range_m is None:
            raise ValueError("range links need range_m")
        return _within(points, range_m)
    simple = {"chain": _chain, "ring": _ring, "star": _star, "complete": _complete}
    if topology in simple:
        return sorted(simple[topology](n))
    if topology == "grid":
        return sorted(_grid_links(n))
    if topology == "nearest":
        return _nearest(points, neighbours)
    raise ValueError(f"unknown topology {topology!r}; expected one of {', '.join(TOPOLOGIES)}")


def closest_pair(slots: Sequence[tuple[float, float]]) -> tuple[float, int, int] | None:
    """The smallest distance between two slots (m) and the pair's indices; None for < 2 slots."""
    best: tuple[float, int, int] | None = None
    for i in range(len(slots)):
        for j in range(i + 1, len(slots)):
            d = _d(tuple(slots[i]), tuple(slots[j]))  # type: ignore[arg-type]
            if best is None or d < best[0]:
                best = (d, i, j)
    return best


def check_connected(names: Sequence[str], links: Sequence[tuple[int, int]], how: str) -> None:
    """Raise :class:`ScenarioError` naming ``how`` if ``links`` leave the UAVs in several groups."""
    groups = components(range(len(names)), links)
    if len(groups) > 1:
        shown = " | ".join("{" + ", ".join(names[i] for i in g) + "}" for g in groups[:4])
        raise ScenarioError(
            "communication",
            how,
            f"a topology connecting all UAVs, but it splits them into {len(groups)} groups: "
            f"{shown}; raise neighbours or range_m, or choose another topology",
        )
