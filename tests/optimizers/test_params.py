"""Parameter records and budgets: bad values raise ScenarioError naming the field."""

from __future__ import annotations

import numpy as np
import pytest

from swarmpc.errors import ScenarioError
from swarmpc.optimizers import CGWO, GWO, PSO, CGWOParams, GWOParams, PSOParams

CGWO_BAD = [
    ("chaotic_map", "lorenz"),
    ("chaotic_map", 3),
    ("chaotic_a", "linear"),
    ("leader_weights", "rank"),
    ("personal_best_weight", -0.1),
    ("personal_best_weight", 1.5),
    ("personal_best_weight", float("nan")),
    ("personal_best_weight", "0.2"),
    ("chaotic_search", "global"),
    ("chaotic_search_steps", -1),
    ("chaotic_search_steps", 2.5),
    ("chaotic_search_steps", True),
    ("greedy_threshold", 1.01),
    ("greedy_threshold", -0.5),
    ("greedy_threshold", None),
]
PSO_BAD = [
    ("inertia", -0.1),
    ("inertia", float("inf")),
    ("cognitive", -1.0),
    ("social", "a lot"),
    ("velocity_clamp", 0.0),
    ("velocity_clamp", -0.2),
    ("velocity_clamp", True),
]


@pytest.mark.parametrize(("field", "value"), CGWO_BAD)
def test_bad_cgwo_params(field, value):
    with pytest.raises(ScenarioError) as info:
        CGWOParams(**{field: value})
    assert info.value.field == f"solver.cgwo.{field}"
    assert f"solver.cgwo.{field}" in str(info.value)


@pytest.mark.parametrize(("field", "value"), PSO_BAD)
def test_bad_pso_params(field, value):
    with pytest.raises(ScenarioError) as info:
        PSOParams(**{field: value})
    assert info.value.field == f"solver.pso.{field}"


def test_defaults_are_the_spec_values():
    """SPEC section 5, its chaotic search read as R0 of docs/method.md (issue 17)."""
    assert CGWOParams() == CGWOParams(
        chaotic_map="logistic",
        chaotic_a="decaying",
        leader_weights="fitness",
        personal_best_weight=0.2,
        chaotic_search="carrier",
        chaotic_search_steps=5,
        greedy_threshold=0.5,
        chaotic_search_around="wolves",
        greedy_selection="chaotic",
        greedy_rule="if_better",
    )
    assert GWOParams() == GWOParams()


def test_numbers_are_normalised():
    p = CGWOParams(personal_best_weight=0, greedy_threshold=1, chaotic_search_steps=np.int64(3))
    assert isinstance(p.personal_best_weight, float) and isinstance(p.greedy_threshold, float)
    assert type(p.chaotic_search_steps) is int
    assert CGWOParams(chaotic_map="mouse").chaotic_map == "mouse"


def test_params_are_frozen():
    with pytest.raises(AttributeError):
        CGWOParams().greedy_threshold = 0.1  # type: ignore[misc]


@pytest.mark.parametrize("cls", [CGWO, GWO, PSO])
@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"population_size": 3}, "solver.population"),
        ({"population_size": 10.0}, "solver.population"),
        ({"population_size": True}, "solver.population"),
        ({"iterations": 0}, "solver.iterations"),
        ({"iterations": -2}, "solver.iterations"),
    ],
)
def test_bad_budgets(cls, kwargs, field):
    with pytest.raises(ScenarioError) as info:
        cls(**kwargs)
    assert info.value.field == field


def test_smallest_budget_runs():
    from swarmpc.optimizers import minimize

    from .objectives import small_box, sphere

    for cls in (CGWO, GWO, PSO):
        result = minimize(
            cls(population_size=4, iterations=1), sphere, small_box(), np.random.default_rng(0)
        )
        assert result.trace.shape == (2,)


def test_cgwo_options_are_named_members_and_choose_the_compiled_reading():
    from swarmpc.optimizers.cgwo_params import (
        COMPILED_READING,
        GreedyRule,
        GreedySelection,
        SearchCentres,
    )

    given = CGWOParams(greedy_rule="threshold", chaotic_search_around="leaders")
    assert given.greedy_rule is GreedyRule.THRESHOLD and given.greedy_rule == "threshold"
    assert given.chaotic_search_around is SearchCentres.LEADERS
    assert given.centres(30) == 3 and CGWOParams().centres(30) == 30
    assert CGWOParams(chaotic_search_around="best").centres(30) == 1
    assert CGWOParams().reading == COMPILED_READING and given.reading != COMPILED_READING
    assert CGWOParams(greedy_selection=GreedySelection.EVERY_MOVE).reading != COMPILED_READING
    with pytest.raises(ScenarioError, match=r"solver\.cgwo\.greedy_rule"):
        CGWOParams(greedy_rule="sometimes")
