"""Per-step safety and shape series of a trajectory: the closest pair and each UAV's slot error.

Both the run summary (``summary.json`` → ``separation``, ``slots``) and the figures
(``separation.png``, ``slot_error.png``) are computed from these functions, so a number named
in a WARNING is the number the figure shows.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["ClosestPairs", "closest_pairs", "pair_distances", "slot_error_series"]

FloatArray = NDArray[np.float64]


def pair_distances(positions: FloatArray, chunk: int = 256) -> Iterator[tuple[int, FloatArray]]:
    """Distances of every pair of UAVs, in chunks of steps.

    Parameters
    ----------
    positions
        Positions ``(T, A, 2)``, m.
    chunk
        Steps per chunk (keeps 100 UAVs over long runs within a few MB).

    Yields
    ------
    tuple
        ``(t0, d)``: first step of the chunk and the distances ``(t, P)``, m, of the
        ``P = A (A − 1) / 2`` pairs in the order of ``numpy.triu_indices(A, 1)``.
    """
    i, j = np.triu_indices(positions.shape[1], 1)
    for t0 in range(0, positions.shape[0], chunk):
        p = positions[t0 : t0 + chunk]
        yield t0, np.hypot(p[:, j, 0] - p[:, i, 0], p[:, j, 1] - p[:, i, 1])


@dataclass(frozen=True)
class ClosestPairs:
    """The closest pair of UAVs at each step.

    ``distance (T,)`` m; ``first (T,)`` and ``second (T,)`` the column indices of the pair
    (``first < second``; on a tie the first pair in ``triu_indices`` order).
    """

    distance: FloatArray
    first: NDArray[np.int64]
    second: NDArray[np.int64]

    def below(self, minimum_m: float) -> NDArray[np.bool_]:
        """Steps at which some pair is closer than ``minimum_m``, ``(T,)``."""
        return np.asarray(self.distance < minimum_m)


def closest_pairs(positions: FloatArray) -> ClosestPairs | None:
    """The closest pair at each step of ``positions (T, A, 2)`` (m); None for fewer than 2 UAVs."""
    count = positions.shape[1]
    if count < 2:
        return None
    i, j = np.triu_indices(count, 1)
    steps = positions.shape[0]
    distance = np.empty(steps)
    pair = np.empty(steps, dtype=np.int64)
    for t0, d in pair_distances(positions):
        best = np.argmin(d, axis=1)
        pair[t0 : t0 + d.shape[0]] = best
        distance[t0 : t0 + d.shape[0]] = d[np.arange(d.shape[0]), best]
    return ClosestPairs(distance, i[pair].astype(np.int64), j[pair].astype(np.int64))


def slot_error_series(
    positions: FloatArray, heading_rad: FloatArray, offsets_m: FloatArray
) -> FloatArray:
    """Distance of each UAV from its slot ``p_c + R(θ_ref) o_i`` at each step, ``(T, A)`` m.

    Parameters
    ----------
    positions
        Positions ``(T, A, 2)``, m; ``p_c`` is their mean at each step (the formation centre).
    heading_rad
        Reference heading θ_ref ``(T,)``, rad.
    offsets_m
        Slot offsets ``(A, 2)`` (along, left of the heading), m; re-centred here to average
        zero, as the formation does.
    """
    offsets = np.asarray(offsets_m, dtype=float)
    offsets = offsets - offsets.mean(axis=0)
    centre = positions.mean(axis=1)  # (T, 2)
    c, s = np.cos(heading_rad)[:, None], np.sin(heading_rad)[:, None]
    x = centre[:, None, 0] + c * offsets[:, 0] - s * offsets[:, 1]
    y = centre[:, None, 1] + s * offsets[:, 0] + c * offsets[:, 1]
    return np.asarray(np.hypot(positions[..., 0] - x, positions[..., 1] - y))
