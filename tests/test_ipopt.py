"""The IPOPT baseline: symbolic cost equal to the numpy cost, solver behaviour, optional casadi."""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from swarmpc.config.catalog import resolve_scenario_path
from swarmpc.config.load import Scenario, load_scenario, parse_scenario
from swarmpc.control.agent import Agent
from swarmpc.control.descent import LINE_STEPS
from swarmpc.control.mpc import LocalProblem, candidates_from, decode
from swarmpc.cost.problem import decision_blocks
from swarmpc.cost.terms import LocalData
from swarmpc.errors import ScenarioError, StateError
from swarmpc.optimizers import minimize, registry
from swarmpc.sim.build import Setup, build_setup
from swarmpc.sim.loop import exchange

MISSING = "casadi installed: pip install 'swarmpc[ipopt]'"


@pytest.fixture(scope="module")
def ca():
    return pytest.importorskip("casadi")


# -- snapshots ------------------------------------------------------------------------------------
def problems_at_start(scenario: Scenario) -> tuple[Setup, list[LocalProblem]]:
    """Every UAV's problem at step 0, after measure and exchange as in the simulator."""
    setup = build_setup(scenario)
    names = setup.names
    agents = [Agent(setup.specs[n], setup.initial_states[k]) for k, n in enumerate(names)]
    for k, a in enumerate(agents):
        a.measure(setup.initial_states[k])
    exchange(agents, {n: setup.specs[n].neighbours for n in names}, 0)
    return setup, [a.problem(0) for a in agents]


def example1() -> Scenario:
    return load_scenario(resolve_scenario_path("example1-circle-cgwo-v1"))


def zone_scenario(**changes) -> Scenario:
    """Three UAVs on a line at 30° with a zone (R = 1500 m) 1900 m ahead of UAV 1: inside the
    horizon random candidates reach all three branches of the penalty (inside, ring, outside).
    Speeds near both ends of the box make the speed clipping bind."""
    heading = math.radians(30.0)
    ahead = np.array([math.cos(heading), math.sin(heading)])
    left = np.array([-math.sin(heading), math.cos(heading)])
    uavs = []
    for k, (lat, speed) in enumerate(((1000.0, 195.0), (0.0, 135.0), (-1000.0, 84.0))):
        pos = lat * left + 40.0 * k * ahead
        uavs.append(
            {
                "name": f"uav{k + 1}",
                "position_m": pos.tolist(),
                "heading_deg": 30.0 + 3.0 * k,
                "speed_mps": speed,
            }
        )
    centre = 1000.0 * left + 1900.0 * ahead
    data = {
        "name": "test-zone-v1",
        "simulation": {"dt_s": 0.5, "steps": 5, "seed": 0},
        "uav": uavs,
        "communication": {"links": [["uav1", "uav2"], ["uav2", "uav3"]]},
        "reference": {
            "kind": "line",
            "start_m": [0.0, 0.0],
            "heading_deg": 30.0,
            "speed_mps": 135.0,
        },
        "formation": {
            "offsets_m": {"uav1": [0.0, 1000.0], "uav2": [0.0, 0.0], "uav3": [0.0, -1000.0]}
        },
        "no_fly_zone": [
            {"center_m": centre.tolist(), "radius_m": 1500.0, "safe_factor": 1.5},
            {"center_m": (centre + 6000.0 * ahead).tolist(), "radius_m": 800.0},
        ],
        "mpc": {"horizon": 10},
    }
    for dotted, value in changes.items():
        table, key = dotted.split("__")
        data.setdefault(table, {})[key] = value
    return parse_scenario(data)


def random_points(setup: Setup, problem: LocalProblem, count: int, seed: int) -> np.ndarray:
    """``count`` uniform points of the box plus the warm start and two corners, (count + 3, D)."""
    rng = np.random.default_rng(seed)
    x = setup.bounds.from_unit(rng.random((count, setup.bounds.dim)))
    extra = [setup.bounds.lower, setup.bounds.upper]
    if problem.warm_start is not None:
        extra.append(problem.warm_start)
    return np.concatenate((x, np.stack(extra)))


