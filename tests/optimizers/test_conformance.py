"""Conformance suite: every registered optimizer must pass all of these.

An optimizer that needs each problem in symbolic form besides the objective's values
(``requires_problem``: IPOPT) is given a symbolic surrogate of the test function (a sphere or
Rastrigin function, as the MPC layer's ``ProblemSolver`` gives it the symbolic local cost); the
numpy objective of the test still scores every candidate, so every invariant below is about it.
Without casadi such an optimizer cannot be built and its cases are skipped with the reason.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from swarmpc.errors import ScenarioError, StateError
from swarmpc.optimizers import (
    Bounds,
    Boxes,
    Optimizer,
    OptimizeResult,
    available,
    make,
    minimize,
    minimize_many,
    run,
)

from .objectives import box, rastrigin, small_box, sphere, symbolic_problem

SMALL = {"population_size": 8, "iterations": 6}
NAMES = available()


def build(name: str, **kwargs) -> Optimizer:
    """``make(name, ...)``, or skip the case when an optional dependency is missing."""
    try:
        return make(name, **kwargs)
    except ScenarioError as error:
        pytest.skip(f"{name} cannot be built here: {error}")


Surrogate = tuple[str, np.ndarray]


def start_many(
    opt: Optimizer,
    boxes: Boxes,
    rngs: list[np.random.Generator],
    warm: list | None = None,
    surrogates: list[Surrogate] | None = None,
):
    """``init_many``, with the symbolic surrogates (kind, shift) if the optimizer needs them
    (default: a sphere about each box's centre)."""
    if not opt.requires_problem:
        return opt.init_many(boxes, rngs, warm)
    if surrogates is None:
        surrogates = [("sphere", b.center) for b in boxes.bounds]
    problems = [symbolic_problem(opt, kind, shift) for kind, shift in surrogates]
    return opt.init_many(boxes, rngs, warm, problems=problems)


def start(opt: Optimizer, bounds: Bounds, rng, warm=None, surrogate: Surrogate | None = None):
    """One problem's state (a batch of one), as :func:`start_many`."""
    surrogates = None if surrogate is None else [surrogate]
    return start_many(opt, bounds.stacked, [rng], [warm], surrogates)


def solve(
    opt: Optimizer,
    objective: Callable[[np.ndarray], np.ndarray],
    bounds: Bounds,
    rng,
    warm=None,
    surrogate: Surrogate | None = None,
) -> OptimizeResult:
    """``minimize(opt, objective, bounds, rng, warm)``, through :func:`start`."""
    if not opt.requires_problem:
        return minimize(opt, objective, bounds, rng, warm)
    state = start(opt, bounds, rng, warm, surrogate)
    return run(opt, state, lambda x: np.asarray(objective(x[0]))[None])[0]


def expected_evaluations(name: str, population: int, iterations: int) -> int | None:
    """The documented budget of the population optimizers at default parameters."""
    if name == "cgwo":
        return 2 * population + iterations * population * (1 + 5)
    if name in ("de", "gwo", "pso"):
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
    assert {"cgwo", "gwo", "pso", "ipopt"} <= set(NAMES)


@pytest.mark.parametrize("name", NAMES)
def test_follows_protocol(name):
    opt = build(name, **SMALL)
    assert isinstance(opt, Optimizer)
    assert opt.name == name
    assert opt.population_size == 8
    assert isinstance(opt.iterations, int) and opt.iterations >= 1


@pytest.mark.parametrize("name", NAMES)
def test_ask_tell_shapes_and_bookkeeping(name):
    opt = build(name, **SMALL)
    bounds = small_box()
    state = start(opt, bounds, np.random.default_rng(0))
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
        result = opt.result(state)
        # Rows told, plus (IPOPT) the evaluations made inside the optimizer.
        assert result.evaluations >= told
        assert result.evaluations == told or opt.requires_problem
        assert result.trace.shape == (rounds,) and result.iterations == rounds - 1
    assert rounds == opt.iterations + 1
    assert result.x.shape == (bounds.dim,)
    assert isinstance(result.cost, float)


@pytest.mark.parametrize("name", NAMES)
def test_protocol_misuse_is_refused(name):
    opt = build(name, **SMALL)
    state = start(opt, small_box(), np.random.default_rng(0))
    with pytest.raises(RuntimeError):
        opt.tell(state, np.zeros((3, 5)), np.zeros(3))
    asked, x = opt.ask(state)
    with pytest.raises(RuntimeError):
        opt.ask(asked)
    with pytest.raises(StateError):
        opt.tell(asked, x, np.zeros(x.shape[0] + 1))
    with pytest.raises(StateError):
        opt.tell(asked, x[:-1], np.zeros(x.shape[0] - 1))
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
    opt = build(name, **SMALL)
    with pytest.raises(StateError, match="warm start"):
        start(opt, small_box(), np.random.default_rng(0), np.zeros(4))
    with pytest.raises(StateError, match="warm start"):
        start(opt, small_box(), np.random.default_rng(0), np.full(5, np.nan))


@pytest.mark.parametrize("name", NAMES)
def test_candidates_always_inside_the_box(name):
    bounds = small_box()
    # The minimum lies far outside the box and so does the warm start (it is clipped).
    target = bounds.upper + 5.0 * bounds.width
    recorder = Recorder(lambda x: sphere(x - target), bounds)
    warm = bounds.lower - 3.0
    opt = build(name, **SMALL)
    result = solve(opt, recorder, bounds, np.random.default_rng(1), warm, ("sphere", target))
    assert recorder.rows == result.evaluations or opt.requires_problem
    assert bounds.contains(result.x)
    clipped = bounds.clip(warm)
    assert (recorder.batches[0] == clipped).all(axis=1).any()


@pytest.mark.parametrize("name", NAMES)
def test_same_seed_same_result_and_different_seed_different(name):
    opt = build(name, **SMALL)
    bounds = small_box()
    surrogate = ("rastrigin", np.zeros(bounds.dim))
    a = solve(opt, rastrigin, bounds, np.random.default_rng(7), surrogate=surrogate)
    b = solve(opt, rastrigin, bounds, np.random.default_rng(7), surrogate=surrogate)
    c = solve(opt, rastrigin, bounds, np.random.default_rng(8), surrogate=surrogate)
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.trace, b.trace)
    assert (a.cost, a.evaluations) == (b.cost, b.evaluations)
    assert not np.array_equal(a.x, c.x)


