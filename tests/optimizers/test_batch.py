"""Batched solves (ask_many/tell_many): each problem's result is its own, and the bookkeeping."""

from __future__ import annotations

import numpy as np
import pytest

from swarmpc.errors import StateError
from swarmpc.optimizers import (
    Bounds,
    Boxes,
    CGWOParams,
    available,
    compiled,
    make,
    minimize,
    minimize_many,
    registry,
)
from swarmpc.optimizers.cgwo_steps import leader_weights
from swarmpc.optimizers.gwo import select_leaders
from swarmpc.optimizers.population import Workspace, draw, gather
from swarmpc.optimizers.progress import Progress, WarmStarts

from .objectives import rastrigin, small_box, sphere
from .reference import leader_weights_reference

NAMES = tuple(n for n in available() if not registry._lookup(n).requires_problem)
VARIANTS = [
    ("cgwo", {}),
    ("cgwo", {"chaotic_search": "local", "chaotic_map": "tent"}),
    ("cgwo", {"chaotic_search_steps": 0}),
    ("cgwo", {"chaotic_map": "sine", "leader_weights": "equal"}),
    ("gwo", None),
    ("pso", None),
]


def build(name: str, params: dict[str, object] | None, population: int = 7, iterations: int = 5):
    values = None if params is None else CGWOParams(**params)
    return make(name, population, iterations, values)


def boxes_of(count: int) -> list[Bounds]:
    base = small_box()
    return [Bounds(base.lower - 0.5 * k, base.upper + k) for k in range(count)]


@pytest.mark.parametrize(("name", "params"), VARIANTS, ids=lambda v: str(v))
@pytest.mark.parametrize("count", [1, 4])
@pytest.mark.parametrize("kernel", ["compiled", "numpy"])
def test_minimize_many_equals_solo_solves(name, params, count, kernel):
    """Every agent draws its own numbers: agent a's result is what it gets alone (a batch of
    one), bit for bit, with its own box, with or without a warm start, whatever the others do."""
    opt = build(name, params)
    boxes = boxes_of(count)
    warm = [None if k % 2 else b.lower + 0.3 * b.width for k, b in enumerate(boxes)]
    shifts = np.array([b.center + 0.1 * b.width for b in boxes])
    with compiled.use_compiled(kernel == "compiled"):
        rngs = [np.random.default_rng([9, k]) for k in range(count)]
        many = minimize_many(opt, lambda x: rastrigin(x - shifts[:, None]), boxes, rngs, warm)
        for k, result in enumerate(many):
            alone = minimize(
                opt,
                lambda x, k=k: rastrigin(x - shifts[k]),
                boxes[k],
                np.random.default_rng([9, k]),
                warm[k],
            )
            assert result.x.tobytes() == alone.x.tobytes()
            assert result.trace.tobytes() == alone.trace.tobytes()
            assert (result.cost, result.evaluations, result.iterations, result.stop_reason) == (
                alone.cost,
                alone.evaluations,
                alone.iterations,
                alone.stop_reason,
            )
            assert not result.x.flags.writeable and not result.trace.flags.writeable


