"""The local finite-horizon problem of one UAV (SPEC section 4) and its plan record.

The decision vector is ``X = [a_0..a_{H-1}, ω_0..ω_{H-1}]`` (length D = 2H). The objective is
vectorised over candidates and, through a leading agent axis, over several UAVs' problems so that
all solving UAVs of a step share one batched rollout.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from swarmpc.core.model import UAVModel
from swarmpc.cost.kernel import KernelCost
from swarmpc.cost.terms import Candidates, CostFunction, LocalData
from swarmpc.optimizers.base import Bounds

__all__ = ["LocalProblem", "Plan", "batched_objective", "control_bounds", "decode", "encode"]


def decode(x: np.ndarray, horizon: int) -> np.ndarray:
    """Decision vectors ``(..., 2H)`` → control sequences ``(..., H, 2)``."""
    return np.stack((x[..., :horizon], x[..., horizon:]), axis=-1)


def encode(controls: np.ndarray) -> np.ndarray:
    """Control sequences ``(..., H, 2)`` → decision vectors ``(..., 2H)``."""
    return np.concatenate((controls[..., 0], controls[..., 1]), axis=-1)


def control_bounds(
    accel: tuple[float, float], yaw_rate: tuple[float, float], horizon: int
) -> Bounds:
    """Box of the decision vector: acceleration for the first H entries, yaw rate for the rest."""
    lower = np.concatenate((np.full(horizon, accel[0]), np.full(horizon, yaw_rate[0])))
    upper = np.concatenate((np.full(horizon, accel[1]), np.full(horizon, yaw_rate[1])))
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


@dataclass(frozen=True)
class LocalProblem:
    """UAV i's FHOCP at one step: its measured state and what it knows.

    ``state (4,)``, ``data`` without a leading agent axis, ``warm_start (2H,)`` or None.
    """

    name: str
    step: int
    state: np.ndarray
    data: LocalData
    warm_start: np.ndarray | None


def candidates_from(model: UAVModel, states: np.ndarray, x: np.ndarray, horizon: int) -> Candidates:
    """Roll out decision vectors ``x (..., B, 2H)`` from ``states (..., 4)``."""
    accel = x[..., :horizon]
    yaw_rate = x[..., horizon:]
    px, py, heading = model.rollout_positions(states[..., None, :], accel, yaw_rate)
    return Candidates(x=px, y=py, headings=heading, accel=accel, yaw_rate=yaw_rate)


def batched_objective(
    model: UAVModel,
    cost: CostFunction,
    problems: Sequence[LocalProblem],
    horizon: int,
    kernel: KernelCost | None = None,
) -> Callable[[np.ndarray], np.ndarray]:
    """Objective ``f(X (A, B, 2H)) -> (A, B)`` for A problems solved in lockstep.

    With ``kernel`` (the compiled kernel's parameters of the same ``cost``) the fused kernel
    computes it; otherwise the numpy terms of ``cost`` do (the reference path).
    """
    states = np.stack([p.state for p in problems])
    data = LocalData.stack([p.data for p in problems])
    if kernel is not None:
        return kernel.objective(states, data)

    def objective(x: np.ndarray) -> np.ndarray:
        return cost.total(candidates_from(model, states, x, horizon), data)

    return objective
