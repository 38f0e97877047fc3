"""Polygonal and moving no-fly zones: the signed distance (a table of points inside, outside
and on an edge), the polygon checks, and the three forms of the zone cost and constraint
(numpy reference, compiled kernel, symbolic) agreeing on random convex and concave polygons
and moving zones."""

from __future__ import annotations

import importlib.util
import math

import numpy as np
import pytest

from swarmpc.control.mpc import batched_objective
from swarmpc.core.model import UAVModel
from swarmpc.core.zones import polygon_problem, polygon_signed_distance
from swarmpc.cost.base import CostFunction, LocalData
from swarmpc.cost.constraints import Constraints
from swarmpc.cost.kernel import KernelCost, numba_available
from swarmpc.cost.no_fly import NoFlyTerm, NoFlyZones, heading_into
from swarmpc.cost.problem import LocalProblem
from swarmpc.cost.zone_shapes import polygon_distance_scalar

MODEL = UAVModel(0.5, 80.0, 200.0)
needs_numba = pytest.mark.skipif(not numba_available(), reason="numba not installed")
needs_casadi = pytest.mark.skipif(
    importlib.util.find_spec("casadi") is None, reason="casadi not installed"
)

# A U open to the north: 0 <= x <= 300, 0 <= y <= 300 without the notch 100 < x < 200, y > 100.
U_SHAPE = np.array(
    [[0, 0], [300, 0], [300, 300], [200, 300], [200, 100], [100, 100], [100, 300], [0, 300]],
    dtype=float,
)

POINTS = [  # (point, signed distance): inside > 0, outside < 0, on an edge 0
    ((50, 50), 50.0),  # inside, nearest the left and bottom edges
    ((150, 50), 50.0),  # inside, under the notch
    ((150, 200), -50.0),  # in the notch: outside, 50 m from its walls
    ((150, 120), -20.0),  # in the notch, just above its floor
    ((-30, 150), -30.0),  # west of the U
    ((340, 330), -50.0),  # beyond the north-east corner: 3-4-5
    ((100, 200), 0.0),  # on the notch's left wall
    ((300, 0), 0.0),  # on a vertex
    ((250, 290), 10.0),  # inside the right arm, near its top
]


@pytest.mark.parametrize(("point", "expected"), POINTS)
def test_signed_distance_table(point, expected):
    s, nearest = polygon_signed_distance(np.array(point, dtype=float), U_SHAPE)
    assert float(s) == pytest.approx(expected, abs=1e-12)
    assert math.dist(point, nearest) == pytest.approx(abs(expected), abs=1e-12)
    # the scalar form (the kernel's) and the reversed vertex order agree
    scalar = polygon_distance_scalar(float(point[0]), float(point[1]), U_SHAPE[None], 0, 8)
    assert scalar[0] == pytest.approx(expected, abs=1e-12)
    rev, _ = polygon_signed_distance(np.array(point, dtype=float), U_SHAPE[::-1])
    assert float(rev) == pytest.approx(expected, abs=1e-12)


@pytest.mark.parametrize(
    ("vertices", "expected"),
    [
        ([[0, 0], [1, 0]], "at least 3 vertices"),
        ([[0, 0], [1, 1], [1, 0], [0, 1]], "edges do not cross"),
        ([[0, 0], [1, 0], [2, 0]], "fold back"),
        ([[0, 0], [1, 0], [1, 0], [0, 1]], "not repeated"),
        ([[0, 0], [4, 0], [4, 4], [2, -1], [0, 4]], "edges do not cross"),
    ],
)
def test_polygon_problems(vertices, expected):
    problem = polygon_problem(vertices)
    assert problem is not None and expected in problem[1]


def test_simple_polygons_pass():
    assert polygon_problem(U_SHAPE.tolist()) is None
    assert polygon_problem([[0, 0], [1, 0], [2, 0], [2, 1]]) is None  # collinear, no fold


