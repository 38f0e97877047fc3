"""Conformance suite: every registered optimizer must pass all of these."""

from __future__ import annotations

import numpy as np
import pytest

from swarmpc.errors import ScenarioError, StateError
from swarmpc.optimizers import (
    Bounds,
    Optimizer,
    available,
    make,
    minimize,
    minimize_many,
    registry,
)

from .objectives import box, rastrigin, small_box, sphere

SMALL = {"population_size": 8, "iterations": 6}


def _runs_on_values(name: str) -> bool:
    """Optimizers that need the problem in symbolic form (``requires_problem``, e.g. ipopt)
    cannot be driven by a plain numpy objective; their own tests cover them."""
    return not getattr(registry._REGISTRY[name], "requires_problem", False)


NAMES = tuple(name for name in available() if _runs_on_values(name))


def expected_evaluations(name: str, population: int, iterations: int) -> int | None:
    """The documented budget of the built-in optimizers at default parameters."""
    if name == "cgwo":
        return 2 * population + iterations * population * (1 + 5)
    if name in ("gwo", "pso"):
        return population + iterations * population
    return None


class Recorder:
    """Objective wrapper that keeps every batch it was asked to evaluate."""

    def __init__(self, objective, bounds: Bounds | None = None) -> None:
        self.objective = objective
        self.bounds = bounds
        self.batches: list[np.ndarray] = []

    def __call__(self, x: np.ndarray) -> np.ndarray:
        if self.bounds is not None:
            assert self.bounds.contains(x).all(), "candidate outside the box"
        self.batches.append(np.array(x))
        return self.objective(x)

    @property
    def rows(self) -> int:
        return sum(b.shape[-2] for b in self.batches)


def test_registry_has_the_paper_optimizers():
    assert {"cgwo", "gwo", "pso"} <= set(NAMES)


@pytest.mark.parametrize("name", available())
def test_every_registered_optimizer_follows_the_protocol(name):
    try:
        opt = make(name, population_size=8, iterations=6)
    except ScenarioError as error:  # an optional dependency is missing
        pytest.skip(str(error))
    assert isinstance(opt, Optimizer)
    assert opt.name == name
    assert opt.population_size == 8


@pytest.mark.parametrize("name", NAMES)
def test_follows_protocol(name):
    opt = make(name, **SMALL)
    assert isinstance(opt, Optimizer)
    assert opt.name == name
    assert (opt.population_size, opt.iterations) == (8, 6)


@pytest.mark.parametrize("name", NAMES)
def test_ask_tell_shapes_and_bookkeeping(name):
    opt = make(name, **SMALL)
    bounds = small_box()
    state = opt.init(bounds, np.random.default_rng(0))
    told = 0
    rounds = 0
    while not opt.done(state):
        state, x = opt.ask(state)
        assert x.ndim == 2 and x.shape[1] == bounds.dim and x.shape[0] >= 1
        assert x.dtype == np.float64
        assert not x.flags.writeable
        state = opt.tell(state, x, sphere(x))
        told += x.shape[0]
        rounds += 1
        assert opt.evaluations(state) == told
        assert opt.trace(state).shape == (rounds,)
    assert rounds == opt.iterations + 1
    best_x, best_cost = opt.best(state)
    assert best_x.shape == (bounds.dim,)
    assert isinstance(best_cost, float)


@pytest.mark.parametrize("name", NAMES)
def test_protocol_misuse_is_refused(name):
    opt = make(name, **SMALL)
    state = opt.init(small_box(), np.random.default_rng(0))
    with pytest.raises(RuntimeError):
        opt.tell(state, np.zeros((3, 5)), np.zeros(3))
    asked, x = opt.ask(state)
    with pytest.raises(RuntimeError):
        opt.ask(asked)
    with pytest.raises(StateError):
        opt.tell(asked, x, np.zeros(x.shape[0] + 1))
    result_state = asked
    while True:
        result_state = opt.tell(result_state, x, sphere(x))
        if opt.done(result_state):
            break
        result_state, x = opt.ask(result_state)
    with pytest.raises(RuntimeError):
        opt.ask(result_state)


