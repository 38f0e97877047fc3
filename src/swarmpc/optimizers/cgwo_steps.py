"""The steps of CGWO as pure functions of arrays, with any leading axes.

Each function works on one pack, e.g. positions (P, D), or on the packs of A problems solved
together, (A, P, D); :mod:`~swarmpc.optimizers.cgwo` composes them into ``ask_many`` and
``tell_many``. The algorithm and its references are described there (docs/method.md; Wang et
al. 2020).

Every step is written so that a batch of A packs gives, element for element, the same floating
point operations in the same order as A separate packs: elementwise operations, sorts along the
last axis, and one matrix product per pack.
"""

from __future__ import annotations

import sys

import numpy as np

from swarmpc.optimizers.box import Box, clip_into
from swarmpc.optimizers.chaos import nudge
from swarmpc.optimizers.chaos_maps import ChaoticMap, chaotic_iterates
from swarmpc.optimizers.gwo import LEADERS, encircle
from swarmpc.optimizers.population import Workspace, scratch

__all__ = [
    "LOCAL_RADIUS_END",
    "LOCAL_RADIUS_START",
    "WEIGHT_FLOOR",
    "cgwo_move",
    "chaotic_candidates",
    "greedy_pick",
    "leader_mix",
    "leader_weights",
    "local_radius",
    "mix_coefficients",
    "odd_ranks",
    "select_pack",
]

LOCAL_RADIUS_START = 0.2
LOCAL_RADIUS_END = 0.01
# Relative floor of the inverse-fitness weights (see leader_weights).
WEIGHT_FLOOR = 1e-12


def odd_ranks(costs: np.ndarray) -> np.ndarray:
    """Indices of the 1st, 3rd, 5th, ... best of ``costs`` (..., N); shape (..., ceil(N/2)).

    Best first. Ties are broken by position (stable sort); costs must be sanitized (no NaN).
    """
    return np.argsort(costs, axis=-1, kind="stable")[..., ::2]


def leader_weights(costs: np.ndarray, mode: str) -> np.ndarray:
    """Weights of α, β, δ, shape (..., 3), summing to 1 over the last axis.

    ``"fitness"`` is the paper's w_L ∝ 1/f_L. To keep it defined for zero or negative costs the
    costs are shifted, ``g_L = f_L - f_min + s`` with ``s = max(f_min, 1e-12·max|f|)``, so that
    ``g = f`` whenever ``f_min >= 1e-12·max|f|`` (the paper's formula, exactly), and as
    f_min -> 0 the weights tend continuously to all on α, the limit of 1/f. Weights are formed as
    ``(s/g_L) / Σ s/g`` so nothing overflows; an infinite cost gets weight 0, and if no cost is
    finite the weights are equal.

    Parameters
    ----------
    costs
        Leader costs f_α, f_β, f_δ, shape (..., 3), sanitized (no NaN).
    mode
        ``"fitness"`` or ``"equal"``.
    """
    n = costs.shape[-1]
    if mode == "equal":
        return np.full(costs.shape, 1.0 / n)
    if not np.isfinite(costs).all():
        return _leader_weights_guarded(costs)
    f_min = costs.min(axis=-1, keepdims=True)
    floor = np.abs(costs).max(axis=-1, keepdims=True)
    floor *= WEIGHT_FLOOR
    shift = np.maximum(np.maximum(f_min, floor), sys.float_info.min)
    exact = f_min >= shift
    ratio = shift / (costs if exact.all() else np.where(exact, costs, costs - f_min + shift))
    return _normalised(ratio)


def _leader_weights_guarded(costs: np.ndarray) -> np.ndarray:
    """:func:`leader_weights` ("fitness") when some costs are infinite."""
    n = costs.shape[-1]
    finite = np.isfinite(costs)
    some = finite.any(axis=-1, keepdims=True)
    # Rows without a finite cost get equal weights below; give them harmless numbers meanwhile.
    f = np.where(some, costs, 1.0)
    finite |= ~some
    f_min = np.where(finite, f, np.inf).min(axis=-1, keepdims=True)
    floor = WEIGHT_FLOOR * np.where(finite, np.abs(f), 0.0).max(axis=-1, keepdims=True)
    shift = np.maximum(np.maximum(f_min, floor), sys.float_info.min)
    ratio = shift / np.where(f_min >= shift, f, f - f_min + shift)
    return np.where(some, _normalised(ratio), 1.0 / n)


