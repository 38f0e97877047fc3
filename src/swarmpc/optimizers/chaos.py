"""One-dimensional chaotic maps used by chaotic grey wolf optimization.

The set and parameters are the standard ones of the chaotic-metaheuristics literature, as in
Saremi, Mirjalili and Lewis, "Biogeography-based optimisation with chaos", Neural Computing and
Applications 25, 2014, doi:10.1007/s00521-014-1597-x, and Kohli and Arora, "Chaotic grey wolf
optimization algorithm for constrained optimization problems", Journal of Computational Design
and Engineering 5(4), 2018, doi:10.1016/j.jcde.2017.02.005 (Wang et al. 2020, Table 1).

Every map is a vectorised function ``(...,) -> (...,)`` on values in (0, 1). Two numerical guards
make them safe to iterate for any seed:

* inputs are clipped into ``[LOWER, UPPER] = [1e-9, 1 - 1e-9]``, so ``1/x``, ``arccos`` and the
  like never see a value they cannot take, and outputs lie in that interval too;
* an output that would leave the open interval (LOWER, UPPER) or that equals its input (a fixed
  point; logistic 0.5 -> 1 -> 0; gauss 1/n -> 0) is replaced by the irrational rotation
  ``frac(x + 1/π)`` of the input, so a sequence never collapses onto a constant or onto the
  short cycles that clipped values run into in floating point.

Seeds come from :func:`chaotic_seed`, which also nudges them away from each map's fixed points
and the points that map exactly onto the interval ends (:func:`special_points`).

The maps themselves, their guards and the fast iteration used by CGWO
(:func:`~swarmpc.optimizers.chaos_maps.chaotic_iterates`) live in
:mod:`~swarmpc.optimizers.chaos_maps`; this module holds the seeds, the special points and
:func:`nudge` (whose lookup table the compiled CGWO steps read too: ``CELL`` and the codes).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from swarmpc.optimizers.chaos_maps import (
    PIECEWISE_P,
    RAW_MAPS,
    TENT_PEAK,
    ChaoticMap,
    chebyshev,
    gauss,
    logistic,
    piecewise,
    resolve_map,
    sine,
    tent,
)

__all__ = [
    "CELL",
    "CELL_HIGH",
    "CELL_LOW",
    "CELL_SHIFT",
    "KEEP",
    "MIXED",
    "avoid_table",
    "chaotic_seed",
    "nudge",
    "special_points",
]

# Half-width of the window around each special point that seeds are moved out of.
_NUDGE = 1e-3

# Points that map exactly onto an interval end (and from there onto a fixed point), beyond those
# found numerically below: e.g. logistic 0.5 -> 1 -> 0, 0.25 -> 0.75 (fixed).
_PREIMAGES: dict[ChaoticMap, tuple[float, ...]] = {
    logistic: (0.25, 0.5),
    tent: (TENT_PEAK,),
    sine: (0.5,),
    chebyshev: (0.5, 0.5 * (1.0 - math.sqrt(0.5)), 0.5 * (1.0 + math.sqrt(0.5))),
    piecewise: (PIECEWISE_P, 0.5, 1.0 - PIECEWISE_P),
    gauss: tuple(1.0 / n for n in range(2, 21)),
}


def _fixed_points(raw: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
    """Sign changes of ``raw(x) - x`` on [0.02, 0.98], refined by bisection; shape (K,).

    Besides the fixed points this also finds the jumps of discontinuous maps (gauss at 1/n),
    which are worth avoiding as seeds just the same.
    """
    grid = np.linspace(0.02, 0.98, 20001)
    g = raw(grid) - grid
    cells = np.flatnonzero(np.signbit(g[:-1]) != np.signbit(g[1:]))
    a, b = grid[cells], grid[cells + 1]
    sign_a = np.signbit(raw(a) - a)
    for _ in range(50):
        m = 0.5 * (a + b)
        same = np.signbit(raw(m) - m) == sign_a
        a, b = np.where(same, m, a), np.where(same, b, m)
    return 0.5 * (a + b)


@functools.cache
def _special_table() -> dict[ChaoticMap, np.ndarray]:
    table = {}
    for fn, raw in RAW_MAPS.items():
        points = np.concatenate(([0.0, 1.0], _fixed_points(raw), _PREIMAGES.get(fn, ())))
        table[fn] = np.unique(points)
    return table


def _forbidden(special: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The union of the windows (p - 1e-3, p + 1e-3) as sorted disjoint intervals (starts, ends)."""
    starts, ends = [special[0] - _NUDGE], [special[0] + _NUDGE]
    for p in special[1:]:
        if p - _NUDGE <= ends[-1]:
            ends[-1] = p + _NUDGE
        else:
            starts.append(p - _NUDGE)
            ends.append(p + _NUDGE)
    return np.array(starts), np.array(ends)


# nudge looks values up in a table of cells of width 1e-5 centred on the multiples of 1e-5 from
# -0.002 to 1.002 (so 0 and 1, the commonest values, wolves on a face of the box, lie mid-cell):
# cell j holds the c with floor(c·1e5 + 200.5) = j. A cell is classified once: its values stay,
# or all move to the same window end, or (a cell across a window edge or a window's middle,
# about one value in 3000) they take the exact test.
CELL = 1e-5
CELL_LOW, CELL_HIGH = -2e-3, 1.0 + 2e-3
CELL_SHIFT = 200.5
_CELLS = 100401
KEEP, MIXED = 0, 1  # cell codes; code 2 + 2i is window i's start, 3 + 2i its end
# Cells are widened by this much before they are classified, far more than any rounding error of
# the index computation, so a value is never judged by the wrong cell.
_CELL_MARGIN = 1e-9


