"""The compiled CGWO steps compute what the numpy steps compute, on random and adversarial inputs.

Values agree to rounding (the loops may sum in another order), selections exactly; whole solves
of the two paths agree in distribution (``test_readings.py``), not bit for bit.
"""

from __future__ import annotations

import numpy as np
import pytest

from swarmpc.optimizers import CGWO, Bounds, CGWOParams, compiled, minimize
from swarmpc.optimizers.box import Boxes, clip_into
from swarmpc.optimizers.cgwo_steps import (
    cgwo_move,
    chaotic_candidates,
    greedy_pick,
    leader_weights,
)
from swarmpc.optimizers.chaos import avoid_table
from swarmpc.optimizers.chaos_maps import fast_map
from swarmpc.optimizers.gwo import select_leaders
from swarmpc.optimizers.population import personal_bests, sanitize
from swarmpc.optimizers.progress import Progress, WarmStarts
from swarmpc.optimizers.splitmix64 import uniforms

from .objectives import box, rastrigin

pytestmark = pytest.mark.skipif(not compiled.available(), reason="numba not installed")

LOGISTIC = fast_map("logistic")


def leader_cost_rows() -> np.ndarray:
    """Sorted leader costs (K, 3) that exercise every branch of the weights: the paper's case,
    zeros, negatives, tiny values, infinities, and ratios whose exact sum is a rounding tie."""
    rng = np.random.default_rng(3)
    special = [
        [1.0, 2.0**53, 2.0**106],  # ratios 1, 2^-53, 2^-106: the sum's rounding matters
        [1.0, 2.0**53, np.inf],
        [0.0, 1.0, 2.0],
        [0.0, 0.0, 0.0],
        [-5.0, -1.0, 3.0],
        [-1.0, -1.0, -1.0],
        [1e-300, 1.0, 2.0],
        [1e-320, 1e-310, 1.0],
        [1.0, np.inf, np.inf],
        [np.inf, np.inf, np.inf],
        [3.0, 3.0, 3.0],
    ]
    random = np.sort(rng.lognormal(0.0, 3.0, (40, 3)), axis=1)
    return np.concatenate((np.array(special), random))


def ask_inputs(A: int, P: int, D: int, seed: int) -> dict[str, np.ndarray]:
    """Random packs, leaders and ϑ (the guard fires on the first four ϑ, A >= 4)."""
    rng = np.random.default_rng(seed)
    theta = rng.random(A)
    theta[:4] = [0.5, 0.75, 1e-9, 1.0 - 1e-9][:A]
    return {
        "keys": rng.integers(0, 2**64, A, dtype=np.uint64),
        "leaders": rng.normal(size=(A, 3, D)) * 3.0,
        "personal_best": rng.normal(size=(A, P, D)) * 3.0,
        "positions": rng.normal(size=(A, P, D)) * 3.0,
        "theta": theta,
    }


def compiled_ask(inputs, leader_costs, boxes, decay, fitness, lam, mode, steps, first=0):
    A, P, D = inputs["positions"].shape
    batch = np.full((A, P * (1 + steps), D), np.nan)
    avoid = avoid_table("logistic")
    theta = compiled.ask(
        inputs["keys"],
        first,
        inputs["leaders"],
        leader_costs,
        inputs["personal_best"],
        inputs["positions"],
        inputs["theta"],
        decay,
        fitness,
        lam,
        boxes.lower,
        boxes.upper,
        boxes.width,
        avoid.starts,
        avoid.ends,
        mode == "local",
        0.13,
        batch,
        steps,
    )
    return theta, batch


@pytest.mark.parametrize("fitness", [True, False])
@pytest.mark.parametrize("decay", [0.37, None])
def test_compiled_moves_equal_the_numpy_steps(fitness, decay):
    """ϑ, the weights, the four moves with the keyed draws, the mix and the clip."""
    costs = leader_cost_rows()
    A, P, D = costs.shape[0], 7, 5
    inputs = ask_inputs(A, P, D, seed=1)
    boxes = Boxes.of([Bounds(np.full(D, -4.0), np.full(D, 3.0 + k % 3)) for k in range(A)])
    first, lam = 12345, 0.2
    theta, batch = compiled_ask(
        inputs, costs, boxes, -1.0 if decay is None else decay, fitness, lam, "carrier", 0, first
    )
    want_theta = LOGISTIC(inputs["theta"])
    a = 2.0 * want_theta
    if decay is not None:
        a *= decay
    weights = leader_weights(costs, "fitness" if fitness else "equal")
    r = uniforms(inputs["keys"], first, (2, 4, P, D))
    want = cgwo_move(
        inputs["positions"],
        inputs["leaders"],
        inputs["personal_best"],
        weights,
        lam,
        a,
        r[:, 0],
        r[:, 1],
        boxes.rows(P),
    )
    np.testing.assert_allclose(theta, want_theta, rtol=1e-15, atol=0)
    np.testing.assert_allclose(batch, want, rtol=1e-14, atol=1e-14)


def unit_starts() -> np.ndarray:
    """Unit coordinates that probe the nudge table and make the guard fire a few steps on:
    f(c) = 1/2 then 1 (c ≈ 0.146), f(c) = 1/4 then the fixed point 3/4 (c ≈ 0.067)."""
    from .reference import adversarial_unit_values

    guard = np.array([(1.0 - np.sqrt(0.5)) / 2.0, (1.0 - np.sqrt(0.75)) / 2.0])
    guard = np.concatenate((guard, guard + 1e-12, guard - 1e-12, 1.0 - guard))
    values = np.concatenate((adversarial_unit_values("logistic"), guard))
    return values[(values >= 0.0) & (values <= 1.0)]


