"""Global-best particle swarm optimization (PSO), the paper's baseline.

Kennedy and Eberhart, "Particle swarm optimization", Proc. ICNN'95, 1942-1948, 1995,
doi:10.1109/ICNN.1995.488968; inertia weight from Shi and Eberhart, "A modified particle swarm
optimizer", Proc. IEEE ICEC 1998, doi:10.1109/ICEC.1998.699146; the defaults w = 0.729,
c1 = c2 = 1.494 are the constriction values of Clerc and Kennedy, IEEE Trans. Evol. Comput. 6(1),
2002, doi:10.1109/4235.985692.

Each iteration, with fresh r1, r2 ~ U(0, 1)^D per particle,
``V <- clip(w V + c1 r1 (X_pb - X) + c2 r2 (g - X), -v_max, v_max)`` and
``X <- clip(X + V)``, where ``v_max = velocity_clamp · (X_max - X_min)`` and g is the best point
found so far. Velocities start at zero (Engelbrecht, "Particle swarm optimization: velocity
initialization", IEEE CEC 2012, doi:10.1109/CEC.2012.6256112) and are kept when a position is
clipped.

:func:`pso_move` takes any leading axes: one swarm (P, D), or the swarms of A problems solved
together (A, P, D), as the optimizer does.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarmpc.optimizers.box import Box, clip_into, readonly
from swarmpc.optimizers.population import (
    PopulationOptimizer,
    PopulationState,
    check_real,
    draw,
    evolve,
    personal_bests,
)

__all__ = ["PSO", "PSOParams", "PSOState", "pso_move"]


@dataclass(frozen=True)
class PSOParams:
    """Parameters of PSO (scenario table ``[solver.pso]``).

    Attributes
    ----------
    inertia
        w >= 0.
    cognitive
        c1 >= 0, pull towards the particle's own best.
    social
        c2 >= 0, pull towards the swarm's best.
    velocity_clamp
        v_max as a fraction (> 0) of the box width.
    """

    inertia: float = 0.729
    cognitive: float = 1.494
    social: float = 1.494
    velocity_clamp: float = 0.2

    def __post_init__(self) -> None:
        for name in ("inertia", "cognitive", "social"):
            value = check_real(getattr(self, name), f"solver.pso.{name}", 0.0)
            object.__setattr__(self, name, value)
        clamp = check_real(self.velocity_clamp, "solver.pso.velocity_clamp", 0.0, open_low=True)
        object.__setattr__(self, "velocity_clamp", clamp)


def pso_move(
    positions: np.ndarray,
    velocities: np.ndarray,
    personal_best: np.ndarray,
    global_best: np.ndarray,
    r1: np.ndarray,
    r2: np.ndarray,
    params: PSOParams,
    bounds: Box,
) -> tuple[np.ndarray, np.ndarray]:
    """One PSO step of the whole swarm.

    Parameters
    ----------
    positions, velocities, personal_best
        Shape (..., P, D).
    global_best
        Shape (..., D).
    r1, r2
        U(0, 1) draws, shape (..., P, D).
    params
        Coefficients.
    bounds
        Box (:class:`~swarmpc.optimizers.box.Bounds`, or
        :class:`~swarmpc.optimizers.box.Boxes` for a leading agent axis); velocities are
        clamped to ``velocity_clamp · width``, positions clipped to it.

    Returns
    -------
    tuple of np.ndarray
        New positions and velocities, each (..., P, D).
    """
    # w V + (c1 r1)(X_pb - X) + (c2 r2)(g - X), summed left to right, in place on new arrays.
    v = np.multiply(velocities, params.inertia)
    pull = np.multiply(r1, params.cognitive)
    pull *= personal_best - positions
    v += pull
    pull = np.multiply(r2, params.social)
    pull *= global_best[..., None, :] - positions
    v += pull
    v_max = params.velocity_clamp * bounds.width
    np.maximum(v, -v_max, out=v)
    np.minimum(v, v_max, out=v)
    x = positions + v
    return clip_into(x, bounds, out=x), v


@dataclass(frozen=True, eq=False)
class PSOState(PopulationState):
    """State of A PSO solves in lockstep: :class:`PopulationState` (whose best-so-far is each
    swarm's best g) and

    Attributes
    ----------
    positions, velocities
        Shape (A, P, D); ``None`` before the initial batch is told.
    personal_best, personal_best_costs
        Each particle's best point and cost, shapes (A, P, D) and (A, P).
    pending_velocities
        The velocities (A, P, D) that produced the pending batches.
    """

    positions: np.ndarray | None = None
    velocities: np.ndarray | None = None
    personal_best: np.ndarray | None = None
    personal_best_costs: np.ndarray | None = None
    pending_velocities: np.ndarray | None = None


class PSO(PopulationOptimizer[PSOState, PSOParams]):
    """Global-best particle swarm optimization; budget and parameters as
    :class:`PopulationOptimizer`, with :class:`PSOParams`.

    Evaluations per solve: P (initial batch) + iterations · P.
    """

    name = "pso"
    params_type = PSOParams
    state_type = PSOState

    def _ask(self, state: PSOState) -> tuple[PSOState, np.ndarray]:
        """Initial batches (P uniform points, the warm start last, zero velocities) or the
        moved swarms; shape (A, P, D). Each problem draws its r1, r2 (P, D) in turn."""
        if state.positions is None or state.velocities is None or state.personal_best is None:
            batch = self._uniform(state)
            velocities = np.zeros(batch.shape)
        else:
            r = draw(state.rngs, (2, self.population_size, state.boxes.dim))
            batch, velocities = pso_move(
                state.positions,
                state.velocities,
                state.personal_best,
                state.progress.best_x,
                r[:, 0],
                r[:, 1],
                self.params,
                state.boxes.rows(self.population_size),
            )
        return evolve(state, pending_velocities=readonly(velocities)), batch

    def _tell(self, state: PSOState, candidates: np.ndarray, costs: np.ndarray) -> PSOState:
        """Personal bests after the batches (A, P, D); each swarm's best is the base's."""
        best, best_f = personal_bests(
            state.personal_best, state.personal_best_costs, candidates, costs
        )
        return evolve(
            state,
            positions=candidates,
            velocities=state.pending_velocities,
            personal_best=best,
            personal_best_costs=best_f,
            pending_velocities=None,
        )
