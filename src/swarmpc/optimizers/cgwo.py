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
"""

from __future__ import annotations

import dataclasses
import math
import sys
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from swarmpc.optimizers.box import Bounds, readonly
from swarmpc.optimizers.chaos import CHAOTIC_MAPS, ChaoticMap, chaotic_seed, fast_map, nudge
from swarmpc.optimizers.gwo import LEADERS, encircle, linear_a, select_leaders
from swarmpc.optimizers.population import (
    PopulationOptimizer,
    Progress,
    check_choice,
    check_count,
    check_real,
    check_warm_start,
)

__all__ = [
    "CGWO",
    "CGWOParams",
    "CGWOState",
    "cgwo_move",
    "chaotic_candidates",
    "leader_weights",
    "local_radius",
    "odd_ranks",
]

LOCAL_RADIUS_START = 0.2
LOCAL_RADIUS_END = 0.01
# Relative floor of the inverse-fitness weights (see leader_weights).
WEIGHT_FLOOR = 1e-12


@dataclass(frozen=True)
class CGWOParams:
    """Parameters of CGWO (scenario table ``[solver.cgwo]``).

    Attributes
    ----------
    chaotic_map
        Name in :data:`~swarmpc.optimizers.chaos.CHAOTIC_MAPS`.
    chaotic_a
        ``"decaying"`` (a = 2ϑ(1 - t/t_max)) or ``"pure"`` (a = 2ϑ).
    leader_weights
        ``"fitness"`` (w_L ∝ 1/f) or ``"equal"``.
    personal_best_weight
        λ_p in [0, 1].
    chaotic_search
        ``"carrier"`` (whole box) or ``"local"`` (shrinking box around the wolf).
    chaotic_search_steps
        C_max >= 0 chaotic candidates per wolf and iteration (0 switches the search off).
    greedy_threshold
        ξ_G in [0, 1], probability that a better chaotic candidate is taken.
    """

    chaotic_map: str = "logistic"
    chaotic_a: str = "decaying"
    leader_weights: str = "fitness"
    personal_best_weight: float = 0.2
    chaotic_search: str = "carrier"
    chaotic_search_steps: int = 5
    greedy_threshold: float = 0.5

    def __post_init__(self) -> None:
        check_choice(self.chaotic_map, "solver.cgwo.chaotic_map", tuple(CHAOTIC_MAPS))
        check_choice(self.chaotic_a, "solver.cgwo.chaotic_a", ("decaying", "pure"))
        check_choice(self.leader_weights, "solver.cgwo.leader_weights", ("fitness", "equal"))
        check_choice(self.chaotic_search, "solver.cgwo.chaotic_search", ("carrier", "local"))
        for name in ("personal_best_weight", "greedy_threshold"):
            value = check_real(getattr(self, name), f"solver.cgwo.{name}", 0.0, 1.0)
            object.__setattr__(self, name, value)
        steps = check_count(self.chaotic_search_steps, "solver.cgwo.chaotic_search_steps", 0)
        object.__setattr__(self, "chaotic_search_steps", steps)


def odd_ranks(costs: np.ndarray) -> np.ndarray:
    """Indices of the 1st, 3rd, 5th, ... best of ``costs`` (N,); shape (ceil(N/2),), best first.

    Ties are broken by position (stable sort); costs must be sanitized (no NaN).
    """
    return np.argsort(costs, kind="stable")[::2]


def leader_weights(costs: np.ndarray, mode: str) -> np.ndarray:
    """Weights of α, β, δ, shape (3,), summing to 1.

    ``"fitness"`` is the paper's w_L ∝ 1/f_L. To keep it defined for zero or negative costs the
    costs are shifted, ``g_L = f_L - f_min + s`` with ``s = max(f_min, 1e-12·max|f|)``, so that
    ``g = f`` whenever ``f_min >= 1e-12·max|f|`` (the paper's formula, exactly), and as
    f_min -> 0 the weights tend continuously to all on α, the limit of 1/f. Weights are formed as
    ``(s/g_L) / Σ s/g`` so nothing overflows; an infinite cost gets weight 0, and if no cost is
    finite the weights are equal.

    Parameters
    ----------
    costs
        Leader costs f_α, f_β, f_δ, shape (3,), sanitized (no NaN).
    mode
        ``"fitness"`` or ``"equal"``.
    """
    n = costs.shape[0]
    if mode == "equal":
        return np.full(n, 1.0 / n)
    # A handful of scalars: plain floats are several times faster than numpy here.
    f = costs.tolist()
    finite = [v for v in f if math.isfinite(v)]
    if not finite:
        return np.full(n, 1.0 / n)
    f_min = min(finite)
    shift = max(f_min, WEIGHT_FLOOR * max(abs(v) for v in finite), sys.float_info.min)
    ratio = [shift / (v if f_min >= shift else v - f_min + shift) for v in f]
    total = math.fsum(ratio)
    return np.array([r / total for r in ratio])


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
    a: float,
    r1: np.ndarray,
    r2: np.ndarray,
    bounds: Bounds,
) -> np.ndarray:
    """The enhanced-leadership move of the whole pack.

    Parameters
    ----------
    positions
        Pack X, shape (P, D).
    leaders
        α, β, δ, shape (3, D).
    personal_best
        X_pb, shape (P, D).
    weights
        w_α, w_β, w_δ, shape (3,), summing to 1.
    personal_best_weight
        λ_p.
    a
        Control parameter.
    r1, r2
        U(0, 1) draws, shape (4, P, D): index 0-2 for α, β, δ, index 3 for the personal best.
    bounds
        Box to clip into.

    Returns
    -------
    np.ndarray
        New positions, shape (P, D), inside the box.
    """
    lam = personal_best_weight
    P, D = positions.shape
    targets = np.empty((LEADERS + 1, P, D))
    targets[:LEADERS] = leaders[:, None, :]
    targets[LEADERS] = personal_best
    moves = encircle(targets, positions, a, r1, r2)
    coefficients = np.empty(LEADERS + 1)
    coefficients[:LEADERS] = (1.0 - lam) * weights
    coefficients[LEADERS] = lam
    mixed = (coefficients @ moves.reshape(LEADERS + 1, P * D)).reshape(P, D)
    return bounds.clip(mixed)


def chaotic_candidates(
    positions: np.ndarray,
    bounds: Bounds,
    chaotic_map: ChaoticMap,
    steps: int,
    mode: str,
    radius: float,
) -> np.ndarray:
    """Chaotic search candidates of every wolf, shape (P, steps, D), inside the box.

    ``cx = (X - X_min)/width`` (nudged off the map's special points) is iterated ``steps`` times;
    iterate c_k gives ``X_min + c_k·width`` (``"carrier"``) or ``clip(X + ρ·width·(2c_k - 1))``
    (``"local"``).

    Parameters
    ----------
    positions
        Moved wolves X, shape (P, D).
    bounds
        Box.
    chaotic_map
        Map function.
    steps
        C_max.
    mode
        ``"carrier"`` or ``"local"``.
    radius
        ρ, used by ``"local"``.
    """
    c = nudge(bounds.to_unit(positions), chaotic_map)
    iterates = np.empty((positions.shape[0], steps, positions.shape[1]))
    for k in range(steps):
        c = chaotic_map(c)
        iterates[:, k] = c
    if mode == "carrier":
        return bounds.from_unit(iterates)
    half = radius * bounds.width
    return bounds.clip(positions[:, None, :] + half * (2.0 * iterates - 1.0))


@dataclass(frozen=True, eq=False)
class CGWOState:
    """State of a CGWO solve.

    Attributes
    ----------
    bounds, rng
        Box and random source of the solve.
    progress
        Iteration, evaluations, best-so-far and trace.
    warm_start
        Clipped warm start, shape (D,), or ``None``.
    theta
        Chaotic variable ϑ of the parameter a.
    positions, costs
        Pack, shapes (P, D) and (P,); ``None`` before the initial batch is told.
    personal_best, personal_best_costs
        Each wolf's best position and cost, shapes (P, D) and (P,).
    leaders, leader_costs
        α, β, δ, shapes (3, D) and (3,).
    pending
        Batch asked for and not yet told, shape (2P, D) first, then (P·(1 + C_max), D).
    """

    bounds: Bounds
    rng: np.random.Generator
    progress: Progress
    warm_start: np.ndarray | None = None
    theta: float = 0.5
    positions: np.ndarray | None = None
    costs: np.ndarray | None = None
    personal_best: np.ndarray | None = None
    personal_best_costs: np.ndarray | None = None
    leaders: np.ndarray | None = None
    leader_costs: np.ndarray | None = None
    pending: np.ndarray | None = None


class CGWO(PopulationOptimizer):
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
        super().__init__(population_size, iterations)
        if params is not None and not isinstance(params, CGWOParams):
            raise TypeError(f"params must be CGWOParams, got {type(params).__name__}")
        self.params = params if params is not None else CGWOParams()
        self._map = fast_map(self.params.chaotic_map)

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
        if state.positions is None:
            return self._ask_initial(state)
        assert state.personal_best is not None and state.leaders is not None
        assert state.leader_costs is not None
        params, P, D = self.params, self.population_size, state.bounds.dim
        t = state.progress.iteration
        theta = float(self._map(np.asarray(state.theta)))
        a = 2.0 * theta
        if params.chaotic_a == "decaying":
            a *= 0.5 * float(linear_a(t, self.iterations))
        r = state.rng.random((2, LEADERS + 1, P, D))
        moved = cgwo_move(
            state.positions,
            state.leaders,
            state.personal_best,
            leader_weights(state.leader_costs, params.leader_weights),
            params.personal_best_weight,
            a,
            r[0],
            r[1],
            state.bounds,
        )
        steps = params.chaotic_search_steps
        if steps > 0:
            radius = local_radius(t, self.iterations)
            candidates = chaotic_candidates(
                moved, state.bounds, self._map, steps, params.chaotic_search, radius
            )
            batch = np.concatenate((moved, candidates.reshape(P * steps, D)))
        else:
            batch = moved
        batch = readonly(batch)
        return dataclasses.replace(state, theta=theta, pending=batch), batch

    def _ask_initial(self, state: CGWOState) -> tuple[CGWOState, np.ndarray]:
        P, D = self.population_size, state.bounds.dim
        c = chaotic_seed(state.rng, (D,), self._map)
        theta = float(chaotic_seed(state.rng, (), self._map))
        iterates = np.empty((2 * P, D))
        for k in range(2 * P):
            c = self._map(c)
            iterates[k] = c
        batch = state.bounds.from_unit(iterates)
        if state.warm_start is not None:
            batch[-1] = state.warm_start
        batch = readonly(batch)
        return dataclasses.replace(state, theta=theta, pending=batch), batch

    def tell(self, state: CGWOState, candidates: np.ndarray, costs: ArrayLike) -> CGWOState:
        """Costs of the batch: odd-rank selection first, then greedy selection per wolf,
        personal bests and leaders."""
        x, f = self._begin_tell(state, candidates, costs)
        progress = state.progress.record(x, f)
        if state.positions is None:
            keep = odd_ranks(f)
            pack, pack_f = readonly(x[keep]), readonly(f[keep])
            leaders, leader_costs = select_leaders(None, None, pack, pack_f)
            return dataclasses.replace(
                state,
                progress=progress,
                positions=pack,
                costs=pack_f,
                personal_best=pack,
                personal_best_costs=pack_f,
                leaders=leaders,
                leader_costs=leader_costs,
                pending=None,
            )
        assert state.personal_best is not None and state.personal_best_costs is not None
        pack, pack_f = self._greedy(state.rng, x, f)
        better = pack_f < state.personal_best_costs
        personal_best = readonly(np.where(better[:, None], pack, state.personal_best))
        personal_best_costs = readonly(np.where(better, pack_f, state.personal_best_costs))
        leaders, leader_costs = select_leaders(state.leaders, state.leader_costs, pack, pack_f)
        return dataclasses.replace(
            state,
            progress=progress,
            positions=pack,
            costs=pack_f,
            personal_best=personal_best,
            personal_best_costs=personal_best_costs,
            leaders=leaders,
            leader_costs=leader_costs,
            pending=None,
        )

    def _greedy(
        self, rng: np.random.Generator, x: np.ndarray, f: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """DE greedy selection: pack (P, D) and costs (P,) after the chaotic search."""
        P, steps = self.population_size, self.params.chaotic_search_steps
        moved, moved_f = x[:P], f[:P]
        if steps == 0:
            return moved, moved_f
        chaos_f = f[P:].reshape(P, steps)
        rows = np.arange(P)
        pick = np.argmin(chaos_f, axis=1)
        pick_f = chaos_f[rows, pick]
        accept = (rng.random(P) < self.params.greedy_threshold) & (pick_f < moved_f)
        if not accept.any():
            return moved, moved_f
        pick_x = x[P:].reshape(P, steps, -1)[rows, pick]
        pack = readonly(np.where(accept[:, None], pick_x, moved))
        return pack, readonly(np.where(accept, pick_f, moved_f))
