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
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
from numpy.typing import ArrayLike

__all__ = [
    "CHAOTIC_MAPS",
    "LOWER",
    "UPPER",
    "ChaoticMap",
    "chaotic_seed",
    "chaotic_sequence",
    "chebyshev",
    "circle",
    "fast_map",
    "gauss",
    "iterative",
    "logistic",
    "nudge",
    "piecewise",
    "sine",
    "singer",
    "sinusoidal",
    "special_points",
    "tent",
]

ChaoticMap = Callable[[np.ndarray], np.ndarray]

LOWER = 1e-9
UPPER = 1.0 - 1e-9

# An irrational shift, so that a replaced value bears no simple relation to the fixed point or
# interval end it came from (a rational shift could map one special point onto another).
_REINJECT_SHIFT = 1.0 / math.pi
# Half-width of the window around each special point that seeds are moved out of.
_NUDGE = 1e-3

_TENT_PEAK = 0.7
_CHEBYSHEV_ORDER = 4
_CIRCLE_A, _CIRCLE_B = 0.5, 0.2
_ITERATIVE_A = 0.7
_PIECEWISE_P = 0.4
_SINGER_MU = 1.07
_SINUSOIDAL_A = 2.3
# The sinusoidal map has a superstable fixed point at 0 whose basin is everything outside
# (0.44208, 0.92841) (the unstable fixed point and its other preimage); about half of all seeds
# in (0, 1) fall into it. Inputs outside the basin are first folded into [0.45, 0.92] by
# x -> 0.45 + 0.47 x. The chaotic attractor itself is [0.4870, 0.9194].
_SINUSOIDAL_BASIN = (0.44209, 0.92841)
_SINUSOIDAL_FOLD = (0.45, 0.47)


def _inside(x: ArrayLike) -> np.ndarray:
    return np.minimum(np.maximum(np.asarray(x, dtype=float), LOWER), UPPER)


