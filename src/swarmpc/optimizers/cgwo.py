"""Chaotic grey wolf optimization (CGWO), the paper's optimizer.

Wang, Zhang, Cai, Zhao and Wu, "Multi-UAV coordination control by chaotic grey wolf
optimization based distributed MPC with event-triggered strategy", Chinese Journal of
Aeronautics 33(11), 2020, doi:10.1016/j.cja.2020.03.028, section 3.3 and Fig. 8, as
reconstructed in docs/method.md. It builds on GWO (Mirjalili et al. 2014, see ``gwo.py``).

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

The steps are pure functions in :mod:`~swarmpc.optimizers.cgwo_steps` that take any leading
axes; :class:`CGWO` composes them for the packs of A problems solved together. With numba
installed, the moves, the chaotic search (logistic map) and the tell of the first reading run
as compiled loops (:mod:`~swarmpc.optimizers.compiled`): the same algorithm and the same draws,
but not the same bits (the loops sum in their own order); each path is deterministic for its
seed and the two agree in distribution (``tests/optimizers/test_readings.py``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from swarmpc.optimizers import compiled, fused
from swarmpc.optimizers.base import offers_compiled
from swarmpc.optimizers.box import Boxes, readonly
from swarmpc.optimizers.cgwo_params import (
    CHAOTIC_SEARCH_CENTRES,
    COMPILED_READING,
    GREEDY_RULES,
    GREEDY_SELECTIONS,
    MAX_CHAOTIC_STEPS,
    CGWOParams,
    ChaoticA,
    ChaoticSearch,
    GreedySelection,
    LeaderWeights,
    SearchCentres,
)
from swarmpc.optimizers.cgwo_steps import (
    cgwo_move,
    chaotic_candidates,
    greedy_pick,
    leader_weights,
    local_radius,
    odd_ranks,
    select_pack,
)
from swarmpc.optimizers.chaos import avoid_table, nudge
from swarmpc.optimizers.chaos_maps import (
    ChaoticMap,
    chaotic_iterates,
    fast_map,
    logistic,
    resolve_map,
)
from swarmpc.optimizers.gwo import LEADERS, linear_a, select_leaders
from swarmpc.optimizers.population import (
    PopulationOptimizer,
    PopulationState,
    Workspace,
    evolve,
    gather,
    personal_bests,
)
from swarmpc.optimizers.splitmix64 import draw_keys, uniforms

__all__ = [
    "CGWO",
    "CHAOTIC_SEARCH_CENTRES",
    "GREEDY_RULES",
    "GREEDY_SELECTIONS",
    "MAX_CHAOTIC_STEPS",
    "CGWOParams",
    "CGWOState",
]


@dataclass(frozen=True, eq=False)
class CGWOState(PopulationState):
    """State of A CGWO solves in lockstep: :class:`PopulationState` (its pending batches are
    (A, 2P, D) first, then (A, P + K·C_max, D)) and

    Attributes
    ----------
    theta
        Chaotic variable ϑ of the parameter a of each problem, shape (A,).
    keys
        Key of each problem's coefficient draws (:mod:`~swarmpc.optimizers.splitmix64`), shape
        (A,), uint64, drawn from its generator after c0 and ϑ0.
    positions, costs
        Packs, shapes (A, P, D) and (A, P); ``None`` before the initial batch is told.
    personal_best, personal_best_costs
        Each wolf's best position and cost, shapes (A, P, D) and (A, P).
    leaders, leader_costs
        α, β, δ of each problem, shapes (A, 3, D) and (A, 3).
    work
        Scratch arrays of the solve (:class:`~swarmpc.optimizers.population.Workspace`).
    """

    theta: np.ndarray | None = None
    keys: np.ndarray | None = None
    positions: np.ndarray | None = None
    costs: np.ndarray | None = None
    personal_best: np.ndarray | None = None
    personal_best_costs: np.ndarray | None = None
    leaders: np.ndarray | None = None
    leader_costs: np.ndarray | None = None
    work: Workspace = dataclasses.field(default_factory=Workspace, repr=False)


_PACK_FIELDS = (
    "positions",
    "costs",
    "personal_best",
    "personal_best_costs",
    "leaders",
    "leader_costs",
)


class CGWO(PopulationOptimizer[CGWOState, CGWOParams]):
    """Chaotic grey wolf optimization; budget (iterations = t_max) and parameters as
    :class:`PopulationOptimizer`, with :class:`CGWOParams`.

    Evaluations per solve: 2P + iterations · P · (1 + C_max) (5460 at the defaults).
    """

    name = "cgwo"
    fuses = True
    params_type = CGWOParams
    state_type = CGWOState

    @cached_property
    def _map(self) -> ChaoticMap:
        return fast_map(self.params.chaotic_map)

    @cached_property
    def _compiled(self) -> bool:
        """Whether the compiled steps apply: they know the logistic map only."""
        return resolve_map(self._map) is logistic

    @cached_property
    def _avoid(self) -> Any:
        return avoid_table(self._map)

    @cached_property
    def _decays(self) -> tuple[float, ...]:
        """``1 - t/t_max`` of each iteration t (``a = 2ϑ`` times it), -1.0 for ``"pure"``."""
        if self.params.chaotic_a is not ChaoticA.DECAYING:
            return (-1.0,) * self.iterations
        return tuple(0.5 * float(linear_a(t, self.iterations)) for t in range(self.iterations))

    @cached_property
    def _radii(self) -> tuple[float, ...]:
        """ρ of the local chaotic search in each iteration."""
        return tuple(local_radius(t, self.iterations) for t in range(self.iterations))

    @cached_property
    def _centres(self) -> int:
        """K, the number of centres of the chaotic search."""
        return self.params.centres(self.population_size)

    def _ask(self, state: CGWOState) -> tuple[CGWOState, np.ndarray]:
        """The 2P chaotic initial points (the warm start last), then per iteration P moved
        wolves and K·C_max chaotic candidates; shape (A, B, D)."""
        if state.positions is None:
            theta, batch = self._initial(state.rngs, state.boxes)
            state.warm.insert(batch)
            keys = readonly(draw_keys(state.rngs))
            return evolve(state, theta=readonly(theta), keys=keys), batch
        theta, batch = self._move(state)
        return evolve(state, theta=readonly(theta)), batch

    def _raw_costs(self, state: CGWOState) -> bool:
        """After the initial batch, the compiled tell (it sanitizes the costs itself)."""
        steps = self.params.chaotic_search_steps
        return (
            state.positions is not None and steps > 0 and self.params.reading == COMPILED_READING
            and compiled.enabled()
        )  # fmt: skip

    def _tell(self, state: CGWOState, candidates: np.ndarray, costs: np.ndarray) -> CGWOState:
        """Odd-rank selection first, then greedy selection per wolf, personal bests and
        leaders."""
        if self._raw_costs(state):
            return self._tell_compiled(state, candidates, costs)
        if state.positions is None:
            fields = self._first_pack(candidates, costs)
        else:
            fields = self._next_pack(candidates, costs, self._greedy_draws(state), state)
        return evolve(state, **fields)

    def finish(
        self, state: CGWOState, objective: Callable[[np.ndarray], ArrayLike]
    ) -> CGWOState | None:
        """From the initial batch (asked, not told), the whole solve in one compiled call
        (:func:`~swarmpc.optimizers.fused.solve`, on numba's threads when that is measured
        faster) when the objective offers the compiled cost kernel and the steps are the
        compiled ones: the same bits as the ask/tell loop."""
        params, steps = self.params, self.params.chaotic_search_steps
        initial, theta = state.pending, state.theta
        if not (
            offers_compiled(objective)
            and initial is not None
            and theta is not None
            and state.keys is not None
            and state.positions is None
            and steps > 0
            and self._compiled
            and params.reading == COMPILED_READING
            and compiled.enabled()
        ):
            return None
        A, _, D = initial.shape
        P, B = self.population_size, self.population_size * (1 + steps)
        # The initial batch (2P) and the iterations' (B each), counted in batches of B.
        kernel = objective.fused(B, D, self.iterations + -(-2 * P // B))
        iterations = range(self.iterations)
        settings = fused.Settings(
            keys=state.keys,
            firsts=np.array([self._first_draw(t, D) for t in iterations], dtype=np.int64),
            tell_offset=self._move_draws(D),
            decays=np.array(self._decays),
            radii=np.array(self._radii),
            fitness=params.leader_weights is LeaderWeights.FITNESS,
            personal_best_weight=params.personal_best_weight,
            lower=state.boxes.lower,
            upper=state.boxes.upper,
            width=state.boxes.width,
            starts=self._avoid.starts,
            ends=self._avoid.ends,
            local=params.chaotic_search is ChaoticSearch.LOCAL,
            threshold=params.greedy_threshold,
            steps=steps,
            initial=initial,
            found=state.progress.found,
        )
        # The pack, personal bests and leaders come from the initial batch's tell.
        pack = (np.empty((A, P, D)), np.empty((A, P))) * 2 + (
            np.empty((A, 3, D)),
            np.empty((A, 3)),
        )
        arrays = (theta, *pack, state.progress.best_x, state.progress.best_cost)
        trace = np.empty((self.iterations + 1, A))
        theta, *fields_out, best_x, best_cost = kernel.run(
            lambda parallel: fused.solve(
                settings, arrays, kernel.data, kernel.params, trace, parallel
            )
        )
        told = 2 * P + self.iterations * B
        progress = state.progress.finished(best_x, best_cost, trace, told)
        fields = dict(zip(_PACK_FIELDS, map(readonly, fields_out), strict=True))
        return evolve(state, theta=readonly(theta), progress=progress, pending=None, **fields)

    def _tell_compiled(self, state: CGWOState, x: np.ndarray, raw: np.ndarray) -> CGWOState:
        """:meth:`_tell` after the initial batch, in one compiled pass (with the bests)."""
        D = x.shape[2]
        assert state.personal_best is not None and state.personal_best_costs is not None
        assert state.leaders is not None and state.leader_costs is not None
        *arrays, best_x, best_cost = compiled.tell(
            x,
            raw,
            state.keys,
            self._first_draw(state.progress.iteration, D) + self._move_draws(D),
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
        return evolve(state, progress=progress, **fields)

    def _initial(
        self, rngs: Sequence[np.random.Generator], boxes: Boxes
    ) -> tuple[np.ndarray, np.ndarray]:
        """ϑ (A,) and the 2P chaotic points (A, 2P, D) of each problem (no warm start yet).

        Each problem draws c0 (D,) then ϑ0 from its own generator.
        """
        D = boxes.dim
        seeds = np.empty((len(rngs), D + 1))
        for rng, row in zip(rngs, seeds, strict=True):
            row[:D] = rng.uniform(0.05, 0.95, size=(D,))
            row[D] = rng.uniform(0.05, 0.95, size=())
        seeds = nudge(seeds, self._map)
        fill = compiled.logistic_fill if self._compiled and compiled.enabled() else None
        iterates = chaotic_iterates(self._map, seeds[:, :D], 2 * self.population_size, fill=fill)
        return seeds[:, D], boxes.rows(2 * self.population_size).from_unit(iterates.swapaxes(0, 1))

    def _move(self, state: CGWOState) -> tuple[np.ndarray, np.ndarray]:
        """ϑ (A,) and the batches (A, P + K·C_max, D) of the state's next iteration."""
        theta, positions, personal_best = state.theta, state.positions, state.personal_best
        leaders, leader_costs = state.leaders, state.leader_costs
        keys = state.keys
        assert theta is not None and positions is not None and personal_best is not None
        assert leaders is not None and leader_costs is not None and keys is not None
        boxes, work, iteration = state.boxes, state.work, state.progress.iteration
        A, P, D = positions.shape
        params, steps, K = self.params, self.params.chaotic_search_steps, self._centres
        decay = self._decays[iteration]  # -1.0: no decay
        first = self._first_draw(iteration, D)
        batch = np.empty((A, P + K * steps, D))
        radius = self._radii[iteration]
        lam = params.personal_best_weight
        around = params.chaotic_search_around
        if self._compiled and steps > 0 and compiled.enabled():
            fitness = params.leader_weights is LeaderWeights.FITNESS
            local = params.chaotic_search is ChaoticSearch.LOCAL
            wolves = around is SearchCentres.WOLVES  # else it starts from the leaders, below
            theta = compiled.ask(
                keys,
                first,
                leaders,
                leader_costs,
                personal_best,
                positions,
                theta,
                decay,
                fitness,
                lam,
                boxes.lower,
                boxes.upper,
                boxes.width,
                self._avoid.starts,
                self._avoid.ends,
                local,
                radius,
                batch,
                steps if wolves else 0,
            )
            if wolves:
                return theta, batch
            moved = batch[:, :P]
        else:
            r = uniforms(keys, first, (2, LEADERS + 1, P, D))
            weights = leader_weights(leader_costs, params.leader_weights)
            theta = self._map(theta)
            a = 2.0 * theta
            if decay >= 0.0:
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
                boxes.rows(P),
                out=batch[:, :P],
                work=work,
            )
        if steps > 0:
            # Splitting the row axis of these rows never needs a copy: a view.
            chaos = batch[:, P:].reshape(A, K, steps, D)
            # The search starts from the moved wolves, or from the leaders before the move.
            wolves = around is SearchCentres.WOLVES
            centres, box = (moved, boxes.rows(P)) if wolves else (leaders[:, :K], boxes.rows(K))
            mode = params.chaotic_search
            chaotic_candidates(centres, box, self._map, steps, mode, radius, out=chaos, work=work)
        return theta, batch

    def _move_draws(self, dim: int) -> int:
        """Draws of an iteration's moves: r1 and r2, (2, 4, P, D)."""
        return 2 * (LEADERS + 1) * self.population_size * dim

    def _first_draw(self, iteration: int, dim: int) -> int:
        """Number of the first draw of iteration t: each iteration takes the next
        ``8·P·D + K`` draws of each problem's key, the moves' r1, r2 then the greedy r3."""
        return iteration * (self._move_draws(dim) + self._centres)

    def _greedy_draws(self, state: CGWOState) -> np.ndarray | None:
        """r3 (A, K) of the greedy selection, or ``None`` without chaotic search."""
        if self.params.chaotic_search_steps == 0:
            return None
        assert state.keys is not None
        D = state.boxes.dim
        first = self._first_draw(state.progress.iteration, D) + self._move_draws(D)
        return uniforms(state.keys, first, (self._centres,))

    @staticmethod
    def _first_pack(x: np.ndarray, f: np.ndarray) -> dict[str, np.ndarray]:
        """Pack, personal bests and leaders from the initial batch: its odd-ranked half."""
        keep = odd_ranks(f)
        pack, pack_f = readonly(gather(x, keep)), readonly(gather(f, keep))
        leaders, leader_costs = select_leaders(None, None, pack, pack_f)
        values = (pack, pack_f, pack, pack_f, leaders, leader_costs)
        return dict(zip(_PACK_FIELDS, values, strict=True))

    def _next_pack(
        self, x: np.ndarray, f: np.ndarray, draws: np.ndarray | None, state: CGWOState
    ) -> dict[str, np.ndarray]:
        """Packs after greedy selection, personal bests and leaders, from an iteration's
        batches ``x`` (A, B, D) with sanitized costs ``f`` (A, B)."""
        P, params = self.population_size, self.params
        steps, threshold = params.chaotic_search_steps, params.greedy_threshold
        if params.reading == COMPILED_READING:
            if draws is None:
                pack, pack_f = x[..., :P, :], f[..., :P]
            else:
                pack, pack_f = greedy_pick(x, f, steps, draws, threshold)
            pool, pool_f = pack, pack_f
        else:
            every = params.greedy_selection is GreedySelection.EVERY_MOVE
            pack, pack_f, picks, picks_f = select_pack(
                x,
                f,
                P,
                steps,
                draws,
                threshold,
                around=params.chaotic_search_around,
                rule=params.greedy_rule,
                previous=state.positions if every else None,
                previous_costs=state.costs if every else None,
            )
            pool, pool_f = pack, pack_f
            if params.chaotic_search_around is not SearchCentres.WOLVES:
                # A chaotic best around a leader competes for the lead whatever the draw.
                pool = np.concatenate((pack, picks), axis=-2)
                pool_f = np.concatenate((pack_f, picks_f), axis=-1)
        pack, pack_f = readonly(pack), readonly(pack_f)
        best, best_f = personal_bests(state.personal_best, state.personal_best_costs, pack, pack_f)
        leaders, leader_costs = select_leaders(state.leaders, state.leader_costs, pool, pool_f)
        values = (pack, pack_f, best, best_f, leaders, leader_costs)
        return dict(zip(_PACK_FIELDS, values, strict=True))