@pytest.mark.parametrize("mode", ["carrier", "local"])
@pytest.mark.parametrize("steps", [1, 5])
def test_clip_and_chaotic_search_equal_the_numpy_steps(mode, steps):
    """With λ_p = 1 and a = 0 every wolf moves exactly onto its personal best, so the search
    starts from chosen points: the nudge table's special values, and a third outside the box."""
    A, P, D = 3, 40, 6
    boxes = Boxes.of([Bounds(np.full(D, -5.0 + k), np.full(D, 5.0 + 2 * k)) for k in range(A)])
    rng = np.random.default_rng(2)
    unit = rng.uniform(-0.3, 1.3, (A, P, D))  # a third outside the box: clipped
    special = unit_starts()
    unit.reshape(-1)[: special.size] = special[: unit.size]
    inputs = ask_inputs(A, P, D, seed=3)
    inputs["personal_best"] = boxes.lower + unit * boxes.width
    costs = np.sort(rng.random((A, 3)), axis=1)
    _, batch = compiled_ask(inputs, costs, boxes, 0.0, True, 1.0, mode, steps)
    rows = boxes.rows(P)
    moved = clip_into(inputs["personal_best"], rows)
    want = chaotic_candidates(moved, rows, LOGISTIC, steps, mode, 0.13)
    np.testing.assert_array_equal(batch[:, :P], moved)  # a move by 0 and a clip: exact
    np.testing.assert_allclose(batch[:, P:], want.reshape(A, P * steps, D), rtol=1e-14, atol=1e-14)


def test_compiled_tell_equals_the_numpy_steps():
    A, P, steps, D = 4, 9, 3, 5
    B = P * (1 + steps)
    rng = np.random.default_rng(4)
    x = rng.normal(size=(A, B, D))
    # Few distinct costs, so ties are everywhere; some NaN and ±inf.
    costs = rng.integers(0, 6, (A, B)).astype(float)
    costs[rng.random((A, B)) < 0.1] = np.nan
    costs[rng.random((A, B)) < 0.05] = np.inf
    costs[rng.random((A, B)) < 0.05] = -np.inf
    costs[3] = np.nan  # a problem where nothing is finite this round
    keys, first = rng.integers(0, 2**64, A, dtype=np.uint64), 777
    draws = uniforms(keys, first, (P,))
    personal_best = rng.normal(size=(A, P, D))
    personal_best_costs = rng.integers(0, 6, (A, P)).astype(float)
    personal_best_costs[0, :3] = np.inf
    leaders = rng.normal(size=(A, 3, D))
    leader_costs = np.sort(rng.integers(0, 4, (A, 3)).astype(float), axis=1)
    best_x = rng.normal(size=(A, D))
    best_cost = leader_costs[:, 0].copy()
    raw = costs.copy()
    got = compiled.tell(
        x,
        costs,
        keys,
        first,
        0.5,
        steps,
        personal_best,
        personal_best_costs,
        leaders,
        leader_costs,
        best_x,
        best_cost,
    )
    assert np.array_equal(costs, raw, equal_nan=True)  # the caller's costs are left alone
    f = sanitize(costs, (A, B))
    warm = WarmStarts(best_x, np.ones(A, dtype=bool))
    progress = Progress(best_x, best_cost, warm.given).record(x, f)
    pack, pack_f = greedy_pick(x, f, steps, draws, 0.5)
    best, best_f = personal_bests(personal_best, personal_best_costs, pack, pack_f)
    new_leaders, new_costs = select_leaders(leaders, leader_costs, pack, pack_f)
    want = (pack, pack_f, best, best_f, new_leaders, new_costs, progress.best_x, progress.best_cost)
    for g, w in zip(got, want, strict=True):  # selections and copies: exactly the same
        np.testing.assert_array_equal(g, w)


CONFIGS = [
    {},
    {"chaotic_search": "local"},
    {"leader_weights": "equal", "chaotic_a": "pure"},
    {"greedy_threshold": 1.0, "personal_best_weight": 0.0},
    {"greedy_threshold": 0.0, "chaotic_search_steps": 1},
]


# The compiled steps cover the logistic map's search from the wolves: the first reading.
FIRST = {
    "chaotic_map": "logistic",
    "chaotic_search": "carrier",
    "chaotic_search_around": "wolves",
    "greedy_selection": "chaotic",
}


@pytest.mark.parametrize("params", CONFIGS, ids=lambda c: ",".join(c) or "defaults")
def test_compiled_solves_keep_the_invariants_and_their_seed(params):
    """The compiled path on its own: inside the box, best never worse, deterministic per seed."""
    opt = CGWO(population_size=9, iterations=7, params=CGWOParams(**{**FIRST, **params}))
    bounds = box(5)
    seen: list[np.ndarray] = []

    def f(x: np.ndarray) -> np.ndarray:
        seen.append(np.array(x))
        return rastrigin(x)

    with compiled.use_compiled(True):
        a = minimize(opt, f, bounds, np.random.default_rng(3))
        b = minimize(opt, rastrigin, bounds, np.random.default_rng(3))
    assert bounds.contains(np.concatenate(seen)).all()
    assert np.all(np.diff(a.trace) <= 0) and a.cost == pytest.approx(float(rastrigin(a.x)))
    assert a.x.tobytes() == b.x.tobytes() and a.trace.tobytes() == b.trace.tobytes()


def test_the_switch_restores_the_previous_setting():
    before = compiled.enabled()
    with compiled.use_compiled(False):
        assert not compiled.enabled()
        with compiled.use_compiled(True):
            assert compiled.enabled()
        assert not compiled.enabled()
    assert compiled.enabled() == before