def breakdown(setup: Setup, problem: LocalProblem, x: np.ndarray) -> dict[str, np.ndarray]:
    block = problem.data.block_steps
    cand = candidates_from(setup.model, problem.state[None], x[None], setup.horizon, block)
    return {k: v[0] for k, v in setup.cost.breakdown(cand, LocalData.stack([problem.data])).items()}


def assert_symbolic_equals_numpy(scenario: Scenario, count: int = 60, seed: int = 0) -> list:
    import casadi as ca

    from swarmpc.control.mpc import batched_objective
    from swarmpc.cost.constraints import INFEASIBLE
    from swarmpc.cost.symbolic import ParameterLayout, symbolic_cost

    setup, problems = problems_at_start(scenario)
    terms = []
    for k, p in enumerate(problems):
        x = random_points(setup, p, count, seed + k)
        # The cost J_i itself (the objective's ranks add the constraints: checked below).
        numpy_cost = batched_objective(setup.model, setup.cost, [p], setup.horizon)(x[None])[0]
        sym = symbolic_cost(setup.model, setup.cost, ParameterLayout.of(p), setup.constraints)
        symbolic = sym(x, p)
        assert np.all(np.isfinite(symbolic))
        np.testing.assert_allclose(symbolic, numpy_cost, rtol=1e-9, atol=0.0)
        if sym.constraints is not None:
            # g(x) >= 0 exactly where the numpy constraints see no violation.
            g = ca.Function("g", [sym.x, sym.p], [sym.constraints])
            rank = setup.objective([p])(x[None])[0]
            params = sym.parameters(p)
            kept = np.array([np.min(np.asarray(g(xi, params))) >= 0.0 for xi in x])
            np.testing.assert_array_equal(kept, rank <= INFEASIBLE)
        terms.append(breakdown(setup, p, x))
    return terms


# -- the symbolic cost ----------------------------------------------------------------------------
def test_symbolic_cost_equals_numpy_on_example1(ca):
    assert_symbolic_equals_numpy(example1())


def test_symbolic_cost_equals_numpy_next_to_a_zone(ca):
    terms = assert_symbolic_equals_numpy(zone_scenario(), count=80)
    no_fly = np.concatenate([t["no_fly"] for t in terms])
    inside = no_fly >= 1e4
    ring = (no_fly > 0) & ~inside
    # The points cover the three branches of the penalty: inside a zone, ring, nothing.
    assert inside.sum() >= 5 and ring.sum() >= 5 and (no_fly == 0).sum() >= 5


def test_symbolic_cost_equals_numpy_with_bands_effort_rate_and_rk4(ca):
    scenario = zone_scenario(
        cost__effort=0.3,
        cost__rate=0.7,
        cost__terminal=2.0,
        formation__distance_band_m=40.0,
        formation__angle_band_deg=2.0,
        mpc__integrator="rk4",
    )
    assert scenario.formation.distance_band_m == 40.0 and scenario.mpc.integrator == "rk4"
    terms = assert_symbolic_equals_numpy(scenario, count=60, seed=7)
    assert all(np.any(t["rate"] > 0) and np.any(t["effort"] > 0) for t in terms)


def test_speed_clipping_binds_in_the_zone_snapshot(ca):
    setup, problems = problems_at_start(zone_scenario())
    full_throttle = decode(setup.bounds.upper, setup.horizon, problems[0].data.block_steps)
    traj = setup.model.rollout(problems[0].state, full_throttle)
    assert traj[-1, 3] == setup.model.speed_max  # uav1 starts at 195 m/s


def test_unknown_cost_term_is_refused(ca):
    from swarmpc.cost.symbolic import ParameterLayout, symbolic_cost

    setup, problems = problems_at_start(example1())

    @dataclasses.dataclass(frozen=True)
    class Strange:
        name: str = "distance"

        def __call__(self, cand, data):
            return np.zeros(cand.positions.shape[:-2])

    cost = dataclasses.replace(setup.cost, terms=(Strange(),))
    with pytest.raises(TypeError, match="no symbolic form"):
        symbolic_cost(setup.model, cost, ParameterLayout.of(problems[0]))


