"""No-fly zones F_i4 (paper Fig. 10), with a penalty that grows with the depth inside a zone."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from swarmpc.cost.base import Candidates, LocalData, StepTerm, register

__all__ = [
    "NO_FLY_INSIDE_PENALTY",
    "ZONE_LINKS_HELD",
    "NoFlyTerm",
    "NoFlyZones",
    "link_factor",
    "no_fly_penalty",
]

NO_FLY_INSIDE_PENALTY = 1.0e4
"""Penalty M for a position inside a zone (at its edge); also the cap of the ring penalty."""

ZONE_LINKS_HELD = 4.0
"""Links (the sum of a UAV's neighbour mask) up to which the zone's weight is as given; beyond,
it grows in proportion (:func:`link_factor`). Each link term pulls a UAV that goes round a zone
back towards its slot, so their pull grows with the links: with the flat weight the hub of a
100-UAV star (99 links) flew 411 m deep into a zone straight ahead, while UAVs of up to 4 links
(a grid's) kept out in every case of the generality benchmark (docs/method.md)."""


def link_factor(mask_sum: Any) -> Any:
    """The zone weight's factor ``max(1, Σ_j mask_j / ZONE_LINKS_HELD)`` (exactly 1 up to
    :data:`ZONE_LINKS_HELD` links); numpy arrays or floats."""
    return np.maximum(1.0, np.asarray(mask_sum, dtype=float) / ZONE_LINKS_HELD)


@dataclass(frozen=True)
class NoFlyZones:
    """Circular no-fly zones: ``centers (Z, 2)`` m, ``radii (Z,)`` m, ``safe_radii (Z,)`` m.

    ``depth_gain`` g: inside a zone the penalty is ``M (1 + g (1 + (R − d)/R))``: a step of
    g M at the edge, then growing with depth (0: the paper's flat ``M``, which leaves a UAV that
    is inside on a plateau and costs no more than skimming the edge heading in; > 0 makes
    entering dearer than any position outside and drives a UAV that is inside out).
    """

    centers: np.ndarray
    radii: np.ndarray
    safe_radii: np.ndarray
    depth_gain: float = field(default=0.0)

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
        Shape ``(..., Z)``: ``M (1 + g (1 + (R − d)/R))`` inside a zone (``M`` for g = 0);
        ``cos σ (d_safe − d)/(d − R)``
        (capped at M) inside the safe ring while heading inwards; 0 otherwise.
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
    if zones.depth_gain == 0.0:
        inside: Any = NO_FLY_INSIDE_PENALTY
    else:
        inside = NO_FLY_INSIDE_PENALTY * (1.0 + zones.depth_gain * (2.0 - d / radius))
    return np.where(d <= radius, inside, out)


def no_fly_penalty_symbolic(position: tuple[Any, Any], heading: Any, zones: NoFlyZones) -> Any:
    """Σ over zones of :func:`no_fly_penalty` at one position, symbolically (same guards)."""
    import casadi as ca

    px, py = position
    c, s = ca.cos(heading), ca.sin(heading)
    total = 0.0
    for (cx, cy), radius, safe in zip(
        zones.centers.tolist(), zones.radii.tolist(), zones.safe_radii.tolist(), strict=True
    ):
        dx, dy = cx - px, cy - py
        d = ca.sqrt(dx * dx + dy * dy)
        in_ring = ca.logic_and(d > radius, d < safe)
        safe_d = ca.if_else(in_ring, d, 2.0 * radius + 1.0)
        cos_sigma = (dx * c + dy * s) / safe_d
        gap = ca.fmax(safe_d - radius, 1e-9 * radius)
        ring = ca.fmin(cos_sigma * (safe - safe_d) / gap, NO_FLY_INSIDE_PENALTY)
        out = ca.if_else(ca.logic_and(in_ring, cos_sigma > 0.0), ring, 0.0)
        inside = NO_FLY_INSIDE_PENALTY * (1.0 + zones.depth_gain * (2.0 - d / radius))
        total += ca.if_else(d <= radius, inside, out)
    return total


@register
@dataclass(frozen=True)
class NoFlyTerm(StepTerm):
    """Σ_k F_i4(k): no-fly penalties summed over zones and horizon steps, times
    :func:`link_factor` of the UAV's links (1 up to :data:`ZONE_LINKS_HELD`)."""

    zones: NoFlyZones
    name: str = "no_fly"

    @classmethod
    def example(cls, rng: np.random.Generator) -> NoFlyTerm:
        """A random instance (for the generic tests): zones around the origin."""
        radii = rng.uniform(80.0, 200.0, 3)
        zones = NoFlyZones(
            centers=rng.uniform(-300.0, 300.0, (3, 2)),
            radii=radii,
            safe_radii=radii * rng.uniform(1.2, 2.0, 3),
            depth_gain=float(rng.choice([0.0, 1.5])),
        )
        return cls(zones)

    def per_step(self, cand: Candidates, data: LocalData) -> np.ndarray | None:
        if len(self.zones) == 0:
            return None  # nothing to add
        pos = np.stack((cand.x, cand.y), axis=-1)
        penalty = no_fly_penalty(pos, cand.headings, self.zones).sum(axis=-1)
        # Times exactly 1.0 up to ZONE_LINKS_HELD links: the same bits as without the factor.
        return penalty * link_factor(data.neighbour_mask.sum(axis=-1))[..., None, None]

    def symbolic(self, cand: Any, sym: Any) -> Any:
        import casadi as ca

        total = 0.0
        if len(self.zones) == 0:
            return total
        for position, heading in zip(cand.positions, cand.headings, strict=True):
            total = total + no_fly_penalty_symbolic(position, heading, self.zones)
        links = sum(sym.neighbour_mask, 0.0)
        return total * ca.fmax(1.0, links / ZONE_LINKS_HELD)
