"""The local problem record handed to solvers: one UAV's state and data at one step."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarmpc.cost.base import LocalData

__all__ = ["LocalProblem", "decision_blocks"]


def decision_blocks(horizon: int, block_steps: int) -> int:
    """Decisions per input, ceil(H / block_steps): the decision vector has twice as many."""
    return -(-horizon // block_steps)


@dataclass(frozen=True)
class LocalProblem:
    """UAV i's FHOCP at one step: its measured state and what it knows.

    ``state (4,)``, ``data`` without a leading agent axis, ``warm_start (D,)`` or None, with
    D = 2 ceil(H / data.block_steps).
    """

    name: str
    step: int
    state: np.ndarray
    data: LocalData
    warm_start: np.ndarray | None