def _normalised(ratio: np.ndarray) -> np.ndarray:
    """``ratio / Σ ratio`` over the last axis."""
    return ratio / ratio.sum(axis=-1, keepdims=True)


def local_radius(iteration: int, iterations: int) -> float:
    """Half-width ρ of the local chaotic search, linear from 0.2 (t = 0) to 0.01 (last t)."""
    if iterations <= 1:
        return LOCAL_RADIUS_START
    fraction = iteration / (iterations - 1)
    return LOCAL_RADIUS_START + (LOCAL_RADIUS_END - LOCAL_RADIUS_START) * fraction


def cgwo_move(
    positions: np.ndarray,
    leaders: np.ndarray,
    personal_best: np.ndarray,
    weights: np.ndarray,
    personal_best_weight: float,
    a: float | np.ndarray,
    r1: np.ndarray,
    r2: np.ndarray,
    bounds: Box,
    out: np.ndarray | None = None,
    work: Workspace | None = None,
) -> np.ndarray:
    """The enhanced-leadership move of the whole pack.

    Parameters
    ----------
    positions
        Pack X, shape (..., P, D).
    leaders
        α, β, δ, shape (..., 3, D).
    personal_best
        X_pb, shape (..., P, D).
    weights
        w_α, w_β, w_δ, shape (..., 3), summing to 1.
    personal_best_weight
        λ_p.
    a
        Control parameter, a float or one per pack, shape (...).
    r1, r2
        U(0, 1) draws, shape (..., 4, P, D): index 0-2 for α, β, δ, index 3 for the personal
        best.
    bounds
        Box to clip into (:class:`~swarmpc.optimizers.box.Bounds`, or
        :class:`~swarmpc.optimizers.box.Boxes` for a leading agent axis).
    out
        Optional array (..., P, D) to write the result to.
    work
        Optional scratch arrays.

    Returns
    -------
    np.ndarray
        New positions, shape (..., P, D), inside the box.
    """
    lam = personal_best_weight
    *lead, P, D = positions.shape
    shape = (*lead, LEADERS + 1, P, D)
    targets = scratch(work, "targets", shape)
    targets[..., :LEADERS, :, :] = leaders[..., :, None, :]
    targets[..., LEADERS, :, :] = personal_best
    a = np.asarray(a, dtype=float)[..., None, None, None]
    moves = encircle(
        targets,
        positions[..., None, :, :],
        a,
        r1,
        r2,
        out=scratch(work, "moves", shape),
        work=scratch(work, "distance", shape),
    )
    coefficients = mix_coefficients(weights, lam)
    mixed = leader_mix(moves.reshape(*lead, LEADERS + 1, P * D), coefficients, work)
    return clip_into(mixed.reshape(*lead, P, D), bounds, out=out)


def mix_coefficients(weights: np.ndarray, personal_best_weight: float) -> np.ndarray:
    """Coefficients ``((1 - λ_p) w_α, (1 - λ_p) w_β, (1 - λ_p) w_δ, λ_p)``, shape (..., 1, 4)."""
    coefficients = np.empty((*weights.shape[:-1], 1, LEADERS + 1))
    coefficients[..., 0, :LEADERS] = (1.0 - personal_best_weight) * weights
    coefficients[..., 0, LEADERS] = personal_best_weight
    return coefficients


