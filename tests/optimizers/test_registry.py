"""Registry: lookup by name, parameter types, errors, and room for more optimizers."""

from __future__ import annotations

import numpy as np
import pytest

from swarmpc.errors import ScenarioError
from swarmpc.optimizers import (
    CGWO,
    GWO,
    PSO,
    CGWOParams,
    GWOParams,
    PSOParams,
    available,
    make,
    make_params,
    params_type,
    register,
    registry,
)


def test_available_names():
    names = available()
    assert {"cgwo", "gwo", "pso"} <= set(names)
    assert list(names) == sorted(names)


@pytest.mark.parametrize(
    ("name", "cls", "params"),
    [("cgwo", CGWO, CGWOParams), ("gwo", GWO, GWOParams), ("pso", PSO, PSOParams)],
)
def test_make_and_params_type(name, cls, params):
    assert params_type(name) is params
    opt = make(name, population_size=12, iterations=7)
    assert type(opt) is cls
    assert (opt.population_size, opt.iterations) == (12, 7)
    assert opt.params == params()


def test_make_passes_params():
    opt = make("cgwo", params=CGWOParams(chaotic_map="tent"))
    assert opt.params.chaotic_map == "tent"
    with pytest.raises(TypeError):
        make("cgwo", params=PSOParams())


def test_unknown_name():
    with pytest.raises(ScenarioError) as info:
        make("nelder-mead")
    assert info.value.field == "solver.algorithm"
    assert info.value.expected == "one of " + ", ".join(available())
    assert info.value.expected.startswith("one of cgwo, de, gwo")
    with pytest.raises(ScenarioError):
        params_type("nelder-mead")


def test_make_params_from_a_scenario_table():
    assert make_params("pso", {"inertia": 0.5}) == PSOParams(inertia=0.5)
    assert make_params("gwo", {}) == GWOParams()
    assert make_params("cgwo") == CGWOParams()
    with pytest.raises(ScenarioError) as info:
        make_params("cgwo", {"chaotic_steps": 3})
    assert info.value.field == "solver.cgwo.chaotic_steps"
    with pytest.raises(ScenarioError) as info:
        make_params("gwo", {"a": 2})
    assert info.value.field == "solver.gwo.a"
    with pytest.raises(ScenarioError) as info:
        make_params("cgwo", {"greedy_threshold": 2.0})
    assert info.value.field == "solver.cgwo.greedy_threshold"


def test_register_another_optimizer():
    class Shifted(GWO):
        name = "shifted-gwo"

    try:
        register("shifted-gwo", Shifted)
        register("shifted-gwo", Shifted)  # the same class again is fine
        assert "shifted-gwo" in available()
        opt = make("shifted-gwo", population_size=5, iterations=2)
        from swarmpc.optimizers import minimize

        from .objectives import small_box, sphere

        assert minimize(opt, sphere, small_box(), np.random.default_rng(0)).evaluations == 15
        with pytest.raises(ValueError):
            register("shifted-gwo", GWO)
    finally:
        registry._REGISTRY.pop("shifted-gwo", None)
    assert "shifted-gwo" not in available()


def test_register_needs_a_params_type():
    class NoParams:
        pass

    with pytest.raises(ValueError):
        register("broken", NoParams)
    with pytest.raises(ValueError):
        register("", GWO)
