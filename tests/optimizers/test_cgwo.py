"""CGWO: each ingredient of SPEC section 5 against a slow reference, and every option."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from swarmpc.optimizers import CGWO, CGWOParams, OptimizeResult, minimize
from swarmpc.optimizers.cgwo_steps import (
    cgwo_move,
    chaotic_candidates,
    leader_weights,
    local_radius,
    odd_ranks,
)
from swarmpc.optimizers.chaos import nudge
from swarmpc.optimizers.chaos_maps import CHAOTIC_MAPS, chaotic_sequence
from swarmpc.optimizers.splitmix64 import uniforms

from .objectives import box, rastrigin, small_box, sphere

# SPEC section 5's first reading, whose mechanics these tests check step by step (the defaults
# are another reading now, docs/method.md "Readings of the chaotic search").
FIRST = {
    "chaotic_map": "logistic",
    "chaotic_search": "carrier",
    "chaotic_search_around": "wolves",
    "greedy_selection": "chaotic",
}


def first(**changes):
    """CGWOParams of the first reading with ``changes``."""
    return CGWOParams(**{**FIRST, **changes})


def loop_cgwo_move(positions, leaders, pbest, weights, lam, a, r1, r2, bounds):
    """Per-wolf, per-dimension reference of the enhanced-leadership move (SPEC 5, step 4)."""
    P, D = positions.shape
    out = np.empty((P, D))
    for i in range(P):
        for d in range(D):
            leader_part = 0.0
            for k in range(3):
                A = 2.0 * a * r1[k, i, d] - a
                C = 2.0 * r2[k, i, d]
                leader_part += weights[k] * (
                    leaders[k, d] - A * abs(C * leaders[k, d] - positions[i, d])
                )
            A = 2.0 * a * r1[3, i, d] - a
            C = 2.0 * r2[3, i, d]
            own = pbest[i, d] - A * abs(C * pbest[i, d] - positions[i, d])
            value = (1.0 - lam) * leader_part + lam * own
            out[i, d] = min(max(value, bounds.lower[d]), bounds.upper[d])
    return out


def loop_chaotic_candidates(positions, bounds, name, steps, mode, radius):
    """Per-wolf reference of the chaotic search (SPEC 5, step 5)."""
    P, D = positions.shape
    out = np.empty((P, steps, D))
    for i in range(P):
        cx = nudge((positions[i] - bounds.lower) / bounds.width, name)
        seq = chaotic_sequence(name, cx, steps)
        for k in range(steps):
            if mode == "carrier":
                out[i, k] = bounds.lower + seq[k] * bounds.width
            else:
                point = positions[i] + radius * bounds.width * (2.0 * seq[k] - 1.0)
                out[i, k] = np.minimum(np.maximum(point, bounds.lower), bounds.upper)
    return out


def run_to_first_iteration(opt, bounds, seed=0, objective=rastrigin, warm=None):
    state = opt.init(bounds, np.random.default_rng(seed), warm)
    state, x = opt.ask(state)
    return opt.tell(state, x, objective(x)), x


def test_odd_ranks_keep_the_best_and_every_other():
    costs = np.random.default_rng(0).random(11)
    keep = odd_ranks(costs)
    assert keep.shape == (6,)
    assert keep[0] == np.argmin(costs)
    np.testing.assert_array_equal(costs[keep], np.sort(costs)[::2])


def test_initial_batch_is_2p_chaotic_points_with_the_warm_start_last():
    bounds = small_box()
    opt = CGWO(population_size=7, iterations=3, params=first())
    warm = bounds.center
    state = opt.init(bounds, np.random.default_rng(0), warm)
    clone = copy.deepcopy(state.rngs[0])
    state, x = opt.ask(state)
    assert x.shape == (14, bounds.dim)
    np.testing.assert_array_equal(x[-1], warm)
    from swarmpc.optimizers.chaos import chaotic_seed

    c0 = chaotic_seed(clone, (bounds.dim,), "logistic")
    expected = bounds.lower + chaotic_sequence("logistic", c0, 14) * bounds.width
    np.testing.assert_allclose(x[:-1], expected[:-1], atol=1e-12)


def test_initial_pack_is_the_odd_ranked_half_and_keeps_the_best():
    bounds = small_box()
    opt = CGWO(population_size=7, iterations=3, params=first())
    state, x = run_to_first_iteration(opt, bounds)
    f = rastrigin(x)
    order = np.argsort(f, kind="stable")
    np.testing.assert_array_equal(state.positions[0], x[order[::2]])
    np.testing.assert_array_equal(state.personal_best, state.positions)
    np.testing.assert_array_equal(state.leaders[0], x[order[[0, 2, 4]]])
    assert opt.result(state).cost == f.min()


def test_vectorised_move_equals_the_loop_reference():
    bounds = small_box()
    rng = np.random.default_rng(3)
    P, D = 8, bounds.dim
    positions, pbest = bounds.from_unit(rng.random((2, P, D)))
    leaders = bounds.from_unit(rng.random((3, D)))
    weights = np.array([0.5, 0.3, 0.2])
    r1, r2 = rng.random((2, 4, P, D))
    got = cgwo_move(positions, leaders, pbest, weights, 0.2, 1.1, r1, r2, bounds)
    want = loop_cgwo_move(positions, leaders, pbest, weights, 0.2, 1.1, r1, r2, bounds)
    np.testing.assert_allclose(got, want, atol=1e-12, rtol=0)


@pytest.mark.parametrize("mode", ["carrier", "local"])
@pytest.mark.parametrize("name", ["logistic", "tent", "sinusoidal"])
def test_chaotic_candidates_equal_the_loop_reference(mode, name):
    bounds = small_box()
    positions = bounds.from_unit(np.random.default_rng(4).random((6, bounds.dim)))
    positions[0] = bounds.lower  # wolves on the boundary and at the centre are nudged
    positions[1] = bounds.center
    got = chaotic_candidates(positions, bounds, CHAOTIC_MAPS[name], 5, mode, 0.1)
    want = loop_chaotic_candidates(positions, bounds, name, 5, mode, 0.1)
    np.testing.assert_allclose(got, want, atol=1e-12, rtol=0)
    assert bounds.contains(got).all()
    if mode == "local":
        assert (np.abs(got - positions[:, None, :]) <= 0.1 * bounds.width + 1e-12).all()


@pytest.mark.parametrize("chaotic_a", ["decaying", "pure"])
@pytest.mark.parametrize("weights", ["fitness", "equal"])
@pytest.mark.parametrize("search", ["carrier", "local"])
def test_one_iteration_equals_the_loop_reference(chaotic_a, weights, search):
    """A whole ask, rebuilt from the same draws with the per-wolf references: iteration t
    takes draws t·(8·P·D + P) … of the solve's key, r1 and r2 (2, 4, P, D) first."""
    bounds = small_box()
    params = first(chaotic_a=chaotic_a, leader_weights=weights, chaotic_search=search)
    opt = CGWO(population_size=6, iterations=4, params=params)
    state, _ = run_to_first_iteration(opt, bounds, seed=5)
    per_iteration = 8 * 6 * bounds.dim + 6
    for t in range(2):
        theta = float(CHAOTIC_MAPS["logistic"](np.array(state.theta[0])))
        a = 2.0 * theta * ((1.0 - t / 4) if chaotic_a == "decaying" else 1.0)
        r1, r2 = uniforms(state.keys, t * per_iteration, (2, 4, 6, bounds.dim))[0]
        if weights == "fitness":
            w = (1.0 / state.leader_costs[0]) / (1.0 / state.leader_costs[0]).sum()
        else:
            w = np.full(3, 1.0 / 3.0)
        moved = loop_cgwo_move(
            state.positions[0], state.leaders[0], state.personal_best[0], w, 0.2, a, r1, r2, bounds
        )
        chaos = loop_chaotic_candidates(moved, bounds, "logistic", 5, search, local_radius(t, 4))
        state, x = opt.ask(state)
        assert x.shape == (6 * 6, bounds.dim)
        np.testing.assert_allclose(x[:6], moved, atol=1e-12, rtol=0)
        np.testing.assert_allclose(x[6:], chaos.reshape(30, bounds.dim), atol=1e-12, rtol=0)
        assert state.theta[0] == theta
        state = opt.tell(state, x, rastrigin(x))


