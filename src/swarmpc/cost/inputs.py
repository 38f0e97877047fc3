"""Input terms: effort w_u and control rate w_r (docs/method.md)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar, Self

import numpy as np

from swarmpc.cost.base import Candidates, LocalData, StepTerm, register

__all__ = ["EffortTerm", "RateTerm"]


class _InputScales:
    """What the input terms share: an acceleration scale (m/s²) then a yaw-rate scale (rad/s),
    each drawn by :meth:`example` from its range in ``_example_ranges``."""

    _example_ranges: ClassVar[tuple[tuple[float, float], tuple[float, float]]]

    @classmethod
    def example(cls, rng: np.random.Generator) -> Self:
        """A random instance (for the generic tests)."""
        return cls(*(float(rng.uniform(low, high)) for low, high in cls._example_ranges))


@register
@dataclass(frozen=True)
class EffortTerm(_InputScales, StepTerm):
    """Σ_k (a/a_max)² + (ω/ω_max)², with a_max, ω_max the largest magnitudes of the input box."""

    accel_max: float
    yaw_rate_max: float
    name: str = "effort"
    _example_ranges = ((3.0, 6.0), (0.05, 0.2))

    def per_step(self, cand: Candidates, data: LocalData) -> np.ndarray:
        a = cand.accel / self.accel_max
        w = cand.yaw_rate / self.yaw_rate_max
        return a * a + w * w

    def symbolic(self, cand: Any, sym: Any) -> Any:
        total = 0.0
        for a, w in cand.controls:
            an, wn = a / self.accel_max, w / self.yaw_rate_max
            total += an * an + wn * wn
        return total


@register
@dataclass(frozen=True)
class RateTerm(_InputScales, StepTerm):
    """Σ_k (Δa_k/(a_max − a_min))² + (Δω_k/(ω_max − ω_min))²; Δ_0 against the previous control.

    With move blocking Δ is taken on the expanded sequence: zero inside a block.
    """

    accel_range: float
    yaw_rate_range: float
    name: str = "rate"
    _example_ranges = ((6.0, 12.0), (0.1, 0.4))

    def per_step(self, cand: Candidates, data: LocalData) -> np.ndarray:
        prev = data.previous_control[..., None, None, :]  # (..., 1, 1, 2)
        out = np.empty(cand.x.shape)
        for series, k, scale in (
            (cand.accel, 0, self.accel_range),
            (cand.yaw_rate, 1, self.yaw_rate_range),
        ):
            delta = np.empty(series.shape)
            delta[..., 0] = series[..., 0] - prev[..., 0, k]
            np.subtract(series[..., 1:], series[..., :-1], out=delta[..., 1:])
            delta *= 1.0 / scale
            delta *= delta
            if k == 0:
                out[...] = delta
            else:
                out += delta
        return out

    def symbolic(self, cand: Any, sym: Any) -> Any:
        total = 0.0
        prev = sym.previous_control
        for a, w in cand.controls:
            da, dw = (a - prev[0]) / self.accel_range, (w - prev[1]) / self.yaw_rate_range
            total += da * da + dw * dw
            prev = (a, w)
        return total
