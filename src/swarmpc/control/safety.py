"""Safety of the applied input: separating planes, keep-outs, backups and the check.

Separation and no-fly zones are hard constraints of every local problem
(:mod:`swarmpc.cost.constraints`: a plan that breaks them never beats one that keeps them).
This module holds what the controller adds around them so that a safe input is applied:

* **Separating planes** (:func:`separating_planes`): UAV i's separation constraint against
  UAV m at step k is a half-plane between the two estimated paths p̂_i(k) and p̂_m(k) (the
  plans both sent this step, which both hold alike): i may move towards m by at most its share
  w of the slack D(k) − d, m by the rest. Two plans that keep their half-planes are at least d
  apart at every step however both re-plan at once; the plan a UAV flies on keeps its own
  half-plane whenever the two estimates are d apart, which they are at the next step if both
  kept their planes at this one. So a feasible plan (the rest of the last one) exists at every
  solve over the steps the last plans covered; constraints against the distance to the others'
  sent plans instead had no such plan when many UAVs re-planned at once (crowded crossings of
  16 UAVs came to 14–22 m, docs/method.md). Where two estimates conflict (closer than d) the
  normal is the pair's miss vector, biased to the right (the right-hand rule,
  :data:`RIGHT_HAND_BIAS`): estimates that pass through each other keep one side. A pair in
  conflict with nobody else whose gap now lies across both headings keeps its present sides
  instead (the side rule, :mod:`swarmpc.control.sides`): aircraft turn apart faster than
  speed changes part them along track.
* **Keep-outs** (:meth:`SafetyPolicy.keepout`): d = ``min_separation_m + margin_m``, widened for
  an estimate of age s steps by how far that UAV can have departed from the plan it sent since
  (:func:`~swarmpc.cost.separation.departure_bound` at a corner of the input box, up to
  ``min_separation_m``), and at least by s R(2): a UAV silent for longer is taken to fly the
  rest of the plan it last broadcast, as a UAV whose agent is down does (a lost-link rule),
  departing from it only by the one input it applied after sending (R(2) = 12.5 m per step with
  the default limits). Against a stale estimate a UAV takes the whole slack (share 1): the
  other may not be planning against its current plan.
* **Backups** (:func:`evasive_candidates`): constant-input manoeuvres — hard right, right,
  straight, left, hard left, each at the lowest, the same and the highest acceleration, held
  for the whole look-ahead or for its first quarter or half then straight. A solve whose warm
  start (the rest of the last plan) breaks a constraint starts from the best of them instead
  (:func:`screen_warm_starts`), so the optimizer refines a manoeuvre that keeps clear, and the
  plan it returns is never worse than any backup.
* **Right of way** (:func:`right_of_way`): of two UAVs, the one ahead along the reference
  heading has it (the overtaking UAV keeps clear); of two abreast (along-track offset within a
  keep-out), the one on the right has it (the rule of converging aircraft); exactly level, the
  name that sorts first. The UAV without it takes ``yield_share`` of the pair's slack, and only
  it carries the separation term against the other. Of two backups that rank the same, the one
  listed first wins, and right turns are listed first: UAVs meeting head-on in a mirror image
  both turn right and pass left to left.
* **Repair solves** (:func:`repair_solves`): a solve that found no feasible plan is run again
  from its best plan with a fresh random stream, up to ``repair_solves`` times (2 by default),
  keeping the better. In crowded crossings the swarm optimizers' budget can run out before
  they find the plan that fixes a conflict at the far end of the look-ahead, and an unfixed
  conflict comes closer every step: an antipodal swap of 50 UAVs came to 84 m with none and
  kept 114 m with two. Runs whose solves are all feasible (Example 1, the grid) never repair.
* **The check** (condition E8, ``conflict``): a UAV that does not re-solve re-checks its stored
  plan against the planes of the step; if the plan breaks one it re-solves, whatever the
  trigger rule says. A UAV whose solve found no feasible plan flies the least-violating one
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
from swarmpc.optimizers.base import OptimizeResult

__all__ = [
    "RIGHT_HAND_BIAS",
    "RIGHT_HAND_SPEED",
    "YIELD_SHARE",
    "SafetyPolicy",
    "evasive_candidates",
    "repair_solves",
    "right_of_way",
    "screen_warm_starts",
    "separating_planes",
]


@dataclass(frozen=True)
class SafetyPolicy:
    """The safety settings of every agent of a run.

    ``keepout_m``: the distance d two UAVs' plans keep (``min_separation_m + margin_m``; 0
    switches the separation constraint off); ``yield_share``: the part of a pair's slack (or
    shortfall) D − d that the UAV without the right of way takes (the other takes the rest,
    :func:`separating_planes`); ``widen_max_m``: the most a stale estimate's keep-out grows;
    ``sense_range_m``: UAVs within it hear each other's messages directly; ``widening``:
    ``(S,)`` m, the growth for an estimate of age s (index s, the last value for older ones);
    ``backups``: ``(K, D)`` decision vectors of the backup manoeuvres; ``repairs``: the
    most repair solves of a solve that found no feasible plan (:func:`repair_solves`);
    ``right_hand_bias``: the right-hand rule where two plans conflict (:func:`separating_planes`);
    ``descent``: the most iterations of the local descent on the violation of a solve that
    still found no feasible plan after its repairs (:mod:`swarmpc.control.descent`).
    """

    keepout_m: float
    widen_max_m: float
    sense_range_m: float
    widening: np.ndarray
    backups: np.ndarray = field(repr=False)
    yield_share: float = 0.5
    repairs: int = 0
    right_hand_bias: float = 0.0
    descent: int = 0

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
        repairs: int = 0,
        descent: int = 0,
    ) -> SafetyPolicy:
        """The policy of a scenario's limits (units as in :class:`SafetyPolicy`)."""
        base = 0.0 if min_separation <= 0.0 else min_separation + margin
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
        return cls(base, widen_max, sense_range, widening, backups, YIELD_SHARE, repairs,
                   RIGHT_HAND_BIAS, descent)  # fmt: skip

    def keepout(self, ages: np.ndarray) -> np.ndarray:
        """Keep-out distances ``(M,)`` m from estimates of ``ages (M,)`` steps: ``keepout_m``
        widened by the age."""
        if self.keepout_m <= 0.0:
            return np.zeros(np.shape(ages))
        index = np.minimum(np.asarray(ages, dtype=int), self.widening.shape[0] - 1)
        return self.keepout_m + self.widening[np.maximum(index, 0)]

    def shares(self, ages: np.ndarray, right_of_way: np.ndarray) -> np.ndarray:
        """This UAV's part of each pair's slack, ``(M,)`` in (0, 1]: ``yield_share`` against a
        UAV that has the right of way over it (``right_of_way (M,)`` True), the rest against
        the others, and all of it against a stale estimate (``ages (M,)`` > 0: that UAV may not
        be solving against this one's current plan)."""
        mine = np.where(right_of_way, self.yield_share, 1.0 - self.yield_share)
        return np.where(np.asarray(ages) > 0, 1.0, mine)