def tell_with(opt, state, x, moved_costs, chaos_costs):
    costs = np.concatenate((moved_costs, chaos_costs.ravel()))
    return opt.tell(state, x, costs)


@pytest.mark.parametrize("threshold", [0.0, 1.0])
def test_greedy_selection_follows_the_threshold(threshold):
    bounds = small_box()
    opt = CGWO(population_size=4, iterations=3, params=first(greedy_threshold=threshold))
    state, _ = run_to_first_iteration(opt, bounds)
    state, x = opt.ask(state)
    moved_f = np.array([5.0, 5.0, 5.0, 5.0])
    chaos_f = np.full((4, 5), 9.0)
    chaos_f[0, 3] = 1.0  # better than wolf 0's move
    chaos_f[1, 2] = 7.0  # worse than wolf 1's move: never taken
    after = tell_with(opt, state, x, moved_f, chaos_f)
    pack, pack_f = after.positions[0], after.costs[0]
    if threshold == 1.0:
        np.testing.assert_array_equal(pack[0], x[4 + 0 * 5 + 3])
        assert pack_f[0] == 1.0
    else:
        np.testing.assert_array_equal(pack[0], x[0])
        assert pack_f[0] == 5.0
    np.testing.assert_array_equal(pack[1:], x[1:4])
    # The best point is the best of everything evaluated, whatever the greedy draw said.
    assert opt.result(after).cost == 1.0
    np.testing.assert_array_equal(opt.result(after).x, x[4 + 3])


