"""One-dimensional chaotic maps, their numerical guards, and fast iteration.

The maps and their parameters are described in :mod:`swarmpc.optimizers.chaos`, which also holds
the seeds and special points; this module holds the maps themselves so that the seed machinery
(which needs the raw maps to find their fixed points) can live beside them without a cycle.

Every map is a vectorised function ``(...,) -> (...,)`` on values in (0, 1), guarded as described
in :mod:`~swarmpc.optimizers.chaos`: inputs are clipped into ``[LOWER, UPPER]``, and an output
that would leave the open interval or that equals its input is replaced by ``frac(x + 1/π)``.
:func:`chaotic_iterates` applies the same guard lazily: it iterates the raw map and checks all
iterates at once, repairing only the (rare) sequences in which the guard fires, which gives the
same values as stepping the guarded map.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from types import MappingProxyType

import numpy as np
from numpy.typing import ArrayLike

__all__ = [
    "CHAOTIC_MAPS",
    "LOWER",
    "PIECEWISE_P",
    "RAW_MAPS",
    "REINJECT_SHIFT",
    "TENT_PEAK",
    "UPPER",
    "ChaoticMap",
    "chaotic_iterates",
    "chaotic_sequence",
    "chebyshev",
    "circle",
    "fast_map",
    "gauss",
    "iterative",
    "logistic",
    "piecewise",
    "resolve_map",
    "sine",
    "singer",
    "sinusoidal",
    "tent",
]

ChaoticMap = Callable[[np.ndarray], np.ndarray]

LOWER = 1e-9
UPPER = 1.0 - 1e-9

# An irrational shift, so that a replaced value bears no simple relation to the fixed point or
# interval end it came from (a rational shift could map one special point onto another).
REINJECT_SHIFT = 1.0 / math.pi

TENT_PEAK = 0.7
_CHEBYSHEV_ORDER = 4
_CIRCLE_A, _CIRCLE_B = 0.5, 0.2
_ITERATIVE_A = 0.7
PIECEWISE_P = 0.4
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
    return np.where(ok, y, _inside(np.mod(x + REINJECT_SHIFT, 1.0)))


def _logistic(x: np.ndarray) -> np.ndarray:
    return 4.0 * x * (1.0 - x)


def _tent(x: np.ndarray) -> np.ndarray:
    return np.where(x < TENT_PEAK, x / TENT_PEAK, (1.0 - x) / (1.0 - TENT_PEAK))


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
    p = PIECEWISE_P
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


def _guarded(raw: Callable[[np.ndarray], np.ndarray], name: str, doc: str) -> ChaoticMap:
    """The public map of ``raw``: input clipped into [LOWER, UPPER], output guarded."""

    def step(x: ArrayLike) -> np.ndarray:
        x = _inside(x)
        return _keep(x, raw(x))

    step.__name__ = step.__qualname__ = name
    step.__doc__ = doc
    return step


logistic = _guarded(_logistic, "logistic", "Logistic map ``x+ = 4 x (1 - x)``; shape (...,).")
tent = _guarded(
    _tent, "tent", "Tent map ``x+ = x/0.7`` for ``x < 0.7``, else ``(10/3)(1 - x)``; (...,)."
)
sine = _guarded(_sine, "sine", "Sine map ``x+ = sin(π x)``; shape (...,).")
chebyshev = _guarded(
    _chebyshev,
    "chebyshev",
    """Chebyshev map of order k = 4 on (0, 1); shape (...,).

    With ``x' = 2x - 1`` in [-1, 1], ``x+ = (cos(4 arccos x') + 1) / 2``: the classical map
    ``x'+ = cos(k arccos x')`` carried over to the unit interval.""",
)
circle = _guarded(
    _circle, "circle", "Circle map ``x+ = mod(x + 0.2 - (0.5/2π) sin 2πx, 1)``; shape (...,)."
)
gauss = _guarded(
    _gauss,
    "gauss",
    """Gauss (mouse) map ``x+ = mod(1/x, 1)``; shape (...,).

    The paper's rule ``0 -> 0`` never applies: inputs are clipped to at least ``LOWER`` first.""",
)
iterative = _guarded(
    _iterative,
    "iterative",
    """Iterative map ``x+ = (sin(0.7π / x) + 1) / 2``; shape (...,).

    The classical map ``sin(aπ/x)`` with a = 0.7, its range [-1, 1] rescaled onto (0, 1).""",
)
piecewise = _guarded(
    _piecewise,
    "piecewise",
    """Piecewise linear chaotic map with P = 0.4; shape (...,).

    ``x/P`` on [0, P), ``(x - P)/(0.5 - P)`` on [P, 0.5), ``(1 - P - x)/(0.5 - P)`` on
    [0.5, 1 - P), ``(1 - x)/P`` on [1 - P, 1).""",
)
singer = _guarded(
    _singer,
    "singer",
    "Singer map ``x+ = μ(7.86x - 23.31x² + 28.75x³ - 13.302875x⁴)``, μ = 1.07; shape (...,).",
)
sinusoidal = _guarded(
    _sinusoidal,
    "sinusoidal",
    """Sinusoidal map ``x+ = 2.3 x² sin(π x)``; shape (...,).

    Inputs outside the basin (0.44209, 0.92841) of the chaotic attractor would decay onto the
    superstable fixed point 0; they are first folded into it by ``x -> 0.45 + 0.47 x``. Outputs
    therefore lie in [0.487, 0.920]: this map explores only that part of the unit interval.""",
)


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

