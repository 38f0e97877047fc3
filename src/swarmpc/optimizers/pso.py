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

:func:`pso_move` takes any leading axes, so the same code moves one swarm (P, D) or the swarms of
A problems solved together (A, P, D) (:meth:`PSO.ask_many`, used by
:func:`~swarmpc.optimizers.base.minimize_many`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from swarmpc.optimizers.batch import BatchProgress, WarmStarts, draw
from swarmpc.optimizers.box import Bounds, Box, Boxes, clip_into, readonly
from swarmpc.optimizers.population import (
    PopulationOptimizer,
    Progress,
    check_real,
    check_warm_start,
    evolve,
    personal_bests,
    uniform_population,
)

__all__ = ["PSO", "PSOBatch", "PSOParams", "PSOState", "pso_move"]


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


@dataclass(frozen=True, eq=False)
class PSOBatch:
    """State of A PSO solves in lockstep: the fields of :class:`PSOState` with a leading axis A.

    Attributes
    ----------
    boxes, rngs
        The A boxes and random sources.
    progress
        Iteration, evaluations, best-so-far (each swarm's g) and traces of all problems.
    warm
        Warm starts.
    positions, velocities, personal_best, personal_best_costs, pending, pending_velocities
        Shapes (A, P, D), except the costs (A, P).
    """

    boxes: Boxes
    rngs: tuple[np.random.Generator, ...]
    progress: BatchProgress
    warm: WarmStarts
    positions: np.ndarray | None = None
    velocities: np.ndarray | None = None
    personal_best: np.ndarray | None = None
    personal_best_costs: np.ndarray | None = None
    pending: np.ndarray | None = None
    pending_velocities: np.ndarray | None = None


class PSO(PopulationOptimizer[PSOParams]):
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
            moved, moved_v = self._move(
                (state.rng,),
                state.bounds.stacked,
                state.positions[None],
                state.velocities[None],
                state.personal_best[None],
                best_x[None],
            )
            batch, velocities = moved[0], moved_v[0]
        batch = readonly(batch)
        new = evolve(state, pending=batch, pending_velocities=readonly(velocities))
        return new, batch

    def tell(self, state: PSOState, candidates: np.ndarray, costs: ArrayLike) -> PSOState:
        """Costs (P,) of the batch (P, D); updates personal bests and the swarm's best."""
        x, f = self._begin_tell(state, candidates, costs)
        best, best_f = personal_bests(state.personal_best, state.personal_best_costs, x, f)
        return evolve(
            state,
            progress=state.progress.record(x, f),
            positions=x,
            velocities=state.pending_velocities,
            personal_best=best,
            personal_best_costs=best_f,
            pending=None,
            pending_velocities=None,
        )

    def init_many(
        self,
        boxes: Boxes,
        rngs: Sequence[np.random.Generator],
        warm_starts: Sequence[np.ndarray | None] | None = None,
    ) -> PSOBatch:
        """Start A solves in lockstep; problem a is :meth:`init` (``boxes.bounds[a]``, ...)."""
        warm = WarmStarts.of(warm_starts, boxes)
        return PSOBatch(boxes, tuple(rngs), BatchProgress.start(warm), warm)

    def ask_many(self, state: PSOBatch) -> tuple[PSOBatch, np.ndarray]:
        """:meth:`ask` of every problem; shape (A, P, D)."""
        self._begin_ask(state)
        shape = (self.population_size, state.boxes.dim)
        if state.positions is None:
            batch = state.boxes.from_unit(draw(state.rngs, shape))
            state.warm.insert_last(batch)
            velocities = np.zeros((state.boxes.count, *shape))
        else:
            assert state.velocities is not None and state.personal_best is not None
            batch, velocities = self._move(
                state.rngs,
                state.boxes,
                state.positions,
                state.velocities,
                state.personal_best,
                state.progress.best_x,
            )
        batch = readonly(batch)
        new = evolve(state, pending=batch, pending_velocities=readonly(velocities))
        return new, batch

    def tell_many(self, state: PSOBatch, candidates: np.ndarray, costs: ArrayLike) -> PSOBatch:
        """:meth:`tell` of every problem: costs (A, P) of the batches (A, P, D)."""
        x, f = self._begin_tell_many(state, candidates, costs)
        best, best_f = personal_bests(state.personal_best, state.personal_best_costs, x, f)
        return evolve(
            state,
            progress=state.progress.record(x, f),
            positions=x,
            velocities=state.pending_velocities,
            personal_best=best,
            personal_best_costs=best_f,
            pending=None,
            pending_velocities=None,
        )

    def _move(
        self,
        rngs: Sequence[np.random.Generator],
        boxes: Boxes,
        positions: np.ndarray,
        velocities: np.ndarray,
        personal_best: np.ndarray,
        global_best: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Moved swarms and velocities (A, P, D), each problem drawing r1, r2 (P, D) in turn."""
        r = draw(rngs, (2, self.population_size, boxes.dim))
        rows = boxes.rows(self.population_size)
        return pso_move(
            positions, velocities, personal_best, global_best, r[:, 0], r[:, 1], self.params, rows
        )