YIELD_SHARE = 0.5
"""Default :attr:`SafetyPolicy.yield_share`."""

RIGHT_HAND_SPEED = 0.25
"""The estimates' relative speed (a fraction of the keep-out per step) from which a conflict's
normal is the miss vector alone; below it the normal blends the line between the two estimates
in, in proportion (:func:`separating_planes`): a dense block whose UAVs close slowly keeps the
line, which the miss vector of a slow, ill-defined relative velocity served badly (a 50-UAV
block forming a ring came to 65 m on it)."""

RIGHT_HAND_BIAS = 0.25
"""The right-hand rule's bias (a fraction of the keep-out, :func:`separating_planes`): how far
to the right of the relative velocity a conflict's miss vector is moved, so that two UAVs on an
exact collision course each give way to their right."""


def separating_planes(
    own: np.ndarray,
    others: np.ndarray,
    keepout: np.ndarray,
    share: np.ndarray,
    now_gap: np.ndarray,
    right_hand: float = 0.0,
) -> np.ndarray:
    """The separation constraint of UAV i against each other UAV m: a half-plane per step.

    ``own (H, 2)`` is p̂_i(1..H), i's estimated path (its plan as the others hold it, from the
    message it sent this step), ``others (M, H, 2)`` the others' p̂_m(1..H), ``keepout (M,)``
    the distances d_m to keep (m; 0: none), ``share (M,)`` the part w_m of each pair's slack i
    takes, ``now_gap (M, 2)`` the others' positions now minus i's (the normal where two
    estimated positions coincide). Returns ``(M, H, 3)`` rows [n_x, n_y, b]: a plan p keeps

        n · p(k) ≤ b = n · p̂_i(k) + w_m (D(k) − d_m),  n = (p̂_m(k) − p̂_i(k)) / D(k),

    with D(k) = |p̂_m(k) − p̂_i(k)|: i moves towards m, along the line between the two
    estimates, by at most its share of the slack D − d_m (away by its share of a shortfall).
    m builds the same rows from the same two estimates with −n and the share 1 − w_m, so any
    two plans that keep their rows are at least d_m apart at every step, n · (p_m − p_i) ≥ d_m,
    however both re-plan in the same step; and the plan a UAV flies on (its estimate itself)
    keeps its row whenever the two estimates are d_m apart, which two such plans are at the
    next step. So a feasible plan always exists over the steps the previous plans covered.

    **Right-hand rule** (``right_hand`` > 0). Where the two estimates are closer than d_m (a
    conflict), the normal is the direction of the pair's miss vector instead: the gap less its
    part along the estimates' relative velocity u (the direction the gap moves from this step to
    the next), plus ``right_hand`` d_m times R(−90°) u, blended with the plain normal below a
    relative speed of :data:`RIGHT_HAND_SPEED` d_m a step, and the slack is measured along it:
    b = n' · p̂_i(k) + w_m (n' · (p̂_m(k) − p̂_i(k)) − d_m). m's gap, relative velocity and
    miss vector are the negatives of i's, so it builds −n' and the two rows still add up to
    n' · (p_m − p_i) ≥ d_m. The line between two estimates that pass through each other turns
    round at the crossing, so its half-planes ask each UAV to stay behind its estimate before
    and ahead of it after, which no fixed-wing UAV can do; the miss vector keeps its side
    through the crossing, so the two pass abreast, and on an exact collision course (no miss)
    the bias sends each to its own right: they pass left to left. Apart (D ≥ d_m) the normal
    is the plain one, and the rest of the last plan keeps its row.
    """
    own = np.asarray(own, dtype=float)
    gap = np.asarray(others, dtype=float) - own[None]
    dist = np.hypot(gap[..., 0], gap[..., 1])
    tie = np.asarray(now_gap, dtype=float)
    tie_len = np.hypot(tie[:, 0], tie[:, 1])
    tie = np.where(tie_len[:, None] > 0.0, tie / np.where(tie_len > 0.0, tie_len, 1.0)[:, None],
                   np.array([1.0, 0.0]))  # fmt: skip
    safe = dist > 1e-9
    normal = np.where(safe[..., None], gap / np.where(safe, dist, 1.0)[..., None], tie[:, None])
    keep = np.asarray(keepout, dtype=float)[:, None]
    nx, ny = normal[..., 0], normal[..., 1]
    conflict = dist < keep
    if right_hand > 0.0 and gap.shape[1] > 1:
        # The miss vector: the gap less its part along the relative velocity of the estimates
        # (forward differences; the last step repeats the one before), biased to the right.
        vel = np.concatenate((gap[:, 1:] - gap[:, :-1], gap[:, -1:] - gap[:, -2:-1]), axis=1)
        speed = np.hypot(vel[..., 0], vel[..., 1])
        moving = speed > 1e-9
        ux = np.where(moving, vel[..., 0] / np.where(moving, speed, 1.0), 0.0)
        uy = np.where(moving, vel[..., 1] / np.where(moving, speed, 1.0), 0.0)
        ahead = gap[..., 0] * ux + gap[..., 1] * uy
        bias = right_hand * keep
        mx = (gap[..., 0] - ahead * ux) + bias * uy
        my = (gap[..., 1] - ahead * uy) - bias * ux
        miss = np.hypot(mx, my)
        # Blended with the plain normal by the relative speed (all of it from a quarter
        # keep-out a step): slowly closing estimates (a dense block) keep the line between them.
        lam = np.minimum(speed / (RIGHT_HAND_SPEED * np.where(keep > 0.0, keep, 1.0)), 1.0)
        bx = (1.0 - lam) * nx + lam * (mx / np.where(miss > 1e-9, miss, 1.0))
        by = (1.0 - lam) * ny + lam * (my / np.where(miss > 1e-9, miss, 1.0))
        blend = np.hypot(bx, by)
        use = conflict & moving & (miss > 1e-9) & (blend > 1e-9)
        rx = np.where(use, bx / np.where(use, blend, 1.0), nx)
        ry = np.where(use, by / np.where(use, blend, 1.0), ny)
        normal = np.stack((rx, ry), axis=-1)
        along = np.where(use, rx * gap[..., 0] + ry * gap[..., 1], dist)
    else:
        along = dist
    bound = (normal[..., 0] * own[None, :, 0] + normal[..., 1] * own[None, :, 1]) + np.asarray(
        share, dtype=float
    )[:, None] * (along - keep)
    rows = np.concatenate((normal, bound[..., None]), axis=-1)
    return np.where((keep > 0.0)[..., None], rows, 0.0)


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


