"""Every registered cost term, in all three forms: the numpy reference, the compiled kernel
(to 1e-12 relative) and the symbolic CasADi cost (to rounding), on random problems.

Adding a term kind to :data:`swarmpc.cost.base.TERMS` adds it to every test here.
"""

from __future__ import annotations

import dataclasses
import importlib.util

import numpy as np
import pytest

from swarmpc.control.mpc import batched_objective, control_bounds
from swarmpc.control.safety import separating_planes
from swarmpc.core.model import UAVModel
from swarmpc.cost import terms as _all_terms  # noqa: F401  (registers every kind)
from swarmpc.cost.base import TERMS, CostFunction, LocalData
from swarmpc.cost.constraints import Constraints
from swarmpc.cost.kernel import KERNEL_TERMS, KernelCost, KernelUnsupported, numba_available
from swarmpc.cost.no_fly import NoFlyTerm, NoFlyZones
from swarmpc.cost.problem import LocalProblem

MODEL = UAVModel(0.5, 80.0, 200.0)
KINDS = sorted(TERMS)
HAS_CASADI = importlib.util.find_spec("casadi") is not None
needs_numba = pytest.mark.skipif(not numba_available(), reason="numba not installed")
needs_casadi = pytest.mark.skipif(not HAS_CASADI, reason="casadi not installed (swarmpc[ipopt])")


def random_problems(rng, agents=3, horizon=7, block_steps=1):
    """``agents`` random local problems: UAVs within a few hundred metres of the origin, up to
    7 neighbours (beyond the 4 links that a zone's weight holds as given) and 3 others within
    reach (some padded), so every term and factor is active somewhere."""
    problems = []
    n_uavs = int(rng.integers(3, 12))
    for a in range(agents):
        j = int(rng.integers(0, 8))
        m = int(rng.integers(0, 4))
        state = np.array(
            [*rng.uniform(-200.0, 200.0, 2), rng.uniform(-np.pi, np.pi), rng.uniform(90, 190)]
        )
        drift = np.cumsum(rng.normal(0.0, 60.0, (horizon, 2)), axis=0)
        others = state[:2] + rng.uniform(-120.0, 120.0, (m, 1, 2)) + drift
        data = LocalData(
            neighbour_positions=state[:2] + rng.uniform(-250.0, 250.0, (j, 1, 2)) + drift,
            neighbour_mask=np.ones(j),
            desired_distance=rng.uniform(50.0, 300.0, j),
            desired_bearing=rng.uniform(-np.pi, np.pi, j),
            others_position_sum=rng.uniform(-500.0, 500.0, (horizon, 2)) * (n_uavs - 1),
            n_uavs=n_uavs,
            reference_position=rng.uniform(-300.0, 300.0, (horizon, 2)),
            reference_heading=rng.uniform(-np.pi, np.pi) + 0.05 * np.arange(horizon),
            previous_control=np.array([rng.uniform(-5, 5), rng.uniform(-0.1, 0.1)]),
            slot_offset=rng.uniform(-300.0, 300.0, 2),
            others_positions=others,
            # the separation term's weight of each (0: a UAV this one has the right of way over)
            others_mask=rng.integers(0, 2, m).astype(float),
            block_steps=block_steps,
            # the separation constraint's half-planes (keep-out 0: none)
            others_planes=separating_planes(state[:2] + drift, others,
                                            rng.choice([0.0, 60.0, 150.0], m),
                                            rng.uniform(0.2, 1.0, m), others[:, 0] - state[:2]),
        )
        problems.append(LocalProblem(f"uav{a}", 0, state, data, None))
    return problems


def random_x(rng, problems, candidates=64):
    data = problems[0].data
    bounds = control_bounds((-5.0, 5.0), (-0.1, 0.1), data.horizon, data.block_steps)
    return bounds.from_unit(rng.random((len(problems), candidates, bounds.lower.shape[0])))


def single_term_cost(kind, rng):
    term = TERMS[kind].example(rng)
    return CostFunction((term,), {term.name: float(rng.uniform(0.5, 2.0))})


def full_cost(rng):
    terms = tuple(TERMS[kind].example(rng) for kind in KINDS)
    return CostFunction(terms, {t.name: float(rng.uniform(0.5, 2.0)) for t in terms})


def test_every_registered_kind_has_all_three_forms():
    assert {"distance", "angle", "tracking", "terminal", "no_fly", "effort", "rate", "slot",
            "separation"} <= set(KINDS)  # fmt: skip
    for kind, cls in TERMS.items():
        assert cls in KERNEL_TERMS, f"{kind}: no compiled form"
        assert callable(getattr(cls, "symbolic", None)), f"{kind}: no symbolic form"
        assert callable(getattr(cls, "example", None)), f"{kind}: no example for these tests"