@pytest.mark.parametrize("name", NAMES)
def test_ask_many_tell_many_protocol(name):
    opt = make(name, 6, 3)
    boxes = Boxes.of(boxes_of(3))
    state = opt.init_many(boxes, [np.random.default_rng(k) for k in range(3)])
    with pytest.raises(RuntimeError):
        opt.tell_many(state, np.zeros((3, 6, 5)), np.zeros((3, 6)))
    rounds = 0
    while not opt.done(state):
        state, x = opt.ask_many(state)
        assert x.ndim == 3 and x.shape[0] == 3 and x.shape[2] == 5
        assert not x.flags.writeable
        assert all(b.contains(row).all() for b, row in zip(boxes.bounds, x, strict=True))
        with pytest.raises(RuntimeError):
            opt.ask_many(state)
        with pytest.raises(StateError):
            opt.tell_many(state, x, np.zeros((3, x.shape[1] + 1)))
        with pytest.raises(StateError):
            opt.tell_many(state, x[:, :-1], np.zeros((3, x.shape[1] - 1)))
        state = opt.tell_many(state, x, sphere(x))
        rounds += 1
    assert rounds == opt.iterations + 1
    with pytest.raises(RuntimeError):
        opt.ask_many(state)
    results = opt.results(state)
    assert [r.trace.shape for r in results] == [(rounds,)] * 3


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("kernel", ["compiled", "numpy"])
def test_telling_other_candidates_clips_them_and_keeps_the_callers_arrays(name, kernel):
    opt = make(name, 5, 3)
    boxes = Boxes.of(boxes_of(2))
    with compiled.use_compiled(kernel == "compiled"):
        state = opt.init_many(boxes, [np.random.default_rng(k) for k in range(2)])
        state = opt.tell_many(*opt.ask_many(state), np.zeros((2, opt.ask_many(state)[1].shape[1])))
        state, x = opt.ask_many(state)
        outside = np.array(x) + 100.0
        costs = sphere(boxes.clip(outside))
        kept = costs.copy()
        state = opt.tell_many(state, outside, costs)
    np.testing.assert_array_equal(costs, kept)
    assert all(b.contains(row).all() for b, row in zip(boxes.bounds, state.positions, strict=True))


@pytest.mark.parametrize(("name", "params"), VARIANTS, ids=lambda v: str(v))
def test_earlier_states_never_change(name, params):
    """States share a scratch workspace; nothing a state holds lives in it."""
    opt = build(name, params)
    state = opt.init_many(Boxes.of(boxes_of(3)), [np.random.default_rng(k) for k in range(3)])
    snapshots = []
    while not opt.done(state):
        state, x = opt.ask_many(state)
        state = opt.tell_many(state, x, rastrigin(x))
        arrays = {k: v for k, v in vars(state).items() if isinstance(v, np.ndarray)}
        snapshots.append((arrays, {k: v.copy() for k, v in arrays.items()}))
    for arrays, copies in snapshots:
        for key, value in arrays.items():
            np.testing.assert_array_equal(value, copies[key], err_msg=key)
            assert not value.flags.writeable, key


def test_minimize_many_gives_the_objective_read_only_new_arrays():
    seen = []

    def objective(x: np.ndarray) -> np.ndarray:
        assert not x.flags.writeable
        seen.append(x)
        return sphere(x)

    minimize_many(make("cgwo", 5, 3), objective, small_box(), [np.random.default_rng(0)] * 2)
    assert len({id(x) for x in seen}) == len(seen)


def test_boxes_stack_and_repeat():
    boxes = Boxes.of(boxes_of(3))
    assert (boxes.count, boxes.dim) == (3, 5)
    assert boxes.lower.shape == (3, 1, 5)
    rows = boxes.rows(4)
    assert rows.lower.shape == (3, 4, 5) and rows.lower.flags.c_contiguous
    assert boxes.rows(4) is rows
    np.testing.assert_array_equal(rows.width[:, 2], boxes.width[:, 0])
    u = np.random.default_rng(0).random((3, 4, 5))
    np.testing.assert_array_equal(rows.from_unit(u), boxes.from_unit(u))
    np.testing.assert_array_equal(
        rows.to_unit(rows.from_unit(u)), boxes.to_unit(boxes.from_unit(u))
    )
    with pytest.raises(StateError):
        Boxes.of([])
    with pytest.raises(StateError):
        Boxes.of([small_box(), Bounds(np.zeros(2), np.ones(2))])


def test_draws_are_each_generators_own():
    rngs = [np.random.default_rng(k) for k in range(3)]
    got = draw(rngs, (2, 4))
    for k in range(3):
        np.testing.assert_array_equal(got[k], np.random.default_rng(k).random((2, 4)))
    out = np.empty((3, 5))
    assert draw([np.random.default_rng(k) for k in range(3)], (5,), out=out) is out