def leader_mix(
    moves: np.ndarray, coefficients: np.ndarray, work: Workspace | None = None
) -> np.ndarray:
    """``(1 - λ_p) Σ_L w_L X^(L) + λ_p X^(pb)`` of the moves (..., 4, N); shape (..., 1, N).

    ``coefficients`` (..., 1, 4) from :func:`mix_coefficients`. One (1, 4) @ (4, N) product
    per pack, so a batch of packs makes the same BLAS call as each pack alone (and gets the
    same bits).
    """
    out = scratch(work, "mixed", (*moves.shape[:-2], 1, moves.shape[-1]))
    return np.matmul(coefficients, moves, out=out)


def chaotic_candidates(
    positions: np.ndarray,
    bounds: Box,
    chaotic_map: ChaoticMap,
    steps: int,
    mode: str,
    radius: float,
    out: np.ndarray | None = None,
    work: Workspace | None = None,
) -> np.ndarray:
    """Chaotic search candidates of every wolf, shape (..., P, steps, D), inside the box.

    ``cx = (X - X_min)/width`` (nudged off the map's special points) is iterated ``steps`` times;
    iterate c_k gives ``X_min + c_k·width`` (``"carrier"``) or ``clip(X + ρ·width·(2c_k - 1))``
    (``"local"``).

    Parameters
    ----------
    positions
        Moved wolves X, shape (..., P, D).
    bounds
        Box (:class:`~swarmpc.optimizers.box.Bounds`, or
        :class:`~swarmpc.optimizers.box.Boxes` for a leading agent axis, best repeated over
        the P rows, ``boxes.rows(P)``).
    chaotic_map
        Map function.
    steps
        C_max.
    mode
        ``"carrier"`` or ``"local"``.
    radius
        ρ, used by ``"local"``.
    out
        Optional array (..., P, steps, D) to write the candidates to.
    work
        Optional scratch arrays.
    """
    unit = np.subtract(positions, bounds.lower, out=scratch(work, "unit", positions.shape))
    unit /= bounds.width
    start = nudge(unit, chaotic_map)
    # Everything is computed in the contiguous layout (steps, ..., P, D) of the iterates, then
    # copied wolf by wolf into the result in one go.
    iterates = scratch(work, "iterates", (steps, *positions.shape))
    candidates = chaotic_iterates(chaotic_map, start, steps, out=iterates)
    if mode == "carrier":
        candidates *= bounds.width
        candidates += bounds.lower
    else:
        candidates *= 2.0
        candidates -= 1.0
        candidates *= radius * bounds.width
        candidates += positions
        clip_into(candidates, bounds, out=candidates)
    if out is None:
        out = np.empty((*positions.shape[:-1], steps, positions.shape[-1]))
    n = out.ndim
    np.copyto(out.transpose(n - 2, *range(n - 2), n - 1), candidates)
    return out


def greedy_pick(
    candidates: np.ndarray, costs: np.ndarray, steps: int, draws: np.ndarray, threshold: float
) -> tuple[np.ndarray, np.ndarray]:
    """DE greedy selection of the pack after the chaotic search.

    Parameters
    ----------
    candidates, costs
        A batch as asked for, (..., P·(1 + steps), D), and its sanitized costs (..., P·(1 +
        steps)): the P moved wolves, then each wolf's ``steps`` chaotic candidates.
    steps
        C_max >= 1.
    draws
        r3 ~ U(0, 1), shape (..., P).
    threshold
        ξ_G: wolf i takes its best chaotic candidate if that is better and r3_i < ξ_G.

    Returns
    -------
    tuple of np.ndarray
        Pack (..., P, D) and costs (..., P).
    """
    P = draws.shape[-1]
    moved, moved_f = candidates[..., :P, :], costs[..., :P]
    lead = costs.shape[:-1]
    # Flat over (leading axes, wolf): row j holds the costs of wolf j's chaotic candidates.
    chaos_f = costs[..., P:].reshape(-1, steps)
    rows = np.arange(chaos_f.shape[0])
    pick = np.argmin(chaos_f, axis=-1)
    pick_f = chaos_f[rows, pick].reshape(*lead, P)
    accept = (draws < threshold) & (pick_f < moved_f)
    if not accept.any():
        return moved, moved_f
    chaos_x = candidates[..., P:, :].reshape(-1, steps, candidates.shape[-1])
    pick_x = chaos_x[rows, pick].reshape(moved.shape)
    return np.where(accept[..., None], pick_x, moved), np.where(accept, pick_f, moved_f)


