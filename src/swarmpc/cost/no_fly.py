"""No-fly zones F_i4 (paper Fig. 10), with a penalty that grows with the depth inside a zone."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from swarmpc.core.zones import polygon_signed_distance
from swarmpc.cost.base import Candidates, LocalData, StepTerm, register
from swarmpc.cost.zone_shapes import polygon_distance_symbolic

__all__ = [
    "NO_FLY_INSIDE_PENALTY",
    "ZONE_LINKS_HELD",
    "NoFlyTerm",
    "NoFlyZones",
    "heading_into",
    "link_factor",
    "no_fly_penalty",
    "no_fly_penalty_symbolic",
    "zone_geometry",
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
    """No-fly zones, circles or simple polygons, each static or moving at constant velocity.

    ``centers (Z, 2)`` m: a circle's centre, a polygon's bounding-box centre; ``radii (Z,)``
    m: a circle's radius R, a polygon's size (equivalent radius sqrt(A / π)); ``safe_radii
    (Z,)`` m: R plus the safe ring's width; ``polygons``: per zone None (a circle) or its
    vertices ``(V, 2)`` m (empty tuple: all circles); ``velocities (Z, 2)`` m/s (None: all
    static): a zone is at its t = 0 place shifted by ``v t`` at time t
    (:attr:`~swarmpc.cost.base.LocalData.times` gives each predicted step's time).

    Every zone is measured by its signed distance s to the edge (positive inside, a circle's
    ``R − d``; :mod:`swarmpc.core.zones`). ``depth_gain`` g: inside a zone the penalty is
    ``M (1 + g (1 + s/R))``: a step of g M at the edge, then growing with depth (0: the paper's
    flat ``M``, which leaves a UAV that is inside on a plateau and costs no more than skimming
    the edge heading in; > 0 makes entering dearer than any position outside and drives a UAV
    that is inside out).
    """

    centers: np.ndarray
    radii: np.ndarray
    safe_radii: np.ndarray
    depth_gain: float = field(default=0.0)
    polygons: tuple[np.ndarray | None, ...] = ()
    velocities: np.ndarray | None = None

    @classmethod
    def empty(cls) -> NoFlyZones:
        return cls(np.zeros((0, 2)), np.zeros(0), np.zeros(0))

    def __len__(self) -> int:
        return int(self.radii.shape[0])

    def polygon(self, z: int) -> np.ndarray | None:
        """Vertices ``(V, 2)`` of zone ``z``, or None for a circle."""
        return self.polygons[z] if self.polygons else None

    def velocity(self, z: int) -> np.ndarray:
        """Velocity ``(2,)`` m/s of zone ``z``."""
        return np.zeros(2) if self.velocities is None else self.velocities[z]

    @property
    def moving(self) -> bool:
        """Whether any zone moves."""
        return self.velocities is not None and bool(np.any(self.velocities != 0.0))

    def key(self) -> tuple[Any, ...]:
        """Everything that fixes the zones, as plain data (for caching compiled forms)."""
        return (
            self.centers.tolist(),
            self.radii.tolist(),
            self.safe_radii.tolist(),
            self.depth_gain,
            [None if p is None else p.tolist() for p in self.polygons],
            None if self.velocities is None else self.velocities.tolist(),
        )


def zone_geometry(
    position: np.ndarray, zones: NoFlyZones, z: int, times: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Signed distance to zone ``z`` and the vector to its nearest boundary point.

    Parameters
    ----------
    position
        Shape ``(..., 2)`` m.
    zones, z
        The zones and which one.
    times
        Time (s) of each position, broadcasting against ``(...)``; None: t = 0.

    Returns
    -------
    signed, dx, dy
        ``(...)`` each: s (m, positive inside); for a circle ``(dx, dy)`` points to the centre
        (its length d = R − s), for a polygon to the nearest boundary point (length |s|).
    """
    v = zones.velocity(z)
    vertices = zones.polygon(z)
    if vertices is None:
        cx, cy = zones.centers[z]
        if times is not None and zones.moving:
            cx = cx + v[0] * times
            cy = cy + v[1] * times
        dx = cx - position[..., 0]
        dy = cy - position[..., 1]
        return zones.radii[z] - np.sqrt(dx * dx + dy * dy), dx, dy
    if times is not None and zones.moving:
        t = np.asarray(times)[..., None]
        position = position - t * v
    signed, nearest = polygon_signed_distance(position, vertices)
    return signed, nearest[..., 0] - position[..., 0], nearest[..., 1] - position[..., 1]


def heading_into(
    zones: NoFlyZones, position: np.ndarray, heading: float, time: float = 0.0
) -> np.ndarray:
    """Per zone ``(Z,)`` bool: whether a UAV at ``position (2,)`` m with ``heading`` (rad) at
    ``time`` (s) is within a zone's safe radius and heading towards it (a circle: towards its
    centre; a polygon: towards its nearest edge point, or inside it) — trigger E1."""
    out = np.zeros(len(zones), dtype=bool)
    direction = np.array([np.cos(heading), np.sin(heading)])
    for z in range(len(zones)):
        signed, dx, dy = zone_geometry(np.asarray(position, dtype=float), zones, z,
                                       np.asarray(time))  # fmt: skip
        toward = float(np.array([dx, dy]) @ direction) > 0.0
        if zones.polygon(z) is None:
            out[z] = float(np.hypot(dx, dy)) <= zones.safe_radii[z] and toward
        else:
            width = zones.safe_radii[z] - zones.radii[z]
            out[z] = signed >= 0.0 or (signed >= -width and toward)
    return out


def _circle_penalty(
    dx: np.ndarray, dy: np.ndarray, c: np.ndarray, s: np.ndarray, radius: float, safe: float,
    depth_gain: float,
) -> np.ndarray:  # fmt: skip
    """Paper Fig. 10 for one circle, from the vector ``(dx, dy)`` to its centre."""
    d = np.sqrt(dx * dx + dy * dy)
    # cos σ = (line to the centre · heading direction) / d, without atan2; d > R > 0 in the ring.
    in_ring = (d > radius) & (d < safe)
    safe_d = np.where(in_ring, d, 2.0 * radius + 1.0)
    cos_sigma = (dx * c + dy * s) / safe_d
    # Guard d → R⁺: the ratio blows up, so the gap is floored and the result capped at M.
    gap = np.maximum(safe_d - radius, 1e-9 * radius)
    ring = np.minimum(cos_sigma * (safe - safe_d) / gap, NO_FLY_INSIDE_PENALTY)
    out = np.where(in_ring & (cos_sigma > 0.0), ring, 0.0)
    if depth_gain == 0.0:
        inside: Any = NO_FLY_INSIDE_PENALTY
    else:
        inside = NO_FLY_INSIDE_PENALTY * (1.0 + depth_gain * (2.0 - d / radius))
    return np.where(d <= radius, inside, out)


def _polygon_penalty(
    signed: np.ndarray, dx: np.ndarray, dy: np.ndarray, c: np.ndarray, s: np.ndarray,
    radius: float, safe: float, depth_gain: float,
) -> np.ndarray:  # fmt: skip
    """The same penalty for a polygon, from the signed distance and the vector ``(dx, dy)`` to
    the nearest boundary point: ``gap = −s`` plays ``d − R`` and ``safe − R + s`` plays
    ``safe − d``."""
    width = safe - radius
    in_ring = (signed < 0.0) & (-signed < width)
    gap = np.where(in_ring, -signed, 1.0)
    cos_sigma = (dx * c + dy * s) / gap
    ring = np.minimum(
        cos_sigma * (width + signed) / np.maximum(gap, 1e-9 * radius), NO_FLY_INSIDE_PENALTY
    )
    out = np.where(in_ring & (cos_sigma > 0.0), ring, 0.0)
    inside = NO_FLY_INSIDE_PENALTY * (1.0 + depth_gain * (1.0 + signed / radius))
    return np.where(signed >= 0.0, inside, out)


def no_fly_penalty(
    position: np.ndarray,
    heading: np.ndarray,
    zones: NoFlyZones,
    times: np.ndarray | None = None,
) -> np.ndarray:
    """Per-zone no-fly penalty (paper Fig. 10), finite for every input.

    Parameters
    ----------
    position
        UAV positions, shape ``(..., 2)`` in m.
    heading
        Headings θ, shape ``(...)`` in rad.
    zones
        The zones.
    times
        Time (s) of each position (moving zones), broadcasting against ``(...)``; None: t = 0.

    Returns
    -------
    numpy.ndarray
        Shape ``(..., Z)``: ``M (1 + g (1 + s/R))`` inside a zone (s ≥ 0; ``M`` for g = 0);
        ``cos σ (ring − gap)/gap`` (capped at M) inside the safe ring while heading towards the
        zone, with gap = −s the distance to the edge, ring = safe − R its width and σ the angle
        between the heading and the line to the nearest edge point (a circle's centre);
        0 otherwise.
    """
    c = np.cos(heading)
    s = np.sin(heading)
    out = []
    for z in range(len(zones)):
        signed, dx, dy = zone_geometry(position, zones, z, times)
        radius, safe = float(zones.radii[z]), float(zones.safe_radii[z])
        if zones.polygon(z) is None:
            out.append(_circle_penalty(dx, dy, c, s, radius, safe, zones.depth_gain))
        else:
            out.append(_polygon_penalty(signed, dx, dy, c, s, radius, safe, zones.depth_gain))
    if not out:
        return np.zeros((*np.shape(heading), 0))
    return np.stack(out, axis=-1)


def no_fly_penalty_symbolic(
    position: tuple[Any, Any], heading: Any, zones: NoFlyZones, time: Any = 0.0
) -> Any:
    """Σ over zones of :func:`no_fly_penalty` at one position at ``time`` (s), symbolically
    (same guards)."""
    import casadi as ca

    px, py = position
    c, s = ca.cos(heading), ca.sin(heading)
    total = 0.0
    for z in range(len(zones)):
        (cx, cy), radius, safe = zones.centers[z].tolist(), float(zones.radii[z]), float(
            zones.safe_radii[z]
        )
        vx, vy = zones.velocity(z).tolist()
        vertices = zones.polygon(z)
        if vertices is not None:
            qx, qy = (px - vx * time, py - vy * time) if zones.moving else (px, py)
            signed, nx, ny = polygon_distance_symbolic(qx, qy, vertices)
            width = safe - radius
            in_ring = ca.logic_and(signed < 0.0, -signed < width)
            gap = ca.if_else(in_ring, -signed, 1.0)
            cos_sigma = ((nx - qx) * c + (ny - qy) * s) / gap
            ring = ca.fmin(
                cos_sigma * (width + signed) / ca.fmax(gap, 1e-9 * radius), NO_FLY_INSIDE_PENALTY
            )
            out = ca.if_else(ca.logic_and(in_ring, cos_sigma > 0.0), ring, 0.0)
            inside = NO_FLY_INSIDE_PENALTY * (1.0 + zones.depth_gain * (1.0 + signed / radius))
            total += ca.if_else(signed >= 0.0, inside, out)
            continue
        if zones.moving:
            cx, cy = cx + vx * time, cy + vy * time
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
        times = None if data.times is None else data.times[..., None, :]  # (..., 1, H)
        penalty = no_fly_penalty(pos, cand.headings, self.zones, times).sum(axis=-1)
        # Times exactly 1.0 up to ZONE_LINKS_HELD links: the same bits as without the factor.
        return penalty * link_factor(data.neighbour_mask.sum(axis=-1))[..., None, None]

    def symbolic(self, cand: Any, sym: Any) -> Any:
        import casadi as ca

        total = 0.0
        if len(self.zones) == 0:
            return total
        for position, heading, time in zip(cand.positions, cand.headings, sym.times, strict=True):
            total = total + no_fly_penalty_symbolic(position, heading, self.zones, time)
        links = sum(sym.neighbour_mask, 0.0)
        return total * ca.fmax(1.0, links / ZONE_LINKS_HELD)
