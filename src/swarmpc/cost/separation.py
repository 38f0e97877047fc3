"""Separation between UAVs (ours, SPEC section 10): zero beyond ``min_separation_m``, a steep
quadratic inside it, over every other UAV whose estimate is held and can come within reach."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from swarmpc.cost.base import Candidates, LocalData, StepTerm, register

__all__ = ["SeparationTerm", "reach_m"]


def reach_m(min_separation: float, speed_max: float, horizon: int, dt: float) -> float:
    """Distance beyond which two UAVs cannot come within ``min_separation`` over the horizon:
    ``min_sep + 2 v_max H dt`` (both flying straight at each other at top speed)."""
    return min_separation + 2.0 * speed_max * horizon * dt


@register
@dataclass(frozen=True)
class SeparationTerm(StepTerm):
    """Σ_k Σ_m (max(0, 1 − d_im(k)/d_min))²: closing inside d_min costs, quadratically in depth.

    ``d_min`` in m (0 disables the term). The others ``m`` are ``LocalData.others_positions``
    (the agent puts there only UAVs that can come within reach over the horizon).
    """

    min_distance: float
    name: str = "separation"

    @classmethod
    def example(cls, rng: np.random.Generator) -> SeparationTerm:
        """A random instance (for the generic tests)."""
        return cls(float(rng.uniform(80.0, 200.0)))

    def per_step(self, cand: Candidates, data: LocalData) -> np.ndarray | None:
        positions, mask = data.others()
        if self.min_distance <= 0.0 or positions.shape[-3] == 0:
            return None
        inv = 1.0 / self.min_distance
        total = np.zeros(cand.x.shape)
        for m in range(positions.shape[-3]):
            dx = positions[..., m, None, :, 0] - cand.x
            dy = positions[..., m, None, :, 1] - cand.y
            gap = np.maximum(1.0 - np.sqrt(dx * dx + dy * dy) * inv, 0.0)
            total += gap * gap * mask[..., m, None, None]
        return total

    def symbolic(self, cand: Any, sym: Any) -> Any:
        import casadi as ca

        total = 0.0
        if self.min_distance <= 0.0:
            return total
        inv = 1.0 / self.min_distance
        for track, mask in zip(sym.others_positions, sym.others_mask, strict=True):
            for (px, py), (ox, oy) in zip(cand.positions, track, strict=True):
                dx, dy = ox - px, oy - py
                gap = ca.fmax(1.0 - ca.sqrt(dx * dx + dy * dy) * inv, 0.0)
                total += gap * gap * mask
        return total
