"""The side rule: a converging pair apart from the rest keeps its present sides.

:func:`~swarmpc.control.safety.separating_planes` gives a conflicting pair the normal of its
miss vector (the right-hand rule), which parts estimates that pass through each other abreast.
Two aircraft that start a little beyond the keep-out on converging headings have a gap across
their tracks and a relative velocity along it, so the miss vector parts them along track, where
only speed changes move them; turning away parts them faster. :func:`side_rule` makes such a
pair keep its present sides (:func:`keep_sides`) when neither UAV is in conflict with a third
(:func:`conflict_counts`): a crowd converging on a point that kept its sides jammed at the
centre, where the miss vector lets the paths pass (docs/method.md, "Side rule").
"""

from __future__ import annotations

import math

import numpy as np

from swarmpc.control.held import box_gaps

__all__ = ["conflict_counts", "keep_sides", "side_rule"]


def conflict_counts(
    table: np.ndarray, rows: np.ndarray, keepout: float, boxes: np.ndarray | None = None
) -> np.ndarray:
    """How many other UAVs each of ``rows`` is in conflict with, ``(P,)`` int.

    ``table (N, L, 2)`` holds the estimated positions over the look-ahead of every UAV a UAV
    holds (its own included), ``rows (P,)`` indexes it; UAV r is in conflict with q ≠ r when
    their paths come closer than ``keepout`` (m) at some step. Every UAV that holds the same
    estimates computes the same counts, so both UAVs of a pair agree on them (the side rule rests
    on that).

    ``boxes (N, 4)`` bound each row's positions (min x, max x, min y, max y; over these steps
    or more; None: taken from ``table``): only the UAVs whose boxes come within ``keepout`` of a
    row's are compared step by step (the others cannot be in conflict with it).
    """
    table = np.asarray(table, dtype=float)
    rows = np.asarray(rows, dtype=int)
    if rows.size == 0 or table.shape[0] == 0:
        return np.zeros(rows.shape[0], dtype=int)
    if boxes is None:
        x, y = table[..., 0], table[..., 1]
        boxes = np.stack((x.min(axis=1), x.max(axis=1), y.min(axis=1), y.max(axis=1)), axis=1)
    counts = np.zeros(rows.shape[0], dtype=int)
    for p, r in enumerate(rows):
        maybe = np.flatnonzero(box_gaps(boxes[r], boxes) <= keepout * (1.0 + 1e-9) + 1e-6)
        maybe = maybe[maybe != r]
        gap = table[maybe] - table[r][None]  # (Q, L, 2)
        counts[p] = int((np.hypot(gap[..., 0], gap[..., 1]) < keepout).any(axis=-1).sum())
    return counts