# -- the solver -----------------------------------------------------------------------------------
def solve(setup: Setup, problems: list[LocalProblem], seed: int = 0, **params):
    from swarmpc.control.solver import IpoptSolver
    from swarmpc.optimizers.ipopt import IpoptParams

    opt = registry.make("ipopt", params=IpoptParams(**params))
    rngs = [np.random.default_rng([seed, k]) for k in range(len(problems))]
    solver = IpoptSolver(opt, setup.model, setup.cost, setup.bounds, setup.objective)
    return solver.solve(problems, rngs)


@pytest.mark.parametrize("scenario", [example1, zone_scenario])
def test_ipopt_solves_inside_the_box_and_beats_the_warm_start(ca, scenario):
    setup, problems = problems_at_start(scenario())
    results = solve(setup, problems)
    objective = setup.objective(problems)
    warm = np.stack([p.warm_start for p in problems])
    warm_cost = objective(warm[:, None, :])[:, 0]
    for k, r in enumerate(results):
        assert setup.bounds.contains(r.x)
        assert r.cost <= warm_cost[k]
        assert r.cost == pytest.approx(
            objective(np.asarray(r.x)[None, None].repeat(len(problems), axis=0))[k, 0], rel=1e-12
        )
        assert r.evaluations > 30 + 4
        assert r.stop_reason.startswith("ipopt: ")
        assert np.all(np.diff(r.trace) <= 0) and r.trace.shape == (2,)


def test_ipopt_is_deterministic_per_seed(ca):
    setup, problems = problems_at_start(example1())
    a, b = solve(setup, problems, seed=3), solve(setup, problems, seed=3)
    for ra, rb in zip(a, b, strict=True):
        np.testing.assert_array_equal(ra.x, rb.x)
        assert ra.cost == rb.cost


def test_ipopt_is_at_least_as_good_as_cgwo_on_example1(ca):
    """The gradient baseline must be a real baseline: on Example 1's first step it reaches a cost
    no worse than CGWO at its default budget."""
    from swarmpc.optimizers import minimize_many

    setup, problems = problems_at_start(example1())
    ip = solve(setup, problems)
    rngs = [np.random.default_rng([0, k]) for k in range(len(problems))]
    warm = np.stack([p.warm_start for p in problems])
    cg = minimize_many(registry.make("cgwo"), setup.objective(problems), setup.bounds, rngs, warm)
    for a, b in zip(ip, cg, strict=True):
        assert a.cost <= b.cost * (1 + 1e-9)


def test_ipopt_needs_the_symbolic_problem(ca):
    opt = registry.make("ipopt")
    assert getattr(opt, "requires_problem", False)
    bounds = build_setup(example1()).bounds
    with pytest.raises(StateError, match="symbolic"):
        minimize(opt, lambda x: (x * x).sum(axis=-1), bounds, np.random.default_rng(0))


def test_ipopt_params_are_validated(ca):
    from swarmpc.optimizers.ipopt import IpoptParams

    assert IpoptParams() == IpoptParams(multi_starts=4, max_iter=200, tol=1e-8)
    for kwargs, field in [
        ({"multi_starts": 0}, "solver.ipopt.multi_starts"),
        ({"max_iter": 2.5}, "solver.ipopt.max_iter"),
        ({"tol": 0.0}, "solver.ipopt.tol"),
        ({"tol": float("nan")}, "solver.ipopt.tol"),
    ]:
        with pytest.raises(ScenarioError) as info:
            IpoptParams(**kwargs)
        assert info.value.field == field


def test_ipopt_in_a_scenario_file(ca):
    from swarmpc.optimizers.ipopt import IPOPT, IpoptParams

    data = {"algorithm": "ipopt", "ipopt": {"multi_starts": 2, "tol": 1e-6}}
    s = parse_scenario({**_raw_zone(), "solver": data})
    assert s.solver.params == IpoptParams(multi_starts=2, tol=1e-6)
    opt = build_setup(s).optimizer
    assert isinstance(opt, IPOPT) and opt.multi_starts == 2
    with pytest.raises(ScenarioError) as info:
        parse_scenario({**_raw_zone(), "solver": {"algorithm": "ipopt", "ipopt": {"starts": 2}}})
    assert info.value.field == "solver.ipopt.starts"


