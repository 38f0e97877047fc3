"""The fused CGWO solve (one compiled call for all iterations after the initial batch, with the
serial cost kernel inside) gives the same bits as the ask/tell loop it replaces.

The loop (``optimizers.base.run`` with :meth:`CGWO.finish` switched off) is the reference:
ask, the kernel objective, tell, one round at a time through Python.
"""

from __future__ import annotations

import numpy as np
import pytest

from swarmpc.control.mpc import batched_objective, control_bounds
from swarmpc.cost.kernel import KernelCost, KernelObjective, numba_available
from swarmpc.cost.serial_or_parallel import Pace
from swarmpc.optimizers import CGWO, CGWOParams, fused
from swarmpc.optimizers.base import minimize_many

from .test_terms_generic import MODEL, full_cost, random_problems

pytestmark = pytest.mark.skipif(not numba_available(), reason="numba not installed")


def solve(optimizer, problems, horizon, cost, at_once, warm=None, seed=0):
    kernel = KernelCost.from_cost(MODEL, cost)
    data = problems[0].data
    bounds = control_bounds((-5.0, 5.0), (-0.1, 0.1), horizon, data.block_steps)
    rngs = [np.random.default_rng([seed, a]) for a in range(len(problems))]
    objective = batched_objective(MODEL, cost, problems, horizon, kernel)
    assert isinstance(objective, KernelObjective)
    if not at_once:
        original = optimizer.finish
        optimizer.finish = lambda state, objective: None  # the ask/tell loop
    calls = []
    try:
        wrapped = fused.solve

        def spy(*args):
            calls.append(1)
            return wrapped(*args)

        fused.solve = spy
        results = minimize_many(optimizer, objective, bounds, rngs, warm)
    finally:
        fused.solve = wrapped
        if not at_once:
            optimizer.finish = original
    return results, len(calls)


@pytest.mark.parametrize("block_steps", [1, 4])
@pytest.mark.parametrize("params", [CGWOParams(), CGWOParams(chaotic_search="local",
                                                             leader_weights="equal")])  # fmt: skip
def test_fused_solve_equals_the_ask_tell_loop_bit_for_bit(block_steps, params):
    rng = np.random.default_rng([21, block_steps])
    cost = full_cost(rng)
    horizon = 8
    problems = random_problems(np.random.default_rng(block_steps), 4, horizon, block_steps)
    D = 2 * -(-horizon // block_steps)
    warm = [rng.uniform(-0.05, 0.05, D), None, rng.uniform(-0.05, 0.05, D), None]
    optimizer = CGWO(population_size=8, iterations=6, params=params)
    once, n_fused = solve(optimizer, problems, horizon, cost, True, warm)
    loop, n_loop = solve(optimizer, problems, horizon, cost, False, warm)
    assert (n_fused, n_loop) == (1, 0)
    for f, r in zip(once, loop, strict=True):
        np.testing.assert_array_equal(f.x, r.x)
        assert f.cost == r.cost
        np.testing.assert_array_equal(f.trace, r.trace)
        assert (f.evaluations, f.iterations, f.stop_reason) == (
            r.evaluations,
            r.iterations,
            r.stop_reason,
        )
    assert once[0].iterations == 6 and once[0].evaluations == 2 * 8 + 6 * 8 * (1 + 5)


def test_the_fused_solve_is_not_used_where_it_does_not_apply():
    rng = np.random.default_rng(4)
    cost = full_cost(rng)
    problems = random_problems(np.random.default_rng(4), 2, 6, 1)
    # No chaotic search, or another reading of the greedy selection: the ask/tell loop.
    for params in (CGWOParams(chaotic_search_steps=0), CGWOParams(greedy_rule="threshold")):
        _, calls = solve(CGWO(8, 4, params=params), problems, 6, cost, True)
        assert calls == 0
    # A plain callable objective: the loop, whatever the optimizer.
    optimizer = CGWO(8, 4)
    state = optimizer.init_many(*_start(optimizer, problems))
    assert optimizer.finish(state, lambda x: np.zeros(x.shape[:2])) is None


def _start(optimizer, problems):
    from swarmpc.optimizers.box import Boxes

    bounds = control_bounds((-5.0, 5.0), (-0.1, 0.1), 6, 1)
    return Boxes.of([bounds] * len(problems)), [np.random.default_rng(a) for a in range(2)]


@pytest.mark.parametrize("parallel", [False, True])
def test_the_parallel_fused_solve_gives_the_same_bits(monkeypatch, parallel):
    """Problems solved one after the other or shared among threads: the same results."""
    from swarmpc.cost import kernel as kernel_module

    rng = np.random.default_rng(8)
    cost = full_cost(rng)
    problems = random_problems(np.random.default_rng(8), 5, 6, 2)
    optimizer = CGWO(population_size=6, iterations=4)
    loop, _ = solve(optimizer, problems, 6, cost, False)
    monkeypatch.setattr(kernel_module, "PARALLEL_MIN_WORK", 1)
    monkeypatch.setattr(kernel_module, "kernel_threads", lambda: 2)
    monkeypatch.setattr(kernel_module, "_own_threads", lambda: True)
    pace = Pace()
    pace.ns[not parallel] = 1.0  # measured: the other form is the slow one
    pace.ns[parallel] = 0.5
    pace.next_try = 10**9
    monkeypatch.setattr(kernel_module, "_fused_pace", pace)
    once, calls = solve(optimizer, problems, 6, cost, True)
    assert calls == 1 and pace.calls == 1
    for f, r in zip(once, loop, strict=True):
        np.testing.assert_array_equal(f.x, r.x)
        np.testing.assert_array_equal(f.trace, r.trace)


def test_the_fused_solve_may_use_threads_only_for_large_solves(monkeypatch):
    from swarmpc.cost import kernel as kernel_module

    cost = full_cost(np.random.default_rng(2))
    problems = random_problems(np.random.default_rng(2), 2, 6, 1)
    objective = batched_objective(MODEL, cost, problems, 6, KernelCost.from_cost(MODEL, cost))
    monkeypatch.setattr(kernel_module, "_own_threads", lambda: True)
    objective.threads = 2
    small = objective.fused(10, 12, 1)
    assert small.data.x.shape == (2, 12, 10) and small.rows == 20 and not small.parallel
    # The work of a solve: 2 agents × candidates × 6 steps × rounds.
    large = -(-kernel_module.PARALLEL_MIN_WORK // 12)  # the fewest candidates that reach it
    assert not objective.fused(large - 1, 12, 1).parallel
    assert objective.fused(large, 12, 1).parallel
    assert not objective.fused(large // 31, 12, 1).parallel
    assert objective.fused(large // 31 + 1, 12, 31).parallel  # many rounds of one call
    objective.threads = 1
    assert not objective.fused(large, 12, 1).parallel
    monkeypatch.setattr(kernel_module, "_own_threads", lambda: False)
    objective.threads = 2
    assert not objective.fused(large, 12, 1).parallel
    monkeypatch.setattr(kernel_module, "_own_threads", lambda: True)
    one = problems[:1]
    single = batched_objective(MODEL, cost, one, 6, KernelCost.from_cost(MODEL, cost))
    single.threads = 2
    assert not single.fused(10 * large, 12, 31).parallel  # one problem: nothing to share