@pytest.mark.parametrize("name", NAMES)
def test_trace_is_non_increasing_and_ends_at_the_result(name):
    opt = build(name, **SMALL)
    surrogate = ("rastrigin", np.zeros(6))
    result = solve(opt, rastrigin, box(6), np.random.default_rng(3), surrogate=surrogate)
    assert result.trace.shape == (opt.iterations + 1,)
    assert result.iterations == opt.iterations
    assert result.stop_reason == "iterations" or opt.requires_problem
    assert result.stop_reason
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

    # The surrogate's minimum lies in the broken half: IPOPT's polish lands there.
    surrogate = ("sphere", bounds.lower + 0.25 * bounds.width)
    opt = build(name, **SMALL)
    result = solve(opt, broken, bounds, np.random.default_rng(2), surrogate=surrogate)
    assert np.isfinite(result.cost)
    assert result.x[0] >= centre[0]
    assert np.isfinite(result.trace).all()


@pytest.mark.parametrize("name", NAMES)
def test_all_non_finite_still_returns_a_point_in_the_box(name):
    bounds = small_box()
    warm = bounds.center + 0.1 * bounds.width

    def nan(x: np.ndarray) -> np.ndarray:
        return np.full(x.shape[0], np.nan)

    opt = build(name, **SMALL)
    result = solve(opt, nan, bounds, np.random.default_rng(0), warm)
    assert result.cost == np.inf
    np.testing.assert_array_equal(result.x, warm)
    cold = solve(opt, nan, bounds, np.random.default_rng(0))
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

    opt = build(name, **SMALL)
    surrogate = ("sphere", bounds.lower)
    result = solve(opt, needle, bounds, np.random.default_rng(4), warm, surrogate)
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
    0.53 on Rastrigin for the population optimizers)."""
    opt = build(name)
    bounds = box(dim)
    surrogate = (objective.__name__, np.zeros(dim))
    ours, random = [], []
    for seed in range(7):
        result = solve(opt, objective, bounds, np.random.default_rng(seed), surrogate=surrogate)
        samples = bounds.from_unit(
            np.random.default_rng(100 + seed).random((result.evaluations, dim))
        )
        ours.append(result.cost)
        random.append(float(objective(samples).min()))
    assert np.median(ours) < ratio * np.median(random)


@pytest.mark.parametrize("name", NAMES)
def test_evaluations_match_the_budget_formula(name):
    opt = build(name, population_size=6, iterations=4)
    recorder = Recorder(sphere)
    result = solve(opt, recorder, small_box(), np.random.default_rng(0))
    assert len(recorder.batches) == opt.iterations + 1
    expected = expected_evaluations(name, 6, 4)
    if opt.requires_problem:
        # P screened rows, K polished ones, and IPOPT's own cost evaluations on top.
        assert recorder.rows == 6 + opt.params.multi_starts < result.evaluations
    else:
        assert result.evaluations == recorder.rows == expected


def test_default_cgwo_budget_is_5460():
    assert minimize(make("cgwo"), sphere, box(3), np.random.default_rng(0)).evaluations == 5460


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("shared_bounds", [True, False], ids=["shared-box", "own-boxes"])
def test_minimize_many_equals_separate_minimize(name, shared_bounds):
    opt = build(name, **SMALL)
    count, dim = 3, 5
    base = small_box()
    boxes = [Bounds(base.lower + k, base.upper + 2 * k) for k in range(count)]
    shifts = np.array([b.center + 0.2 * b.width for b in boxes])
    warm = np.array([b.lower + 0.25 * b.width for b in boxes])
    surrogates = [("rastrigin", s) for s in shifts]

    def one(k: int):
        return lambda x: rastrigin(x - shifts[k])

    calls = []

    def many(x: np.ndarray) -> np.ndarray:
        assert x.shape[0] == count and x.shape[2] == dim
        calls.append(x.shape)
        return rastrigin(x - shifts[:, None, :])

    rngs = [np.random.default_rng([5, k]) for k in range(count)]
    if opt.requires_problem:
        stacked = Boxes.of([base] * count if shared_bounds else boxes)
        together = run(opt, start_many(opt, stacked, rngs, list(warm), surrogates), many)
    else:
        together = minimize_many(opt, many, base if shared_bounds else boxes, rngs, warm)
    assert len(calls) == opt.iterations + 1
    for k, result in enumerate(together):
        alone = solve(
            opt,
            one(k),
            base if shared_bounds else boxes[k],
            np.random.default_rng([5, k]),
            warm[k],
            surrogates[k],
        )
        np.testing.assert_array_equal(result.x, alone.x)
        np.testing.assert_array_equal(result.trace, alone.trace)
        assert (result.cost, result.evaluations) == (alone.cost, alone.evaluations)


@pytest.mark.parametrize("name", NAMES)
def test_minimize_many_accepts_missing_warm_starts(name):
    opt = build(name, **SMALL)
    bounds = small_box()
    warm = bounds.center
    rngs = [np.random.default_rng(k) for k in range(2)]
    boxes = Boxes.of([bounds, bounds])
    results = run(opt, start_many(opt, boxes, rngs, [None, warm]), sphere)
    alone = solve(opt, sphere, bounds, np.random.default_rng(0))
    np.testing.assert_array_equal(results[0].x, alone.x)
    assert results[1].cost <= float(sphere(warm[None])[0])


def test_ipopt_needs_its_problems_in_symbolic_form():
    opt = build("ipopt", **SMALL)
    with pytest.raises(StateError, match="symbolic form"):
        minimize(opt, sphere, small_box(), np.random.default_rng(0))


def test_ipopt_pads_ragged_batches_and_drops_the_padding():
    """A screened problem beside one that runs once from its warm start: one batch (A, P, D),
    the short one padded with its last row, whose costs are never used."""
    opt = build("ipopt", population_size=6, iterations=1)
    bounds = small_box()
    warm = [bounds.center, bounds.lower + 0.3 * bounds.width]
    surrogates = [("sphere", np.zeros(5)), ("sphere", bounds.upper)]
    problems = [symbolic_problem(opt, kind, shift) for kind, shift in surrogates]
    rngs = [np.random.default_rng(k) for k in range(2)]
    boxes = Boxes.of([bounds, bounds])
    state = opt.init_many(boxes, rngs, warm, problems=problems, screen=[True, False])
    state, x = opt.ask_many(state)
    assert x.shape == (2, 6, 5)
    np.testing.assert_array_equal(x[1], np.repeat(warm[1][None], 6, axis=0))
    costs = sphere(x)
    costs[1, 1:] = -1e9  # padding: a "better" cost that must be dropped
    state = opt.tell_many(state, x, costs)
    assert [s.shape[0] for s in state.starts] == [opt.multi_starts, 1]
    state, x = opt.ask_many(state)
    assert x.shape == (2, opt.multi_starts, 5)
    results = opt.results(opt.tell_many(state, x, sphere(x)))
    assert results[1].cost >= 0.0 and results[1].trace[0] == sphere(warm[1][None])[0]
    assert results[1].evaluations > 2 and results[0].evaluations > 6 + opt.multi_starts
    assert all(r.stop_reason.startswith("ipopt: ") for r in results)
