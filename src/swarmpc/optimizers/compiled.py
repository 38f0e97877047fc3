"""Compiled CGWO steps (numba): the encircling moves, the clip plus chaotic search, the tell.

The numpy steps (:func:`~swarmpc.optimizers.gwo.encircle`,
:func:`~swarmpc.optimizers.cgwo_steps.chaotic_candidates` with the guards of
:mod:`~swarmpc.optimizers.chaos_maps` and :func:`~swarmpc.optimizers.chaos.nudge`,
:func:`~swarmpc.optimizers.cgwo_steps.greedy_pick` and the bookkeeping) are the reference: the
loops compute the same quantities from the same draws, but sums need not be formed in the same
order, so the two paths agree to rounding (the tests bound the difference) and in distribution
over seeds, not bit for bit. Each is deterministic for its seed. They exist because a CGWO
round is about a hundred small array operations over (A, P, D) = (3, 30, 20): numpy's per-call
cost and the temporaries dominate, and the loops replace most of them. Only the logistic map
(the default, and the paper's) is compiled; the other maps use numpy.

Used when numba is installed, unless switched off with ``SWARMPC_OPTIMIZER_KERNEL=numpy`` (or by
tests through :func:`use_compiled`). The leader mix (a BLAS product) and all random draws stay
in numpy. The loop sources (``*_source``) are plain Python (they also run uncompiled, slowly,
which helps when debugging); numba compiles them on first use and caches the machine code.
"""

from __future__ import annotations

import importlib.util
import math
import os
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

import numpy as np

from swarmpc.optimizers.cgwo_steps import WEIGHT_FLOOR
from swarmpc.optimizers.chaos import CELL, CELL_HIGH, CELL_LOW, CELL_SHIFT, KEEP, MIXED
from swarmpc.optimizers.chaos_maps import LOWER, REINJECT_SHIFT, UPPER

__all__ = [
    "available",
    "enabled",
    "encircle_moves",
    "encircle_source",
    "search_from_mix",
    "search_source",
    "tell",
    "tell_source",
    "use_compiled",
]

_switch: bool | None = None
_environment: bool | None = None


def available() -> bool:
    """Whether numba can be imported."""
    return importlib.util.find_spec("numba") is not None


def enabled() -> bool:
    """Whether the compiled steps are used (numba installed and not switched off)."""
    global _environment  # read once: the environment of the process
    if _switch is not None:
        return _switch
    if _environment is None:
        wanted = os.environ.get("SWARMPC_OPTIMIZER_KERNEL", "auto") != "numpy"
        _environment = wanted and available()
    return _environment


@contextmanager
def use_compiled(on: bool) -> Iterator[None]:
    """Force the compiled steps on or off inside a ``with`` block (tests compare both)."""
    global _switch  # a switch between two paths of the same algorithm
    previous = _switch
    _switch = on and available()
    try:
        yield
    finally:
        _switch = previous


_compiled: dict[str, Callable[..., Any]] = {}


def _kernel(name: str) -> Callable[..., Any]:
    kernel = _compiled.get(name)
    if kernel is None:
        import numba

        source: Callable[..., Any] = globals()[f"{name}_source"]
        kernel = _compiled[name] = numba.njit(cache=True, nogil=True)(source)
    return kernel


