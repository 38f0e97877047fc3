"""Bounds, results and driver edge cases."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from swarmpc.errors import StateError
from swarmpc.optimizers import Bounds, make, minimize, minimize_many
from swarmpc.optimizers.population import sanitize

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


def test_sanitize():
    raw = np.array([[1.0, np.nan, -np.inf, np.inf, -2.0]])
    f = sanitize(raw, (1, 5))
    np.testing.assert_array_equal(f, [[1.0, np.inf, np.inf, np.inf, -2.0]])
    assert np.isnan(raw[0, 1])  # a new array: the caller's is left alone
    with pytest.raises(StateError):
        sanitize(np.zeros((5, 1)), (1, 5))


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
    assert bounds.contains(state.positions[0]).all()


def test_the_callers_cost_array_is_neither_kept_nor_changed():
    bounds = small_box()
    for name in ("cgwo", "gwo", "pso"):
        opt = make(name, population_size=5, iterations=2)
        state = opt.init(bounds, np.random.default_rng(0))
        state, x = opt.ask(state)
        costs = sphere(x)
        state = opt.tell(state, x, costs)
        assert costs.flags.writeable
        best = opt.result(state).cost
        costs[:] = -1.0
        assert opt.result(state).cost == best
        stored = getattr(state, "costs", None)
        if stored is not None:
            assert (stored >= 0).all()


def test_minimize_is_minimize_many_of_one():
    """A single problem is a batch of one over the same code: the same draws, the same result."""
    for name in ("cgwo", "gwo", "pso"):
        opt = make(name, population_size=5, iterations=3)
        alone = minimize(opt, sphere, small_box(), np.random.default_rng(4), small_box().center)
        (many,) = minimize_many(
            opt, sphere, small_box(), [np.random.default_rng(4)], [small_box().center]
        )
        assert alone.x.tobytes() == many.x.tobytes()
        assert alone.trace.tobytes() == many.trace.tobytes()
        assert alone.evaluations == many.evaluations


def test_optimizers_are_batched():
    """Every registered class is an Optimizer: ask_many/tell_many over (A, B, D)."""
    from swarmpc.optimizers import Optimizer, registry

    assert all(issubclass(registry._lookup(n), Optimizer) for n in registry.available())
    with pytest.raises(TypeError):
        Optimizer()  # type: ignore[abstract]


class _Compiled:
    """A plain objective that also says it offers a compiled kernel (``fused``)."""

    def __call__(self, x):
        return sphere(x.reshape(-1, x.shape[-1])).reshape(x.shape[:2])

    def fused(self, candidates, dim, rounds):
        raise AssertionError("not called here")


def test_the_driver_offers_the_compiled_solve_only_to_an_optimizer_that_fuses():
    from swarmpc.optimizers import GWO, run
    from swarmpc.optimizers.base import CompiledObjective

    calls = []

    class Fusing(GWO):
        fuses = True

        def finish(self, state, objective):
            calls.append(type(objective))
            return None

    class NotFusing(Fusing):
        fuses = False

    assert isinstance(_Compiled(), CompiledObjective) and not isinstance(sphere, CompiledObjective)
    box, rng = small_box(), np.random.default_rng(0)
    for cls, objective in ((NotFusing, _Compiled()), (Fusing, lambda x: _Compiled()(x))):
        opt = cls(6, 3)
        run(opt, opt.init_many(box.stacked, [rng]), objective)
    assert calls == []
    opt = Fusing(6, 3)
    run(opt, opt.init_many(box.stacked, [rng]), _Compiled())
    assert calls == [_Compiled] * 4  # after each ask: it declined, the loop went on


def test_the_problem_solver_follows_the_declared_capability_not_the_type():
    from swarmpc.control.solver import IpoptSolver, PopulationSolver, problem_solver
    from swarmpc.optimizers import GWO

    class NeedsProblems(GWO):
        requires_problem = True

    args = (None, None, small_box(), lambda problems: sphere)
    assert isinstance(problem_solver(GWO(6, 2), *args), PopulationSolver)
    assert isinstance(problem_solver(NeedsProblems(6, 2), *args), IpoptSolver)