def _keep(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Return ``y`` where it is a usable next value, else a deterministic fresh one.

    Usable: strictly inside (LOWER, UPPER) and different from ``x``. Otherwise (a fixed point;
    a value that fell onto or past an interval end, as logistic 0.5 -> 1 or gauss 1/n -> 0;
    NaN) the value becomes ``frac(x + 1/π)``. Exact equality suffices for fixed points: near an
    unstable one rounding errors grow, so a value that stays put sits exactly on it. Replacing
    rather than clipping matters: in floating point, clipped values re-enter the map at the same
    bound every time, and e.g. the gauss map then runs into a short cycle.
    """
    ok = (y > LOWER) & (y < UPPER) & (y != x)
    if ok.all():
        return y
    return np.where(ok, y, _inside(np.mod(x + _REINJECT_SHIFT, 1.0)))


def _logistic(x: np.ndarray) -> np.ndarray:
    return 4.0 * x * (1.0 - x)


def _tent(x: np.ndarray) -> np.ndarray:
    return np.where(x < _TENT_PEAK, x / _TENT_PEAK, (1.0 - x) / (1.0 - _TENT_PEAK))


def _sine(x: np.ndarray) -> np.ndarray:
    return np.sin(np.pi * x)


def _chebyshev(x: np.ndarray) -> np.ndarray:
    return 0.5 * (np.cos(_CHEBYSHEV_ORDER * np.arccos(2.0 * x - 1.0)) + 1.0)


def _circle(x: np.ndarray) -> np.ndarray:
    return np.mod(x + _CIRCLE_B - (_CIRCLE_A / (2.0 * np.pi)) * np.sin(2.0 * np.pi * x), 1.0)


def _gauss(x: np.ndarray) -> np.ndarray:
    return np.mod(1.0 / x, 1.0)


def _iterative(x: np.ndarray) -> np.ndarray:
    return 0.5 * (np.sin(_ITERATIVE_A * np.pi / x) + 1.0)


def _piecewise(x: np.ndarray) -> np.ndarray:
    p = _PIECEWISE_P
    return np.where(
        x < p,
        x / p,
        np.where(
            x < 0.5,
            (x - p) / (0.5 - p),
            np.where(x < 1.0 - p, (1.0 - p - x) / (0.5 - p), (1.0 - x) / p),
        ),
    )


def _singer(x: np.ndarray) -> np.ndarray:
    return _SINGER_MU * (x * (7.86 + x * (-23.31 + x * (28.75 - 13.302875 * x))))


def _sinusoidal(x: np.ndarray) -> np.ndarray:
    lo, hi = _SINUSOIDAL_BASIN
    x = np.where((x < lo) | (x > hi), _SINUSOIDAL_FOLD[0] + _SINUSOIDAL_FOLD[1] * x, x)
    return _SINUSOIDAL_A * x * x * np.sin(np.pi * x)


def logistic(x: ArrayLike) -> np.ndarray:
    """Logistic map ``x+ = 4 x (1 - x)``; input and output shape (...,)."""
    x = _inside(x)
    return _keep(x, _logistic(x))


def tent(x: ArrayLike) -> np.ndarray:
    """Tent map ``x+ = x/0.7`` for ``x < 0.7``, else ``(10/3)(1 - x)``; shape (...,)."""
    x = _inside(x)
    return _keep(x, _tent(x))


def sine(x: ArrayLike) -> np.ndarray:
    """Sine map ``x+ = sin(π x)``; shape (...,)."""
    x = _inside(x)
    return _keep(x, _sine(x))


def chebyshev(x: ArrayLike) -> np.ndarray:
    """Chebyshev map of order k = 4 on (0, 1); shape (...,).

    With ``x' = 2x - 1`` in [-1, 1], ``x+ = (cos(4 arccos x') + 1) / 2``: the classical map
    ``x'+ = cos(k arccos x')`` carried over to the unit interval.
    """
    x = _inside(x)
    return _keep(x, _chebyshev(x))


def circle(x: ArrayLike) -> np.ndarray:
    """Circle map ``x+ = mod(x + 0.2 - (0.5/2π) sin 2πx, 1)``; shape (...,)."""
    x = _inside(x)
    return _keep(x, _circle(x))


def gauss(x: ArrayLike) -> np.ndarray:
    """Gauss (mouse) map ``x+ = mod(1/x, 1)``; shape (...,).

    The paper's rule ``0 -> 0`` never applies: inputs are clipped to at least ``LOWER`` first.
    """
    x = _inside(x)
    return _keep(x, _gauss(x))


def iterative(x: ArrayLike) -> np.ndarray:
    """Iterative map ``x+ = (sin(0.7π / x) + 1) / 2``; shape (...,).

    The classical map ``sin(aπ/x)`` with a = 0.7, its range [-1, 1] rescaled onto (0, 1).
    """
    x = _inside(x)
    return _keep(x, _iterative(x))


def piecewise(x: ArrayLike) -> np.ndarray:
    """Piecewise linear chaotic map with P = 0.4; shape (...,).

    ``x/P`` on [0, P), ``(x - P)/(0.5 - P)`` on [P, 0.5), ``(1 - P - x)/(0.5 - P)`` on
    [0.5, 1 - P), ``(1 - x)/P`` on [1 - P, 1).
    """
    x = _inside(x)
    return _keep(x, _piecewise(x))


def singer(x: ArrayLike) -> np.ndarray:
    """Singer map ``x+ = μ(7.86x - 23.31x² + 28.75x³ - 13.302875x⁴)``, μ = 1.07; shape (...,)."""
    x = _inside(x)
    return _keep(x, _singer(x))


def sinusoidal(x: ArrayLike) -> np.ndarray:
    """Sinusoidal map ``x+ = 2.3 x² sin(π x)``; shape (...,).

    Inputs outside the basin (0.44209, 0.92841) of the chaotic attractor would decay onto the
    superstable fixed point 0; they are first folded into it by ``x -> 0.45 + 0.47 x``. Outputs
    therefore lie in [0.487, 0.920]: this map explores only that part of the unit interval.
    """
    x = _inside(x)
    return _keep(x, _sinusoidal(x))


CHAOTIC_MAPS: Mapping[str, ChaoticMap] = MappingProxyType(
    {
        "logistic": logistic,
        "tent": tent,
        "sine": sine,
        "chebyshev": chebyshev,
        "circle": circle,
        "gauss": gauss,
        "mouse": gauss,
        "iterative": iterative,
        "piecewise": piecewise,
        "singer": singer,
        "sinusoidal": sinusoidal,
    }
)
"""The chaotic maps by name; ``"mouse"`` is another name of ``"gauss"``."""

_RAW: dict[ChaoticMap, Callable[[np.ndarray], np.ndarray]] = {
    logistic: _logistic,
    tent: _tent,
    sine: _sine,
    chebyshev: _chebyshev,
    circle: _circle,
    gauss: _gauss,
    iterative: _iterative,
    piecewise: _piecewise,
    singer: _singer,
    sinusoidal: _sinusoidal,
}


def _unchecked(raw: Callable[[np.ndarray], np.ndarray]) -> ChaoticMap:
    def step(x: np.ndarray) -> np.ndarray:
        return _keep(x, raw(x))

    return step


_FAST: dict[ChaoticMap, ChaoticMap] = {fn: _unchecked(raw) for fn, raw in _RAW.items()}
_PUBLIC: dict[ChaoticMap, ChaoticMap] = {fast: fn for fn, fast in _FAST.items()}


def fast_map(chaotic_map: str | ChaoticMap) -> ChaoticMap:
    """The same map without clipping its input, for hot loops whose values are already inside
    [LOWER, UPPER] (outputs of a map, or of :func:`nudge`); shape (...,) in and out."""
    fn = _resolve(chaotic_map)
    return _FAST.get(fn, fn)


# Points that map exactly onto an interval end (and from there onto a fixed point), beyond those
# found numerically below: e.g. logistic 0.5 -> 1 -> 0, 0.25 -> 0.75 (fixed).
_PREIMAGES: dict[ChaoticMap, tuple[float, ...]] = {
    logistic: (0.25, 0.5),
    tent: (_TENT_PEAK,),
    sine: (0.5,),
    chebyshev: (0.5, 0.5 * (1.0 - math.sqrt(0.5)), 0.5 * (1.0 + math.sqrt(0.5))),
    piecewise: (_PIECEWISE_P, 0.5, 1.0 - _PIECEWISE_P),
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


def _special_table() -> dict[ChaoticMap, np.ndarray]:
    table = {}
    for fn, raw in _RAW.items():
        points = np.concatenate(([0.0, 1.0], _fixed_points(raw), _PREIMAGES.get(fn, ())))
        table[fn] = np.unique(points)
    return table


_SPECIAL = _special_table()
_SPECIAL_ALL = np.unique(np.concatenate(list(_SPECIAL.values())))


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


def _near_table(special: np.ndarray) -> np.ndarray:
    """Cells of width 1e-3 on [0, 1] (plus one for 1.0) within one cell of a special point."""
    cells = round(1.0 / _NUDGE)
    near = np.zeros(cells + 2, dtype=bool)
    hits = np.floor(special / _NUDGE).astype(np.intp)
    for offset in (-1, 0, 1):
        near[np.clip(hits + offset, 0, cells + 1)] = True
    return near


@dataclass(frozen=True, eq=False)
class _Avoid:
    """What :func:`nudge` needs to know about one map's special points."""

    points: np.ndarray
    starts: np.ndarray
    ends: np.ndarray
    near: np.ndarray

    @classmethod
    def of(cls, points: np.ndarray) -> _Avoid:
        return cls(points, *_forbidden(points), _near_table(points))