def _cell_codes(starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """Per cell, what :func:`nudge` does to the values in it; shape (_CELLS,), uint8 codes.

    ``KEEP``: the cell meets no window. ``2 + 2i`` / ``3 + 2i``: the cell lies inside window i,
    on one side of the point where the nearer end changes, so every value moves to its start /
    end. ``MIXED``: anything else.
    """
    j = np.arange(_CELLS)
    lo = (j - CELL_SHIFT) * CELL - _CELL_MARGIN
    hi = (j + 1 - CELL_SHIFT) * CELL + _CELL_MARGIN
    codes = np.full(_CELLS, MIXED, dtype=np.uint8)
    touching = np.zeros(_CELLS, dtype=np.intp)
    for s, e in zip(starts, ends, strict=True):
        touching += (s < hi) & (e > lo)
    codes[touching == 0] = KEEP
    for i, (s, e) in enumerate(zip(starts, ends, strict=True)):
        alone = (touching == 1) & (s < lo) & (hi < e)
        middle = 0.5 * (s + e)
        if e > 1.0:
            to_start = alone
            to_end = np.zeros_like(alone)
        elif s < 0.0:
            to_start, to_end = np.zeros_like(alone), alone
        else:
            to_start = alone & (hi < middle - _CELL_MARGIN)
            to_end = alone & (lo > middle + _CELL_MARGIN)
        codes[to_start] = 2 + 2 * i
        codes[to_end] = 3 + 2 * i
    return codes


@dataclass(frozen=True, eq=False)
class _Avoid:
    """What :func:`nudge` needs to know about one map's special points."""

    points: np.ndarray
    starts: np.ndarray
    ends: np.ndarray
    codes: np.ndarray
    targets: np.ndarray

    @classmethod
    def of(cls, points: np.ndarray) -> _Avoid:
        starts, ends = _forbidden(points)
        if 2 + 2 * starts.size > np.iinfo(np.uint8).max:
            raise ValueError("too many special points for the nudge table")
        targets = np.concatenate(([np.nan, np.nan], np.column_stack((starts, ends)).ravel()))
        return cls(points, starts, ends, _cell_codes(starts, ends), targets)


@functools.cache
def _avoid(chaotic_map: ChaoticMap | None) -> _Avoid:
    """:func:`avoid_table` of a resolved map, built on first use (the tables of all maps take
    about 0.3 s, which every process would pay at import otherwise)."""
    if chaotic_map is None:
        special = _special_table()
        return _Avoid.of(np.unique(np.concatenate(list(special.values()))))
    points = _special_table().get(chaotic_map)
    return _Avoid.of(np.array([0.0, 1.0]) if points is None else points)


def avoid_table(chaotic_map: str | ChaoticMap | None) -> _Avoid:
    """The windows and the lookup table that :func:`nudge` uses for ``chaotic_map``."""
    return _avoid(None if chaotic_map is None else resolve_map(chaotic_map))


def special_points(chaotic_map: str | ChaoticMap | None = None) -> np.ndarray:
    """Points a seed of ``chaotic_map`` must avoid, sorted; shape (K,).

    They are 0, 1, the fixed points in [0.02, 0.98] (found numerically), and points that map
    exactly onto 0 or 1. ``None`` gives the union over all maps.
    """
    return avoid_table(chaotic_map).points


def nudge(c: ArrayLike, chaotic_map: str | ChaoticMap | None = None) -> np.ndarray:
    """Move values closer than 1e-3 to a special point out of that window; shape (...,).

    Deterministic. The windows (p - 1e-3, p + 1e-3) of all special points p are merged; a value
    inside one moves to its nearer end (never outside [0, 1]), so the result is at least 1e-3
    from every special point. Values already clear of them are returned unchanged (and if no
    value moves, ``c`` itself is returned).
    """
    c = np.asarray(c, dtype=float)
    avoid = avoid_table(chaotic_map)
    return _nudge(c, np.minimum(np.maximum(c, CELL_LOW), CELL_HIGH), avoid)


def _nudge(c: np.ndarray, clipped: np.ndarray, avoid: _Avoid) -> np.ndarray:
    """:func:`nudge` of ``c``, given ``c`` clipped into [CELL_LOW, CELL_HIGH]."""
    cell = clipped * (1.0 / CELL)
    cell += CELL_SHIFT
    code = avoid.codes[cell.astype(np.intp)]
    keep = code == KEEP
    if keep.all():
        return c
    out = np.where(keep, c, avoid.targets[code])
    mixed = code == MIXED
    if mixed.any():
        hit = np.flatnonzero(mixed)
        out.reshape(-1)[hit] = _out_of_windows(c.reshape(-1)[hit], avoid)
    return out


def _out_of_windows(c: np.ndarray, avoid: _Avoid) -> np.ndarray:
    """Values (K,) inside a merged window moved to its nearer end; the others unchanged."""
    i = np.maximum(np.searchsorted(avoid.starts, c, side="right") - 1, 0)
    start, end = avoid.starts[i], avoid.ends[i]
    inside = (c > start) & (c < end)
    to_start = ((c - start < end - c) & (start >= 0.0)) | (end > 1.0)
    return np.where(inside, np.where(to_start, start, end), c)


def chaotic_seed(
    rng: np.random.Generator,
    shape: int | tuple[int, ...],
    chaotic_map: str | ChaoticMap | None = None,
) -> np.ndarray:
    """Draw chaotic seeds c0 ~ U(0.05, 0.95) away from special points; shape ``shape``.

    Parameters
    ----------
    rng
        Source of the draw.
    shape
        Shape of the result.
    chaotic_map
        Map whose special points to avoid (:func:`special_points`); ``None`` avoids those of
        every map.
    """
    return nudge(rng.uniform(0.05, 0.95, size=shape), chaotic_map)
