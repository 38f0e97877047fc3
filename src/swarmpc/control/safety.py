"""Safety of the applied input: keep-outs, backup manoeuvres and the check before applying.

Separation and no-fly zones are hard constraints of every local problem
(:mod:`swarmpc.cost.constraints`: a plan that breaks them never beats one that keeps them).
This module holds what the controller adds around them so that a safe input is applied:

* **Keep-outs** (:meth:`SafetyPolicy.keepout`): UAV i keeps ``min_separation_m + margin_m``
  from the estimate of every other UAV it holds, widened for an estimate of age s steps by how
  far that UAV can have departed from the plan it sent since (:func:`~swarmpc.cost.separation.
  departure_bound` at a corner of the input box, up to ``min_separation_m``), and at least by
  s R(2): a UAV silent for longer is taken to fly the rest of the plan it last broadcast, as a
  UAV whose agent is down does (a lost-link rule), departing from it only by the one input it
  applied after sending (R(2) = 12.5 m per step with the default limits).
* **Backups** (:func:`evasive_candidates`): constant-input manoeuvres — hard right, right,
  straight, left, hard left, each at the lowest, the same and the highest acceleration, held
  for the whole look-ahead or for its first quarter or half then straight. A solve whose warm
  start (the rest of the last plan) breaks a constraint starts from the best of them instead
  (:func:`screen_warm_starts`), so the optimizer refines a manoeuvre that keeps clear, and the
  plan it returns is never worse than any backup.
* **Right of way** (:func:`right_of_way`): of two UAVs, the one ahead along the reference
  heading has it (the overtaking UAV keeps clear); of two abreast (along-track offset within a
  keep-out), the one on the right has it (the rule of converging aircraft); exactly level, the
  name that sorts first. A UAV keeps ``min_separation_m + margin_m`` and a band more from the
  UAVs with the right of way over it, and ``min_separation_m + margin_m`` from the others, so
  that between the two only one of them gives way: two UAVs never both dodge into each other. Of two
  backups that rank the same, the one listed first wins, and right turns are listed first:
  UAVs meeting head-on in a mirror image both turn right and pass left to left.
* **The check** (condition E8, ``conflict``): a UAV that does not re-solve re-checks its stored
  plan against the estimates of the step; if the plan breaks a constraint it re-solves, whatever
  the trigger rule says. A UAV whose solve found no feasible plan flies the least-violating one
  (it is no worse than any backup), logged as ``fallback``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from swarmpc.cost.constraints import INFEASIBLE
from swarmpc.cost.problem import LocalProblem, decision_blocks
from swarmpc.cost.separation import departure_bound

__all__ = ["SafetyPolicy", "evasive_candidates", "right_of_way", "screen_warm_starts"]


@dataclass(frozen=True)
class SafetyPolicy:
    """The safety settings of every agent of a run.

    ``keepout_m``: the keep-out of a UAV from a fresh estimate of a UAV that has the right of
    way over it (``min_separation_m + margin_m`` plus the yielding band; 0 switches the
    separation constraint off); ``yield_keepout_m``: its keep-out from a UAV it has the right
    of way over (``min_separation_m + margin_m``); ``widen_max_m``: the most a stale
    estimate's keep-out grows; ``sense_range_m``: UAVs within it hear each other's messages
    directly; ``widening``: ``(S,)`` m, the growth for an estimate of age s (index s, the last
    value for older ones); ``backups``: ``(K, D)`` decision vectors of the backup manoeuvres.
    """

    keepout_m: float
    widen_max_m: float
    sense_range_m: float
    widening: np.ndarray
    backups: np.ndarray = field(repr=False)
    yield_keepout_m: float = 0.0

    @classmethod
    def from_limits(
        cls,
        min_separation: float,
        margin: float,
        sense_range: float,
        accel: tuple[float, float],
        yaw_rate: tuple[float, float],
        speed: tuple[float, float],
        dt: float,
        horizon: int,
        block_steps: int,
        rk4: bool = False,
        slot_spacing: float = math.inf,
    ) -> SafetyPolicy:
        """The policy of a scenario's limits (units as in :class:`SafetyPolicy`);
        ``slot_spacing`` is the distance of the formation's two closest slots (m).

        Both UAVs of a pair keep ``min_separation + margin`` from each other's plans; the one
        without the right of way keeps a band more, ``margin`` wide (less where the formation's
        closest slots are nearer than ``min_separation + 2 margin``: at most 0.95 of their
        distance), so that between the two keep-outs only it gives way, and the other's
        constraint is a backstop that still holds the minimum plus the margin. With one
        keep-out for both, the two dodged into each other (a 6-UAV mirror closed to 9 m); with
        the other UAV keeping less than the minimum (55 or 75 m), the yielding one was boxed in
        (71 and 89 m); with the band, 116–149 m on the same five crossings.
        """
        if min_separation <= 0.0:
            base = 0.0
            band = 0.0
        else:
            base = min_separation + margin
            band = float(np.clip(0.95 * slot_spacing - base, 0.0, margin))
        widen_max = min_separation
        steps = max(4 * horizon, 8)
        corner = np.tile([accel[0], yaw_rate[0]], (steps, 1))
        bound = departure_bound(corner, accel, yaw_rate, speed, dt, rk4)
        # Age 0: none; age s: the bound at step s (k = s + 1 of a plan s steps old), capped; and
        # at least s times its growth per step after one differing input, R(2): a UAV silent
        # that long is taken to fly the plan it last broadcast (its agent down, or its radio:
        # a lost-link rule), which departs from it only by the input applied after sending.
        ages = np.arange(steps, dtype=float)
        capped = np.minimum(np.concatenate(([0.0], bound[1:])), widen_max)
        widening = np.maximum(capped, bound[1] * ages)
        backups = evasive_candidates(accel, yaw_rate, horizon, block_steps)
        return cls(base + band, widen_max, sense_range, widening, backups, base)

    def keepout(self, ages: np.ndarray, right_of_way: np.ndarray | None = None) -> np.ndarray:
        """Keep-out distances ``(M,)`` m of estimates of ``ages (M,)`` steps: ``keepout_m``
        from a UAV that has the right of way over this one (``right_of_way (M,)`` True, the
        default), ``yield_keepout_m`` from the others; both widened by the age."""
        if self.keepout_m <= 0.0:
            return np.zeros(np.shape(ages))
        index = np.minimum(np.asarray(ages, dtype=int), self.widening.shape[0] - 1)
        base = np.full(np.shape(ages), self.keepout_m)
        if right_of_way is not None:
            base = np.where(right_of_way, self.keepout_m, self.yield_keepout_m)
        return base + self.widening[np.maximum(index, 0)]


def right_of_way(
    own: np.ndarray,
    others: np.ndarray,
    heading: float,
    abreast_m: float,
    name: str,
    names: Sequence[str],
) -> np.ndarray:
    """Which of the other UAVs have the right of way over this one, ``(M,)`` bool.

    ``own (2,)`` this UAV's position, ``others (M, 2)`` the others' (m), ``heading`` the
    reference heading (rad), ``abreast_m`` the along-track offset within which two UAVs count
    as abreast, ``name`` and ``names (M,)`` for exact ties. The relation is antisymmetric: of
    two UAVs exactly one has it over the other (both compute it from the same positions when
    their estimates are current).
    """
    if len(others) == 0:
        return np.zeros(0, dtype=bool)
    gap = np.asarray(others, dtype=float) - np.asarray(own, dtype=float)
    c, s = math.cos(heading), math.sin(heading)
    along = gap[:, 0] * c + gap[:, 1] * s
    left = -gap[:, 0] * s + gap[:, 1] * c
    by_name = np.array([n < name for n in names])
    abreast = np.abs(along) <= abreast_m
    lateral = np.where(left != 0.0, left < 0.0, by_name)
    return np.where(abreast, lateral, along > 0.0)


def evasive_candidates(
    accel: tuple[float, float], yaw_rate: tuple[float, float], horizon: int, block_steps: int
) -> np.ndarray:
    """The backup manoeuvres as decision vectors ``(K, D)``, right turns first.

    Yaw rates: the lowest (hardest right), half of it, 0, half the highest, the highest; each
    at the lowest, zero (clipped into the box) and the highest acceleration; each held for the
    whole look-ahead, for its first half, and for its first quarter (then zero inputs, clipped).
    K = 45 with the default limits; D = 2 ceil(H / block_steps).
    """
    n = decision_blocks(horizon, block_steps)
    yaws = (yaw_rate[0], 0.5 * yaw_rate[0], 0.0, 0.5 * yaw_rate[1], yaw_rate[1])
    accels = (0.0, accel[0], accel[1])
    rows = []
    for fraction in (1.0, 0.5, 0.25):
        held = max(1, math.ceil(n * fraction))
        for yaw in yaws:
            for acc in accels:
                a = np.full(n, min(max(0.0, accel[0]), accel[1]))
                w = np.full(n, min(max(0.0, yaw_rate[0]), yaw_rate[1]))
                a[:held] = min(max(acc, accel[0]), accel[1])
                w[:held] = min(max(yaw, yaw_rate[0]), yaw_rate[1])
                rows.append(np.concatenate((a, w)))
    out = np.unique(np.array(rows), axis=0, return_index=True)[1]
    ordered = np.array(rows)[np.sort(out)]  # drop repeats, keep the order (right turns first)
    ordered.flags.writeable = False
    return ordered


def screen_warm_starts(
    problems: Sequence[LocalProblem],
    objective_of: Callable[[Sequence[LocalProblem]], Callable[[np.ndarray], np.ndarray]],
    backups: np.ndarray,
) -> list[LocalProblem]:
    """The problems, each whose warm start breaks a constraint (or is missing) starting from the
    best-ranked of its warm start and the ``backups (K, D)`` instead; the others unchanged.

    One objective call for all problems (A, 1 + K, D). Ties go to the earlier row: the warm
    start, then the backups in their order (right of way).
    """
    if not problems:
        return []
    rows = []
    for p in problems:
        warm = p.warm_start if p.warm_start is not None else backups[0]
        rows.append(np.vstack((warm[None], backups)))
    ranks = np.asarray(objective_of(problems)(np.stack(rows)))
    out = []
    for p, rank, cand in zip(problems, ranks, rows, strict=True):
        if p.warm_start is not None and rank[0] <= INFEASIBLE:
            out.append(p)
            continue
        best = int(np.argmin(rank))  # the first of equal ranks
        out.append(replace(p, warm_start=np.array(cand[best])))
    return out