def _conflict_steps(
    own: np.ndarray, others: np.ndarray, keepout: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The gaps ``(M, H, 2)`` from ``own (H, 2)`` to ``others (M, H, 2)`` and the conflict steps
    ``(M, H)`` bool: closer than the pair's ``keepout (M,)`` (m; 0: never)."""
    gap = np.asarray(others, dtype=float) - np.asarray(own, dtype=float)[None]
    keep = np.asarray(keepout, dtype=float)[:, None]
    return gap, (np.hypot(gap[..., 0], gap[..., 1]) < keep) & (keep > 0.0)


def keep_sides(
    planes: np.ndarray,
    own: np.ndarray,
    others: np.ndarray,
    keepout: np.ndarray,
    share: np.ndarray,
    now_gap: np.ndarray,
    apart: np.ndarray,
) -> np.ndarray:
    """The side rule: the half-planes ``planes (M, H, 3)`` (of
    :func:`~swarmpc.control.safety.separating_planes`, same
    arguments: ``own (H, 2)``, ``others (M, H, 2)``, ``keepout``, ``share``, ``now_gap``), with
    each conflicting pair that is ``apart (M,)`` (neither UAV in conflict with a third) keeping
    its present sides where that is the easier way apart.

    Two aircraft that start a little beyond the keep-out on converging headings have a gap
    across their tracks and a relative velocity along it, so the miss vector (the right-hand
    rule) parts them along track, where only speed changes move them: a pair converging from
    220 m at −20° and +15° came to 81 m where turning away at the limits keeps 105 m. For such
    a pair, when the gap now (the normal ``now_gap`` gives) is more across both UAVs' headings
    (their first estimated steps) than the normal of the pair's first conflict step,
    |t × ĥ_i| + |t × ĥ_m| > |n × ĥ_i| + |n × ĥ_m|, every conflict step takes the gap now as its
    normal, b = t · p̂_i(k) + w (t · (p̂_m(k) − p̂_i(k)) − d): each turns away from the other.
    The other UAV computes the same comparison on the negated vectors, so both pick alike and
    the rows still add up to t · (p_m − p_i) ≥ d. Only for pairs apart from the rest: a crowd
    converging on a point that kept its present sides jammed at the centre (an antipodal ring
    of 50 came to 14 m), where the miss vector lets the paths pass.
    """
    out = np.array(planes, dtype=float, copy=True)
    if out.shape[0] == 0 or out.shape[1] < 2:
        return out
    own = np.asarray(own, dtype=float)
    keep = np.asarray(keepout, dtype=float)
    gap, conflict = _conflict_steps(own, others, keep)
    tie = np.asarray(now_gap, dtype=float)
    tie_len = np.hypot(tie[:, 0], tie[:, 1])
    heading = own[1] - own[0]
    h_len = math.hypot(heading[0], heading[1])
    hx, hy = (heading / h_len) if h_len > 0.0 else heading
    for m in np.flatnonzero(np.asarray(apart, dtype=bool) & conflict.any(axis=1) & (tie_len > 0)):
        tx, ty = tie[m] / tie_len[m]
        other = others[m, 1] - others[m, 0]
        o_len = math.hypot(other[0], other[1])
        ox, oy = (other / o_len) if o_len > 0.0 else other
        first = int(np.argmax(conflict[m]))
        fx, fy = out[m, first, 0], out[m, first, 1]
        ease_side = abs(tx * hy - ty * hx) + abs(tx * oy - ty * ox)
        ease_first = abs(fx * hy - fy * hx) + abs(fx * oy - fy * ox)
        if not ease_side > ease_first:
            continue
        k = conflict[m]
        along = tx * gap[m, k, 0] + ty * gap[m, k, 1]
        out[m, k, 0] = tx
        out[m, k, 1] = ty
        out[m, k, 2] = (tx * own[k, 0] + ty * own[k, 1]) + share[m] * (along - keep[m])
    return out


def side_rule(
    planes: np.ndarray,
    own: np.ndarray,
    others: np.ndarray,
    keepout: np.ndarray,
    share: np.ndarray,
    now_gap: np.ndarray,
    ages: np.ndarray,
    table: np.ndarray,
    own_row: int,
    rows: np.ndarray,
    base_keepout: float,
    boxes: np.ndarray | None = None,
) -> np.ndarray:
    """The half-planes ``planes (C, H, 3)`` against ``others (C, H, 2)`` (with ``own (H, 2)``,
    ``keepout``, ``share``, ``now_gap`` as :func:`keep_sides`), with :func:`keep_sides` applied
    to the pairs apart from the rest: the other's estimate current (``ages (C,)`` 0), and
    neither UAV in conflict with any UAV but the other (:func:`conflict_counts` at
    ``base_keepout``) among ``table (N, L, 2)``, every estimate held over the constraint's
    look-ahead, in which this UAV is row ``own_row`` and the others are ``rows (C,)``
    (``boxes (N, 4)``: bounds of the table's rows, as :func:`conflict_counts` takes them).
    """
    if planes.shape[0] == 0:
        return planes
    conflict = _conflict_steps(own, others, keepout)[1].any(axis=1)
    candidates = np.flatnonzero(conflict & (np.asarray(ages) == 0))
    if candidates.size == 0:
        return planes
    counts = conflict_counts(table, np.concatenate(([own_row], np.asarray(rows)[candidates])),
                             base_keepout, boxes)  # fmt: skip
    apart = np.zeros(planes.shape[0], dtype=bool)
    if counts[0] <= 1:
        apart[candidates] = counts[1:] <= 1
    if not apart.any():
        return planes
    return keep_sides(planes, own, others, keepout, share, now_gap, apart)