@pytest.mark.parametrize("name", NAMES)
def test_bad_warm_start_is_refused(name):
    opt = make(name, **SMALL)
    with pytest.raises(StateError):
        opt.init(small_box(), np.random.default_rng(0), np.zeros(4))
    with pytest.raises(StateError):
        opt.init(small_box(), np.random.default_rng(0), np.full(5, np.nan))


@pytest.mark.parametrize("name", NAMES)
def test_candidates_always_inside_the_box(name):
    bounds = small_box()
    # The minimum lies far outside the box and so does the warm start (it is clipped).
    target = bounds.upper + 5.0 * bounds.width
    recorder = Recorder(lambda x: sphere(x - target), bounds)
    warm = bounds.lower - 3.0
    result = minimize(make(name, **SMALL), recorder, bounds, np.random.default_rng(1), warm)
    assert recorder.rows == result.evaluations
    assert bounds.contains(result.x)
    np.testing.assert_array_equal(recorder.batches[0][-1], bounds.clip(warm))


@pytest.mark.parametrize("name", NAMES)
def test_same_seed_same_result_and_different_seed_different(name):
    opt = make(name, **SMALL)
    bounds = small_box()
    a = minimize(opt, rastrigin, bounds, np.random.default_rng(7))
    b = minimize(opt, rastrigin, bounds, np.random.default_rng(7))
    c = minimize(opt, rastrigin, bounds, np.random.default_rng(8))
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.trace, b.trace)
    assert (a.cost, a.evaluations) == (b.cost, b.evaluations)
    assert not np.array_equal(a.x, c.x)


@pytest.mark.parametrize("name", NAMES)
def test_trace_is_non_increasing_and_ends_at_the_result(name):
    opt = make(name, **SMALL)
    result = minimize(opt, rastrigin, box(6), np.random.default_rng(3))
    assert result.trace.shape == (opt.iterations + 1,)
    assert result.iterations == opt.iterations
    assert result.stop_reason == "iterations"
    assert np.all(np.diff(result.trace) <= 0.0)
    assert result.trace[-1] == result.cost
    assert result.cost == pytest.approx(float(rastrigin(result.x)), abs=0.0)


@pytest.mark.parametrize("name", NAMES)
def test_nan_and_inf_costs_never_win(name):
    bounds = small_box()
    centre = bounds.center

    def broken(x: np.ndarray) -> np.ndarray:
        # The better half of the box (x0 below the centre) returns NaN, -inf or +inf.
        f = sphere(x - centre)
        bad = x[:, 0] < centre[0]
        f = np.where(bad, np.nan, f)
        f[bad & (x[:, 1] < centre[1])] = -np.inf
        f[bad & (x[:, 2] < centre[2])] = np.inf
        return f

    result = minimize(make(name, **SMALL), broken, bounds, np.random.default_rng(2))
    assert np.isfinite(result.cost)
    assert result.x[0] >= centre[0]
    assert np.isfinite(result.trace).all()


@pytest.mark.parametrize("name", NAMES)
def test_all_non_finite_still_returns_a_point_in_the_box(name):
    bounds = small_box()
    warm = bounds.center + 0.1 * bounds.width

    def nan(x: np.ndarray) -> np.ndarray:
        return np.full(x.shape[0], np.nan)

    opt = make(name, **SMALL)
    result = minimize(opt, nan, bounds, np.random.default_rng(0), warm)
    assert result.cost == np.inf
    np.testing.assert_array_equal(result.x, warm)
    cold = minimize(opt, nan, bounds, np.random.default_rng(0))
    assert cold.cost == np.inf
    assert bounds.contains(cold.x)