def test_workspace_reuses_arrays_of_the_same_shape():
    work = Workspace()
    a = work.array("x", (2, 3))
    assert work.array("x", (2, 3)) is a
    assert work.array("x", (3, 3)).shape == (3, 3)
    assert work.array("x", (3, 3), np.intp).dtype == np.intp


def test_warm_starts_are_validated_and_clipped_per_problem():
    boxes = Boxes.of(boxes_of(3))
    warm = WarmStarts.of([None, boxes.bounds[1].upper + 5.0, boxes.bounds[2].center], boxes)
    np.testing.assert_array_equal(warm.given, [False, True, True])
    np.testing.assert_array_equal(warm.points[1], boxes.bounds[1].upper)
    np.testing.assert_array_equal(warm.points[0], boxes.bounds[0].center)
    with pytest.raises(StateError):
        WarmStarts.of([None, None], boxes)
    with pytest.raises(StateError):
        WarmStarts.of([None, np.zeros(4), None], boxes)
    with pytest.raises(StateError):
        WarmStarts.of([None, np.full(5, np.nan), None], boxes)


def test_progress_keeps_the_best_of_each_problem():
    boxes = Boxes.of(boxes_of(2))
    warm = WarmStarts.of([boxes.bounds[0].center, None], boxes)
    progress = Progress.start(warm)
    rng = np.random.default_rng(0)
    seen_x, seen_f = [], []
    for _ in range(3):
        x = rng.random((2, 4, 5))
        f = rng.random((2, 4))
        f[1, :2] = np.inf
        progress = progress.record(x, f)
        seen_x.append(x)
        seen_f.append(f)
    assert progress.iteration == 2 and progress.evaluations == 12
    all_x, all_f = np.concatenate(seen_x, axis=1), np.concatenate(seen_f, axis=1)
    best = all_f.argmin(axis=1)
    np.testing.assert_array_equal(progress.best_cost, all_f[[0, 1], best])
    np.testing.assert_array_equal(progress.best_x, all_x[[0, 1], best])
    results = progress.results(boxes)
    for a, result in enumerate(results):
        assert result.cost == progress.best_cost[a] and result.evaluations == 12
        assert result.trace.shape == (3,) and np.all(np.diff(result.trace) <= 0)
    # Nothing told and no warm start: the centre of the box, at cost inf.
    empty = Progress.start(WarmStarts.of(None, boxes)).results(boxes)
    np.testing.assert_array_equal(empty[1].x, boxes.bounds[1].center)
    assert empty[1].cost == np.inf and empty[1].trace.shape == (0,)


def test_batched_leader_weights_equal_the_scalar_reference():
    from .test_compiled import leader_cost_rows

    costs = leader_cost_rows()
    for mode in ("fitness", "equal"):
        batched = leader_weights(costs, mode)
        for row, got in zip(costs, batched, strict=True):
            np.testing.assert_allclose(got, leader_weights_reference(row, mode), rtol=1e-15)
            assert leader_weights(row, mode).tobytes() == got.tobytes()


def test_batched_leader_selection_equals_per_problem_selection():
    rng = np.random.default_rng(8)
    leaders, positions = rng.normal(size=(4, 3, 5)), rng.normal(size=(4, 6, 5))
    leader_costs = np.sort(rng.integers(0, 3, (4, 3)).astype(float), axis=1)
    costs = rng.integers(0, 3, (4, 6)).astype(float)  # ties with the leaders
    got_x, got_f = select_leaders(leaders, leader_costs, positions, costs)
    for k in range(4):
        want_x, want_f = select_leaders(leaders[k], leader_costs[k], positions[k], costs[k])
        np.testing.assert_array_equal(got_x[k], want_x)
        np.testing.assert_array_equal(got_f[k], want_f)
    index = rng.integers(0, 6, (2, 3, 4))
    values = rng.normal(size=(2, 3, 6, 5))
    np.testing.assert_array_equal(
        gather(values, index), np.take_along_axis(values, index[..., None], axis=-2)
    )
    np.testing.assert_array_equal(
        gather(values[..., 0], index), np.take_along_axis(values[..., 0], index, axis=-1)
    )
