"""Formation-keeping terms: link distances F_i1, link bearings F_i2 (paper) and the per-UAV slot
term (ours, docs/method.md)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, ClassVar, Self

import numpy as np

from swarmpc.core.formation import rotate
from swarmpc.cost.base import Candidates, LocalData, StepTerm, register, squared

__all__ = ["AngleTerm", "DistanceTerm", "SlotTerm", "slot_targets"]


def _neighbour_sum(
    data: LocalData, per_link: Callable[[int], np.ndarray], shape: tuple[int, ...]
) -> np.ndarray:
    """Σ_j mask_j · per_link(j) over neighbours, each ``(..., B, H)``; zeros if J = 0."""
    mask = data.neighbour_mask
    total: np.ndarray | None = None
    for j in range(mask.shape[-1]):
        value = per_link(j)
        m = mask[..., j]
        if not np.all(m == 1.0):
            value = value * m[..., None, None]
        total = value if total is None else total + value
    return np.zeros(shape) if total is None else total


def _link_vectors(cand: Candidates, data: LocalData, j: int) -> tuple[np.ndarray, np.ndarray]:
    """Vector from UAV i to neighbour j, dx and dy ``(..., B, H)`` (cached per candidate set)."""

    def compute() -> tuple[np.ndarray, np.ndarray]:
        nb = data.neighbour_positions[..., j, None, :, :]  # (..., 1, H, 2)
        return nb[..., 0] - cand.x, nb[..., 1] - cand.y

    return cand.memo(f"link{j}-{id(data)}", compute)


def _banded_square_sym(error: Any, width: float) -> Any:
    """ρ(e; δ)² symbolically; δ = 0 gives e² (the same value, and smooth)."""
    import casadi as ca

    if width == 0.0:
        return error * error
    r = ca.fmax(ca.fabs(error) - width, 0.0)
    return r * r


LinkErrors = Callable[[int], np.ndarray]
"""Error of link j (to the j-th neighbour) per candidate and step, ``(..., B, H)``."""


@dataclass(frozen=True)
class _LinkTerm(StepTerm):
    """Σ_j mask_j Σ_k ρ(e_j(k); δ)² / s²: a banded squared error per link (F_i1, F_i2).

    A subclass gives the error of a link: :meth:`link_errors` (numpy, for all candidates) and
    :meth:`link_error_sym` (one step, symbolic).
    """

    scale: float
    band: float = 0.0
    # What :meth:`example` draws from: the scale's range and the bands to choose among.
    _example_scale: ClassVar[tuple[float, float]]
    _example_bands: ClassVar[tuple[float, float]]

    @classmethod
    def example(cls, rng: np.random.Generator) -> Self:
        """A random instance (for the generic tests)."""
        return cls(float(rng.uniform(*cls._example_scale)), float(rng.choice(cls._example_bands)))

    def link_errors(self, cand: Candidates, data: LocalData) -> LinkErrors:
        """The error of each link for these candidates, ``error(j) -> (..., B, H)``."""
        raise NotImplementedError

    def link_error_sym(self, sym: Any, j: int, k: int, dx: Any, dy: Any) -> Any:
        """Error of link j at horizon step k from the link vector ``(dx, dy)``, symbolically."""
        raise NotImplementedError

    def per_step(self, cand: Candidates, data: LocalData) -> np.ndarray:
        inv = 1.0 / (self.scale * self.scale)
        error = self.link_errors(cand, data)
        return _neighbour_sum(data, lambda j: squared(error(j), self.band), cand.x.shape) * inv

    def symbolic(self, cand: Any, sym: Any) -> Any:
        total = 0.0
        for j, track in enumerate(sym.neighbour_positions):
            link = 0.0
            for k, ((px, py), (nx, ny)) in enumerate(zip(cand.positions, track, strict=True)):
                link += _banded_square_sym(
                    self.link_error_sym(sym, j, k, nx - px, ny - py), self.band
                )
            total += link * sym.neighbour_mask[j]
        return total / (self.scale * self.scale)


@register
@dataclass(frozen=True)
class DistanceTerm(_LinkTerm):
    """Σ_k F_i1(k): squared banded link-distance errors over s_d² (formation distances)."""

    name: str = "distance"
    _example_scale = (50.0, 150.0)
    _example_bands = (0.0, 3.0)

    def link_errors(self, cand: Candidates, data: LocalData) -> LinkErrors:
        def error(j: int) -> np.ndarray:
            dx, dy = _link_vectors(cand, data, j)
            dist = np.sqrt(dx * dx + dy * dy)
            dist -= data.desired_distance[..., j, None, None]
            return dist

        return error

    def link_error_sym(self, sym: Any, j: int, k: int, dx: Any, dy: Any) -> Any:
        import casadi as ca

        return ca.sqrt(dx * dx + dy * dy) - sym.desired_distance[j]


@register
@dataclass(frozen=True)
class AngleTerm(_LinkTerm):
    """Σ_k F_i2(k): squared banded bearing errors (relative to θ_ref) over s_β²."""

    name: str = "angle"
    _example_scale = (0.05, 0.2)
    _example_bands = (0.0, 0.01)

    def link_errors(self, cand: Candidates, data: LocalData) -> LinkErrors:
        # wrap(β_ij − φ) with φ = θ_ref + β_des is the angle of the link vector rotated by −φ;
        # one arctan2 of the rotated vector gives it in (−π, π] without a separate wrap.
        phi = data.reference_heading[..., None, :] + data.desired_bearing[..., :, None]
        cos_phi, sin_phi = np.cos(phi), np.sin(phi)  # (..., J, H)

        def error(j: int) -> np.ndarray:
            dx, dy = _link_vectors(cand, data, j)
            c = cos_phi[..., j, None, :]
            s = sin_phi[..., j, None, :]
            return np.arctan2(dy * c - dx * s, dx * c + dy * s)

        return error

    def link_error_sym(self, sym: Any, j: int, k: int, dx: Any, dy: Any) -> Any:
        import casadi as ca

        phi = sym.reference_heading[k] + sym.desired_bearing[j]
        c, s = ca.cos(phi), ca.sin(phi)
        return ca.atan2(dy * c - dx * s, dx * c + dy * s)


def slot_targets(data: LocalData) -> tuple[np.ndarray, float]:
    """``(target (..., H, 2), gain)`` with slot error ``e(k) = gain · p_i(k) − target(k)``.

    e = p_i − (p̂_c + R(θ_ref) o_i) and p̂_c = (p_i + Σ_{l≠i} p̂_l)/N, so gain = 1 − 1/N and
    target = Σ_{l≠i} p̂_l / N + R(θ_ref) o_i (o_i = [along, left] in the reference frame).
    """
    inv_n = 1.0 / data.n_uavs
    target = data.others_position_sum * inv_n
    target += rotate(data.slot()[..., None, :], data.reference_heading)  # (..., H, 2)
    return target, 1.0 - inv_n


@register
@dataclass(frozen=True)
class SlotTerm(StepTerm):
    """Σ_k ‖p_i(k) − (p̂_c(k) + R(θ_ref(k)) o_i)‖² / s_o²: this UAV's distance to its slot.

    Unlike the link terms it pulls every UAV towards one point, so errors cannot build up
    along a chain of links; unlike the centre term it does not fade as 1/N².
    """

    scale: float
    name: str = "slot"

    @classmethod
    def example(cls, rng: np.random.Generator) -> SlotTerm:
        """A random instance (for the generic tests)."""
        return cls(float(rng.uniform(50.0, 150.0)))

    def per_step(self, cand: Candidates, data: LocalData) -> np.ndarray:
        target, gain = slot_targets(data)
        ex = cand.x * gain - target[..., None, :, 0]
        ey = cand.y * gain - target[..., None, :, 1]
        return (ex * ex + ey * ey) * (1.0 / (self.scale * self.scale))

    def symbolic(self, cand: Any, sym: Any) -> Any:
        import casadi as ca

        total = 0.0
        along, left = sym.slot_offset
        for k, (px, py) in enumerate(cand.positions):
            th = sym.reference_heading[k]
            c, s = ca.cos(th), ca.sin(th)
            ox, oy = sym.others_position_sum[k]
            cx = (px + ox) * sym.inverse_n + c * along - s * left
            cy = (py + oy) * sym.inverse_n + s * along + c * left
            ex, ey = px - cx, py - cy
            total += ex * ex + ey * ey
        return total / (self.scale * self.scale)