def test_personal_bests_only_improve():
    bounds = small_box()
    opt = CGWO(population_size=5, iterations=6, params=first())
    state, _ = run_to_first_iteration(opt, bounds)
    while not opt.done(state):
        previous = state.personal_best_costs
        state, x = opt.ask(state)
        state = opt.tell(state, x, rastrigin(x))
        assert (state.personal_best_costs <= previous).all()
        np.testing.assert_array_equal(rastrigin(state.personal_best), state.personal_best_costs)


def test_fitness_weights_are_inverse_costs_when_positive():
    costs = np.array([2.0, 4.0, 8.0])
    np.testing.assert_allclose(leader_weights(costs, "fitness"), [4 / 7, 2 / 7, 1 / 7], rtol=1e-15)
    np.testing.assert_array_equal(leader_weights(costs, "equal"), np.full(3, 1 / 3))


@pytest.mark.parametrize(
    "costs",
    [
        [0.0, 1.0, 2.0],
        [0.0, 0.0, 0.0],
        [-5.0, -1.0, 3.0],
        [-1.0, -1.0, -1.0],
        [1e-300, 1.0, 2.0],
        [1.0, np.inf, np.inf],
        [np.inf, np.inf, np.inf],
        [3.0, 3.0, 3.0],
        [1e-320, 1e-310, 1.0],
    ],
)
def test_fitness_weights_are_defined_for_any_costs(costs):
    w = leader_weights(np.array(costs), "fitness")
    assert np.isfinite(w).all() and (w >= 0).all()
    assert w.sum() == pytest.approx(1.0, abs=1e-12)
    assert w[0] == w.max()  # the costs are sorted best first


def test_fitness_weights_tend_continuously_to_alpha_only():
    near = leader_weights(np.array([1e-9, 1.0, 2.0]), "fitness")
    at = leader_weights(np.array([0.0, 1.0, 2.0]), "fitness")
    assert near[0] > 0.999999 and at[0] > 0.999999
    np.testing.assert_allclose(
        leader_weights(np.array([1.0, np.inf, np.inf]), "fitness"), [1, 0, 0]
    )


def test_local_radius_shrinks_from_0_2_to_0_01():
    r = [local_radius(t, 30) for t in range(30)]
    assert r[0] == 0.2 and r[-1] == pytest.approx(0.01, abs=1e-15)
    np.testing.assert_allclose(np.diff(r), -0.19 / 29, atol=1e-15)
    assert local_radius(0, 1) == 0.2


def test_no_chaotic_search_asks_only_the_moved_wolves():
    opt = CGWO(population_size=5, iterations=4, params=first(chaotic_search_steps=0))
    result = minimize(opt, sphere, small_box(), np.random.default_rng(0))
    assert result.evaluations == 2 * 5 + 4 * 5


@pytest.mark.parametrize(
    "change",
    [
        {"leader_weights": "equal"},
        {"chaotic_search": "local"},
        {"chaotic_a": "pure"},
        {"chaotic_map": "tent"},
        {"personal_best_weight": 0.0},
        {"greedy_threshold": 1.0},
        {"chaotic_search_steps": 2},
    ],
    ids=lambda c: "-".join(f"{k}={v}" for k, v in c.items()),
)
def test_every_option_runs_and_changes_the_search(change):
    """Each option changes the points asked for (the best alone may coincide: on this small
    problem the best is often found in the first iterations, before the options diverge)."""
    bounds = box(6)

    def search(params: CGWOParams) -> tuple[OptimizeResult, np.ndarray]:
        asked: list[np.ndarray] = []

        def f(x: np.ndarray) -> np.ndarray:
            asked.append(np.array(x))
            return rastrigin(x)

        opt = CGWO(population_size=10, iterations=8, params=params)
        return minimize(opt, f, bounds, np.random.default_rng(11)), np.concatenate(asked)

    _, base = search(first())
    other, asked = search(first(**change))
    assert np.isfinite(other.cost)
    assert np.all(np.diff(other.trace) <= 0)
    assert base.shape != asked.shape or not np.array_equal(base, asked)


@pytest.mark.parametrize("name", sorted(CHAOTIC_MAPS))
def test_every_chaotic_map_drives_a_solve(name):
    opt = CGWO(population_size=6, iterations=4, params=first(chaotic_map=name))
    result = minimize(opt, sphere, small_box(), np.random.default_rng(0), small_box().center)
    assert result.cost <= float(sphere(small_box().center[None])[0])
