"""Feasibility restoration: a local descent on the violation of solves that found no safe plan.

A swarm optimizer that ends its budget without a feasible plan returns its least-violating
candidate (Deb's rules, :mod:`swarmpc.cost.constraints`). In crowded crossings that candidate
often misses the feasible set by a few metres at a few steps — a shortfall a small, directed
change of the plan removes, but one a population's random moves rarely find in 20 dimensions.
:func:`descend_violation` makes that change: from the best plan, a projected descent on the
rank (``INFEASIBLE + v``: the violation v in metres, weighted towards the near steps) with
central finite differences along each coordinate of the decision vector and a line search
along the normalised direction, in the box. It stops at the first feasible candidate (the
cheapest of those it evaluated in that iteration), or after ``iterations``, and keeps the best
plan it met: never worse than the result it started from.

Deterministic (no random stream) and per problem: a problem's outcome is the same alone as in
a batch. Each iteration costs 2D + :data:`LINE_STEPS` evaluations (48 with the default 10
blocks of two inputs), against the thousands of a solve, and runs only on infeasible results,
so runs whose solves all find feasible plans are unchanged.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import replace

import numpy as np

from swarmpc.cost.constraints import INFEASIBLE
from swarmpc.cost.problem import LocalProblem
from swarmpc.optimizers.base import OptimizeResult
from swarmpc.optimizers.box import Bounds

__all__ = ["FIRST_STEP", "LINE_STEPS", "MIN_STEP", "descend_violation"]

FIRST_STEP = 0.02
"""The first finite-difference step, a fraction of each coordinate's box width."""

MIN_STEP = 1e-4
"""The descent of a problem stops once its finite-difference step is below this fraction."""

LINE_STEPS = 8
"""Points of the line search: a move of 2^-s half box widths along the direction, s = 0..7."""


def descend_violation(
    problems: Sequence[LocalProblem],
    results: Sequence[OptimizeResult],
    objective_of: Callable[[Sequence[LocalProblem]], Callable[[np.ndarray], np.ndarray]],
    bounds: Bounds,
    iterations: int,
) -> list[OptimizeResult]:
    """The ``results`` of ``problems``, each above :data:`INFEASIBLE` (no feasible plan)
    replaced by the best plan of a local descent on its rank from ``result.x``.

    ``objective_of(problems)`` is the batched objective ``f(X (A, B, D)) -> ranks (A, B)``
    of those problems; ``bounds`` the decision box ``(D,)``. Per iteration and problem: the
    ranks at x ± h e_d (h a fraction of the box width, halved after an iteration that does
    not improve), the direction g of their differences scaled to the box, and the ranks at x −
    2^-s (width / 2) g / |g|, s = 0..:data:`LINE_STEPS` − 1, all clipped into the box. The
    best of these becomes x when it ranks lower. A feasible candidate ends the descent. The
    result keeps its trace; its evaluations grow by those of the descent.
    """
    out = list(results)
    todo = [k for k, r in enumerate(out) if r.cost > INFEASIBLE]
    if not todo or iterations <= 0:
        return out
    lower, upper = np.asarray(bounds.lower, float), np.asarray(bounds.upper, float)
    width = upper - lower
    dim = width.shape[0]
    eye = np.eye(dim)
    alphas = 0.5 ** np.arange(LINE_STEPS)
    x = {k: np.clip(np.asarray(out[k].x, dtype=float), lower, upper) for k in todo}
    rank = {k: float(out[k].cost) for k in todo}
    step = dict.fromkeys(todo, FIRST_STEP)
    used = dict.fromkeys(todo, 0)
    active = list(todo)
    for _ in range(iterations):
        if not active:
            break
        f = objective_of([problems[k] for k in active])
        base = np.stack([x[k] for k in active])  # (A, D)
        h = np.array([step[k] for k in active])[:, None] * width[None]  # (A, D)
        plus = np.clip(base[:, None] + eye[None] * h[:, None], lower, upper)  # (A, D, D)
        minus = np.clip(base[:, None] - eye[None] * h[:, None], lower, upper)
        probes = np.asarray(f(np.concatenate((plus, minus), axis=1)))  # (A, 2D)
        dx = np.clip(base + h, lower, upper) - np.clip(base - h, lower, upper)  # (A, D)
        grad = np.where(dx > 0.0, (probes[:, :dim] - probes[:, dim:])
                        / np.where(dx > 0.0, dx, 1.0), 0.0) * width[None]  # fmt: skip
        norm = np.linalg.norm(grad, axis=1)
        direction = -grad / np.where(norm > 0.0, norm, 1.0)[:, None] * (0.5 * width)[None]
        line = np.clip(base[:, None] + alphas[None, :, None] * direction[:, None], lower, upper)
        ranks = np.concatenate((probes, np.asarray(f(line))), axis=1)  # (A, 2D + LINE_STEPS)
        points = np.concatenate((plus, minus, line), axis=1)
        still = []
        for a, k in enumerate(active):
            used[k] += ranks.shape[1]
            best = int(np.argmin(ranks[a]))  # the first of equal ranks
            if ranks[a, best] < rank[k]:
                x[k], rank[k] = points[a, best].copy(), float(ranks[a, best])
            else:
                step[k] *= 0.5
            if rank[k] > INFEASIBLE and step[k] >= MIN_STEP:
                still.append(k)
        active = still
    for k in todo:
        old = out[k]
        if rank[k] < old.cost:
            out[k] = replace(old, x=x[k], cost=rank[k], evaluations=old.evaluations + used[k])
        else:
            out[k] = replace(old, evaluations=old.evaluations + used[k])
    return out