RAW_MAPS: dict[ChaoticMap, Callable[[np.ndarray], np.ndarray]] = {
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


_FAST: dict[ChaoticMap, ChaoticMap] = {fn: _unchecked(raw) for fn, raw in RAW_MAPS.items()}
_PUBLIC: dict[ChaoticMap, ChaoticMap] = {fast: fn for fn, fast in _FAST.items()}


def fast_map(chaotic_map: str | ChaoticMap) -> ChaoticMap:
    """The same map without clipping its input, for hot loops whose values are already inside
    [LOWER, UPPER] (outputs of a map, or of :func:`nudge`); shape (...,) in and out."""
    fn = resolve_map(chaotic_map)
    return _FAST.get(fn, fn)


def resolve_map(chaotic_map: str | ChaoticMap) -> ChaoticMap:
    """The public map of a name, or of a map returned by :func:`fast_map`; others unchanged."""
    if isinstance(chaotic_map, str):
        try:
            return CHAOTIC_MAPS[chaotic_map]
        except KeyError:
            raise KeyError(
                f"unknown chaotic map {chaotic_map!r}; one of {', '.join(CHAOTIC_MAPS)}"
            ) from None
    return _PUBLIC.get(chaotic_map, chaotic_map)


def chaotic_sequence(chaotic_map: str | ChaoticMap, start: ArrayLike, steps: int) -> np.ndarray:
    """Iterate a map ``steps`` times from ``start``; shape (steps, *start.shape).

    Row k is the (k+1)-th iterate; ``start`` itself is not included.
    """
    fn = resolve_map(chaotic_map)
    x = np.asarray(start, dtype=float)
    out = np.empty((steps, *x.shape))
    for k in range(steps):
        x = fn(x)
        out[k] = x
    return out


def _logistic_into(x: np.ndarray, out: np.ndarray) -> None:
    # The same operations as _logistic, 4x first, then times (1 - x), written into ``out``.
    np.multiply(x, 4.0, out=out)
    out *= 1.0 - x


_RAW_INTO: dict[Callable[[np.ndarray], np.ndarray], Callable[[np.ndarray, np.ndarray], None]] = {
    _logistic: _logistic_into
}


def chaotic_iterates(
    chaotic_map: str | ChaoticMap,
    start: np.ndarray,
    steps: int,
    out: np.ndarray | None = None,
    fill: Callable[[np.ndarray, np.ndarray], None] | None = None,
) -> np.ndarray:
    """Iterate a guarded map ``steps`` times from ``start``; shape (steps, *start.shape).

    Row k is the (k+1)-th iterate, equal bit for bit to stepping :func:`fast_map`, the map
    without input clipping, so ``start`` should already lie in [LOWER, UPPER] (outputs of a map,
    or seeds from :func:`~swarmpc.optimizers.chaos.nudge` of values in [0, 1], as in CGWO). The
    raw map is iterated without the guard, then every iterate is checked at once; the few
    sequences in which the guard would have fired are recomputed with it. Written to ``out``
    (C-contiguous, that shape, not overlapping ``start``) if given. ``fill(start, out)``, if
    given, writes the raw map's iterates in one pass instead of the numpy loop (the compiled
    logistic loop, :func:`~swarmpc.optimizers.compiled.logistic_fill`): it must give the same
    bits as the raw map of ``chaotic_map``.
    """
    fn = resolve_map(chaotic_map)
    start = np.asarray(start, dtype=float)
    if out is None:
        out = np.empty((steps, *start.shape))
    raw = RAW_MAPS.get(fn)
    if raw is None:  # a map from elsewhere: step it as it is
        x = start
        for k in range(steps):
            x = out[k] = fn(x)
        return out
    into = _RAW_INTO.get(raw)
    x = start
    if fill is not None and steps > 0:
        fill(start, out)
    elif into is not None:
        for k in range(steps):
            into(x, out[k])
            x = out[k]
    else:
        # Unguarded, a value the guard would have replaced (gauss ... -> 0) may run into 1/0
        # and the like on the next step; such sequences are recomputed below, so stay quiet.
        with np.errstate(all="ignore"):
            for k in range(steps):
                x = out[k] = raw(x)
    if steps == 0:
        return out
    # Per element, the smallest and largest of its iterates; min/max propagate NaN, so a NaN
    # iterate fails the interval test too.
    low, high = out.min(axis=0), out.max(axis=0)
    inside = low.min() > LOWER and high.max() < UPPER
    if inside and not (out[0] == start).any() and not (out[1:] == out[:-1]).any():
        return out
    _repair(raw, start, out, low, high)
    return out


def _repair(
    raw: Callable[[np.ndarray], np.ndarray],
    start: np.ndarray,
    out: np.ndarray,
    low: np.ndarray,
    high: np.ndarray,
) -> None:
    """Recompute with the guard the sequences (elements of ``start``) in which it fires."""
    bad = ~((low > LOWER) & (high < UPPER))
    bad |= out[0] == start
    bad |= (out[1:] == out[:-1]).any(axis=0)
    where = np.flatnonzero(bad)
    flat = out.reshape(out.shape[0], -1)
    x = start.reshape(-1)[where]
    for k in range(out.shape[0]):
        x = _keep(x, raw(x))
        flat[k, where] = x
