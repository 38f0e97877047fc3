"""PSO: the update against a per-particle loop, velocity clamp, personal bests."""

from __future__ import annotations

import copy

import numpy as np

from swarmpc.optimizers import PSO, PSOParams
from swarmpc.optimizers.pso import pso_move

from .objectives import rastrigin, small_box


def loop_pso_move(x, v, pbest, gbest, r1, r2, params, bounds):
    P, D = x.shape
    new_x, new_v = np.empty((P, D)), np.empty((P, D))
    for i in range(P):
        for d in range(D):
            vel = (
                params.inertia * v[i, d]
                + params.cognitive * r1[i, d] * (pbest[i, d] - x[i, d])
                + params.social * r2[i, d] * (gbest[d] - x[i, d])
            )
            v_max = params.velocity_clamp * (bounds.upper[d] - bounds.lower[d])
            vel = min(max(vel, -v_max), v_max)
            new_v[i, d] = vel
            new_x[i, d] = min(max(x[i, d] + vel, bounds.lower[d]), bounds.upper[d])
    return new_x, new_v


def test_defaults_are_the_constriction_values():
    assert PSOParams() == PSOParams(
        inertia=0.729, cognitive=1.494, social=1.494, velocity_clamp=0.2
    )


def test_vectorised_move_equals_the_loop_reference():
    bounds = small_box()
    rng = np.random.default_rng(0)
    x, pbest = bounds.from_unit(rng.random((2, 7, bounds.dim)))
    v = rng.normal(size=(7, bounds.dim)) * bounds.width
    gbest = bounds.center
    r1, r2 = rng.random((2, 7, bounds.dim))
    params = PSOParams()
    got = pso_move(x, v, pbest, gbest, r1, r2, params, bounds)
    want = loop_pso_move(x, v, pbest, gbest, r1, r2, params, bounds)
    np.testing.assert_allclose(got[0], want[0], atol=1e-12)
    np.testing.assert_allclose(got[1], want[1], atol=1e-12)


def test_solve_follows_the_reference_and_clamps_velocity():
    bounds = small_box()
    opt = PSO(population_size=6, iterations=5, params=PSOParams(velocity_clamp=0.1))
    state = opt.init(bounds, np.random.default_rng(1))
    state, x = opt.ask(state)
    state = opt.tell(state, x, rastrigin(x))
    np.testing.assert_array_equal(state.velocities, 0.0)
    while not opt.done(state):
        clone = copy.deepcopy(state.rngs[0])
        r1, r2 = clone.random((2, 6, bounds.dim))
        want_x, want_v = loop_pso_move(
            state.positions[0],
            state.velocities[0],
            state.personal_best[0],
            state.progress.best_x[0],
            r1,
            r2,
            opt.params,
            bounds,
        )
        previous_best = state.personal_best_costs
        state, x = opt.ask(state)
        np.testing.assert_allclose(x, want_x, atol=1e-12)
        state = opt.tell(state, x, rastrigin(x))
        np.testing.assert_allclose(state.velocities[0], want_v, atol=1e-12)
        assert (np.abs(state.velocities) <= 0.1 * bounds.width + 1e-15).all()
        assert (state.personal_best_costs <= previous_best).all()
