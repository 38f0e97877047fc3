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
    check_real,
    check_warm_start,
    uniform_population,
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
    bounds: Bounds,
) -> tuple[np.ndarray, np.ndarray]:
    """One PSO step of the whole swarm.

    Parameters
    ----------
    positions, velocities, personal_best
        Shape (P, D).
    global_best
        Shape (D,).
    r1, r2
        U(0, 1) draws, shape (P, D).
    params
        Coefficients.
    bounds
        Box; velocities are clamped to ``velocity_clamp · width``, positions clipped to it.

    Returns
    -------
    tuple of np.ndarray
        New positions and velocities, each (P, D).
    """
    v = (
        params.inertia * velocities
        + params.cognitive * r1 * (personal_best - positions)
        + params.social * r2 * (global_best - positions)
    )
    v_max = params.velocity_clamp * bounds.width
    v = np.minimum(np.maximum(v, -v_max), v_max)
    return bounds.clip(positions + v), v


@dataclass(frozen=True, eq=False)
class PSOState:
    """State of a PSO solve.

    Attributes
    ----------
    bounds, rng
        Box and random source of the solve.
    progress
        Iteration, evaluations, best-so-far (the swarm's best g) and trace.
    warm_start
        Clipped warm start, shape (D,), or ``None``.
    positions, velocities
        Shape (P, D); ``None`` before the initial batch is told.
    personal_best, personal_best_costs
        Each particle's best point and cost, shapes (P, D) and (P,).
    pending, pending_velocities
        Batch asked for and not yet told (P, D), and the velocities that produced it.
    """

    bounds: Bounds
    rng: np.random.Generator
    progress: Progress
    warm_start: np.ndarray | None = None
    positions: np.ndarray | None = None
    velocities: np.ndarray | None = None
    personal_best: np.ndarray | None = None
    personal_best_costs: np.ndarray | None = None
    pending: np.ndarray | None = None
    pending_velocities: np.ndarray | None = None


class PSO(PopulationOptimizer):
    """Global-best particle swarm optimization.

    Evaluations per solve: P (initial batch) + iterations · P.

    Parameters
    ----------
    population_size
        P >= 4.
    iterations
        Iterations >= 1 after the initial batch.
    params
        :class:`PSOParams`.
    """

    name = "pso"
    params_type = PSOParams

    def __init__(
        self,
        population_size: int = 30,
        iterations: int = 30,
        params: PSOParams | None = None,
    ) -> None:
        super().__init__(population_size, iterations)
        if params is not None and not isinstance(params, PSOParams):
            raise TypeError(f"params must be PSOParams, got {type(params).__name__}")
        self.params = params if params is not None else PSOParams()

    def init(
        self,
        bounds: Bounds,
        rng: np.random.Generator,
        warm_start: ArrayLike | None = None,
    ) -> PSOState:
        """Start a solve; ``warm_start`` (D,) replaces the last random point of the first batch."""
        start = check_warm_start(warm_start, bounds)
        return PSOState(bounds, rng, Progress(best_x=start), warm_start=start)

    def ask(self, state: PSOState) -> tuple[PSOState, np.ndarray]:
        """Initial batch (P uniform points) or the moved swarm; shape (P, D)."""
        self._begin_ask(state)
        P, D = self.population_size, state.bounds.dim
        if state.positions is None:
            batch = uniform_population(state.rng, state.bounds, P)
            if state.warm_start is not None:
                batch[-1] = state.warm_start
            velocities = np.zeros((P, D))
        else:
            assert state.velocities is not None and state.personal_best is not None
            best_x = state.progress.best_x
            assert best_x is not None
            r = state.rng.random((2, P, D))
            batch, velocities = pso_move(
                state.positions,
                state.velocities,
                state.personal_best,
                best_x,
                r[0],
                r[1],
                self.params,
                state.bounds,
            )
        batch = readonly(batch)
        new = dataclasses.replace(state, pending=batch, pending_velocities=readonly(velocities))
        return new, batch

    def tell(self, state: PSOState, candidates: np.ndarray, costs: ArrayLike) -> PSOState:
        """Costs (P,) of the batch (P, D); updates personal bests and the swarm's best."""
        x, f = self._begin_tell(state, candidates, costs)
        if state.personal_best is None or state.personal_best_costs is None:
            best, best_f = x, readonly(f)
        else:
            better = f < state.personal_best_costs
            best = readonly(np.where(better[:, None], x, state.personal_best))
            best_f = readonly(np.where(better, f, state.personal_best_costs))
        return dataclasses.replace(
            state,
            progress=state.progress.record(x, f),
            positions=x,
            velocities=state.pending_velocities,
            personal_best=best,
            personal_best_costs=best_f,
            pending=None,
            pending_velocities=None,
        )
