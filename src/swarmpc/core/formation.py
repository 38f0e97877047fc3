"""Formation geometry: slot offsets to desired link distances and bearings (docs/method.md).

Offsets are given in the reference frame: ``along`` the reference heading and ``left`` of it
(metres). The desired bearing of j seen from i is measured relative to the reference heading θ_ref,
so the world bearing of j from i in formation is ``θ_ref + β_ij^des``.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

__all__ = ["Formation", "link_measures", "rotate", "wrap_angle"]


def wrap_angle(angle: np.ndarray | float) -> np.ndarray:
    """Wrap angles to (−π, π]; any shape."""
    a = np.asarray(angle, dtype=float)
    wrapped = np.pi - np.mod(np.pi - a, 2.0 * np.pi)
    return wrapped


def rotate(offset: np.ndarray, heading: np.ndarray) -> np.ndarray:
    """R(θ)·o: offsets ``(..., 2)`` [along, left] in the frame of heading θ ``(...)`` (rad) as
    world-frame vectors ``(..., 2)`` (m); the leading axes broadcast.

    The one place the slot rotation is written (slots, the slot cost term, stale neighbours).
    """
    o = np.asarray(offset, dtype=float)
    c, s = np.cos(heading), np.sin(heading)
    along, left = o[..., 0], o[..., 1]
    return np.stack((c * along - s * left, s * along + c * left), axis=-1)


def link_measures(
    vector: np.ndarray, reference_heading: np.ndarray | float, desired_bearing: np.ndarray | float
) -> tuple[np.ndarray, np.ndarray]:
    """Length and bearing error of link vectors ``(..., 2)`` from UAV i to UAV j (m).

    Returns the distance ``(...)`` (m) and the bearing error wrap(atan2(v) − θ_ref − β_des)
    ``(...)`` (rad, in (−π, π]); ``reference_heading`` and ``desired_bearing`` broadcast
    against ``(...)``. The distance error is the distance minus d_des. The numpy cost terms
    (:mod:`swarmpc.cost.formation_terms`) compute the same errors in a vectorised form that
    tests compare with this one.
    """
    distance = np.hypot(vector[..., 0], vector[..., 1])
    bearing = np.arctan2(vector[..., 1], vector[..., 0])
    return distance, wrap_angle(bearing - reference_heading - desired_bearing)


@dataclass(frozen=True)
class Formation:
    """Slot offsets of each UAV from the formation centre.

    Parameters
    ----------
    offsets
        Mapping name → (along, left) in metres; re-centred so they average to zero.
    distance_band
        Tolerance band δ_d in m (an error inside costs nothing).
    angle_band
        Tolerance band δ_β in rad.
    """

    offsets: Mapping[str, tuple[float, float]]
    distance_band: float = 0.0
    angle_band: float = 0.0

    def __post_init__(self) -> None:
        names = list(self.offsets)
        arr = np.array([self.offsets[n] for n in names], dtype=float).reshape(len(names), 2)
        mean = arr.mean(axis=0) if names else np.zeros(2)
        centred = {
            n: (float(arr[k, 0] - mean[0]), float(arr[k, 1] - mean[1])) for k, n in enumerate(names)
        }
        object.__setattr__(self, "offsets", centred)

    @functools.cached_property
    def slot_items(self) -> tuple[tuple[str, tuple[float, float]], ...]:
        """``(name, (along, left))`` of every UAV, in order: one tuple, shared by every UAV's
        targets in this formation."""
        return tuple(self.offsets.items())

    def offset(self, name: str) -> np.ndarray:
        """Offset (along, left) of ``name`` in m, shape ``(2,)``."""
        return np.asarray(self.offsets[name], dtype=float)

    def desired_distance(self, i: str, j: str) -> float:
        """Desired distance d_ij^des in m."""
        d = self.offset(j) - self.offset(i)
        return float(math.hypot(d[0], d[1]))

    def desired_bearing(self, i: str, j: str) -> float:
        """Desired bearing β_ij^des of j seen from i, relative to the reference heading (rad)."""
        d = self.offset(j) - self.offset(i)
        return float(math.atan2(d[1], d[0]))

    def slot_positions(
        self, centre: np.ndarray, heading: np.ndarray, names: list[str]
    ) -> np.ndarray:
        """World positions of the slots for a centre ``(..., 2)`` and heading ``(...)``.

        Returns shape ``(..., len(names), 2)``.
        """
        off = np.array([self.offsets[n] for n in names])  # (A, 2)
        return centre[..., None, :] + rotate(off, np.asarray(heading)[..., None])
