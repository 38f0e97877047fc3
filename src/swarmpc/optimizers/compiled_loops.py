"""Loop sources of the compiled CGWO steps, compiled by numba in :mod:`.compiled`.

Plain Python as written (they also run uncompiled, slowly, which helps when debugging); every
loop mirrors, operation for operation, the numpy step named in its comments, so the compiled
code gives the same bits. Arguments are described by the wrappers in :mod:`.compiled`.
"""

from __future__ import annotations

import math
import sys

import numpy as np

from swarmpc.optimizers.cgwo_steps import WEIGHT_FLOOR
from swarmpc.optimizers.chaos import _CELL, _CELL_HIGH, _CELL_LOW, _CELL_SHIFT, _KEEP, _MIXED
from swarmpc.optimizers.chaos_maps import LOWER, REINJECT_SHIFT, UPPER

__all__ = ["encircle_source", "search_source", "tell_source"]

_CELL_SCALE = 1.0 / _CELL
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
    theta_out: np.ndarray,
    coefficients: np.ndarray,
    moves: np.ndarray,
) -> None:  # pragma: no cover - compiled by numba; checked against the numpy path in tests
    A, P, D = positions.shape
    ratio = np.empty(3)
    partials = np.empty(4)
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
            # math.fsum of the three ratios (CPython's algorithm: Shewchuk's partials, then
            # the exactly rounded sum of the partials).
            n = 0
            for j in range(3):
                x = ratio[j]
                kept = 0
                for m in range(n):
                    y = partials[m]
                    if abs(x) < abs(y):
                        x, y = y, x
                    hi = x + y
                    lo = y - (hi - x)
                    if lo != 0.0:
                        partials[kept] = lo
                        kept += 1
                    x = hi
                n = kept
                if x != 0.0:
                    partials[n] = x
                    n += 1
            total, lo = 0.0, 0.0
            if n > 0:
                n -= 1
                total = partials[n]
                while n > 0:
                    x = total
                    n -= 1
                    y = partials[n]
                    total = x + y
                    lo = y - (total - x)
                    if lo != 0.0:
                        break
                if n > 0 and (
                    (lo < 0.0 and partials[n - 1] < 0.0) or (lo > 0.0 and partials[n - 1] > 0.0)
                ):
                    y = lo * 2.0
                    x = total + y
                    if y == x - total:
                        total = x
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
) -> None:  # pragma: no cover - compiled by numba; checked against the numpy path in tests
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
                clipped = min(max(c, _CELL_LOW), _CELL_HIGH)
                code = codes[int(clipped * _CELL_SCALE + _CELL_SHIFT)]
                if code == _MIXED:  # chaos._out_of_windows for one value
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
                elif code != _KEEP:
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
) -> tuple[np.ndarray, ...]:  # pragma: no cover - compiled by numba; checked against numpy in tests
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
        # sanitize_batch, then BatchProgress.record: the first least cost, if better.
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