def _raw_zone() -> dict:
    from swarmpc.config.load import scenario_to_dict

    data = scenario_to_dict(zone_scenario())
    data.pop("solver", None)
    return data


def test_compiled_solver_is_reused_across_steps(ca):
    setup, problems = problems_at_start(example1())
    from swarmpc.control.solver import IpoptSolver

    opt = registry.make("ipopt")
    first = [
        IpoptSolver(opt, setup.model, setup.cost, setup.bounds, setup.objective).symbolic(p)
        for p in problems
    ]
    again = [
        IpoptSolver(opt, setup.model, setup.cost, setup.bounds, setup.objective).symbolic(p)
        for p in problems
    ]
    assert all(a.nlp is b.nlp for a, b in zip(first, again, strict=True))
    assert len({id(s.nlp) for s in first}) == 2  # uav2 has two neighbours, the others one
    for s, p in zip(first, problems, strict=True):
        x = random_points(setup, p, 5, 1)
        np.testing.assert_allclose(s.cost(x), setup.objective([p])(x[None])[0], rtol=1e-9)


def test_closed_loop_with_the_solver_seam(ca):
    """The simulator solves through ``Setup.solver`` (control/solver.py): IPOPT needs no special
    case there."""
    from swarmpc.sim import loop as sim

    log = sim.simulate(zone_scenario(solver__algorithm="ipopt", simulation__steps=4))
    assert log.solved.all() and np.isfinite(log.states).all()
    # A cost for every solve but those that found no plan keeping out of the zone (fallback).
    assert (np.isfinite(log.cost) | (log.fallback == 1)).all()
    # Step 0 screens P = 30 points and runs 4 starts; later steps run once from the warm start
    # (its row plus the solution's, plus IPOPT's own cost calls).
    assert (log.evaluations[0] > 34).all()
    later, found = log.evaluations[1:], log.fallback[1:] == 0
    assert (later >= 2).all() and (later[found] < 30).all()
    # A solve that found no plan keeping out of the zone runs again up to twice (repairs),
    # then descends on its violation: at most `descent_iterations` rounds of 2D + LINE_STEPS
    # evaluations (D = the decision vector's length).
    scenario = zone_scenario(solver__algorithm="ipopt", simulation__steps=4)
    dim = 2 * decision_blocks(scenario.mpc.horizon, scenario.mpc.block_steps)
    descent = scenario.safety.descent_iterations * (2 * dim + LINE_STEPS)
    assert (later[~found] < 3 * 30 + descent).all()
    screened = sim.simulate(
        zone_scenario(
            solver__algorithm="ipopt",
            simulation__steps=2,
            solver__ipopt={"later_starts": "screened"},
        )
    )
    assert (screened.evaluations > 34).all()


# -- without casadi -------------------------------------------------------------------------------
def test_without_casadi_the_package_works_and_ipopt_says_what_is_missing():
    code = textwrap.dedent(
        f"""
        import sys
        sys.modules["casadi"] = None  # import casadi now raises ImportError
        from swarmpc.errors import ScenarioError
        from swarmpc.optimizers import registry
        assert {{"cgwo", "gwo", "pso"}} <= set(registry.available()), registry.available()
        try:
            registry.make("ipopt")
        except ScenarioError as e:
            assert (e.field, e.value, e.expected) == ("solver.algorithm", "ipopt", {MISSING!r}), e
        else:
            raise AssertionError("no error")
        from swarmpc.sim.build import build_setup
        from swarmpc.config.catalog import resolve_scenario_path
        from swarmpc.config.load import load_scenario
        path = resolve_scenario_path("example1-circle-cgwo-v1")
        build_setup(load_scenario(path))  # the default algorithm still works
        scenario = load_scenario(path, ["solver.algorithm=ipopt"])
        try:
            build_setup(scenario)
        except ScenarioError as e:
            assert str(e) == "solver.algorithm: got 'ipopt', expected " + {MISSING!r}, str(e)
        else:
            raise AssertionError("no error")
        print("ok")
        """
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "ok"
