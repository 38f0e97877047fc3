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
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from swarmpc.optimizers.box import Bounds, readonly
from swarmpc.optimizers.population import (
    PopulationOptimizer,
    Progress,
    check_warm_start,
    uniform_population,
)

__all__ = ["GWO", "GWOParams", "GWOState", "encircle", "gwo_move", "linear_a", "select_leaders"]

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
    targets: np.ndarray, positions: np.ndarray, a: float, r1: np.ndarray, r2: np.ndarray
) -> np.ndarray:
    """The encircling move ``X_L - A·|C·X_L - X|`` with ``A = 2a·r1 - a``, ``C = 2·r2``.

    Parameters
    ----------
    targets
        X_L, shape broadcastable with ``positions`` and the draws, e.g. (L, P, D) or (L, 1, D).
    positions
        X, shape (P, D).
    a
        Control parameter.
    r1, r2
        U(0, 1) draws, shape (L, P, D).

    Returns
    -------
    np.ndarray
        Moves, shape (L, P, D); not clipped.
    """
    return targets - a * (2.0 * r1 - 1.0) * np.abs(2.0 * r2 * targets - positions)


def gwo_move(
    positions: np.ndarray,
    leaders: np.ndarray,
    a: float,
    r1: np.ndarray,
    r2: np.ndarray,
    bounds: Bounds,
) -> np.ndarray:
    """One GWO position update of the whole pack.

    Parameters
    ----------
    positions
        Pack, shape (P, D).
    leaders
        α, β, δ, shape (3, D).
    a
        Control parameter.
    r1, r2
        Draws, shape (3, P, D); index 0, 1, 2 belong to α, β, δ.
    bounds
        Box to clip into.

    Returns
    -------
    np.ndarray
        New positions, shape (P, D), inside the box.
    """
    moves = encircle(leaders[:, None, :], positions, a, r1, r2)
    return bounds.clip((moves[0] + moves[1] + moves[2]) / 3.0)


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
        Previous α, β, δ, shapes (3, D) and (3,), or ``None`` at the start.
    positions, costs
        Pack, shapes (P, D) and (P,), costs sanitized (no NaN).

    Returns
    -------
    tuple of np.ndarray
        Leaders (3, D) sorted best first, and their costs (3,).
    """
    if leaders is None or leader_costs is None:
        pool_x, pool_f = positions, costs
    else:
        pool_x = np.concatenate((leaders, positions))
        pool_f = np.concatenate((leader_costs, costs))
    order = np.argsort(pool_f, kind="stable")[:LEADERS]
    return readonly(pool_x[order]), readonly(pool_f[order])


@dataclass(frozen=True, eq=False)
class GWOState:
    """State of a GWO solve.

    Attributes
    ----------
    bounds, rng
        Box and random source of the solve.
    progress
        Iteration, evaluations, best-so-far and trace.
    warm_start
        Clipped warm start, shape (D,), or ``None``.
    positions, costs
        Pack, shapes (P, D) and (P,); ``None`` before the initial batch is told.
    leaders, leader_costs
        α, β, δ, shapes (3, D) and (3,).
    pending
        Batch asked for and not yet told, shape (P, D), or ``None``.
    """

    bounds: Bounds
    rng: np.random.Generator
    progress: Progress
    warm_start: np.ndarray | None = None
    positions: np.ndarray | None = None
    costs: np.ndarray | None = None
    leaders: np.ndarray | None = None
    leader_costs: np.ndarray | None = None
    pending: np.ndarray | None = None


class GWO(PopulationOptimizer):
    """Grey wolf optimizer.

    Evaluations per solve: P (initial batch) + iterations · P.

    Parameters
    ----------
    population_size
        P >= 4.
    iterations
        Iterations >= 1 after the initial batch.
    params
        :class:`GWOParams` (no fields).
    """

    name = "gwo"
    params_type = GWOParams

    def __init__(
        self,
        population_size: int = 30,
        iterations: int = 30,
        params: GWOParams | None = None,
    ) -> None:
        super().__init__(population_size, iterations)
        if params is not None and not isinstance(params, GWOParams):
            raise TypeError(f"params must be GWOParams, got {type(params).__name__}")
        self.params = params if params is not None else GWOParams()

    def init(
        self,
        bounds: Bounds,
        rng: np.random.Generator,
        warm_start: ArrayLike | None = None,
    ) -> GWOState:
        """Start a solve; ``warm_start`` (D,) replaces the last random point of the first batch."""
        start = check_warm_start(warm_start, bounds)
        return GWOState(bounds, rng, Progress(best_x=start), warm_start=start)

    def ask(self, state: GWOState) -> tuple[GWOState, np.ndarray]:
        """Initial batch (P uniform points) or the moved pack; shape (P, D)."""
        self._begin_ask(state)
        P, D = self.population_size, state.bounds.dim
        if state.positions is None:
            batch = uniform_population(state.rng, state.bounds, P)
            if state.warm_start is not None:
                batch[-1] = state.warm_start
        else:
            assert state.leaders is not None
            a = linear_a(state.progress.iteration, self.iterations)
            r = state.rng.random((2, LEADERS, P, D))
            batch = gwo_move(state.positions, state.leaders, float(a), r[0], r[1], state.bounds)
        batch = readonly(batch)
        return dataclasses.replace(state, pending=batch), batch

    def tell(self, state: GWOState, candidates: np.ndarray, costs: ArrayLike) -> GWOState:
        """Costs (P,) of the batch (P, D): the batch becomes the pack."""
        x, f = self._begin_tell(state, candidates, costs)
        f = readonly(f)
        leaders, leader_costs = select_leaders(state.leaders, state.leader_costs, x, f)
        return dataclasses.replace(
            state,
            progress=state.progress.record(x, f),
            positions=x,
            costs=f,
            leaders=leaders,
            leader_costs=leader_costs,
            pending=None,
        )