def repair_solves(
    problems: Sequence[LocalProblem],
    results: Sequence[OptimizeResult],
    solve: Callable[[Sequence[LocalProblem], list[np.random.Generator]], list[OptimizeResult]],
    rng_of: Callable[[int, int], np.random.Generator],
    rounds: int,
) -> list[OptimizeResult]:
    """The ``results`` of ``problems``, each that found no feasible plan (rank above
    :data:`~swarmpc.cost.constraints.INFEASIBLE`) solved again from its best plan (as the warm
    start) by ``solve(problems, rngs)``, up to ``rounds`` times or until it finds one.

    ``rng_of(k, r)`` is problem k's random stream for repair round r = 1..rounds (a stream of
    its own, so that a problem's outcome does not depend on the others of the batch). A repair
    keeps the better of its result and the one before (never worse); the evaluations add up and
    the trace stays the first solve's. Feasible results are returned as they are, so a run
    whose solves all find feasible plans solves exactly as without repairs.
    """
    out = list(results)
    for r in range(1, rounds + 1):
        again = [k for k, res in enumerate(out) if res.cost > INFEASIBLE]
        if not again:
            break
        starts = [replace(problems[k], warm_start=np.asarray(out[k].x)) for k in again]
        for k, new in zip(again, solve(starts, [rng_of(k, r) for k in again]), strict=True):
            old = out[k]
            best = new if new.cost < old.cost else old
            out[k] = replace(best, evaluations=old.evaluations + new.evaluations, trace=old.trace)
    return out
