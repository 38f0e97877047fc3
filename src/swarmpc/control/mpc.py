"""The local finite-horizon problem of one UAV (docs/method.md) and its plan record.

The decision vector is ``X = [a_0..a_{n-1}, ω_0..ω_{n-1}]`` with n = ceil(H / block_steps)
(length D = 2n; block_steps = 1, the paper, gives D = 2H): decision k // block_steps drives step
k (move blocking). The objective is
vectorised over candidates and, through a leading agent axis, over several UAVs' problems so that
all solving UAVs of a step share one batched rollout.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from swarmpc.core.model import UAVModel
from swarmpc.cost.constraints import Constraints, ranked
from swarmpc.cost.kernel import KernelCost
from swarmpc.cost.problem import LocalProblem, decision_blocks
from swarmpc.cost.terms import Candidates, CostFunction, LocalData
from swarmpc.optimizers.base import Bounds

__all__ = [
    "LocalProblem",
    "Plan",
    "batched_objective",
    "control_bounds",
    "decision_blocks",
    "decode",
    "encode",
    "expand",
]


def expand(x: np.ndarray, horizon: int, block_steps: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Decision vectors ``(..., 2n)`` → per-step ``accel``, ``yaw_rate`` ``(..., H)``."""
    n = x.shape[-1] // 2
    accel, yaw_rate = x[..., :n], x[..., n:]
    if block_steps == 1:
        return accel, yaw_rate
    return (
        np.repeat(accel, block_steps, axis=-1)[..., :horizon],
        np.repeat(yaw_rate, block_steps, axis=-1)[..., :horizon],
    )


def decode(x: np.ndarray, horizon: int, block_steps: int = 1) -> np.ndarray:
    """Decision vectors ``(..., 2n)`` → control sequences ``(..., H, 2)`` (blocks expanded)."""
    accel, yaw_rate = expand(x, horizon, block_steps)
    return np.stack((accel, yaw_rate), axis=-1)


def encode(controls: np.ndarray, block_steps: int = 1) -> np.ndarray:
    """Control sequences ``(..., H, 2)`` → decision vectors ``(..., 2n)``: each block takes the
    control of its first step (exact for a blocked plan; a shifted plan's nearest blocked one)."""
    picked = controls[..., ::block_steps, :]
    return np.concatenate((picked[..., 0], picked[..., 1]), axis=-1)


def control_bounds(
    accel: tuple[float, float], yaw_rate: tuple[float, float], horizon: int, block_steps: int = 1
) -> Bounds:
    """Box of the decision vector: acceleration for the first n entries, yaw rate for the rest."""
    n = decision_blocks(horizon, block_steps)
    lower = np.concatenate((np.full(n, accel[0]), np.full(n, yaw_rate[0])))
    upper = np.concatenate((np.full(n, accel[1]), np.full(n, yaw_rate[1])))
    return Bounds(lower, upper)


@dataclass(frozen=True)
class Plan:
    """A UAV's stored control plan.

    Attributes
    ----------
    controls
        Planned inputs from ``solved_step`` on, shape ``(H, 2)``.
    solved_step
        Step of the solve that produced it (−1 for the initial plan).
    cost
        Optimal cost J_i at the solve (NaN for the initial plan).
    neighbour_prediction
        Predicted neighbour positions at the solve, name → ``(H+1, 2)`` for steps
        ``solved_step .. solved_step+H`` (used by condition E3).
    """

    controls: np.ndarray
    solved_step: int
    cost: float
    neighbour_prediction: dict[str, np.ndarray]

    @classmethod
    def initial(cls, horizon: int) -> Plan:
        """Hold speed and heading (zero inputs); marked as never solved."""
        return cls(np.zeros((horizon, 2)), -1, float("nan"), {})

    def remaining(self, step: int) -> np.ndarray:
        """The unused rest of the plan at ``step``, shape ``(H − k, 2)`` (may be empty)."""
        k = step - self.solved_step if self.solved_step >= 0 else 0
        return self.controls[k:]

    def shifted(self, step: int, horizon: int) -> np.ndarray:
        """Warm start: the rest of the plan padded by holding its last element, ``(H, 2)``."""
        from swarmpc.control.messages import pad_controls

        rest = self.remaining(step)
        if rest.shape[0] == 0:
            rest = self.controls[-1:]
        return pad_controls(rest, horizon)


def candidates_from(
    model: UAVModel, states: np.ndarray, x: np.ndarray, horizon: int, block_steps: int = 1
) -> Candidates:
    """Roll out decision vectors ``x (..., B, D)`` from ``states (..., 4)``."""
    accel, yaw_rate = expand(x, horizon, block_steps)
    px, py, heading = model.rollout_positions(states[..., None, :], accel, yaw_rate)
    return Candidates(x=px, y=py, headings=heading, accel=accel, yaw_rate=yaw_rate)


def batched_objective(
    model: UAVModel,
    cost: CostFunction,
    problems: Sequence[LocalProblem],
    horizon: int,
    kernel: KernelCost | None = None,
    constraints: Constraints | None = None,
) -> Callable[[np.ndarray], np.ndarray]:
    """Objective ``f(X (A, B, D)) -> (A, B)`` for A problems solved in lockstep: the rank of
    each candidate (:func:`swarmpc.cost.constraints.ranked`: its cost J_i when it keeps the
    constraints, else above every feasible cost by its violation).

    With ``kernel`` (the compiled kernel's parameters of the same ``cost`` and zones) the fused
    kernel computes it; otherwise the numpy terms of ``cost`` and ``constraints`` do (the
    reference path; without ``constraints`` the rank is the cost alone).
    """
    states = np.stack([p.state for p in problems])
    data = LocalData.stack([p.data for p in problems])
    if kernel is not None:
        return kernel.objective(states, data)

    def objective(x: np.ndarray) -> np.ndarray:
        cand = candidates_from(model, states, x, horizon, data.block_steps)
        total = cost.total(cand, data)
        if constraints is None:
            return total
        return ranked(total, constraints.violation(cand, data))

    return objective
