"""Slow references: the optimizers' helpers as they were written before the speed-up of issue 5.

The fast versions (lookup tables, lazy guards, batched arrays) must give these values: exactly
where no sum is formed (the nudge table), to rounding otherwise (the leader weights).
"""

from __future__ import annotations

import math
import sys

import numpy as np

from swarmpc.optimizers.chaos import avoid_table, special_points


def nudge_reference(c: np.ndarray, chaotic_map: str | None) -> np.ndarray:
    """``nudge`` as a plain search over the merged windows of ``special_points``."""
    c = np.asarray(c, dtype=float)
    points = special_points(chaotic_map)
    starts, ends = [points[0] - 1e-3], [points[0] + 1e-3]
    for p in points[1:]:
        if p - 1e-3 <= ends[-1]:
            ends[-1] = p + 1e-3
        else:
            starts.append(p - 1e-3)
            ends.append(p + 1e-3)
    start_arr, end_arr = np.array(starts), np.array(ends)
    table = avoid_table(chaotic_map)
    np.testing.assert_array_equal(table.starts, start_arr)
    np.testing.assert_array_equal(table.ends, end_arr)
    i = np.maximum(np.searchsorted(start_arr, c, side="right") - 1, 0)
    start, end = start_arr[i], end_arr[i]
    inside = (c > start) & (c < end)
    to_start = ((c - start < end - c) & (start >= 0.0)) | (end > 1.0)
    return np.where(inside, np.where(to_start, start, end), c)


def leader_weights_reference(costs: np.ndarray, mode: str) -> np.ndarray:
    """CGWO's leader weights of one row (3,), in plain floats."""
    n = costs.shape[0]
    if mode == "equal":
        return np.full(n, 1.0 / n)
    f = costs.tolist()
    finite = [v for v in f if math.isfinite(v)]
    if not finite:
        return np.full(n, 1.0 / n)
    f_min = min(finite)
    shift = max(f_min, 1e-12 * max(abs(v) for v in finite), sys.float_info.min)
    ratio = [shift / (v if f_min >= shift else v - f_min + shift) for v in f]
    total = math.fsum(ratio)
    return np.array([r / total for r in ratio])


def adversarial_unit_values(chaotic_map: str | None) -> np.ndarray:
    """Values in and around [0, 1] that probe every branch of ``nudge``: the special points,
    the window edges and middles, the cell edges of the lookup table (multiples of 1e-5 and
    the points half-way), each with its floating-point neighbours."""
    points = special_points(chaotic_map)
    table = avoid_table(chaotic_map)
    edges = np.concatenate(
        (points, table.starts, table.ends, 0.5 * (table.starts + table.ends), [0.0, 1.0])
    )
    cells = np.round(edges / 1e-5)
    grid = ((cells[:, None] + np.arange(-4, 5)[None, :] * 0.5) * 1e-5).ravel()
    values = np.concatenate((edges, grid, [-1.0, -0.0015, 1.0015, 2.0]))
    return np.unique(np.concatenate((values, np.nextafter(values, 2), np.nextafter(values, -2))))
