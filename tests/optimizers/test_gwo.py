"""GWO: the a schedule, the move against a per-wolf loop, and leader bookkeeping."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from swarmpc.optimizers import GWO, minimize
from swarmpc.optimizers.gwo import gwo_move, linear_a, select_leaders

from .objectives import rastrigin, small_box, sphere


def test_a_schedule_is_linear_from_2_to_0():
    t_max = 30
    a = linear_a(np.arange(t_max + 1), t_max)
    assert a[0] == 2.0
    assert a[-1] == 0.0
    np.testing.assert_allclose(np.diff(a), -2.0 / t_max, rtol=0, atol=1e-14)
    assert linear_a(0, 7) == 2.0 and linear_a(7, 7) == 0.0
    assert isinstance(linear_a(3, 7), float)


def loop_gwo_move(positions, leaders, a, r1, r2, bounds):
    """Per-wolf, per-dimension reference of Mirjalili et al. (2014), Eqs. 3.1-3.7."""
    P, D = positions.shape
    out = np.empty((P, D))
    for i in range(P):
        for d in range(D):
            total = 0.0
            for k in range(3):
                A = 2.0 * a * r1[k, i, d] - a
                C = 2.0 * r2[k, i, d]
                dist = abs(C * leaders[k, d] - positions[i, d])
                total += leaders[k, d] - A * dist
            out[i, d] = min(max(total / 3.0, bounds.lower[d]), bounds.upper[d])
    return out


def test_vectorised_move_equals_the_loop_reference():
    bounds = small_box()
    rng = np.random.default_rng(0)
    positions = bounds.from_unit(rng.random((9, bounds.dim)))
    leaders = bounds.from_unit(rng.random((3, bounds.dim)))
    r1, r2 = rng.random((2, 3, 9, bounds.dim))
    got = gwo_move(positions, leaders, 1.3, r1, r2, bounds)
    np.testing.assert_allclose(
        got, loop_gwo_move(positions, leaders, 1.3, r1, r2, bounds), atol=1e-12
    )


def test_each_iteration_moves_with_the_scheduled_a():
    bounds = small_box()
    opt = GWO(population_size=6, iterations=5)
    state = opt.init(bounds, np.random.default_rng(1))
    state, x = opt.ask(state)
    state = opt.tell(state, x, sphere(x))
    for t in range(opt.iterations):
        clone = copy.deepcopy(state.rngs[0])
        r1, r2 = clone.random((2, 3, 6, bounds.dim))
        a = linear_a(t, 5)
        expected = loop_gwo_move(state.positions[0], state.leaders[0], a, r1, r2, bounds)
        state, x = opt.ask(state)
        np.testing.assert_allclose(x, expected, atol=1e-12)
        state = opt.tell(state, x, sphere(x))


def test_leaders_are_the_three_best_so_far():
    bounds = small_box()
    opt = GWO(population_size=5, iterations=8)
    state = opt.init(bounds, np.random.default_rng(2))
    seen_x, seen_f = [], []
    while not opt.done(state):
        state, x = opt.ask(state)
        f = rastrigin(x)
        seen_x.append(x)
        seen_f.append(f)
        state = opt.tell(state, x, f)
        all_f = np.concatenate(seen_f)
        np.testing.assert_array_equal(state.leader_costs[0], np.sort(all_f)[:3])
        assert state.leader_costs[0, 0] == opt.result(state).cost


def test_select_leaders_prefers_older_points_on_ties():
    old = np.array([[0.0], [1.0], [2.0]])
    new = np.array([[5.0], [6.0]])
    leaders, costs = select_leaders(old, np.array([1.0, 2.0, 3.0]), new, np.array([1.0, 1.5]))
    np.testing.assert_array_equal(leaders[:, 0], [0.0, 5.0, 6.0])
    np.testing.assert_array_equal(costs, [1.0, 1.0, 1.5])


def test_params_has_no_fields_and_type_is_checked():
    from swarmpc.optimizers import GWOParams, PSOParams

    assert GWO().params == GWOParams()
    with pytest.raises(TypeError):
        GWO(params=PSOParams())


def test_gwo_finds_the_constrained_minimum_of_a_sphere():
    bounds = small_box()
    optimum = float(sphere(bounds.clip(np.zeros(bounds.dim))))
    result = minimize(GWO(), sphere, bounds, np.random.default_rng(0))
    assert result.cost == pytest.approx(optimum, abs=1e-3)