def encircle_moves(*arrays: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Step ϑ, weigh the leaders and compute CGWO's four encircling moves of every wolf.

    Arguments, in order: ``r`` (A, 2, 4, P, D) holding r1, r2; ``leaders`` (A, 3, D) and their
    costs (A, 3); ``personal_best`` (A, P, D); ``positions`` (A, P, D); ``theta`` (A,);
    ``decay`` (1 - t/t_max, or -1.0 for none); ``fitness`` (inverse-fitness weights, else
    equal); ``personal_best_weight`` λ_p. ϑ is stepped by the guarded logistic map, giving
    ``a = 2ϑ`` (times ``decay``); the targets are α, β, δ and the wolf's personal best.
    Returns the new ϑ (A,), the mixing coefficients (A, 1, 4) of
    :func:`~swarmpc.optimizers.cgwo_steps.mix_coefficients` and the moves (A, 4, P·D).
    """
    result: tuple[np.ndarray, np.ndarray, np.ndarray] = _kernel("encircle")(*arrays)
    return result


def search_from_mix(
    mixed: np.ndarray,
    box: Any,
    avoid: Any,
    local: bool,
    radius: float,
    batch: np.ndarray,
    steps: int,
) -> None:
    """Clip the mixed moves and run the logistic chaotic search from the clipped wolves.

    ``mixed`` (A, 1, P·D) are the leader mixes; the clipped wolves go to rows 0 .. P-1 of
    ``batch`` (A, P·(1 + C_max), D), C-contiguous, and wolf p's C_max = ``steps`` candidates to
    rows P + p·C_max + k, as :func:`~swarmpc.optimizers.box.clip_into` then
    :func:`~swarmpc.optimizers.cgwo_steps.chaotic_candidates` would give. ``box`` has arrays
    (A, 1, D); ``avoid`` is the nudge table of the logistic map.
    """
    _kernel("search")(
        mixed,
        np.ascontiguousarray(box.lower[:, 0, :]),
        np.ascontiguousarray(box.upper[:, 0, :]),
        np.ascontiguousarray(box.width[:, 0, :]),
        avoid.codes,
        avoid.targets,
        avoid.starts,
        avoid.ends,
        local,
        radius,
        batch,
        steps,
    )


def tell(*arrays: Any) -> tuple[np.ndarray, ...]:
    """CGWO's tell after an iteration, for problems that have a best point already.

    Arguments, in order: ``x`` (A, P·(1 + C_max), D) and ``costs`` (A, P·(1 + C_max)), the
    batch and its raw costs (NaN and ±inf count as +inf, the caller's array is left alone),
    ``draws`` r3 (A, P), ``threshold`` ξ_G, ``steps`` C_max >= 1, ``personal_best`` (A, P, D)
    and costs (A, P), ``leaders`` (A, 3, D) and costs (A, 3), ``best_x`` (A, D) and
    ``best_cost`` (A,) the best so far. Returns new arrays: pack (A, P, D) and costs (A, P),
    personal bests (A, P, D) and costs (A, P), leaders (A, 3, D) and costs (A, 3), best points
    (A, D) and costs (A,), as the numpy path gives them (``sanitize``, ``Progress.record``,
    ``greedy_pick``, ``personal_bests``, ``select_leaders``).
    """
    result: tuple[np.ndarray, ...] = _kernel("tell")(*arrays)
    return result


# -- loop sources, compiled by _kernel -------------------------------------------------------
_CELL_SCALE = 1.0 / CELL
_FLOAT_MIN = sys.float_info.min


def encircle_source(
    r: np.ndarray,
    leaders: np.ndarray,
    leader_costs: np.ndarray,
    personal_best: np.ndarray,
    positions: np.ndarray,
    theta: np.ndarray,
    decay: float,
    fitness: bool,
    personal_best_weight: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:  # pragma: no cover - compiled by numba
    A, P, D = positions.shape
    theta_out = np.empty(A)
    coefficients = np.empty((A, 1, 4))
    moves = np.empty((A, 4, P * D))
    ratio = np.empty(3)
    for i in range(A):
        # The chaotic parameter: ϑ stepped by the guarded logistic map, a = 2ϑ(·decay).
        x = theta[i]
        y = 4.0 * x * (1.0 - x)
        if not (y > LOWER and y < UPPER and y != x):
            y = min(max(np.mod(x + REINJECT_SHIFT, 1.0), LOWER), UPPER)
        theta_out[i] = y
        a = 2.0 * y
        if decay >= 0.0:
            a *= decay
        # cgwo_steps.leader_weights, then the coefficients of leader_mix.
        finite, f_min, largest = 0, math.inf, 0.0
        for j in range(3):
            c = leader_costs[i, j]
            if math.isfinite(c):
                finite += 1
                f_min = c if c < f_min else f_min
                largest = max(largest, abs(c))
        if not fitness or finite == 0:
            for j in range(3):
                coefficients[i, 0, j] = (1.0 - personal_best_weight) * (1.0 / 3.0)
        else:
            shift = max(max(f_min, largest * WEIGHT_FLOOR), _FLOAT_MIN)
            for j in range(3):
                c = leader_costs[i, j]
                ratio[j] = shift / (c if f_min >= shift else c - f_min + shift)
            total = ratio[0] + ratio[1] + ratio[2]
            for j in range(3):
                coefficients[i, 0, j] = (1.0 - personal_best_weight) * (ratio[j] / total)
        coefficients[i, 0, 3] = personal_best_weight
        for target in range(4):
            for p in range(P):
                for d in range(D):
                    t = leaders[i, target, d] if target < 3 else personal_best[i, p, d]
                    step = (r[i, 0, target, p, d] * 2.0 - 1.0) * a
                    distance = abs(r[i, 1, target, p, d] * 2.0 * t - positions[i, p, d])
                    moves[i, target, p * D + d] = t - step * distance
    return theta_out, coefficients, moves


def search_source(
    mixed: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    width: np.ndarray,
    codes: np.ndarray,
    targets: np.ndarray,
    starts: np.ndarray,
    ends: np.ndarray,
    local: bool,
    radius: float,
    batch: np.ndarray,
    steps: int,
) -> None:  # pragma: no cover - compiled by numba
    # batch (A, P·(1 + steps), D), C-contiguous: row p the moved wolf, row P + p·steps + k
    # its k-th candidate.
    A, rows, D = batch.shape
    P = rows // (1 + steps)
    start = np.empty(D)
    for i in range(A):
        for p in range(P):
            for d in range(D):
                lo, hi, w = lower[i, d], upper[i, d], width[i, d]
                x = mixed[i, 0, p * D + d]
                x = x if x >= lo else lo  # np.maximum, then np.minimum
                x = x if x <= hi else hi
                batch[i, p, d] = x
                c = (x - lo) / w
                clipped = min(max(c, CELL_LOW), CELL_HIGH)
                code = codes[int(clipped * _CELL_SCALE + CELL_SHIFT)]
                if code == MIXED:  # chaos._out_of_windows for one value
                    lo_i, hi_i = 0, starts.shape[0]
                    while lo_i < hi_i:  # the last window with start <= c
                        mid = (lo_i + hi_i) // 2
                        if starts[mid] <= c:
                            lo_i = mid + 1
                        else:
                            hi_i = mid
                    first, last = starts[max(lo_i - 1, 0)], ends[max(lo_i - 1, 0)]
                    if c > first and c < last:
                        to_first = ((c - first < last - c) and first >= 0.0) or last > 1.0
                        c = first if to_first else last
                elif code != KEEP:
                    c = targets[code]
                start[d] = c
            # As chaotic_iterates: the raw map over the wolf's D values (a loop the compiler
            # vectorises), the guard checked afterwards; where it would have fired, the wolf's
            # sequences are stepped again with it (the same values where it does not fire).
            row = P + p * steps
            clean = True
            for k in range(steps):
                for d in range(D):
                    x = start[d] if k == 0 else batch[i, row + k - 1, d]
                    y = 4.0 * x * (1.0 - x)
                    clean &= (y > LOWER) & (y < UPPER) & (y != x)
                    batch[i, row + k, d] = y
            if not clean:
                for d in range(D):
                    x = start[d]
                    for k in range(steps):
                        y = 4.0 * x * (1.0 - x)
                        if not (y > LOWER and y < UPPER and y != x):
                            y = min(max(np.mod(x + REINJECT_SHIFT, 1.0), LOWER), UPPER)
                        batch[i, row + k, d] = y
                        x = y
            for k in range(steps):
                for d in range(D):
                    y = batch[i, row + k, d]
                    if local:
                        lo, hi = lower[i, d], upper[i, d]
                        v = (y * 2.0 - 1.0) * (radius * width[i, d]) + batch[i, p, d]
                        v = v if v >= lo else lo
                        batch[i, row + k, d] = v if v <= hi else hi
                    else:
                        batch[i, row + k, d] = y * width[i, d] + lower[i, d]


def tell_source(
    x: np.ndarray,
    costs: np.ndarray,
    draws: np.ndarray,
    threshold: float,
    steps: int,
    personal_best: np.ndarray,
    personal_best_costs: np.ndarray,
    leaders: np.ndarray,
    leader_costs: np.ndarray,
    best_x: np.ndarray,
    best_cost: np.ndarray,
) -> tuple[np.ndarray, ...]:  # pragma: no cover - compiled by numba
    A, P, D = personal_best.shape
    B = costs.shape[1]
    pack = np.empty((A, P, D))
    pack_f = np.empty((A, P))
    best = np.empty((A, P, D))
    best_f = np.empty((A, P))
    new_leaders = np.empty((A, 3, D))
    new_costs = np.empty((A, 3))
    new_x = np.empty((A, D))
    new_cost = np.empty(A)
    f = np.empty(B)
    top = np.empty(3, dtype=np.int64)
    top_f = np.empty(3)
    for i in range(A):
        # sanitize, then Progress.record: the first least cost, if better.
        first = 0
        for j in range(B):
            c = costs[i, j]
            f[j] = c if math.isfinite(c) else math.inf
            if f[j] < f[first]:
                first = j
        if f[first] < best_cost[i]:
            new_x[i] = x[i, first]
            new_cost[i] = f[first]
        else:
            new_x[i] = best_x[i]
            new_cost[i] = best_cost[i]
        for p in range(P):
            # greedy_pick: the first best chaotic candidate, taken if better and r3 < ξ_G.
            row = P + p * steps
            pick, pick_f = row, f[row]
            for k in range(1, steps):
                if f[row + k] < pick_f:
                    pick, pick_f = row + k, f[row + k]
            source, cost = p, f[p]
            if draws[i, p] < threshold and pick_f < cost:
                source, cost = pick, pick_f
            pack[i, p] = x[i, source]
            pack_f[i, p] = cost
            # personal_bests: only a strict improvement moves it.
            if cost < personal_best_costs[i, p]:
                best[i, p] = x[i, source]
                best_f[i, p] = cost
            else:
                best[i, p] = personal_best[i, p]
                best_f[i, p] = personal_best_costs[i, p]
        # select_leaders: the first three of a stable sort of (leaders, pack) by cost; a later
        # entry displaces an earlier one only if strictly better.
        count = 0
        for j in range(3 + P):
            cost = leader_costs[i, j] if j < 3 else pack_f[i, j - 3]
            slot = count
            while slot > 0 and cost < top_f[slot - 1]:
                slot -= 1
            if slot < 3:
                for s in range(min(count, 2), slot, -1):
                    top[s], top_f[s] = top[s - 1], top_f[s - 1]
                top[slot], top_f[slot] = j, cost
                count = min(count + 1, 3)
        for s in range(3):
            j = top[s]
            new_leaders[i, s] = leaders[i, j] if j < 3 else pack[i, j - 3]
            new_costs[i, s] = top_f[s]
    return pack, pack_f, best, best_f, new_leaders, new_costs, new_x, new_cost