@pytest.mark.parametrize("block_steps", [1, 3])
@pytest.mark.parametrize("kind", KINDS)
def test_numpy_term_is_finite_non_negative_and_active(kind, block_steps):
    rng = np.random.default_rng([11, KINDS.index(kind), block_steps])
    cost = single_term_cost(kind, rng)
    values = []
    for seed in range(4):
        problems = random_problems(np.random.default_rng([seed, block_steps]), 3, 7, block_steps)
        f = batched_objective(MODEL, cost, problems, 7)
        values.append(f(random_x(rng, problems)))
    values = np.concatenate(values, axis=None)
    assert np.all(np.isfinite(values)) and np.all(values >= 0.0)
    assert values.max() > 0.0, f"{kind} never active on the random problems"


@needs_numba
@pytest.mark.parametrize("block_steps", [1, 3])
@pytest.mark.parametrize("kind", [*KINDS, "all"])
def test_kernel_equals_numpy(kind, block_steps):
    rng = np.random.default_rng([5, len(kind), block_steps])
    cost = full_cost(rng) if kind == "all" else single_term_cost(kind, rng)
    assert_kernel_matches_numpy(cost, rng, 7, agents=4, horizon=9, block_steps=block_steps,
                                candidates=97)  # fmt: skip


def assert_kernel_matches_numpy(cost, rng, key, agents, horizon, block_steps, candidates):
    """The compiled kernel's ranks equal the numpy terms' and constraints' (1e-12) on 3 sets of
    random problems: the costs of feasible candidates, the violations of the others."""
    zones = next((t.zones for t in cost.terms if isinstance(t, NoFlyTerm)), NoFlyZones.empty())
    look = int(rng.integers(1, horizon + 2))  # the separation look-ahead, at most H or beyond
    margin = float(rng.choice([0.0, 25.0]))  # the zones' margin
    constraints = Constraints(zones, look, margin)
    kernel = KernelCost.from_cost(MODEL, cost, look, margin)
    for seed in range(3):
        problems = random_problems(
            np.random.default_rng([seed, key]), agents, horizon, block_steps
        )
        x = random_x(rng, problems, candidates)
        reference = batched_objective(MODEL, cost, problems, horizon, None, constraints)(x)
        compiled = batched_objective(MODEL, cost, problems, horizon, kernel)(x)
        np.testing.assert_allclose(compiled, reference, rtol=1e-12, atol=1e-12)


@needs_numba
@pytest.mark.parametrize("block_steps", [4, 40])
def test_kernel_equals_numpy_over_the_defaults_horizon(block_steps):
    # H = 40 as the defaults: blocks of 4 (the defaults) and one block over the whole horizon,
    # the longest run of heading rotations; 203 candidates (not a multiple of the SIMD width);
    # others both within and far beyond reach, so the separation term's skip test both skips
    # and passes.
    rng = np.random.default_rng([17, block_steps])
    assert_kernel_matches_numpy(full_cost(rng), rng, 40, agents=3, horizon=40,
                                block_steps=block_steps, candidates=203)  # fmt: skip


@needs_casadi
@pytest.mark.parametrize("block_steps", [1, 2])
@pytest.mark.parametrize("kind", [*KINDS, "all"])
def test_symbolic_equals_numpy(kind, block_steps):
    from swarmpc.cost.symbolic import ParameterLayout, symbolic_cost

    rng = np.random.default_rng([9, len(kind), block_steps])
    cost = full_cost(rng) if kind == "all" else single_term_cost(kind, rng)
    for problem in random_problems(rng, 3, 5, block_steps):
        sym = symbolic_cost(MODEL, cost, ParameterLayout.of(problem))
        x = random_x(rng, [problem], 16)
        reference = batched_objective(MODEL, cost, [problem], 5)(x)[0]
        np.testing.assert_allclose(sym(x[0], problem), reference, rtol=1e-9, atol=1e-9)


@dataclasses.dataclass(frozen=True)
class _Unknown:
    name: str = "unknown"

    def __call__(self, cand, data):
        return np.zeros(cand.shape)


def test_a_kind_the_kernel_lacks_is_refused_at_set_up():
    cost = CostFunction((_Unknown(),), {"unknown": 1.0})
    with pytest.raises(KernelUnsupported, match="unknown"):
        KernelCost.from_cost(MODEL, cost)