def select_pack(
    candidates: np.ndarray,
    costs: np.ndarray,
    population: int,
    steps: int,
    draws: np.ndarray | None,
    threshold: float,
    *,
    around: str = "wolves",
    rule: str = "if_better",
    previous: np.ndarray | None = None,
    previous_costs: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The pack after an iteration under any reading of the DE greedy selection.

    Parameters
    ----------
    candidates, costs
        A batch as asked for, (..., P + K·steps, D), and its sanitized costs: the P moved
        wolves, then the ``steps`` chaotic candidates of each of the K centres.
    population
        P.
    steps
        C_max >= 0.
    draws
        r3 ~ U(0, 1), shape (..., K), or ``None`` when ``steps`` is 0.
    threshold
        ξ_G.
    around
        ``"wolves"``: centre k is wolf k (K = P), its chaotic best may replace it;
        ``"leaders"`` / ``"best"``: the centres are leaders, and centre k's chaotic best may
        replace the worst wolf of the pack (centres taken in order).
    rule
        ``"if_better"``: replace when r3 < ξ_G and the chaotic best is better;
        ``"threshold"``: replace when r3 < ξ_G.
    previous, previous_costs
        The pack before the move, (..., P, D) and (..., P): given (DE greedy selection on
        every move), a wolf keeps its previous position unless the move is strictly better.

    Returns
    -------
    tuple of np.ndarray
        Pack (..., P, D), its costs (..., P), and the chaotic best of each centre (..., K, D)
        and costs (..., K) (empty along K when ``steps`` is 0).
    """
    P, D = population, candidates.shape[-1]
    lead = costs.shape[:-1]
    x = candidates.reshape(-1, candidates.shape[-2], D)
    f = costs.reshape(-1, costs.shape[-1])
    pack, pack_f = x[:, :P], f[:, :P]
    if previous is not None and previous_costs is not None:
        take = pack_f < previous_costs.reshape(-1, P)
        pack = np.where(take[..., None], pack, previous.reshape(-1, P, D))
        pack_f = np.where(take, pack_f, previous_costs.reshape(-1, P))
    if steps == 0 or draws is None:
        empty = np.empty((*lead, 0, D)), np.empty((*lead, 0))
        return pack.reshape(*lead, P, D), pack_f.reshape(*lead, P), *empty
    n = f.shape[0]
    chaos_f = f[:, P:].reshape(n, -1, steps)
    K = chaos_f.shape[1]
    pick = np.argmin(chaos_f, axis=-1)
    pick_f = np.take_along_axis(chaos_f, pick[..., None], axis=-1)[..., 0]
    chaos_x = x[:, P:].reshape(n, K, steps, D)
    pick_x = np.take_along_axis(chaos_x, pick[..., None, None], axis=-2)[..., 0, :]
    gate = draws.reshape(n, K) < threshold
    if around == "wolves":
        accept = gate if rule == "threshold" else gate & (pick_f < pack_f)
        pack = np.where(accept[..., None], pick_x, pack)
        pack_f = np.where(accept, pick_f, pack_f)
    else:
        pack, pack_f = np.array(pack), np.array(pack_f)
        rows = np.arange(n)
        for k in range(K):
            worst = np.argmax(pack_f, axis=-1)
            accept = gate[:, k]
            if rule != "threshold":
                accept = accept & (pick_f[:, k] < pack_f[rows, worst])
            hit = rows[accept]
            pack[hit, worst[hit]] = pick_x[hit, k]
            pack_f[hit, worst[hit]] = pick_f[hit, k]
    return (
        pack.reshape(*lead, P, D),
        pack_f.reshape(*lead, P),
        pick_x.reshape(*lead, K, D),
        pick_f.reshape(*lead, K),
    )
