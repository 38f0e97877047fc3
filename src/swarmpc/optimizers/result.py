"""The frozen outcome of one solve, shared by every optimizer and both drivers."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["OptimizeResult"]


@dataclass(frozen=True, eq=False)
class OptimizeResult:
    """Outcome of one solve.

    Attributes
    ----------
    x
        Best point found, shape (D,), inside the box.
    cost
        Its cost; ``inf`` if no evaluated cost was finite.
    evaluations
        Number of objective evaluations (rows) used.
    trace
        Best cost after the initial batch and after each iteration, shape (iterations + 1,);
        non-increasing.
    iterations
        Iterations performed after the initial batch.
    stop_reason
        Why the solve stopped, e.g. ``"iterations"`` (budget used up).
    """

    x: np.ndarray
    cost: float
    evaluations: int
    trace: np.ndarray
    iterations: int
    stop_reason: str