def random_polygon(rng, convex):
    """A star-shaped polygon around the origin, a few hundred metres across (convex: the
    same radius at every vertex)."""
    n = int(rng.integers(3, 9))
    angles = np.sort(rng.uniform(0, 2 * np.pi, n)) if not convex else np.linspace(0, 2 * np.pi, n,
                                                                                 endpoint=False)
    angles = angles + rng.uniform(0, 2 * np.pi)
    radii = np.full(n, rng.uniform(100, 250)) if convex else rng.uniform(40, 250, n)
    if not convex and n < 5:
        angles = np.linspace(0, 2 * np.pi, 6, endpoint=False)
        radii = np.array([250, 60, 250, 60, 250, 60.0]) * rng.uniform(0.7, 1.0)
    pts = np.stack((radii * np.cos(angles), radii * np.sin(angles)), axis=-1)
    assert polygon_problem(pts.tolist()) is None
    return pts


def random_zones(rng, moving):
    polys = [random_polygon(rng, True) + rng.uniform(-200, 200, 2),
             random_polygon(rng, False) + rng.uniform(-200, 200, 2)]  # fmt: skip
    centers = [0.5 * (p.min(0) + p.max(0)) for p in polys] + [rng.uniform(-300, 300, 2)]
    radii = np.array([math.sqrt(abs(_area(p)) / math.pi) for p in polys] + [120.0])
    velocities = rng.uniform(-30, 30, (3, 2)) if moving else None
    return NoFlyZones(
        centers=np.array(centers),
        radii=radii,
        safe_radii=radii * rng.uniform(1.3, 2.0, 3),
        depth_gain=float(rng.choice([0.0, 1.5])),
        polygons=(polys[0], polys[1], None),
        velocities=velocities,
    )


def _area(p):
    x, y = p[:, 0], p[:, 1]
    return 0.5 * (x @ np.roll(y, -1) - np.roll(x, -1) @ y)


def problems(rng, horizon, moving, agents=3, zones=None):
    """Random problems; with ``zones``, agent a starts near zone a % Z's safe ring (where the
    zone is at its first step's time), heading roughly at it."""
    out = []
    for a in range(agents):
        state = np.array([*rng.uniform(-600, 600, 2), rng.uniform(-np.pi, np.pi), 120.0])
        t0 = float(rng.uniform(0, 10))
        if zones is not None:
            z = a % len(zones)
            bearing = rng.uniform(-np.pi, np.pi)
            centre = zones.centers[z] + (zones.velocity(z) * t0 if moving else 0.0)
            vertices = zones.polygon(z)
            outer = zones.radii[z] if vertices is None else np.hypot(
                *(vertices - zones.centers[z]).T).max()  # fmt: skip
            reach = outer + (zones.safe_radii[z] - zones.radii[z]) * rng.uniform(0.1, 1.2)
            state[:2] = centre + reach * np.array([np.cos(bearing), np.sin(bearing)])
            # even agents head at the zone, odd ones along its edge (into the ring and out)
            state[2] = bearing + (np.pi if a % 2 == 0 else np.pi / 2) + rng.uniform(-0.6, 0.6)
        data = LocalData(
            neighbour_positions=np.zeros((0, horizon, 2)),
            neighbour_mask=np.zeros(0),
            desired_distance=np.zeros(0),
            desired_bearing=np.zeros(0),
            others_position_sum=np.zeros((horizon, 2)),
            n_uavs=1,
            reference_position=np.zeros((horizon, 2)),
            reference_heading=np.zeros(horizon),
            previous_control=np.zeros(2),
            times=(t0 + 0.5 * np.arange(1, horizon + 1)) if moving else None,
        )
        out.append(LocalProblem(f"uav{a}", 0, state, data, None))
    return out


def candidates(rng, probs, horizon, count):
    return np.concatenate(
        [rng.uniform(-5, 5, (len(probs), count, horizon)),
         rng.uniform(-0.1, 0.1, (len(probs), count, horizon))], axis=-1,
    )  # fmt: skip


