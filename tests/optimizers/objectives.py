"""Test objectives and boxes shared by the optimizer tests."""

from __future__ import annotations

import numpy as np

from swarmpc.optimizers import Bounds


def sphere(x: np.ndarray) -> np.ndarray:
    """Sum of squares over the last axis; (..., D) -> (...,)."""
    return (x * x).sum(axis=-1)


def rastrigin(x: np.ndarray) -> np.ndarray:
    """Rastrigin function over the last axis; (..., D) -> (...,)."""
    return 10.0 * x.shape[-1] + (x * x - 10.0 * np.cos(2.0 * np.pi * x)).sum(axis=-1)


def box(dim: int, low: float = -5.12, high: float = 5.12) -> Bounds:
    return Bounds(np.full(dim, low), np.full(dim, high))


def small_box() -> Bounds:
    """An asymmetric box, so that symmetric mistakes do not cancel out; D = 5."""
    return Bounds(np.array([-1.0, 0.0, 2.0, -3.0, 10.0]), np.array([1.0, 0.5, 4.0, 3.0, 11.0]))
