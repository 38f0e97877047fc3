"""Properties every reading of CGWO keeps (issue 17), and the two CGWO paths agree over seeds.

These replace the golden hashes of the first implementation: instead of pinning bits, they
state what any correct CGWO under any ``[solver.cgwo]`` reading must do.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy import stats

from swarmpc.errors import ScenarioError
from swarmpc.optimizers import CGWO, CGWOParams, compiled, minimize, minimize_many

from .objectives import box, rastrigin, small_box

AROUND = ("wolves", "leaders", "best")
SELECTION = ("chaotic", "every_move")
RULE = ("if_better", "threshold")
READINGS = [
    {"chaotic_search_around": a, "greedy_selection": s, "greedy_rule": r, "chaotic_search": m}
    for a, s, r, m in itertools.product(AROUND, SELECTION, RULE, ("carrier", "local"))
]


def _id(reading: dict[str, str]) -> str:
    return "-".join(reading.values())


def bumpy(x: np.ndarray) -> np.ndarray:
    """Shifted rippled bowl, NaN where x0 > 0.8 and -inf where x1 > 0.45 (both broken)."""
    z = x - np.linspace(-0.3, 0.3, x.shape[-1])
    f = (z * z - np.cos(3.0 * z)).sum(-1) + x.shape[-1]
    f = np.where(x[..., 0] > 0.8, np.nan, f)
    return np.where(x[..., 1] > 0.45, -np.inf, f)


def _solve(reading, seed, warm=None, population=8, iterations=6):
    opt = CGWO(population, iterations, params=CGWOParams(**reading))
    seen: list[np.ndarray] = []

    def f(x: np.ndarray) -> np.ndarray:
        seen.append(np.array(x))
        return bumpy(x)

    result = minimize(opt, f, small_box(), np.random.default_rng(seed), warm)
    return opt, result, np.concatenate(seen)


@pytest.mark.parametrize("reading", READINGS, ids=_id)
def test_every_reading_keeps_the_invariants(reading):
    bounds = small_box()
    warm = bounds.lower + 0.3 * bounds.width
    opt, result, seen = _solve(reading, 3, warm)
    assert bounds.contains(seen).all()
    assert bounds.contains(result.x[None]).all()
    # Best never worse, and never worse than the warm start (which is evaluated).
    assert np.all(np.diff(result.trace) <= 0)
    assert result.cost <= float(bumpy(warm[None])[0])
    # NaN and -inf are broken costs: they never become the best.
    assert np.isfinite(result.cost)
    assert result.cost == pytest.approx(float(bumpy(result.x[None])[0]))
    # 2P + t_max·(P + K·C_max) rows, K = P, 3 or 1 centres.
    P, steps = 8, opt.params.chaotic_search_steps
    K = {"wolves": P, "leaders": 3, "best": 1}[reading["chaotic_search_around"]]
    assert result.evaluations == seen.shape[0] == 2 * P + 6 * (P + K * steps)
    assert result.trace.shape == (7,)


@pytest.mark.parametrize("reading", READINGS, ids=_id)
def test_same_seed_same_result_different_seed_different(reading):
    _, a, seen_a = _solve(reading, 5)
    _, b, seen_b = _solve(reading, 5)
    _, _, seen_c = _solve(reading, 6)
    assert a.cost == b.cost and np.array_equal(seen_a, seen_b)
    assert not np.array_equal(seen_a, seen_c)


@pytest.mark.parametrize("reading", READINGS, ids=_id)
def test_solving_together_equals_solving_alone(reading):
    opt = CGWO(6, 4, params=CGWOParams(**reading))
    bounds = box(5)
    alone = [minimize(opt, rastrigin, bounds, np.random.default_rng(s)) for s in range(3)]
    together = minimize_many(opt, rastrigin, bounds, [np.random.default_rng(s) for s in range(3)])
    for x, y in zip(alone, together, strict=True):
        assert x.cost == y.cost and np.array_equal(x.x, y.x)


def test_every_move_never_lets_a_wolf_get_worse():
    """DE's greedy selection on every move: each wolf's cost only falls from round to round."""
    opt = CGWO(8, 6, params=CGWOParams(greedy_selection="every_move"))
    bounds = box(4)
    state = opt.init(bounds, np.random.default_rng(0))
    previous = None
    while not opt.done(state):
        state, x = opt.ask(state)
        state = opt.tell(state, x, rastrigin(x))
        if previous is not None:
            assert np.all(state.costs[0] <= previous)
        previous = state.costs[0]


def test_threshold_rule_takes_the_chaotic_best_whatever_its_cost():
    """ξ_G = 1 with the threshold rule: every wolf is its best chaotic candidate."""
    params = CGWOParams(
        chaotic_search_around="wolves",
        greedy_selection="chaotic",
        greedy_rule="threshold",
        greedy_threshold=1.0,
        chaotic_search_steps=2,
    )
    opt = CGWO(4, 2, params=params)
    bounds = box(3)
    state = opt.init(bounds, np.random.default_rng(1))
    state, x = opt.ask(state)
    state = opt.tell(state, x, rastrigin(x))
    state, x = opt.ask(state)
    f = rastrigin(x)
    state = opt.tell(state, x, f)
    chaos_f = f[4:].reshape(4, 2)
    assert np.array_equal(state.costs[0], chaos_f.min(axis=1))


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("chaotic_search_around", "alpha"),
        ("greedy_selection", "always"),
        ("greedy_rule", 1),
    ],
)
def test_bad_reading_names_the_field(field, value):
    with pytest.raises(ScenarioError) as info:
        CGWOParams(**{field: value})
    assert info.value.field == f"solver.cgwo.{field}"


@pytest.mark.skipif(not compiled.available(), reason="numba is not installed")
@pytest.mark.parametrize("reading", [{}, READINGS[0], READINGS[-1]], ids=["default", "R0", "last"])
def test_compiled_and_numpy_paths_agree_in_distribution(reading):
    """Over 20 seeds the final costs of the two paths are one distribution (no bit promise).

    Each path is deterministic for a seed (tests above); here a two-sided Mann–Whitney test
    at 1 % must not tell the paths apart, and their medians agree within 25 %.
    """
    opt = CGWO(10, 8, params=CGWOParams(**reading))
    bounds = box(6)
    costs = {}
    for on in (True, False):
        with compiled.use_compiled(on):
            costs[on] = [
                minimize(opt, rastrigin, bounds, np.random.default_rng([s, 9])).cost
                for s in range(20)
            ]
    assert stats.mannwhitneyu(costs[True], costs[False]).pvalue > 0.01
    assert np.median(costs[True]) == pytest.approx(np.median(costs[False]), rel=0.25)
