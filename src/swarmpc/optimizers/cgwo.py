"""Chaotic grey wolf optimization (CGWO), the paper's optimizer.

Wang, Zhang, Cai, Zhao and Wu, "Multi-UAV coordination control by chaotic grey wolf
optimization based distributed MPC with event-triggered strategy", Chinese Journal of
Aeronautics 33(11), 2020, doi:10.1016/j.cja.2020.03.028, section 3.3 and Fig. 8, as
reconstructed in SPEC.md section 5. It builds on GWO (Mirjalili et al. 2014, see ``gwo.py``).

Ingredients, each named in the paper:

1. Chaotic initialisation: from c0 ~ U(0.05, 0.95)^D the map is iterated 2P times, each iterate
   mapped onto the box; the warm start replaces the last of these points; the 2P points are
   evaluated, sorted by cost, and the odd-ranked ones (1st, 3rd, ...) form the pack of P wolves.
2. Chaotic parameter: ``a = 2ϑ(1 - t/t_max)`` (``"decaying"``) or ``a = 2ϑ`` (``"pure"``), with
   ϑ iterated by the map once per iteration (t is the 0-based iteration, as in GWO).
3. Personal best: each wolf remembers its best position X_pb and cost.
4. Enhanced leadership: ``X <- clip((1 - λ_p) Σ_L w_L X^(L) + λ_p X^(pb))`` over L = α, β, δ,
   with ``X^(pb) = X_pb - A·|C·X_pb - X|`` and weights w_L ∝ 1/f(X_L) (``"fitness"``,
   :func:`leader_weights`) or 1/3 (``"equal"``); A, C as in GWO with fresh draws per move.
5. Chaotic search with DE greedy selection: from each moved wolf, ``cx = (X - X_min)/width`` is
   iterated C_max times; each iterate gives a candidate (:func:`chaotic_candidates`, modes
   ``"carrier"`` over the whole box and ``"local"`` in a box of half-width ρ·width around the
   wolf, ρ from 0.2 to 0.01, :func:`local_radius`). The best candidate replaces the moved wolf if
   it is better and r3 < ξ_G (r3 ~ U(0, 1) per wolf).

One iteration asks for one batch of ``P·(1 + C_max)`` rows: the P moved wolves, then wolf 0's
C_max chaotic candidates, wolf 1's, and so on. Evaluations per solve:
``2P + t_max·P·(1 + C_max)``. Leaders are the three best of the previous leaders and the pack
after greedy selection; the reported best is the best of every point evaluated, including
chaotic candidates that the greedy draw rejected.

The steps are pure functions in :mod:`~swarmpc.optimizers.cgwo_steps` (re-exported here) that take
any leading axes; :class:`CGWO` composes them for one pack (``ask``/``tell``) and for the packs
of A problems solved together (``ask_many``/``tell_many``, used by
:func:`~swarmpc.optimizers.base.minimize_many`), with the same draws and the same results. With
numba installed, the moves and chaotic search (logistic map) and the batched tell run as
compiled loops (:mod:`~swarmpc.optimizers.compiled`) that give the same bits as these steps.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from swarmpc.optimizers import compiled
from swarmpc.optimizers.batch import BatchProgress, WarmStarts, Workspace, draw, scratch
from swarmpc.optimizers.box import Bounds, Boxes, clip_into, readonly
from swarmpc.optimizers.cgwo_state import CGWOBatch, CGWOParams, CGWOState
from swarmpc.optimizers.cgwo_steps import (
    LOCAL_RADIUS_END,
    LOCAL_RADIUS_START,
    WEIGHT_FLOOR,
    cgwo_move,
    chaotic_candidates,
    greedy_pick,
    leader_mix,
    leader_weights,
    local_radius,
    odd_ranks,
    select_pack,
)
from swarmpc.optimizers.chaos import (
    avoid_table,
    chaotic_iterates,
    fast_map,
    logistic,
    nudge,
    resolve_map,
)
from swarmpc.optimizers.gwo import LEADERS, linear_a, select_leaders
from swarmpc.optimizers.population import (
    PopulationOptimizer,
    Progress,
    check_warm_start,
    evolve,
    gather,
    personal_bests,
)

__all__ = [
    "CGWO",
    "LOCAL_RADIUS_END",
    "LOCAL_RADIUS_START",
    "WEIGHT_FLOOR",
    "CGWOBatch",
    "CGWOParams",
    "CGWOState",
    "cgwo_move",
    "chaotic_candidates",
    "greedy_pick",
    "leader_weights",
    "local_radius",
    "odd_ranks",
]


_PACK_FIELDS = (
    "positions",
    "costs",
    "personal_best",
    "personal_best_costs",
    "leaders",
    "leader_costs",
)


class CGWO(PopulationOptimizer[CGWOParams]):
    """Chaotic grey wolf optimization.

    Evaluations per solve: 2P + iterations · P · (1 + C_max) (5460 at the defaults).

    Parameters
    ----------
    population_size
        P >= 4.
    iterations
        t_max >= 1 iterations after the initial batch.
    params
        :class:`CGWOParams`.
    """

    name = "cgwo"
    params_type = CGWOParams

    def __init__(
        self,
        population_size: int = 30,
        iterations: int = 30,
        params: CGWOParams | None = None,
    ) -> None:
        super().__init__(population_size, iterations, params)
        self._map = fast_map(self.params.chaotic_map)
        # The compiled steps know the logistic map only (see compiled.py).
        self._compiled = resolve_map(self._map) is logistic
        self._avoid = avoid_table(self._map)

    def init(
        self,
        bounds: Bounds,
        rng: np.random.Generator,
        warm_start: ArrayLike | None = None,
    ) -> CGWOState:
        """Start a solve; ``warm_start`` (D,) replaces the last of the 2P chaotic points."""
        start = check_warm_start(warm_start, bounds)
        return CGWOState(bounds, rng, Progress(best_x=start), warm_start=start)

    def ask(self, state: CGWOState) -> tuple[CGWOState, np.ndarray]:
        """The 2P chaotic initial points, then per iteration P moved wolves and P·C_max
        chaotic candidates; shape (B, D)."""
        self._begin_ask(state)
        rngs, boxes = (state.rng,), state.bounds.stacked
        if state.positions is None:
            theta, batch = self._initial(rngs, boxes)
            if state.warm_start is not None:
                batch[0, -1] = state.warm_start
        else:
            assert state.personal_best is not None and state.leaders is not None
            assert state.leader_costs is not None
            theta, batch = self._move(
                rngs,
                boxes,
                state.progress.iteration,
                np.array([state.theta]),
                state.positions[None],
                state.personal_best[None],
                state.leaders[None],
                state.leader_costs[None],
            )
        batch = readonly(batch[0])
        return evolve(state, theta=float(theta[0]), pending=batch), batch

    def tell(self, state: CGWOState, candidates: np.ndarray, costs: ArrayLike) -> CGWOState:
        """Costs of the batch: odd-rank selection first, then greedy selection per wolf,
        personal bests and leaders."""
        x, f = self._begin_tell(state, candidates, costs)
        progress = state.progress.record(x, f)
        if state.positions is None:
            fields = self._first_pack(x, f)
        else:
            draws = self._greedy_draws((state.rng,))
            fields = self._next_pack(
                x,
                f,
                None if draws is None else draws[0],
                state.positions,
                state.costs,
                state.personal_best,
                state.personal_best_costs,
                state.leaders,
                state.leader_costs,
            )
        return evolve(state, progress=progress, pending=None, **fields)

    def init_many(
        self,
        boxes: Boxes,
        rngs: Sequence[np.random.Generator],
        warm_starts: Sequence[np.ndarray | None] | None = None,
    ) -> CGWOBatch:
        """Start A solves in lockstep; problem a is :meth:`init` (``boxes.bounds[a]``, ...)."""
        warm = WarmStarts.of(warm_starts, boxes)
        return CGWOBatch(boxes, tuple(rngs), BatchProgress.start(warm), warm)

    def ask_many(self, state: CGWOBatch) -> tuple[CGWOBatch, np.ndarray]:
        """:meth:`ask` of every problem; shape (A, B, D)."""
        self._begin_ask(state)
        if state.positions is None:
            theta, batch = self._initial(state.rngs, state.boxes)
            state.warm.insert_last(batch)
        else:
            assert state.theta is not None and state.personal_best is not None
            assert state.leaders is not None and state.leader_costs is not None
            theta, batch = self._move(
                state.rngs,
                state.boxes,
                state.progress.iteration,
                state.theta,
                state.positions,
                state.personal_best,
                state.leaders,
                state.leader_costs,
                state.work,
            )
        batch = readonly(batch)
        return evolve(state, theta=readonly(theta), pending=batch), batch

    def tell_many(self, state: CGWOBatch, candidates: np.ndarray, costs: ArrayLike) -> CGWOBatch:
        """:meth:`tell` of every problem: costs (A, B) of the batches (A, B, D)."""
        steps = self.params.chaotic_search_steps
        legacy = self.params.legacy()
        if state.positions is not None and steps > 0 and legacy and compiled.enabled():
            return self._tell_compiled(state, candidates, costs)
        x, f = self._begin_tell_many(state, candidates, costs)
        progress = state.progress.record(x, f)
        if state.positions is None:
            fields = self._first_pack(x, f)
        else:
            fields = self._next_pack(
                x,
                f,
                self._greedy_draws(state.rngs),
                state.positions,
                state.costs,
                state.personal_best,
                state.personal_best_costs,
                state.leaders,
                state.leader_costs,
            )
        return evolve(state, progress=progress, pending=None, **fields)

    def _tell_compiled(
        self, state: CGWOBatch, candidates: np.ndarray, costs: ArrayLike
    ) -> CGWOBatch:
        """:meth:`tell_many` after the initial batch, in one compiled pass (same values)."""
        x, raw = self._begin_tell_many(state, candidates, costs, sanitize=False)
        draws = self._greedy_draws(state.rngs)
        assert draws is not None and state.personal_best is not None
        assert state.personal_best_costs is not None
        assert state.leaders is not None and state.leader_costs is not None
        *arrays, best_x, best_cost = compiled.tell(
            x,
            raw,
            draws,
            self.params.greedy_threshold,
            self.params.chaotic_search_steps,
            state.personal_best,
            state.personal_best_costs,
            state.leaders,
            state.leader_costs,
            state.progress.best_x,
            state.progress.best_cost,
        )
        progress = state.progress.advanced(best_x, best_cost, x.shape[1])
        fields = dict(zip(_PACK_FIELDS, map(readonly, arrays), strict=True))
        return evolve(state, progress=progress, pending=None, **fields)

    def _initial(
        self, rngs: Sequence[np.random.Generator], boxes: Boxes
    ) -> tuple[np.ndarray, np.ndarray]:
        """ϑ (A,) and the 2P chaotic points (A, 2P, D) of each problem (no warm start yet).

        Each problem draws c0 (D,) then ϑ0 from its generator, as a solo solve does.
        """
        D = boxes.dim
        seeds = np.empty((len(rngs), D + 1))
        for rng, row in zip(rngs, seeds, strict=True):
            row[:D] = rng.uniform(0.05, 0.95, size=(D,))
            row[D] = rng.uniform(0.05, 0.95, size=())
        seeds = nudge(seeds, self._map)
        iterates = chaotic_iterates(self._map, seeds[:, :D], 2 * self.population_size)
        return seeds[:, D], boxes.rows(2 * self.population_size).from_unit(iterates.swapaxes(0, 1))

    def _move(
        self,
        rngs: Sequence[np.random.Generator],
        boxes: Boxes,
        iteration: int,
        theta: np.ndarray,
        positions: np.ndarray,
        personal_best: np.ndarray,
        leaders: np.ndarray,
        leader_costs: np.ndarray,
        work: Workspace | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """ϑ (A,) and the batch (A, P·(1 + C_max), D) of iteration ``iteration``."""
        params, P, D = self.params, self.population_size, boxes.dim
        A, steps = len(rngs), params.chaotic_search_steps
        decay = None
        if params.chaotic_a == "decaying":
            decay = 0.5 * float(linear_a(iteration, self.iterations))
        shape = (2, LEADERS + 1, P, D)
        r = draw(rngs, shape, out=scratch(work, "draws", (A, *shape)))
        K = params.centres(P)
        batch = np.empty((A, P + K * steps, D))
        # Splitting the row axis of these rows never needs a copy: a view.
        chaos = batch[:, P:].reshape(A, K, steps, D)
        radius = local_radius(iteration, self.iterations)
        lam = params.personal_best_weight
        around = params.chaotic_search_around
        rows = boxes.rows(P)
        if self._compiled and steps > 0 and compiled.enabled():
            fitness = params.leader_weights == "fitness"
            theta, coefficients, moves = compiled.encircle_moves(
                r, leaders, leader_costs, personal_best, positions, theta, decay, fitness, lam
            )
            mixed = leader_mix(moves, coefficients, work)
            if around == "wolves":
                local = params.chaotic_search == "local"
                compiled.search_from_mix(mixed, boxes, self._avoid, local, radius, batch, steps)
                return theta, batch
            moved = clip_into(mixed.reshape(A, P, D), rows, out=batch[:, :P])
        else:
            weights = leader_weights(leader_costs, params.leader_weights)
            theta = self._map(theta)
            a = 2.0 * theta
            if decay is not None:
                a *= decay
            moved = cgwo_move(
                positions,
                leaders,
                personal_best,
                weights,
                lam,
                a,
                r[:, 0],
                r[:, 1],
                rows,
                out=batch[:, :P],
                work=work,
            )
        if steps > 0:
            # The search starts from the moved wolves, or from the leaders before the move.
            centres, box = (moved, rows) if around == "wolves" else (leaders[:, :K], boxes.rows(K))
            mode = params.chaotic_search
            chaotic_candidates(centres, box, self._map, steps, mode, radius, out=chaos, work=work)
        return theta, batch

    def _greedy_draws(self, rngs: Sequence[np.random.Generator]) -> np.ndarray | None:
        """r3 (A, P) of the greedy selection, or ``None`` without chaotic search."""
        if self.params.chaotic_search_steps == 0:
            return None
        return draw(rngs, (self.params.centres(self.population_size),))

    @staticmethod
    def _first_pack(x: np.ndarray, f: np.ndarray) -> dict[str, np.ndarray]:
        """Pack, personal bests and leaders from the initial batch: its odd-ranked half."""
        keep = odd_ranks(f)
        pack, pack_f = readonly(gather(x, keep)), readonly(gather(f, keep))
        leaders, leader_costs = select_leaders(None, None, pack, pack_f)
        return {
            "positions": pack,
            "costs": pack_f,
            "personal_best": pack,
            "personal_best_costs": pack_f,
            "leaders": leaders,
            "leader_costs": leader_costs,
        }

    def _next_pack(
        self,
        x: np.ndarray,
        f: np.ndarray,
        draws: np.ndarray | None,
        positions: np.ndarray | None,
        costs: np.ndarray | None,
        personal_best: np.ndarray | None,
        personal_best_costs: np.ndarray | None,
        leaders: np.ndarray | None,
        leader_costs: np.ndarray | None,
    ) -> dict[str, np.ndarray]:
        """Pack after greedy selection, personal bests and leaders, from an iteration's batch."""
        P, params = self.population_size, self.params
        steps, threshold = params.chaotic_search_steps, params.greedy_threshold
        if params.legacy():
            if draws is None:
                pack, pack_f = x[..., :P, :], f[..., :P]
            else:
                pack, pack_f = greedy_pick(x, f, steps, draws, threshold)
            pool, pool_f = pack, pack_f
        else:
            every = params.greedy_selection == "every_move"
            pack, pack_f, picks, picks_f = select_pack(
                x,
                f,
                P,
                steps,
                draws,
                threshold,
                around=params.chaotic_search_around,
                rule=params.greedy_rule,
                previous=positions if every else None,
                previous_costs=costs if every else None,
            )
            pool, pool_f = pack, pack_f
            if params.chaotic_search_around != "wolves":
                # A chaotic best around a leader competes for the lead whatever the draw.
                pool = np.concatenate((pack, picks), axis=-2)
                pool_f = np.concatenate((pack_f, picks_f), axis=-1)
        pack, pack_f = readonly(pack), readonly(pack_f)
        best, best_f = personal_bests(personal_best, personal_best_costs, pack, pack_f)
        leaders, leader_costs = select_leaders(leaders, leader_costs, pool, pool_f)
        return {
            "positions": pack,
            "costs": pack_f,
            "personal_best": best,
            "personal_best_costs": best_f,
            "leaders": leaders,
            "leader_costs": leader_costs,
        }
