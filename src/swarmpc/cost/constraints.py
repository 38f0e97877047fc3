"""The hard constraints of the local problem and the feasibility-first ranking of candidates.

A plan is **feasible** when, at every step k = 1..L of its first L steps (the separation
look-ahead, ``Constraints.separation_steps``), its position p(k) keeps the half-plane
n_m(k) · p(k) ≤ b_m(k) of every other UAV m it holds an estimate of (``LocalData.
others_planes``, built by :func:`swarmpc.control.safety.separating_planes` so that two UAVs
keeping their planes are at least the keep-out apart), and at every step k = 1..H of the
horizon stays outside every no-fly zone (signed distance s_iz ≤ 0 to its edge, positive
inside: a circle's R_z − d_iz, a polygon's distance to its nearest edge, the zone where it is
at that step's time). Its **violation** is how far it breaks them, in metres summed over those
steps:

    v = Σ_{k≤L} (L + 1 − k) Σ_m max(0, n_m(k) · p(k) − b_m(k))
        + Σ_{k≤H} (H + 1 − k) Σ_z max(0, s_iz(k))

(≥ 0; a breach weighs more the sooner it comes, so that of two plans that cannot keep clear
the one that gives way now wins over one that cuts across and hopes, and a plan does not
enter a zone now to spare a conflict with another UAV's plan 14 s ahead).

Separation over L steps, three times the time a UAV needs to move a keep-out aside by turning
(:func:`~swarmpc.cost.separation.separation_lookahead`): a conflict further ahead is resolved
once it comes within L, and the separation *term* of the cost keeps pushing plans apart over
the whole horizon.

Candidates are compared by Deb's rules (Deb, "An efficient constraint handling method for
genetic algorithms", CMAME 186, 2000): a feasible candidate beats every infeasible one; of two
feasible ones the lower cost wins; of two infeasible ones the smaller violation wins. The rules
are a total order, so they are written once here as one number per candidate, the **rank**
(:func:`ranked`): the cost itself when feasible (capped at :data:`INFEASIBLE`, which no real cost
reaches), ``INFEASIBLE + v`` when not. Every comparison an optimizer makes (``<``, sorting,
taking the best) on ranks is Deb's comparison, so every optimizer — and the compiled solves —
handle the constraints by construction, without a line of their own; among feasible plans the
cost is exactly the paper's. Violations are resolved to 1.2e-4 m at this offset.

:func:`ranked_scalar` is the same formula on one candidate for compiled code (the kernel
inlines it); :func:`ranked` is its numpy form, and :func:`split` undoes it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from swarmpc.cost.base import Candidates, LocalData
from swarmpc.cost.no_fly import NoFlyZones, zone_geometry

__all__ = [
    "INFEASIBLE",
    "Constraints",
    "feasible",
    "ranked",
    "ranked_scalar",
    "split",
]

INFEASIBLE = 1.0e12
"""Rank offset of infeasible candidates: above any cost a feasible plan can have (the largest
default costs, a 100-UAV swarm 10 km off its reference, are about 1e9)."""


def ranked_scalar(cost: float, violation: float) -> float:
    """Rank of one candidate (see the module docstring): ``cost`` if ``violation <= 0`` (capped
    at :data:`INFEASIBLE`, non-finite → inf), else ``INFEASIBLE + violation``."""
    if violation > 0.0:
        return INFEASIBLE + violation if math.isfinite(violation) else math.inf
    if not math.isfinite(cost):
        return math.inf
    return min(cost, INFEASIBLE)


def ranked(cost: np.ndarray, violation: np.ndarray) -> np.ndarray:
    """:func:`ranked_scalar` elementwise: ranks of the same shape as ``cost`` and ``violation``."""
    cost = np.asarray(cost, dtype=float)
    violation = np.asarray(violation, dtype=float)
    good = np.where(np.isfinite(cost), np.minimum(cost, INFEASIBLE), np.inf)
    bad = np.where(np.isfinite(violation), INFEASIBLE + violation, np.inf)
    return np.where(violation > 0.0, bad, good)


def feasible(rank: np.ndarray | float) -> np.ndarray | bool:
    """Whether a rank is that of a feasible candidate."""
    return np.asarray(rank) <= INFEASIBLE if np.ndim(rank) else bool(rank <= INFEASIBLE)


def split(rank: float) -> tuple[float, float]:
    """``(cost, violation)`` of a rank: the cost and 0 when feasible, NaN and the violation
    when not (an infeasible rank keeps no cost)."""
    if rank <= INFEASIBLE:
        return float(rank), 0.0
    return math.nan, float(rank - INFEASIBLE)


@dataclass(frozen=True)
class Constraints:
    """The constraints of every local problem of a run: the zones and the separation
    look-ahead L (steps; the keep-outs come with each problem's data,
    ``LocalData.others_keepout``: 0 for an other UAV means no constraint against it, as with
    ``safety.min_separation_m = 0``), and ``zone_margin`` (m): plans keep that much outside
    every zone's radius (the plant may fly wide of the plan: an aircraft rolls into a turn)."""

    zones: NoFlyZones
    separation_steps: int = 1_000_000
    zone_margin: float = 0.0

    def violation(self, cand: Candidates, data: LocalData) -> np.ndarray:
        """v per candidate, ``(..., B)`` m (0: feasible); the numpy reference of the kernel's."""
        total = np.zeros(cand.shape)
        planes = data.planes()
        if planes.shape[-3]:
            steps = min(self.separation_steps, cand.x.shape[-1])
            urgency = (self.separation_steps - np.arange(steps)).astype(float)
            for m in range(planes.shape[-3]):
                nx = planes[..., m, None, :steps, 0]
                ny = planes[..., m, None, :steps, 1]
                b = planes[..., m, None, :steps, 2]
                breach = np.maximum(nx * cand.x[..., :steps] + ny * cand.y[..., :steps] - b, 0.0)
                total += (breach * urgency).sum(axis=-1)
        if len(self.zones):
            total += self.zone_violation(cand, data)
        return total

    def zone_violation(self, cand: Candidates, data: LocalData) -> np.ndarray:
        """Σ_k (H + 1 − k) Σ_z max(0, s_z(k) + margin) per candidate, ``(..., B)`` m: s the
        signed distance to zone z's edge (positive inside) where the zone is at step k's
        time."""
        total = np.zeros(cand.shape)
        times = None if data.times is None else data.times[..., None, :]  # (..., 1, H)
        steps = cand.x.shape[-1]
        urgency = (steps - np.arange(steps)).astype(float)  # H + 1 − k for k = 1..H
        for z in range(len(self.zones)):
            if self.zones.polygon(z) is None and not self.zones.moving:
                cx, cy = self.zones.centers[z]
                out_to = self.zones.radii[z] + self.zone_margin
                depth = out_to - np.hypot(cand.x - cx, cand.y - cy)
            else:
                position = np.stack((cand.x, cand.y), axis=-1)
                depth = zone_geometry(position, self.zones, z, times)[0] + self.zone_margin
            total += (np.maximum(depth, 0.0) * urgency).sum(axis=-1)
        return total
