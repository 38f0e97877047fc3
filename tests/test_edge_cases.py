"""Numerical edge cases of the local cost and the optimizers (issue 6, SPEC sections 4-5).

The cost under test is the real one: scenarios go through the loader, ``build_setup`` and the
agents' first message exchange exactly as in ``sim.simulate``, and the batched objective is
``Setup.objective(problems)``. Property: every decision vector inside the box gives a finite,
non-negative cost (``CostFunction.total`` maps NaN to +inf, so *finite* also rules out a NaN
that was hidden), for random states, coincident UAVs, a UAV whose next position lies exactly
on a zone's boundary, its safe ring or its centre, minimum (and zero) speed, and a zone on the
reference path. Every registered optimizer keeps every candidate and its result inside the box,
even when the objective returns NaN, ±inf or huge values.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import tomllib
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from swarmpc.config.catalog import shipped_scenarios
from swarmpc.config.load import Scenario, parse_scenario
from swarmpc.control.agent import Agent
from swarmpc.control.mpc import LocalProblem
from swarmpc.control.solver import problem_solver
from swarmpc.cost.terms import (
    NO_FLY_INSIDE_PENALTY,
    Candidates,
    LocalData,
    NoFlyZones,
    no_fly_penalty,
)
from swarmpc.optimizers import registry
from swarmpc.optimizers.base import Bounds, minimize, minimize_many
from swarmpc.sim.build import Setup, build_setup
from swarmpc.sim.loop import exchange, simulate

SEED = tomllib.loads(shipped_scenarios()["example1-circle-cgwo-v1"].read_text(encoding="utf-8"))
FAST = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def seed_data(**tables: Any) -> dict[str, Any]:
    data = copy.deepcopy(SEED)
    data.update(tables)
    return data


def first_problems(scenario: Scenario) -> tuple[Setup, list[LocalProblem]]:
    """The step-0 problems of every UAV, built as ``sim.simulate`` builds them."""
    setup = build_setup(scenario)
    names = setup.names
    agents = [Agent(setup.specs[n], setup.initial_states[k]) for k, n in enumerate(names)]
    for agent, state in zip(agents, setup.initial_states, strict=True):
        agent.measure(state)
    exchange(agents, {n: setup.specs[n].neighbours for n in names}, 0)
    return setup, [agent.problem(0) for agent in agents]


def in_box(setup: Setup, unit: np.ndarray) -> np.ndarray:
    """Unit-cube points ``(..., D)`` mapped into the decision box (corners included exactly)."""
    b = setup.bounds
    return np.where(unit >= 1.0, b.upper, np.where(unit <= 0.0, b.lower, b.from_unit(unit)))


def assert_finite_costs(setup: Setup, problems: list[LocalProblem], x: np.ndarray) -> np.ndarray:
    costs = np.asarray(setup.objective(problems)(x))
    assert costs.shape == x.shape[:2]
    assert np.isfinite(costs).all(), costs
    assert (costs >= 0.0).all(), costs
    return costs


def unit_batches(a: int, d: int) -> st.SearchStrategy[np.ndarray]:
    """(A, B, D) points of the unit cube, mixing corners, faces and the interior."""
    element = st.one_of(st.sampled_from([0.0, 1.0, 0.5]), st.floats(0.0, 1.0))
    return st.integers(1, 6).flatmap(lambda b: hnp.arrays(np.float64, (a, b, d), elements=element))


# --- scenarios ------------------------------------------------------------------------------

ZONE_NEAR = {"center_m": [1500.0, 7000.0], "radius_m": 600.0}
EXAMPLE1 = parse_scenario(seed_data(no_fly_zone=[ZONE_NEAR]))
EXAMPLE3 = parse_scenario(
    tomllib.loads(shipped_scenarios()["example3-line-nofly-v1"].read_text(encoding="utf-8"))
) if "example3-line-nofly-v1" in shipped_scenarios() else EXAMPLE1  # fmt: skip


def line_scenario(zones: list[dict[str, Any]], integrator: str = "euler",
                  speed_limits: tuple[float, float] = (80.0, 200.0),
                  uav1_speed: float = 100.0) -> Scenario:  # fmt: skip
    """UAV 1 at the origin heading +x at ``uav1_speed``: with T = 0.5 s its first predicted
    position is exactly (0.5·v, 0) whatever the controls (Euler moves with the current v, θ)."""
    return parse_scenario(
        {
            "name": "edge-line-v1",
            "simulation": {"dt_s": 0.5, "steps": 10},
            "limits": {"speed_mps": list(speed_limits)},
            "uav": [
                {"name": "uav1", "position_m": [0.0, 0.0], "heading_deg": 0.0,
                 "speed_mps": uav1_speed},
                {"name": "uav2", "position_m": [0.0, -1000.0], "heading_deg": 0.0,
                 "speed_mps": 100.0},
                {"name": "uav3", "position_m": [0.0, -2000.0], "heading_deg": 0.0,
                 "speed_mps": 100.0},
            ],
            "communication": {"links": [["uav1", "uav2"], ["uav2", "uav3"]]},
            "reference": {"kind": "line", "start_m": [0.0, -1000.0], "heading_deg": 0.0,
                          "speed_mps": 100.0},
            "formation": {"offsets_m": {"uav1": [0, 1000], "uav2": [0, 0], "uav3": [0, -1000]}},
            "no_fly_zone": zones,
            "mpc": {"horizon": 6, "integrator": integrator},
        }
    )  # fmt: skip


# --- the real objective is finite everywhere in the box -------------------------------------


@pytest.mark.parametrize("scenario", [EXAMPLE1, EXAMPLE3], ids=["example1+zone", "example3"])
@FAST
@given(data=st.data())
def test_cost_is_finite_everywhere_in_the_box(scenario: Scenario, data: st.DataObject) -> None:
    setup, problems = first_problems(scenario)
    unit = data.draw(unit_batches(len(problems), setup.bounds.dim))
    assert_finite_costs(setup, problems, in_box(setup, unit))


@FAST
@given(
    data=st.data(),
    xy=st.tuples(st.floats(-1e5, 1e5), st.floats(-1e5, 1e5)),
    heading=st.floats(-1e3, 1e3),
    speed=st.floats(80.0, 200.0),
)
def test_cost_is_finite_from_any_state(
    data: st.DataObject, xy: tuple[float, float], heading: float, speed: float
) -> None:
    setup, problems = first_problems(EXAMPLE1)
    problems[0] = dataclasses.replace(problems[0], state=np.array([*xy, heading, speed]))
    unit = data.draw(unit_batches(len(problems), setup.bounds.dim))
    assert_finite_costs(setup, problems, in_box(setup, unit))


def test_cost_is_finite_for_coincident_uavs() -> None:
    same = {"position_m": [0.0, 6000.0], "heading_deg": 0.0, "speed_mps": 135.0}
    uavs = [{"name": u["name"], **same} for u in SEED["uav"]]
    setup, problems = first_problems(parse_scenario(seed_data(uav=uavs)))
    rng = np.random.default_rng(0)
    unit = rng.random((len(problems), 16, setup.bounds.dim))
    unit[:, 0] = 0.5  # zero input: the own rollout coincides with the neighbours' estimates
    costs = assert_finite_costs(setup, problems, in_box(setup, unit))
    assert costs.shape == (3, 16)


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
@pytest.mark.parametrize(
    "zone",
    [
        {"center_m": [1050.0, 0.0], "radius_m": 1000.0},  # next position exactly on d = R
        {"center_m": [1550.0, 0.0], "radius_m": 1000.0},  # exactly on d = d_safe = 1.5 R
        {"center_m": [50.0, 0.0], "radius_m": 10.0},  # exactly at the centre
        {"center_m": [50.0, 1000.0], "radius_m": 1000.0},  # on the boundary, heading tangential
    ],
    ids=["boundary", "safe-ring edge", "centre", "tangent"],
)
def test_cost_is_finite_on_zone_boundaries_and_centres(
    zone: dict[str, Any], integrator: str
) -> None:
    setup, problems = first_problems(line_scenario([zone], integrator))
    rng = np.random.default_rng(1)
    unit = np.concatenate([np.full((3, 1, setup.bounds.dim), 0.5),
                           rng.random((3, 12, setup.bounds.dim))], axis=1)  # fmt: skip
    assert_finite_costs(setup, problems, in_box(setup, unit))
    if integrator == "euler":  # the exact geometry holds for Euler only
        p1 = np.array([50.0, 0.0])
        d = math.dist(p1, zone["center_m"])
        assert d in (zone["radius_m"], 1.5 * zone["radius_m"], 0.0)
        zones = setup.specs["uav1"].zones
        penalty = no_fly_penalty(p1, np.array(0.0), zones)[0]
        # d <= R costs M (1 + g (1 + (R − d)/R)): M (1 + g) on the boundary (and tangent),
        # M (1 + 2 g) at the centre; d = d_safe is outside the ring: 0.
        inside = NO_FLY_INSIDE_PENALTY * (1.0 + zones.depth_gain * (2.0 - d / zone["radius_m"]))
        assert penalty == pytest.approx(0.0 if d == 1.5 * zone["radius_m"] else inside)
        assert zones.depth_gain > 0.0  # the default: a UAV inside is pushed out


@FAST
@given(
    angle=st.floats(-math.pi, math.pi),
    relative=st.sampled_from([0.0, 1.0, 1.5]) | st.floats(0.0, 2.0),
    nudge=st.sampled_from([-1, 0, 1]),
    heading=st.floats(-10.0, 10.0),
    radius=st.sampled_from([1e-6, 1.0, 1500.0, 1e7]),
)
def test_no_fly_penalty_is_finite_and_bounded_near_any_zone(
    angle: float, relative: float, nudge: int, heading: float, radius: float
) -> None:
    zones = NoFlyZones(np.array([[3.0, -7.0]]), np.array([radius]), np.array([1.5 * radius]))
    d = np.nextafter(relative * radius, math.inf * nudge) if nudge else relative * radius
    position = np.array([3.0 + d * math.cos(angle), -7.0 + d * math.sin(angle)])
    penalty = no_fly_penalty(position, np.array(heading), zones)
    assert penalty.shape == (1,)
    assert np.isfinite(penalty).all()
    assert 0.0 <= penalty[0] <= NO_FLY_INSIDE_PENALTY


@FAST
@given(
    inside=st.floats(0.0, 0.999),
    # Strictly outside after rounding: at 1 + 2e-16 radii the point's distance rounds to R.
    outside=st.floats(1.0 + 1e-9, 3.0),
    angle=st.floats(-math.pi, math.pi),
    heading=st.floats(-math.pi, math.pi),
    gain=st.floats(0.01, 10.0),
)
def test_entering_a_zone_costs_more_than_any_position_outside_it(
    inside: float, outside: float, angle: float, heading: float, gain: float
) -> None:
    """With a depth gain g > 0 the penalty steps up by g M at the edge and grows inwards: a UAV
    skimming the edge heading in (the ring term's cap M) pays less than one just inside, so
    the optimiser never trades a shallow entry for a tighter turn."""
    radius = 600.0
    zones = NoFlyZones(np.array([[0.0, 0.0]]), np.array([radius]), np.array([1.5 * radius]), gain)
    unit = np.array([math.cos(angle), math.sin(angle)])
    p_in, p_out = inside * radius * unit, outside * radius * unit
    cost_in = no_fly_penalty(p_in, np.array(heading), zones)[0]
    cost_out = no_fly_penalty(p_out, np.array(heading), zones)[0]
    assert cost_in == pytest.approx(NO_FLY_INSIDE_PENALTY * (1.0 + gain * (2.0 - inside)))
    assert cost_out <= NO_FLY_INSIDE_PENALTY < (1.0 + gain) * NO_FLY_INSIDE_PENALTY <= cost_in
    deeper = no_fly_penalty(0.5 * p_in, np.array(heading), zones)[0]
    assert deeper >= cost_in  # and deeper costs more


def test_cost_is_finite_with_every_position_at_a_zone_centre() -> None:
    """LocalData built by hand: the UAV and its neighbours sit on the centre for the whole
    horizon (the loader refuses a start inside a zone, so no scenario gets here)."""
    scenario = line_scenario([{"center_m": [50.0, 0.0], "radius_m": 10.0}])
    setup, _ = first_problems(scenario)
    h, b, j = setup.horizon, 5, 2
    centre = np.array([50.0, 0.0])
    rng = np.random.default_rng(2)
    controls = np.stack([rng.uniform(-5, 5, (b, h)), rng.uniform(-0.1, 0.1, (b, h))], axis=-1)
    cand = Candidates(
        positions=np.broadcast_to(centre, (b, h, 2)).copy(),
        headings=rng.uniform(-math.pi, math.pi, (b, h)),
        controls=controls,
    )
    data = LocalData(
        neighbour_positions=np.broadcast_to(centre, (j, h, 2)).copy(),
        neighbour_mask=np.ones(j),
        desired_distance=np.array([1000.0, 0.0]),
        desired_bearing=np.array([-math.pi / 2, 0.0]),
        others_position_sum=np.broadcast_to(2 * centre, (h, 2)).copy(),
        n_uavs=3,
        reference_position=np.broadcast_to(centre, (h, 2)).copy(),
        reference_heading=np.zeros(h),
        previous_control=np.zeros(2),
    )
    total = setup.cost.total(cand, data)
    assert np.isfinite(total).all()
    parts = setup.cost.breakdown(cand, data)
    assert all(np.isfinite(v).all() and (v >= 0).all() for v in parts.values())
    gain = setup.specs["uav1"].zones.depth_gain  # at the centre: depth R, M (1 + 2 g) per step
    assert np.allclose(parts["no_fly"], h * NO_FLY_INSIDE_PENALTY * (1.0 + 2.0 * gain))


@pytest.mark.parametrize(
    ("limits", "speed"),
    [((80.0, 200.0), 80.0), ((0.0, 200.0), 0.0)],
    ids=["at v_min", "standing still"],
)
def test_cost_is_finite_at_minimum_speed(limits: tuple[float, float], speed: float) -> None:
    zone = {"center_m": [0.0, 400.0], "radius_m": 100.0}
    setup, problems = first_problems(line_scenario([zone], speed_limits=limits, uav1_speed=speed))
    unit = np.zeros((3, 3, setup.bounds.dim))  # full braking, full right turn
    unit[:, 1] = 0.5
    unit[:, 2, setup.horizon :] = 1.0  # full braking, full left turn
    assert_finite_costs(setup, problems, in_box(setup, unit))


def _zone_on_reference() -> Scenario:
    angle = math.radians(80.0)  # the clockwise reference reaches 80 deg about 12 s after the start
    centre = [6000.0 * math.cos(angle), 6000.0 * math.sin(angle)]
    return parse_scenario(
        seed_data(
            no_fly_zone=[{"center_m": centre, "radius_m": 300.0}],
            simulation={"dt_s": 0.5, "steps": 30, "seed": 0},
            solver={"algorithm": "cgwo", "population": 8, "iterations": 3},
        )
    )


def test_zone_on_the_reference_path_keeps_costs_and_states_finite() -> None:
    scenario = _zone_on_reference()
    setup, problems = first_problems(scenario)
    unit = np.random.default_rng(3).random((3, 20, setup.bounds.dim))
    assert_finite_costs(setup, problems, in_box(setup, unit))
    log = simulate(scenario)
    assert np.isfinite(log.states).all()
    assert np.isfinite(log.controls).all()
    assert np.isfinite(log.cost[log.solved]).all()


# --- optimizers keep to the box whatever the objective returns ------------------------------

Pathology = Callable[[np.ndarray, np.random.Generator], np.ndarray]
_SPECIAL = np.array([np.nan, np.inf, -np.inf, 1e308, -1e308, 0.0, 5e-324])

PATHOLOGIES: dict[str, Pathology] = {
    "nan": lambda x, rng: np.full(x.shape[:-1], np.nan),
    "inf": lambda x, rng: np.full(x.shape[:-1], np.inf),
    "-inf": lambda x, rng: np.full(x.shape[:-1], -np.inf),
    "huge": lambda x, rng: np.full(x.shape[:-1], 1e308),
    "mixed": lambda x, rng: rng.choice(_SPECIAL, size=x.shape[:-1]),
    "nan above the centre": lambda x, rng: np.where(
        x[..., 0] > 0.0, np.nan, np.abs(x).sum(axis=-1)
    ),
    "overflowing slope": lambda x, rng: 1e300 * x.sum(axis=-1) * 1e10,
    "minimum far outside": lambda x, rng: ((x - 1e9) ** 2).sum(axis=-1),
}
POPULATION_OPTIMIZERS = [
    name for name in registry.available()
    if not getattr(registry._lookup(name), "requires_problem", False)
]  # fmt: skip
PROBLEM_OPTIMIZERS = [n for n in registry.available() if n not in POPULATION_OPTIMIZERS]

_widths = st.sampled_from([1e-9, 1.0, 10.0]) | st.floats(1e-6, 1e6)
boxes = st.integers(1, 10).flatmap(
    lambda d: st.tuples(
        hnp.arrays(np.float64, d, elements=st.floats(-1e6, 1e6)),
        hnp.arrays(np.float64, d, elements=_widths),
    )
)


def _checked(bounds: Bounds, f: Pathology, rng: np.random.Generator,
             seen: list[int]) -> Callable[[np.ndarray], np.ndarray]:  # fmt: skip
    def objective(x: np.ndarray) -> np.ndarray:
        assert np.isfinite(x).all()
        assert bounds.contains(x).all(), "a candidate left the box"
        seen.append(x.shape[-2])
        with np.errstate(all="ignore"):
            return f(x, rng)

    return objective


def _assert_result_in_box(result: Any, bounds: Bounds) -> None:
    assert np.isfinite(result.x).all()
    assert bounds.contains(result.x)
    assert not math.isnan(result.cost)
    trace = np.asarray(result.trace)
    assert not np.isnan(trace).any()
    assert (trace[1:] <= trace[:-1]).all(), "the best got worse"


@pytest.mark.parametrize("name", POPULATION_OPTIMIZERS)
@pytest.mark.parametrize("pathology", list(PATHOLOGIES))
@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(box=boxes, seed=st.integers(0, 2**32 - 1), warm=st.sampled_from(["none", "in", "out"]),
       population=st.integers(4, 9), iterations=st.integers(1, 3))  # fmt: skip
def test_optimizers_stay_in_the_box_whatever_the_objective_returns(
    name: str, pathology: str, box: tuple[np.ndarray, np.ndarray], seed: int, warm: str,
    population: int, iterations: int,
) -> None:  # fmt: skip
    lower, width = box
    bounds = Bounds(lower, lower + width)
    if not (bounds.upper > bounds.lower).all():  # width below the float spacing of lower
        return
    rng = np.random.default_rng(seed)
    warm_start = {"none": None, "in": bounds.center,
                  "out": bounds.upper + 10.0 * bounds.width}[warm]  # fmt: skip
    optimizer = registry.make(name, population, iterations)
    seen: list[int] = []
    result = minimize(optimizer, _checked(bounds, PATHOLOGIES[pathology], rng, seen), bounds,
                      np.random.default_rng(seed), warm_start)  # fmt: skip
    _assert_result_in_box(result, bounds)
    assert result.evaluations == sum(seen)


@pytest.mark.parametrize("name", POPULATION_OPTIMIZERS)
def test_batched_solves_stay_in_the_box_with_a_broken_objective(name: str) -> None:
    bounds = Bounds(np.full(6, -1.0), np.full(6, 2.0))
    rng = np.random.default_rng(4)

    def objective(x: np.ndarray) -> np.ndarray:  # (A, B, D) -> (A, B)
        assert bounds.contains(x).all()
        return rng.choice(_SPECIAL, size=x.shape[:-1])

    rngs = [np.random.default_rng([4, a]) for a in range(3)]
    warm = np.stack([bounds.lower, bounds.upper, bounds.center])
    results = minimize_many(registry.make(name, 6, 3), objective, bounds, rngs, warm)
    for result in results:
        _assert_result_in_box(result, bounds)


@pytest.mark.parametrize("name", PROBLEM_OPTIMIZERS)
@pytest.mark.parametrize("pathology", ["nan", "mixed", "inf"])
def test_problem_optimizers_stay_in_the_box_with_a_broken_objective(
    name: str, pathology: str
) -> None:
    scenario = parse_scenario(seed_data(mpc={"horizon": 3}, no_fly_zone=[ZONE_NEAR]))
    try:
        optimizer = registry.make(name, 4, 1)
    except Exception as error:  # e.g. ipopt without casadi
        pytest.skip(f"{name} is not available here: {error}")
    setup, problems = first_problems(scenario)
    rng = np.random.default_rng(5)
    seen: list[int] = []
    objective = _checked(setup.bounds, PATHOLOGIES[pathology], rng, seen)
    rngs = [np.random.default_rng([5, a]) for a in range(len(problems))]
    solver = problem_solver(optimizer, setup.model, setup.cost, setup.bounds, lambda _: objective)
    results = solver.solve(problems, rngs)
    for result in results:
        assert np.isfinite(result.x).all()
        assert setup.bounds.contains(result.x)


@pytest.mark.parametrize("name", POPULATION_OPTIMIZERS)
def test_a_box_too_wide_for_floats_is_refused_or_respected(name: str) -> None:
    from swarmpc.errors import SwarmpcError

    try:
        bounds = Bounds(np.full(2, -1e308), np.full(2, 1e308))
    except SwarmpcError:
        return  # refusing such a box is the fix
    with np.errstate(all="ignore"):
        result = minimize(registry.make(name, 4, 1), lambda x: x.sum(axis=-1), bounds,
                          np.random.default_rng(0))  # fmt: skip
    assert bounds.contains(result.x)