_AVOID = {fn: _Avoid.of(points) for fn, points in _SPECIAL.items()}
_AVOID_ALL = _Avoid.of(_SPECIAL_ALL)
_AVOID_ENDS = _Avoid.of(np.array([0.0, 1.0]))


def _resolve(chaotic_map: str | ChaoticMap) -> ChaoticMap:
    if isinstance(chaotic_map, str):
        try:
            return CHAOTIC_MAPS[chaotic_map]
        except KeyError:
            raise KeyError(
                f"unknown chaotic map {chaotic_map!r}; one of {', '.join(CHAOTIC_MAPS)}"
            ) from None
    return _PUBLIC.get(chaotic_map, chaotic_map)


def special_points(chaotic_map: str | ChaoticMap | None = None) -> np.ndarray:
    """Points a seed of ``chaotic_map`` must avoid, sorted; shape (K,).

    They are 0, 1, the fixed points in [0.02, 0.98] (found numerically), and points that map
    exactly onto 0 or 1. ``None`` gives the union over all maps.
    """
    if chaotic_map is None:
        return _SPECIAL_ALL
    return _AVOID.get(_resolve(chaotic_map), _AVOID_ENDS).points


def nudge(c: ArrayLike, chaotic_map: str | ChaoticMap | None = None) -> np.ndarray:
    """Move values closer than 1e-3 to a special point out of that window; shape (...,).

    Deterministic. The windows (p - 1e-3, p + 1e-3) of all special points p are merged; a value
    inside one moves to its nearer end (never outside [0, 1]), so the result is at least 1e-3
    from every special point. Values already clear of them are returned unchanged.
    """
    c = np.asarray(c, dtype=float)
    avoid = _AVOID_ALL if chaotic_map is None else _AVOID.get(_resolve(chaotic_map), _AVOID_ENDS)
    # Cheap screen first: almost no value is near a special point.
    cell = np.minimum(np.maximum(c, 0.0), 1.0) * (1.0 / _NUDGE)
    if not avoid.near[cell.astype(np.intp)].any():
        return c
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


def chaotic_sequence(chaotic_map: str | ChaoticMap, start: ArrayLike, steps: int) -> np.ndarray:
    """Iterate a map ``steps`` times from ``start``; shape (steps, *start.shape).

    Row k is the (k+1)-th iterate; ``start`` itself is not included.
    """
    fn = _resolve(chaotic_map)
    x = np.asarray(start, dtype=float)
    out = np.empty((steps, *x.shape))
    for k in range(steps):
        x = fn(x)
        out[k] = x
    return out
