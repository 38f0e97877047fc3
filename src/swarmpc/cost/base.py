"""Shared pieces of the cost layer: candidate and local data records, the term protocol, the
weighted sum and the registry of term kinds (docs/method.md).

Shapes: leading axes ``...`` (e.g. agents A), candidates B, horizon H, neighbours J, other
UAVs M, zones Z. Candidate data (:class:`Candidates`) has shape ``(..., B, H, ·)``; what the UAV
knows (:class:`LocalData`) has shape ``(..., J, H, ·)`` or ``(..., H, ·)`` without the B axis.

Every term kind is registered here (:func:`register`) with its numpy reference
(``per_step`` / ``__call__``) and its symbolic form (``symbolic``); the compiled kernel
(:mod:`swarmpc.cost.kernel`) implements every registered kind and refuses, at set-up, a cost
holding a kind it does not know. ``tests/cost/test_terms_generic.py`` checks all three forms
of every registered kind against each other.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Protocol, TypeVar

import numpy as np

__all__ = [
    "TERMS",
    "Candidates",
    "CostFunction",
    "CostTerm",
    "LocalData",
    "band",
    "register",
    "squared",
]

T = TypeVar("T")

TERMS: dict[str, type] = {}
"""Registered cost-term kinds, name → class (filled by :func:`register`)."""


def register(cls: type[T]) -> type[T]:
    """Class decorator: add a cost-term kind to :data:`TERMS` under its default ``name``."""
    name = cls.__dataclass_fields__["name"].default  # type: ignore[attr-defined]
    if name in TERMS and TERMS[name] is not cls:
        raise ValueError(f"cost term {name!r} registered twice")
    TERMS[name] = cls
    return cls


def band(error: np.ndarray, width: float) -> np.ndarray:
    """ρ(e; δ) = max(0, |e| − δ); any shape."""
    if width == 0.0:
        return np.abs(error)
    return np.maximum(np.abs(error) - width, 0.0)


def squared(err: np.ndarray, width: float) -> np.ndarray:
    """ρ(e; δ)² elementwise (no abs needed when δ = 0)."""
    if width != 0.0:
        err = np.maximum(np.abs(err) - width, 0.0)
    return err * err


class Candidates:
    """Rolled-out candidates of one UAV.

    Stored as contiguous components, each ``(..., B, H)``: positions ``x``, ``y`` (m) and
    ``headings`` (rad) at k = 1..H, inputs ``accel`` (m/s²) and ``yaw_rate`` (rad/s) applied at
    k = 0..H−1 (expanded: with move blocking each block's value repeated). Build from
    ``positions (..., B, H, 2)``, ``headings`` and ``controls (..., B, H, 2)``, or from the
    components by keyword. Intermediate results shared by several terms (link geometry, centre
    error) are computed once and kept in ``cache``.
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


def _pad_into(arrays: list[np.ndarray], axis: int) -> np.ndarray:
    """Stack ``arrays`` on a new leading axis, padding ``axis`` with zeros to the longest."""
    first = arrays[0]
    shape = list(first.shape)
    shape[axis] = max(a.shape[axis] for a in arrays)
    out = np.zeros((len(arrays), *shape), dtype=np.result_type(*arrays))
    for k, a in enumerate(arrays):
        # np.pad is slow for these small arrays: write each into its leading slots.
        index = [slice(None)] * a.ndim
        index[axis] = slice(0, a.shape[axis])
        out[k][tuple(index)] = a
    return out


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
        Formation size N (the UAVs this one knows of, itself included).
    reference_position, reference_heading
        r_p(t+k) ``(..., H, 2)`` and θ_ref(t+k) ``(..., H)``.
    previous_control
        Control applied in the previous step, ``(..., 2)`` (for the rate term's Δ_0).
    slot_offset
        This UAV's slot o_i in the reference frame [along-track, left] (m), ``(..., 2)``
        (slot term); zeros if not given.
    others_positions, others_mask
        Estimated positions of the other UAVs that can come within reach over the horizon
        (separation term), ``(..., M, H, 2)``, and 1/0 for real/padding ``(..., M)``; M = 0
        if not given.
    others_planes
        The separation constraint against each of those others (:mod:`swarmpc.cost.
        constraints`), one half-plane per step: ``[n_x, n_y, b]`` asks the UAV's position p(k)
        to keep n · p(k) ≤ b, ``(..., M, H, 3)`` (:func:`swarmpc.control.safety.
        separating_planes` builds them); ``[0, 0, 0]`` (or absent) means no constraint.
    block_steps
        Move blocking: each decision is held for this many steps (1: the paper).
    times
        Time (s) of the predicted steps k = 1..H, ``(..., H)``: where a moving no-fly zone is
        at each step (None: every zone stands at its t = 0 place).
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
    slot_offset: np.ndarray | None = None
    others_positions: np.ndarray | None = None
    others_mask: np.ndarray | None = None
    block_steps: int = 1
    others_planes: np.ndarray | None = None
    times: np.ndarray | None = None

    @property
    def horizon(self) -> int:
        """H."""
        return int(self.reference_heading.shape[-1])

    def slot(self) -> np.ndarray:
        """``slot_offset``, zeros ``(..., 2)`` when absent."""
        if self.slot_offset is None:
            return np.zeros((*self.previous_control.shape[:-1], 2))
        return self.slot_offset

    def others(self) -> tuple[np.ndarray, np.ndarray]:
        """``others_positions (..., M, H, 2)`` and ``others_mask (..., M)`` (M = 0 if absent)."""
        if self.others_positions is None or self.others_mask is None:
            lead = self.previous_control.shape[:-1]
            return np.zeros((*lead, 0, self.horizon, 2)), np.zeros((*lead, 0))
        return self.others_positions, self.others_mask

    def step_times(self) -> np.ndarray:
        """``times (..., H)``, zeros when absent."""
        if self.times is None:
            return np.zeros(self.reference_heading.shape)
        return self.times

    def planes(self) -> np.ndarray:
        """``others_planes (..., M, H, 3)``, zeros (no constraint) when absent."""
        positions, _ = self.others()
        if self.others_planes is None:
            return np.zeros((*positions.shape[:-1], 3))
        return self.others_planes

    @staticmethod
    def stack(items: list[LocalData]) -> LocalData:
        """Stack agents' data along a new leading axis, padding neighbours with mask 0."""
        blocks = {d.block_steps for d in items}
        if len(blocks) != 1:
            raise ValueError(f"cannot stack problems with different block_steps {sorted(blocks)}")
        others = [d.others() for d in items]
        return LocalData(
            neighbour_positions=_pad_into([d.neighbour_positions for d in items], -3),
            neighbour_mask=_pad_into([d.neighbour_mask for d in items], -1),
            desired_distance=_pad_into([d.desired_distance for d in items], -1),
            desired_bearing=_pad_into([d.desired_bearing for d in items], -1),
            others_position_sum=np.stack([d.others_position_sum for d in items]),
            n_uavs=items[0].n_uavs,
            reference_position=np.stack([d.reference_position for d in items]),
            reference_heading=np.stack([d.reference_heading for d in items]),
            previous_control=np.stack([d.previous_control for d in items]),
            slot_offset=np.stack([d.slot() for d in items]),
            others_positions=_pad_into([o[0] for o in others], -3),
            others_mask=_pad_into([o[1] for o in others], -1),
            block_steps=items[0].block_steps,
            others_planes=_pad_into([d.planes() for d in items], -3),
            times=None
            if all(d.times is None for d in items)
            else np.stack([d.step_times() for d in items]),
        )


class CostTerm(Protocol):
    """A named cost term: unweighted, non-negative cost per candidate, shape ``(..., B)``.

    A registered kind also offers ``example(rng)``, a random instance for the generic tests.

    A term that is a sum over the horizon also offers ``per_step(cand, data) -> (..., B, H)``
    so that :class:`CostFunction` sums all weighted terms over the horizon once. Every
    registered kind also has ``symbolic(cand, sym) -> expression`` (CasADi,
    :mod:`swarmpc.cost.symbolic`).
    """

    @property
    def name(self) -> str: ...

    def __call__(self, cand: Candidates, data: LocalData) -> np.ndarray: ...


class StepTerm:
    """Mixin: a term that is a sum over the horizon of ``per_step``."""

    def per_step(self, cand: Candidates, data: LocalData) -> np.ndarray | None:
        raise NotImplementedError

    def __call__(self, cand: Candidates, data: LocalData) -> np.ndarray:
        value = self.per_step(cand, data)
        return np.zeros(cand.shape) if value is None else value.sum(axis=-1)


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

    def term(self, name: str) -> Any:
        """The term called ``name``, or None."""
        return next((t for t in self.terms if t.name == name), None)
