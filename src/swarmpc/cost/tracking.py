"""Centre tracking F_i3 and its terminal penalty γ F_i3(H) (paper), scaled by N/3 so that the
pull on each UAV does not fade as 1/N in larger formations (equal to the paper at N = 3)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Self

import numpy as np

from swarmpc.cost.base import Candidates, LocalData, StepTerm, register

__all__ = ["PAPER_N", "TerminalTerm", "TrackingTerm", "centre_error_squared", "size_factor"]

PAPER_N = 3
"""Formation size of the paper's examples: the tracking terms are scaled by N/PAPER_N."""


def size_factor(n_uavs: Any) -> Any:
    """N/3: the gradient of ‖p̂_c − r‖² with respect to one UAV's position is 2(p̂_c − r)/N.

    Times N/3 it is the same for every UAV at every N (the paper's at N = 3). All N UAVs
    answer the same centre error at once, so a pull that grows with N overshoots: with (N/3)²
    (each UAV pulled N/3 times harder than at N = 3) the formations of 20 and 30 UAVs
    oscillated and never converged (docs/method.md, "Scaling of the tracking weight with N").
    """
    return n_uavs / PAPER_N


def centre_error_squared(cand: Candidates, data: LocalData) -> np.ndarray:
    """‖p̂_c(k) − r_p(t+k)‖², shape ``(..., B, H)`` (cached per candidate set)."""

    def compute() -> np.ndarray:
        inv_n = 1.0 / data.n_uavs
        target = data.reference_position - data.others_position_sum * inv_n  # (..., H, 2)
        ex = cand.x * inv_n
        ex -= target[..., None, :, 0]
        ey = cand.y * inv_n
        ey -= target[..., None, :, 1]
        ex *= ex
        ey *= ey
        ex += ey
        return ex

    return cand.memo(f"centre{id(data)}", compute)


def _centre_errors_sym(cand: Any, sym: Any) -> list[Any]:
    """‖p̂_c(k) − r_p(t+k)‖² for k = 1..H, symbolically."""
    out = []
    for (px, py), (ox, oy), (rx, ry) in zip(
        cand.positions, sym.others_position_sum, sym.reference_position, strict=True
    ):
        ex = (px + ox) * sym.inverse_n - rx
        ey = (py + oy) * sym.inverse_n - ry
        out.append(ex * ex + ey * ey)
    return out


@dataclass(frozen=True)
class _CentreTerm:
    """What the tracking and the terminal term share: the scale s_p and the (N/3)/s_p² gain."""

    scale: float

    @classmethod
    def example(cls, rng: np.random.Generator) -> Self:
        """A random instance (for the generic tests)."""
        return cls(float(rng.uniform(50.0, 150.0)))

    def gain(self, n_uavs: int) -> float:
        """(N/3) / s_p², the weight of a squared centre error."""
        return (1.0 / (self.scale * self.scale)) * size_factor(n_uavs)

    def scaled_symbolic(self, error: Any, sym: Any) -> Any:
        """``error`` (a squared centre error, symbolic) times the same gain."""
        return error * size_factor(1.0 / sym.inverse_n) / (self.scale * self.scale)


@register
@dataclass(frozen=True)
class TrackingTerm(_CentreTerm, StepTerm):
    """Σ_k (N/3) F_i3(k): squared error of the estimated centre to the reference over s_p²."""

    name: str = "tracking"

    def per_step(self, cand: Candidates, data: LocalData) -> np.ndarray:
        return centre_error_squared(cand, data) * self.gain(data.n_uavs)

    def symbolic(self, cand: Any, sym: Any) -> Any:
        total = 0.0
        for error in _centre_errors_sym(cand, sym):
            total = total + error
        return self.scaled_symbolic(total, sym)


@register
@dataclass(frozen=True)
class TerminalTerm(_CentreTerm):
    """(N/3) F_i3(H): the centre-tracking error at the end of the horizon (terminal penalty)."""

    name: str = "terminal"

    def __call__(self, cand: Candidates, data: LocalData) -> np.ndarray:
        return centre_error_squared(cand, data)[..., -1] * self.gain(data.n_uavs)

    def symbolic(self, cand: Any, sym: Any) -> Any:
        return self.scaled_symbolic(_centre_errors_sym(cand, sym)[-1], sym)
