"""Grey wolf optimizer (GWO).

Mirjalili, Mirjalili and Lewis, "Grey Wolf Optimizer", Advances in Engineering Software 69,
46-61, 2014, doi:10.1016/j.advengsoft.2013.12.007.

α, β, δ are the three best points found so far. Each iteration every wolf X moves, for each
leader L with fresh r1, r2 ~ U(0, 1)^D, to ``X^(L) = X_L - A·|C·X_L - X|`` with
``A = 2a·r1 - a`` and ``C = 2·r2``, then to ``clip((X^(α) + X^(β) + X^(δ)) / 3)``. The parameter a
falls linearly from 2 to 0 (:func:`linear_a`); as in the authors' reference code, iteration t
(0-based) uses ``a(t)``, so the first move has a = 2 and the schedule reaches 0 at t = t_max.

Leaders are the three best of the previous leaders and the current pack, so the best point is
never lost (the reference code keeps α the same way, but does not demote an overtaken α to β).

The move functions take any leading axes: one pack (P, D), or the packs of A problems solved
together (A, P, D), as the optimizer does.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from swarmpc.optimizers.box import Box, clip_into, readonly
from swarmpc.optimizers.population import (
    PopulationOptimizer,
    PopulationState,
    draw,
    evolve,
    gather,
)

__all__ = [
    "GWO",
    "GWOParams",
    "GWOState",
    "encircle",
    "gwo_move",
    "linear_a",
    "select_leaders",
]

LEADERS = 3


@dataclass(frozen=True)
class GWOParams:
    """Parameters of GWO: none beyond population size and iterations."""


def linear_a(iteration: ArrayLike, iterations: int) -> float | np.ndarray:
    """GWO's control parameter ``a = 2 (1 - t / t_max)``: 2 at t = 0, 0 at t = t_max.

    Parameters
    ----------
    iteration
        t, scalar or array of any shape; iteration t (0-based) of a solve moves with ``a(t)``.
    iterations
        t_max.

    Returns
    -------
    float or np.ndarray
        A float for scalar ``iteration``, else an array of its shape.
    """
    a = 2.0 * (1.0 - np.asarray(iteration, dtype=float) / iterations)
    return float(a) if a.ndim == 0 else a


def encircle(
    targets: np.ndarray,
    positions: np.ndarray,
    a: float | np.ndarray,
    r1: np.ndarray,
    r2: np.ndarray,
    out: np.ndarray | None = None,
    work: np.ndarray | None = None,
) -> np.ndarray:
    """The encircling move ``X_L - A·|C·X_L - X|`` with ``A = 2a·r1 - a``, ``C = 2·r2``.

    Evaluated as ``X_L - (a·(2 r1 - 1))·|(2 r2)·X_L - X|``, in that order, in place on new
    arrays.

    Parameters
    ----------
    targets
        X_L, shape broadcastable with ``positions`` and the draws, e.g. (L, P, D) or (L, 1, D),
        with any leading axes, e.g. (A, L, 1, D).
    positions
        X, shape broadcastable likewise, e.g. (P, D) or (A, 1, P, D).
    a
        Control parameter: a float, or an array broadcastable likewise, e.g. (A, 1, 1, 1).
    r1, r2
        U(0, 1) draws, shape (..., L, P, D).
    out, work
        Optional arrays of the shape of ``r1`` for the result and for a temporary.

    Returns
    -------
    np.ndarray
        Moves, shape of ``r1``; not clipped.
    """
    step = np.multiply(r1, 2.0, out=out)
    step -= 1.0
    step *= a
    distance = np.multiply(r2, 2.0, out=work)
    distance *= targets
    distance -= positions
    np.abs(distance, out=distance)
    step *= distance
    return np.subtract(targets, step, out=step)


def gwo_move(
    positions: np.ndarray,
    leaders: np.ndarray,
    a: float,
    r1: np.ndarray,
    r2: np.ndarray,
    bounds: Box,
) -> np.ndarray:
    """One GWO position update of the whole pack.

    Parameters
    ----------
    positions
        Pack, shape (..., P, D).
    leaders
        α, β, δ, shape (..., 3, D).
    a
        Control parameter.
    r1, r2
        Draws, shape (..., 3, P, D); index 0, 1, 2 belong to α, β, δ.
    bounds
        Box to clip into (:class:`~swarmpc.optimizers.box.Bounds` or, for a leading agent
        axis, :class:`~swarmpc.optimizers.box.Boxes`).

    Returns
    -------
    np.ndarray
        New positions, shape (..., P, D), inside the box.
    """
    moves = encircle(leaders[..., :, None, :], positions[..., None, :, :], a, r1, r2)
    mixed = moves[..., 0, :, :] + moves[..., 1, :, :]
    mixed += moves[..., 2, :, :]
    mixed /= 3.0
    return clip_into(mixed, bounds, out=mixed)


def select_leaders(
    leaders: np.ndarray | None,
    leader_costs: np.ndarray | None,
    positions: np.ndarray,
    costs: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """The three best of the previous leaders and the pack (ties keep the older point).

    Parameters
    ----------
    leaders, leader_costs
        Previous α, β, δ, shapes (..., 3, D) and (..., 3), or ``None`` at the start.
    positions, costs
        Pack, shapes (..., P, D) and (..., P), costs sanitized (no NaN).

    Returns
    -------
    tuple of np.ndarray
        Leaders (..., 3, D) sorted best first, and their costs (..., 3).
    """
    if leaders is None or leader_costs is None:
        pool_x, pool_f = positions, costs
    else:
        pool_x = np.concatenate((leaders, positions), axis=-2)
        pool_f = np.concatenate((leader_costs, costs), axis=-1)
    order = np.argsort(pool_f, axis=-1, kind="stable")[..., :LEADERS]
    return readonly(gather(pool_x, order)), readonly(gather(pool_f, order))


@dataclass(frozen=True, eq=False)
class GWOState(PopulationState):
    """State of A GWO solves in lockstep: :class:`PopulationState` and

    Attributes
    ----------
    positions, costs
        Packs, shapes (A, P, D) and (A, P); ``None`` before the initial batch is told.
    leaders, leader_costs
        α, β, δ of each problem, shapes (A, 3, D) and (A, 3).
    """

    positions: np.ndarray | None = None
    costs: np.ndarray | None = None
    leaders: np.ndarray | None = None
    leader_costs: np.ndarray | None = None


class GWO(PopulationOptimizer[GWOState, GWOParams]):
    """Grey wolf optimizer; budget and parameters as :class:`PopulationOptimizer`, with
    :class:`GWOParams` (no fields).

    Evaluations per solve: P (initial batch) + iterations · P.
    """

    name = "gwo"
    params_type = GWOParams
    state_type = GWOState

    def _ask(self, state: GWOState) -> tuple[GWOState, np.ndarray]:
        """Initial batches (P uniform points, the warm start last) or the moved packs;
        shape (A, P, D). Each problem draws its r1, r2 (3, P, D) in turn."""
        if state.positions is None or state.leaders is None:
            return state, self._uniform(state)
        P, D = self.population_size, state.boxes.dim
        a = float(linear_a(state.progress.iteration, self.iterations))
        r = draw(state.rngs, (2, LEADERS, P, D))
        rows = state.boxes.rows(P)
        return state, gwo_move(state.positions, state.leaders, a, r[:, 0], r[:, 1], rows)

    def _tell(self, state: GWOState, candidates: np.ndarray, costs: np.ndarray) -> GWOState:
        """The batches (A, P, D) and their costs become the packs; the leaders follow."""
        f = readonly(costs)
        leaders, leader_costs = select_leaders(state.leaders, state.leader_costs, candidates, f)
        return evolve(
            state, positions=candidates, costs=f, leaders=leaders, leader_costs=leader_costs
        )
