"""Named cost terms of the local finite-horizon problem (SPEC section 4).

Each term returns one unweighted, non-negative cost per candidate; :class:`CostFunction` forms
the weighted sum and can also return the per-term breakdown.

Shapes: leading axes ``...`` (e.g. agents A), candidates B, horizon H, neighbours J, zones Z.
Candidate data (:class:`Candidates`) has shape ``(..., B, H, ·)``; what the UAV knows
(:class:`LocalData`) has shape ``(..., J, H, ·)`` or ``(..., H, ·)`` without the B axis.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from .formation import wrap_angle

__all__ = [
    "NO_FLY_INSIDE_PENALTY",
    "AngleTerm",
    "Candidates",
    "CostFunction",
    "CostTerm",
    "DistanceTerm",
    "EffortTerm",
    "LocalData",
    "NoFlyTerm",
    "NoFlyZones",
    "RateTerm",
    "TerminalTerm",
    "TrackingTerm",
    "band",
    "no_fly_penalty",
]

NO_FLY_INSIDE_PENALTY = 1.0e4
"""Penalty M for a position inside a zone; also the cap of the ring penalty."""


def band(error: np.ndarray, width: float) -> np.ndarray:
    """ρ(e; δ) = max(0, |e| − δ); any shape."""
    if width == 0.0:
        return np.abs(error)
    return np.maximum(np.abs(error) - width, 0.0)


@dataclass(frozen=True)
class NoFlyZones:
    """Circular no-fly zones: ``centers (Z, 2)`` m, ``radii (Z,)`` m, ``safe_radii (Z,)`` m."""

    centers: np.ndarray
    radii: np.ndarray
    safe_radii: np.ndarray

    @classmethod
    def empty(cls) -> NoFlyZones:
        return cls(np.zeros((0, 2)), np.zeros(0), np.zeros(0))

    def __len__(self) -> int:
        return int(self.radii.shape[0])


def no_fly_penalty(position: np.ndarray, heading: np.ndarray, zones: NoFlyZones) -> np.ndarray:
    """Per-zone no-fly penalty (paper Fig. 10), finite for every input.

    Parameters
    ----------
    position
        UAV positions, shape ``(..., 2)`` in m.
    heading
        Headings θ, shape ``(...)`` in rad.
    zones
        The zones.

    Returns
    -------
    numpy.ndarray
        Shape ``(..., Z)``: ``M`` inside a zone; ``cos σ (d_safe − d)/(d − R)`` (capped at M)
        inside the safe ring while heading inwards; 0 otherwise.
    """
    dx = zones.centers[:, 0] - position[..., None, 0]
    dy = zones.centers[:, 1] - position[..., None, 1]
    d = np.sqrt(dx * dx + dy * dy)
    # cos σ = (line to the centre · heading direction) / d, without atan2; d > R > 0 in the ring.
    c = np.cos(heading)[..., None]
    s = np.sin(heading)[..., None]
    radius = zones.radii
    in_ring = (d > radius) & (d < zones.safe_radii)
    safe_d = np.where(in_ring, d, 2.0 * radius + 1.0)
    cos_sigma = (dx * c + dy * s) / safe_d
    # Guard d → R⁺: the ratio blows up, so the gap is floored and the result capped at M.
    gap = np.maximum(safe_d - radius, 1e-9 * radius)
    ring = np.minimum(cos_sigma * (zones.safe_radii - safe_d) / gap, NO_FLY_INSIDE_PENALTY)
    out = np.where(in_ring & (cos_sigma > 0.0), ring, 0.0)
    return np.where(d <= radius, NO_FLY_INSIDE_PENALTY, out)


@dataclass(frozen=True)
class Candidates:
    """Rolled-out candidates of one UAV.

    ``positions (..., B, H, 2)`` m and ``headings (..., B, H)`` rad at k = 1..H;
    ``controls (..., B, H, 2)`` the inputs [a, ω] applied at k = 0..H−1.
    """

    positions: np.ndarray
    headings: np.ndarray
    controls: np.ndarray


@dataclass(frozen=True)
class LocalData:
    """What UAV i knows when it solves at step t (only from its own state and messages).

    Attributes
    ----------
    neighbour_positions
        Estimated neighbour positions p̂_j(k), k = 1..H, shape ``(..., J, H, 2)``.
    neighbour_mask
        1 for a real neighbour, 0 for padding (batched agents with fewer neighbours), ``(..., J)``.
    desired_distance, desired_bearing
        d_ij^des (m) and β_ij^des (rad, relative to θ_ref), shape ``(..., J)``.
    others_position_sum
        Σ_{l≠i} p̂_l(k) over all other UAVs, shape ``(..., H, 2)``.
    n_uavs
        Formation size N.
    reference_position, reference_heading
        r_p(t+k) ``(..., H, 2)`` and θ_ref(t+k) ``(..., H)``.
    previous_control
        Control applied in the previous step, ``(..., 2)`` (for the rate term's Δ_0).
    """

    neighbour_positions: np.ndarray
    neighbour_mask: np.ndarray
    desired_distance: np.ndarray
    desired_bearing: np.ndarray
    others_position_sum: np.ndarray
    n_uavs: int
    reference_position: np.ndarray
    reference_heading: np.ndarray
    previous_control: np.ndarray

    @staticmethod
    def stack(items: list[LocalData]) -> LocalData:
        """Stack agents' data along a new leading axis, padding neighbours with mask 0."""
        j_max = max(d.neighbour_mask.shape[-1] for d in items)

        def pad(a: np.ndarray, axis: int) -> np.ndarray:
            missing = j_max - a.shape[axis]
            if missing == 0:
                return a
            widths = [(0, 0)] * a.ndim
            widths[axis] = (0, missing)
            return np.pad(a, widths)

        return LocalData(
            neighbour_positions=np.stack([pad(d.neighbour_positions, -3) for d in items]),
            neighbour_mask=np.stack([pad(d.neighbour_mask, -1) for d in items]),
            desired_distance=np.stack([pad(d.desired_distance, -1) for d in items]),
            desired_bearing=np.stack([pad(d.desired_bearing, -1) for d in items]),
            others_position_sum=np.stack([d.others_position_sum for d in items]),
            n_uavs=items[0].n_uavs,
            reference_position=np.stack([d.reference_position for d in items]),
            reference_heading=np.stack([d.reference_heading for d in items]),
            previous_control=np.stack([d.previous_control for d in items]),
        )


class CostTerm(Protocol):
    """A named cost term: unweighted, non-negative cost per candidate, shape ``(..., B)``."""

    @property
    def name(self) -> str: ...

    def __call__(self, cand: Candidates, data: LocalData) -> np.ndarray: ...


def _link_geometry(cand: Candidates, data: LocalData) -> tuple[np.ndarray, np.ndarray]:
    """Vectors from UAV i to each neighbour: dx, dy of shape ``(..., B, J, H)``."""
    nb = data.neighbour_positions[..., None, :, :, :]  # (..., 1, J, H, 2)
    own = cand.positions[..., :, None, :, :]  # (..., B, 1, H, 2)
    return nb[..., 0] - own[..., 0], nb[..., 1] - own[..., 1]


@dataclass(frozen=True)
class DistanceTerm:
    """Σ_k F_i1(k): squared banded link-distance errors over s_d² (formation distances)."""

    scale: float
    band: float = 0.0
    name: str = "distance"

    def __call__(self, cand: Candidates, data: LocalData) -> np.ndarray:
        dx, dy = _link_geometry(cand, data)
        err = band(
            np.sqrt(dx * dx + dy * dy) - data.desired_distance[..., None, :, None], self.band
        )
        per_link = (err * err).sum(axis=-1) * data.neighbour_mask[..., None, :]
        return per_link.sum(axis=-1) / (self.scale * self.scale)


@dataclass(frozen=True)
class AngleTerm:
    """Σ_k F_i2(k): squared banded bearing errors (relative to θ_ref) over s_β²."""

    scale: float
    band: float = 0.0
    name: str = "angle"

    def __call__(self, cand: Candidates, data: LocalData) -> np.ndarray:
        dx, dy = _link_geometry(cand, data)
        target = (
            data.reference_heading[..., None, None, :] + data.desired_bearing[..., None, :, None]
        )
        err = band(wrap_angle(np.arctan2(dy, dx) - target), self.band)
        per_link = (err * err).sum(axis=-1) * data.neighbour_mask[..., None, :]
        return per_link.sum(axis=-1) / (self.scale * self.scale)


def centre_error_squared(cand: Candidates, data: LocalData) -> np.ndarray:
    """‖p̂_c(k) − r_p(t+k)‖², shape ``(..., B, H)``."""
    inv_n = 1.0 / data.n_uavs
    ex = (cand.positions[..., 0] + data.others_position_sum[..., None, :, 0]) * inv_n - (
        data.reference_position[..., None, :, 0]
    )
    ey = (cand.positions[..., 1] + data.others_position_sum[..., None, :, 1]) * inv_n - (
        data.reference_position[..., None, :, 1]
    )
    return ex * ex + ey * ey


@dataclass(frozen=True)
class TrackingTerm:
    """Σ_k F_i3(k): squared error of the estimated formation centre to the reference over s_p²."""

    scale: float
    name: str = "tracking"

    def __call__(self, cand: Candidates, data: LocalData) -> np.ndarray:
        return centre_error_squared(cand, data).sum(axis=-1) / (self.scale * self.scale)


@dataclass(frozen=True)
class TerminalTerm:
    """F_i3(H): the centre-tracking error at the end of the horizon (terminal penalty)."""

    scale: float
    name: str = "terminal"

    def __call__(self, cand: Candidates, data: LocalData) -> np.ndarray:
        return centre_error_squared(cand, data)[..., -1] / (self.scale * self.scale)


@dataclass(frozen=True)
class NoFlyTerm:
    """Σ_k F_i4(k): no-fly penalties summed over zones and horizon steps."""

    zones: NoFlyZones
    name: str = "no_fly"

    def __call__(self, cand: Candidates, data: LocalData) -> np.ndarray:
        if len(self.zones) == 0:
            return np.zeros(cand.positions.shape[:-2])
        return no_fly_penalty(cand.positions, cand.headings, self.zones).sum(axis=(-1, -2))


@dataclass(frozen=True)
class EffortTerm:
    """Σ_k (a/a_max)² + (ω/ω_max)², with a_max, ω_max the largest magnitudes of the input box."""

    accel_max: float
    yaw_rate_max: float
    name: str = "effort"

    def __call__(self, cand: Candidates, data: LocalData) -> np.ndarray:
        a = cand.controls[..., 0] / self.accel_max
        w = cand.controls[..., 1] / self.yaw_rate_max
        return (a * a + w * w).sum(axis=-1)


@dataclass(frozen=True)
class RateTerm:
    """Σ_k (Δa_k/(a_max − a_min))² + (Δω_k/(ω_max − ω_min))²; Δ_0 against the previous control."""

    accel_range: float
    yaw_rate_range: float
    name: str = "rate"

    def __call__(self, cand: Candidates, data: LocalData) -> np.ndarray:
        prev = np.broadcast_to(
            data.previous_control[..., None, None, :], (*cand.controls.shape[:-2], 1, 2)
        )
        full = np.concatenate((prev, cand.controls), axis=-2)
        delta = np.diff(full, axis=-2)
        a = delta[..., 0] / self.accel_range
        w = delta[..., 1] / self.yaw_rate_range
        return (a * a + w * w).sum(axis=-1)


@dataclass(frozen=True)
class CostFunction:
    """Weighted sum of named cost terms.

    Parameters
    ----------
    terms
        The terms, each with a unique ``name``.
    weights
        Mapping term name → weight ≥ 0; terms with weight 0 are skipped in :meth:`total`.
    """

    terms: tuple[CostTerm, ...]
    weights: Mapping[str, float]

    def total(self, cand: Candidates, data: LocalData) -> np.ndarray:
        """Weighted cost J_i per candidate, shape ``(..., B)``; non-finite values become +inf."""
        total: np.ndarray | None = None
        for term in self.terms:
            w = self.weights[term.name]
            if w == 0.0:
                continue
            value = w * term(cand, data)
            total = value if total is None else total + value
        if total is None:
            return np.zeros(cand.positions.shape[:-2])
        return np.where(np.isfinite(total), total, np.inf)

    def breakdown(self, cand: Candidates, data: LocalData) -> dict[str, np.ndarray]:
        """Unweighted value of every term, name → ``(..., B)``."""
        return {term.name: term(cand, data) for term in self.terms}
