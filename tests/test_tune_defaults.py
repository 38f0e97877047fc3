"""``benchmarks/tune_defaults.py`` builds its swarms with the package's generators (``shape``,
``topology``, ``[swarm]``) and measures them from the run summary."""

from __future__ import annotations

import math

import pytest

from benchmark_modules import benchmark_module
from swarmpc.config import generators
from swarmpc.config.load import parse_scenario

CHEAP = ["solver.population=6", "solver.iterations=2", "mpc.horizon=3", "mpc.kernel=numpy"]


@pytest.fixture(scope="module")
def tune():
    with benchmark_module("tune_defaults") as module:
        yield module


@pytest.mark.parametrize("shape", generators.SHAPES)
def test_every_shape_and_topology_is_the_packages(tune, shape):
    for topology in generators.TOPOLOGIES:
        case = tune.Case(5, shape, topology, "circle" if shape == "box" else "line", True, 1)
        data = tune.scenario_data(case, 20, 300.0)
        assert "cost" not in data and "solver" not in data  # the defaults under test
        scenario = parse_scenario(data)
        names = scenario.uav_names
        offsets = [dict(scenario.formation.offsets_m)[name] for name in names]
        expected = generators.shape_offsets(shape, 5, 300.0)
        assert [tuple(o) for o in offsets] == [tuple(o) for o in expected]
        assert len(names) == 5
        slots = dict(zip(names, offsets, strict=True))
        for uav in scenario.uavs:  # on its slot, scattered by at most 100 m
            gap = math.dist(uav.position_m, slots[uav.name])
            assert gap <= 100.0 + 1e-6, (shape, topology, uav.name, gap)


def test_a_short_run_is_measured_from_its_summary(tune):
    case = tune.Case(3, "vee", "chain", "line", False, 0)
    row = tune.measure(case, 4, 300.0, CHEAP)
    assert set(row) == {"t_c", "slot", "link", "min_d", "zone", "chat_a", "chat_w", "s_step"}
    assert row["zone"] == math.inf and row["min_d"] > 0 and row["s_step"] > 0
    assert row["slot"] >= 0 and row["link"] >= 0 and 0 <= row["chat_a"] <= 1
