"""Named cost terms of the local finite-horizon problem (SPEC section 4).

Each term returns one unweighted, non-negative cost per candidate; :class:`CostFunction` forms
the weighted sum and can also return the per-term breakdown.

Shapes: leading axes ``...`` (e.g. agents A), candidates B, horizon H, neighbours J, zones Z.
Candidate data (:class:`Candidates`) has shape ``(..., B, H, ·)``; what the UAV knows
(:class:`LocalData`) has shape ``(..., J, H, ·)`` or ``(..., H, ·)`` without the B axis.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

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


class Candidates:
    """Rolled-out candidates of one UAV.

    Stored as contiguous components, each ``(..., B, H)``: positions ``x``, ``y`` (m) and
    ``headings`` (rad) at k = 1..H, inputs ``accel`` (m/s²) and ``yaw_rate`` (rad/s) applied at
    k = 0..H−1. Build from ``positions (..., B, H, 2)``, ``headings`` and
    ``controls (..., B, H, 2)``, or from the components by keyword. Intermediate results shared
    by several terms (link geometry, centre error) are computed once and kept in ``cache``.
    """

    __slots__ = ("accel", "cache", "headings", "x", "y", "yaw_rate")

    def __init__(
        self,
        positions: np.ndarray | None = None,
        headings: np.ndarray | None = None,
        controls: np.ndarray | None = None,
        *,
        x: np.ndarray | None = None,
        y: np.ndarray | None = None,
        accel: np.ndarray | None = None,
        yaw_rate: np.ndarray | None = None,
    ) -> None:
        if positions is not None:
            x, y = positions[..., 0], positions[..., 1]
        if controls is not None:
            accel, yaw_rate = controls[..., 0], controls[..., 1]
        if x is None or y is None or headings is None or accel is None or yaw_rate is None:
            raise TypeError("Candidates needs positions (or x, y), headings and controls")
        self.x = np.ascontiguousarray(x, dtype=float)
        self.y = np.ascontiguousarray(y, dtype=float)
        self.headings = np.asarray(headings, dtype=float)
        self.accel = np.asarray(accel, dtype=float)
        self.yaw_rate = np.asarray(yaw_rate, dtype=float)
        self.cache: dict[str, Any] = {}

    @property
    def positions(self) -> np.ndarray:
        """Positions ``(..., B, H, 2)``."""
        return np.stack((self.x, self.y), axis=-1)

    @property
    def controls(self) -> np.ndarray:
        """Inputs ``(..., B, H, 2)``."""
        return np.stack((self.accel, self.yaw_rate), axis=-1)

    @property
    def shape(self) -> tuple[int, ...]:
        """``(..., B)``."""
        return self.x.shape[:-1]

    def memo(self, key: str, compute: Callable[[], Any]) -> Any:
        """``compute()`` once per candidate set and key."""
        hit = self.cache.get(key)
        if hit is None:
            hit = self.cache[key] = compute()
        return hit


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

        def padded(arrays: list[np.ndarray], axis: int) -> np.ndarray:
            # Zeros of the stacked shape, each agent's array written into its leading slots
            # along the neighbour axis (np.pad is slow for these small arrays).
            first = arrays[0]
            shape = list(first.shape)
            shape[axis] = j_max
            out = np.zeros((len(arrays), *shape), dtype=np.result_type(*arrays))
            for k, a in enumerate(arrays):
                index = [slice(None)] * a.ndim
                index[axis] = slice(0, a.shape[axis])
                out[k][tuple(index)] = a
            return out

        return LocalData(
            neighbour_positions=padded([d.neighbour_positions for d in items], -3),
            neighbour_mask=padded([d.neighbour_mask for d in items], -1),
            desired_distance=padded([d.desired_distance for d in items], -1),
            desired_bearing=padded([d.desired_bearing for d in items], -1),
            others_position_sum=np.stack([d.others_position_sum for d in items]),
            n_uavs=items[0].n_uavs,
            reference_position=np.stack([d.reference_position for d in items]),
            reference_heading=np.stack([d.reference_heading for d in items]),
            previous_control=np.stack([d.previous_control for d in items]),
        )


class CostTerm(Protocol):
    """A named cost term: unweighted, non-negative cost per candidate, shape ``(..., B)``.

    A term that is a sum over the horizon also offers ``per_step(cand, data) -> (..., B, H)``
    so that :class:`CostFunction` sums all weighted terms over the horizon once.
    """

    @property
    def name(self) -> str: ...

    def __call__(self, cand: Candidates, data: LocalData) -> np.ndarray: ...


def _squared(err: np.ndarray, width: float) -> np.ndarray:
    """ρ(e; δ)² elementwise (no abs needed when δ = 0)."""
    if width != 0.0:
        err = np.maximum(np.abs(err) - width, 0.0)
    return err * err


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


@dataclass(frozen=True)
class DistanceTerm:
    """Σ_k F_i1(k): squared banded link-distance errors over s_d² (formation distances)."""

    scale: float
    band: float = 0.0
    name: str = "distance"

    def per_step(self, cand: Candidates, data: LocalData) -> np.ndarray:
        inv = 1.0 / (self.scale * self.scale)

        def link(j: int) -> np.ndarray:
            dx, dy = _link_vectors(cand, data, j)
            dist = np.sqrt(dx * dx + dy * dy)
            dist -= data.desired_distance[..., j, None, None]
            return _squared(dist, self.band)

        return _neighbour_sum(data, link, cand.x.shape) * inv

    def __call__(self, cand: Candidates, data: LocalData) -> np.ndarray:
        return self.per_step(cand, data).sum(axis=-1)


@dataclass(frozen=True)
class AngleTerm:
    """Σ_k F_i2(k): squared banded bearing errors (relative to θ_ref) over s_β²."""

    scale: float
    band: float = 0.0
    name: str = "angle"

    def per_step(self, cand: Candidates, data: LocalData) -> np.ndarray:
        inv = 1.0 / (self.scale * self.scale)
        # wrap(β_ij − φ) with φ = θ_ref + β_des is the angle of the link vector rotated by −φ;
        # one arctan2 of the rotated vector gives it in (−π, π] without a separate wrap.
        phi = data.reference_heading[..., None, :] + data.desired_bearing[..., :, None]
        cos_phi, sin_phi = np.cos(phi), np.sin(phi)  # (..., J, H)

        def link(j: int) -> np.ndarray:
            dx, dy = _link_vectors(cand, data, j)
            c = cos_phi[..., j, None, :]
            s = sin_phi[..., j, None, :]
            err = np.arctan2(dy * c - dx * s, dx * c + dy * s)
            return _squared(err, self.band)

        return _neighbour_sum(data, link, cand.x.shape) * inv

    def __call__(self, cand: Candidates, data: LocalData) -> np.ndarray:
        return self.per_step(cand, data).sum(axis=-1)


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


@dataclass(frozen=True)
class TrackingTerm:
    """Σ_k F_i3(k): squared error of the estimated formation centre to the reference over s_p²."""

    scale: float
    name: str = "tracking"

    def per_step(self, cand: Candidates, data: LocalData) -> np.ndarray:
        return centre_error_squared(cand, data) * (1.0 / (self.scale * self.scale))

    def __call__(self, cand: Candidates, data: LocalData) -> np.ndarray:
        return self.per_step(cand, data).sum(axis=-1)


@dataclass(frozen=True)
class TerminalTerm:
    """F_i3(H): the centre-tracking error at the end of the horizon (terminal penalty)."""

    scale: float
    name: str = "terminal"

    def __call__(self, cand: Candidates, data: LocalData) -> np.ndarray:
        return centre_error_squared(cand, data)[..., -1] * (1.0 / (self.scale * self.scale))


@dataclass(frozen=True)
class NoFlyTerm:
    """Σ_k F_i4(k): no-fly penalties summed over zones and horizon steps."""

    zones: NoFlyZones
    name: str = "no_fly"

    def per_step(self, cand: Candidates, data: LocalData) -> np.ndarray | None:
        if len(self.zones) == 0:
            return None  # nothing to add
        pos = np.stack((cand.x, cand.y), axis=-1)
        return no_fly_penalty(pos, cand.headings, self.zones).sum(axis=-1)

    def __call__(self, cand: Candidates, data: LocalData) -> np.ndarray:
        value = self.per_step(cand, data)
        return np.zeros(cand.shape) if value is None else value.sum(axis=-1)


@dataclass(frozen=True)
class EffortTerm:
    """Σ_k (a/a_max)² + (ω/ω_max)², with a_max, ω_max the largest magnitudes of the input box."""

    accel_max: float
    yaw_rate_max: float
    name: str = "effort"

    def per_step(self, cand: Candidates, data: LocalData) -> np.ndarray:
        a = cand.accel / self.accel_max
        w = cand.yaw_rate / self.yaw_rate_max
        return a * a + w * w

    def __call__(self, cand: Candidates, data: LocalData) -> np.ndarray:
        return self.per_step(cand, data).sum(axis=-1)


@dataclass(frozen=True)
class RateTerm:
    """Σ_k (Δa_k/(a_max − a_min))² + (Δω_k/(ω_max − ω_min))²; Δ_0 against the previous control."""

    accel_range: float
    yaw_rate_range: float
    name: str = "rate"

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

    def __call__(self, cand: Candidates, data: LocalData) -> np.ndarray:
        return self.per_step(cand, data).sum(axis=-1)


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
        """Weighted cost J_i per candidate, shape ``(..., B)``; non-finite values become +inf.

        Terms with a ``per_step`` method are weighted per horizon step and summed over the
        horizon once; the others (the terminal term) are added per candidate.
        """
        steps: np.ndarray | None = None
        total: np.ndarray | None = None
        for term in self.terms:
            w = self.weights[term.name]
            if w == 0.0:
                continue
            per_step = getattr(term, "per_step", None)
            if per_step is not None:
                value = per_step(cand, data)
                if value is None:
                    continue
                value = value * w if w != 1.0 else value
                steps = value if steps is None else steps + value
            else:
                value = w * term(cand, data)
                total = value if total is None else total + value
        if steps is not None:
            summed = steps.sum(axis=-1)
            total = summed if total is None else summed + total
        if total is None:
            return np.zeros(cand.shape)
        return np.where(np.isfinite(total), total, np.inf)

    def breakdown(self, cand: Candidates, data: LocalData) -> dict[str, np.ndarray]:
        """Unweighted value of every term, name → ``(..., B)``."""
        return {term.name: term(cand, data) for term in self.terms}
