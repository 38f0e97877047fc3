"""Bounds, results and driver edge cases."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from swarmpc.errors import StateError
from swarmpc.optimizers import Bounds, make, minimize, minimize_many
from swarmpc.optimizers.base import sanitize_costs

from .objectives import small_box, sphere


def test_bounds_properties():
    b = Bounds([0.0, -1.0], [2.0, 1.0])
    assert b.dim == 2
    np.testing.assert_array_equal(b.width, [2.0, 2.0])
    np.testing.assert_array_equal(b.center, [1.0, 0.0])
    np.testing.assert_array_equal(
        b.clip(np.array([[3.0, -5.0], [1.0, 0.5]])), [[2.0, -1.0], [1.0, 0.5]]
    )
    np.testing.assert_array_equal(b.contains(np.array([[3.0, 0.0], [1.0, 0.5]])), [False, True])
    u = np.random.default_rng(0).random((4, 2))
    np.testing.assert_allclose(b.to_unit(b.from_unit(u)), u, atol=1e-15)


def test_bounds_are_immutable_copies():
    lower = np.zeros(3)
    b = Bounds(lower, np.ones(3))
    lower[0] = 5.0
    assert b.lower[0] == 0.0
    with pytest.raises(ValueError):
        b.lower[0] = 1.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        b.lower = np.ones(3)  # type: ignore[misc]


@pytest.mark.parametrize(
    ("lower", "upper"),
    [
        ([0.0, 0.0], [1.0]),
        ([[0.0]], [[1.0]]),
        ([], []),
        ([0.0, np.nan], [1.0, 1.0]),
        ([0.0, 0.0], [1.0, np.inf]),
        ([0.0, 1.0], [1.0, 1.0]),
        ([0.0, 2.0], [1.0, 1.0]),
    ],
)
def test_bad_bounds(lower, upper):
    with pytest.raises(StateError):
        Bounds(np.array(lower, dtype=float), np.array(upper, dtype=float))


def test_sanitize_costs():
    f = sanitize_costs([1.0, np.nan, -np.inf, np.inf, -2.0], 5)
    np.testing.assert_array_equal(f, [1.0, np.inf, np.inf, np.inf, -2.0])
    with pytest.raises(StateError):
        sanitize_costs(np.zeros((5, 1)), 5)


def test_result_is_frozen_and_consistent():
    result = minimize(
        make("gwo", population_size=5, iterations=3), sphere, small_box(), np.random.default_rng(0)
    )
    with pytest.raises(dataclasses.FrozenInstanceError):
        result.cost = 0.0  # type: ignore[misc]
    assert result.x.shape == (5,)
    assert not result.x.flags.writeable and not result.trace.flags.writeable


def test_objective_returning_the_wrong_shape():
    opt = make("pso", population_size=5, iterations=2)
    with pytest.raises(StateError):
        minimize(opt, lambda x: sphere(x)[:-1], small_box(), np.random.default_rng(0))
    with pytest.raises(StateError):
        minimize_many(opt, lambda x: sphere(x)[:, :-1], small_box(), [np.random.default_rng(0)])


def test_minimize_many_argument_checks():
    opt = make("gwo", population_size=5, iterations=2)
    rngs = [np.random.default_rng(k) for k in range(2)]
    assert minimize_many(opt, sphere, small_box(), []) == []
    with pytest.raises(StateError):
        minimize_many(opt, sphere, [small_box()] * 3, rngs)
    with pytest.raises(StateError):
        minimize_many(opt, sphere, [small_box(), Bounds(np.zeros(2), np.ones(2))], rngs)
    with pytest.raises(StateError):
        minimize_many(opt, sphere, small_box(), rngs, np.zeros((3, 5)))
    with pytest.raises(StateError):
        minimize_many(opt, sphere, small_box(), rngs, np.zeros(5))


def test_tell_with_a_modified_batch_clips_it():
    bounds = small_box()
    opt = make("gwo", population_size=5, iterations=2)
    state = opt.init(bounds, np.random.default_rng(0))
    state, x = opt.ask(state)
    outside = np.array(x) + 100.0
    state = opt.tell(state, outside, sphere(bounds.clip(outside)))
    assert bounds.contains(state.positions).all()


def test_the_callers_cost_array_is_neither_kept_nor_changed():
    bounds = small_box()
    for name in ("cgwo", "gwo", "pso"):
        opt = make(name, population_size=5, iterations=2)
        state = opt.init(bounds, np.random.default_rng(0))
        state, x = opt.ask(state)
        costs = sphere(x)
        state = opt.tell(state, x, costs)
        assert costs.flags.writeable
        best = opt.best(state)[1]
        costs[:] = -1.0
        assert opt.best(state)[1] == best
        stored = getattr(state, "costs", None)
        if stored is not None:
            assert (stored >= 0).all()


class RaggedSearch:
    """Random search whose batch size and number of rounds depend on its rng: exercises the
    padding path of minimize_many (problems of different batch sizes that finish at different
    rounds)."""

    name = "ragged"
    population_size = 4
    iterations = 3

    def init(self, bounds, rng, warm_start=None):
        rounds = int(rng.integers(1, 4))
        sizes = tuple(int(n) for n in rng.integers(1, 6, size=rounds))
        return {
            "bounds": bounds,
            "rng": rng,
            "sizes": sizes,
            "round": 0,
            "best": (None, np.inf),
            "evaluations": 0,
            "trace": (),
        }

    def ask(self, state):
        size = state["sizes"][state["round"]]
        return state, state["bounds"].from_unit(state["rng"].random((size, state["bounds"].dim)))

    def tell(self, state, candidates, costs):
        costs = sanitize_costs(costs, candidates.shape[0])
        best_x, best_f = state["best"]
        i = int(np.argmin(costs))
        if best_x is None or costs[i] < best_f:
            best_x, best_f = candidates[i], float(costs[i])
        return {
            **state,
            "round": state["round"] + 1,
            "best": (best_x, best_f),
            "evaluations": state["evaluations"] + candidates.shape[0],
            "trace": (*state["trace"], best_f),
        }

    def done(self, state):
        return state["round"] == len(state["sizes"])

    def best(self, state):
        return state["best"]

    def evaluations(self, state):
        return state["evaluations"]

    def trace(self, state):
        return np.array(state["trace"])


def test_minimize_many_pads_ragged_batches_and_early_finishers():
    opt = RaggedSearch()
    bounds = small_box()
    seeds = range(6)
    rounds = []

    def many(x):
        rounds.append(x.shape)
        return sphere(x)

    together = minimize_many(opt, many, bounds, [np.random.default_rng(s) for s in seeds])
    for s, result in zip(seeds, together, strict=True):
        alone = minimize(opt, sphere, bounds, np.random.default_rng(s))
        np.testing.assert_array_equal(result.x, alone.x)
        np.testing.assert_array_equal(result.trace, alone.trace)
        assert result.evaluations == alone.evaluations
    assert len(rounds) == max(r.trace.shape[0] for r in together)
    assert all(shape[0] == 6 for shape in rounds)