def kernel_case(seed, moving):
    """The numpy ranks and the compiled kernel's of one random case."""
    rng = np.random.default_rng([33, seed, moving])
    zones = random_zones(rng, moving)
    cost = CostFunction((NoFlyTerm(zones),), {"no_fly": 1.3})
    margin = float(rng.choice([0.0, 25.0]))
    constraints = Constraints(zones, 5, margin)
    kernel = KernelCost.from_cost(MODEL, cost, 5, margin)
    probs = problems(rng, 8, moving, agents=6, zones=zones)
    x = candidates(rng, probs, 8, 101)
    reference = batched_objective(MODEL, cost, probs, 8, None, constraints)(x)
    compiled = batched_objective(MODEL, cost, probs, 8, kernel)(x)
    return reference, compiled


@needs_numba
@pytest.mark.parametrize("moving", [False, True])
@pytest.mark.parametrize("seed", range(4))
def test_kernel_equals_numpy_on_polygons_and_moving_zones(seed, moving):
    reference, compiled = kernel_case(seed, moving)
    np.testing.assert_allclose(compiled, reference, rtol=1e-9, atol=1e-9)


@needs_numba
def test_the_random_cases_reach_every_branch():
    ranks = np.concatenate([kernel_case(seed, moving)[0].ravel()
                            for seed in range(4) for moving in (False, True)])  # fmt: skip
    feasible = ranks < 1e12
    assert feasible.any() and (~feasible).any()  # both sides of the constraint
    assert (ranks[feasible] > 0).any() and (ranks[feasible] == 0).any()  # the ring acts or not


@needs_casadi
@pytest.mark.parametrize("moving", [False, True])
@pytest.mark.parametrize("seed", range(3))
def test_symbolic_equals_numpy_on_polygons_and_moving_zones(seed, moving):
    from swarmpc.cost.symbolic import ParameterLayout, symbolic_cost

    rng = np.random.default_rng([34, seed, moving])
    zones = random_zones(rng, moving)
    cost = CostFunction((NoFlyTerm(zones),), {"no_fly": 0.7})
    constraints = Constraints(zones, 5, 10.0)
    values = []
    for problem in problems(rng, 6, moving, zones=zones):
        sym = symbolic_cost(MODEL, cost, ParameterLayout.of(problem), constraints)
        x = candidates(rng, [problem], 6, 24)
        reference = batched_objective(MODEL, cost, [problem], 6)(x)[0]
        np.testing.assert_allclose(sym(x[0], problem), reference, rtol=1e-9, atol=1e-9)
        values.append(reference)
        # the NLP's zone constraints: g ≥ 0 exactly when numpy's violation is 0
        import casadi as ca

        g = ca.Function("g", [sym.x, sym.p], [sym.constraints])
        p = sym.parameters(problem)
        full = batched_objective(MODEL, cost, [problem], 6, None, constraints)(x)[0]
        for b in range(x.shape[1]):
            ok = bool(np.all(np.asarray(g(x[0, b], p)) >= 0.0))
            assert ok == (full[b] < 1e12)
    assert np.concatenate(values).max() > 0.0


def test_a_moving_zone_is_where_its_velocity_takes_it():
    zones = NoFlyZones(np.array([[0.0, 0.0]]), np.array([100.0]), np.array([150.0]),
                       polygons=(U_SHAPE - 150.0,), velocities=np.array([[10.0, 0.0]]))  # fmt: skip
    cost = CostFunction((NoFlyTerm(zones),), {"no_fly": 1.0})
    # A UAV at (1000, -100) heading west at 120 m/s (no input): at t = 0 the zone is 850 m
    # away; at t = 100 s it has moved 1000 m east, onto the UAV's predicted path.
    for t0, inside in ((0.0, False), (100.0, True)):
        probs = problems(np.random.default_rng(0), 4, True, agents=1)
        prob = probs[0]
        data = prob.data.__class__(**{**prob.data.__dict__,
                                      "times": t0 + 0.5 * np.arange(1, 5)})  # fmt: skip
        state = np.array([1000.0, -100.0, np.pi, 120.0])
        prob = LocalProblem("uav0", 0, state, data, None)
        value = batched_objective(MODEL, cost, [prob], 4)(np.zeros((1, 1, 8)))[0, 0]
        assert (value >= 1e4) == inside
    assert heading_into(zones, np.array([1000.0, -100.0]), math.pi, 100.0)[0]
    assert not heading_into(zones, np.array([1000.0, -100.0]), math.pi, 0.0)[0]