@pytest.mark.parametrize("name", NAMES)
def test_warm_start_is_never_lost(name):
    bounds = small_box()
    warm = bounds.lower + np.array([0.3, 0.9, 0.1, 0.5, 0.7]) * bounds.width

    def needle(x: np.ndarray) -> np.ndarray:
        # Exactly 0 at the warm start only; a smooth bowl elsewhere that points away from it.
        f = 1.0 + sphere(x - bounds.lower)
        return np.where((x == warm).all(axis=1), 0.0, f)

    result = minimize(make(name, **SMALL), needle, bounds, np.random.default_rng(4), warm)
    assert result.cost == 0.0
    np.testing.assert_array_equal(result.x, warm)


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize(
    ("objective", "dim", "ratio"),
    [(sphere, 20, 0.2), (rastrigin, 10, 0.75)],
    ids=["sphere20", "rastrigin10"],
)
def test_clearly_better_than_random_sampling(name, objective, dim, ratio):
    """Default budget, 7 seeds; ``ratio`` bounds the median best cost relative to the median of
    random search with the same number of evaluations (observed: at most 0.06 on the sphere and
    0.53 on Rastrigin)."""
    opt = make(name)
    bounds = box(dim)
    ours, random = [], []
    for seed in range(7):
        result = minimize(opt, objective, bounds, np.random.default_rng(seed))
        samples = bounds.from_unit(
            np.random.default_rng(100 + seed).random((result.evaluations, dim))
        )
        ours.append(result.cost)
        random.append(float(objective(samples).min()))
    assert np.median(ours) < ratio * np.median(random)


@pytest.mark.parametrize("name", NAMES)
def test_evaluations_match_the_budget_formula(name):
    opt = make(name, population_size=6, iterations=4)
    recorder = Recorder(sphere)
    result = minimize(opt, recorder, small_box(), np.random.default_rng(0))
    assert result.evaluations == recorder.rows
    assert len(recorder.batches) == opt.iterations + 1
    expected = expected_evaluations(name, 6, 4)
    if expected is not None:
        assert result.evaluations == expected


def test_default_cgwo_budget_is_5460():
    assert minimize(make("cgwo"), sphere, box(3), np.random.default_rng(0)).evaluations == 5460


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("shared_bounds", [True, False], ids=["shared-box", "own-boxes"])
def test_minimize_many_equals_separate_minimize(name, shared_bounds):
    opt = make(name, **SMALL)
    count, dim = 3, 5
    base = small_box()
    boxes = [Bounds(base.lower + k, base.upper + 2 * k) for k in range(count)]
    shifts = np.array([b.center + 0.2 * b.width for b in boxes])
    warm = np.array([b.lower + 0.25 * b.width for b in boxes])

    def one(k: int):
        return lambda x: rastrigin(x - shifts[k])

    calls = []

    def many(x: np.ndarray) -> np.ndarray:
        assert x.shape[0] == count and x.shape[2] == dim
        calls.append(x.shape)
        return rastrigin(x - shifts[:, None, :])

    bounds = base if shared_bounds else boxes
    together = minimize_many(
        opt, many, bounds, [np.random.default_rng([5, k]) for k in range(count)], warm
    )
    assert len(calls) == opt.iterations + 1
    for k, result in enumerate(together):
        alone = minimize(
            opt, one(k), base if shared_bounds else boxes[k], np.random.default_rng([5, k]), warm[k]
        )
        np.testing.assert_array_equal(result.x, alone.x)
        np.testing.assert_array_equal(result.trace, alone.trace)
        assert (result.cost, result.evaluations) == (alone.cost, alone.evaluations)


@pytest.mark.parametrize("name", NAMES)
def test_minimize_many_accepts_missing_warm_starts(name):
    opt = make(name, **SMALL)
    bounds = small_box()
    warm = bounds.center
    rngs = [np.random.default_rng(k) for k in range(2)]
    results = minimize_many(opt, sphere, bounds, rngs, [None, warm])
    alone = minimize(opt, sphere, bounds, np.random.default_rng(0))
    np.testing.assert_array_equal(results[0].x, alone.x)
    assert results[1].cost <= float(sphere(warm[None])[0])
