"""FHOCP benchmark: every registered optimizer on fixed snapshots of the paper examples.

A *snapshot* is the set of local problems (one per UAV) at one step of a closed loop. Each
optimizer solves each UAV's problem alone, at its default budget, once per seed; the cost is
compared with J_ref, the best of a many-start IPOPT solve of the same cost.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from bench_common import Spread, agents_at_start, line_scenario, spread, step_zero_problems
from swarmpc.config.catalog import resolve_scenario_path, shipped_scenarios
from swarmpc.config.load import load_scenario, parse_scenario
from swarmpc.control.mpc import LocalProblem, batched_objective, candidates_from
from swarmpc.control.solver import problem_solver
from swarmpc.cost.terms import LocalData
from swarmpc.optimizers import registry
from swarmpc.optimizers.base import Optimizer, OptimizeResult, minimize, minimize_many
from swarmpc.sim.build import Setup, build_setup
from swarmpc.sim.loop import exchange

__all__ = [
    "YARDSTICK",
    "YARDSTICK_COMPILED",
    "Snapshot",
    "example1_snapshot",
    "example3_snapshot",
    "fhocp_benchmark",
    "reference_solutions",
    "synthetic_zone_snapshot",
    "yardstick_burst_ms",
    "yardstick_gwo",
]

YARDSTICK = "numpy-gwo (yardstick)"
# The same yardstick GWO, but on the compiled cost kernel the closed loop uses: shows how much
# of the closed-loop advantage is batching and how much is the kernel.
YARDSTICK_COMPILED = "numpy-gwo on the compiled cost"
YARDSTICK_EVALUATIONS = 5460  # CGWO's default budget: 2·30 + 30·30·(1 + 5)
YARDSTICK_WOLVES = 30


@dataclass(frozen=True, eq=False)
class Snapshot:
    """Local problems of all UAVs at one step of a scenario."""

    label: str
    note: str
    setup: Setup
    problems: list[LocalProblem]

    def objective(self, k: int, numpy_cost: bool = False) -> Callable[[np.ndarray], np.ndarray]:
        """Single-UAV objective ``f(X (B, D)) -> (B,)`` of problem k.

        It uses the scenario's cost kernel (the compiled one by default); ``numpy_cost`` forces
        the numpy reference path.
        """
        if numpy_cost:
            s = self.setup
            batched = batched_objective(s.model, s.cost, [self.problems[k]], s.horizon)
        else:
            batched = self.setup.objective([self.problems[k]])

        def f(x: np.ndarray) -> np.ndarray:
            return batched(x[None])[0]

        return f

    def breakdown(self, k: int, x: np.ndarray) -> dict[str, float]:
        """Unweighted cost terms of problem k at one decision vector ``x (D,)``."""
        p = self.problems[k]
        cand = candidates_from(
            self.setup.model, p.state[None], x[None, None], self.setup.horizon, p.data.block_steps
        )
        terms = self.setup.cost.breakdown(cand, LocalData.stack([p.data]))
        return {name: float(v.reshape(-1)[0]) for name, v in terms.items()}


def example1_snapshot() -> Snapshot:
    """Example 1 (shipped ``example1-circle-cgwo-v1``) at step 0, every UAV."""
    scenario = load_scenario(resolve_scenario_path("example1-circle-cgwo-v1"))
    setup, problems = step_zero_problems(scenario)
    return Snapshot(
        "Example 1, step 0", "example1-circle-cgwo-v1 at its first step", setup, problems
    )


def _no_fly_at(setup: Setup, problem: LocalProblem, x: np.ndarray) -> float:
    snap = Snapshot("", "", setup, [problem])
    return snap.breakdown(0, x)["no_fly"]


def example3_snapshot(
    min_no_fly: float = 1.0, max_steps: int = 400, overrides: Sequence[str] = ()
) -> Snapshot | None:
    """Example 3 (shipped ``example3-line-nofly-v1``) at the first step where the no-fly term
    of some UAV's stored plan (its warm start) is at least ``min_no_fly``.

    The closed loop is run exactly as :func:`swarmpc.sim.loop.simulate` runs it (measure, exchange,
    trigger, batched solve, apply) up to that step, with the scenario's ``overrides`` (``--set``
    strings) applied. ``None`` if the scenario is not shipped or the step is not reached.
    """
    if "example3-line-nofly-v1" not in shipped_scenarios():
        return None
    scenario = load_scenario(resolve_scenario_path("example3-line-nofly-v1"), overrides)
    setup = build_setup(scenario)
    agents = agents_at_start(setup)
    col = {n: k for k, n in enumerate(setup.names)}
    neighbours = {n: setup.specs[n].neighbours for n in setup.names}
    states = setup.initial_states.copy()
    for t in range(min(max_steps, scenario.simulation.steps)):
        for a in agents:
            a.measure(states[col[a.name]])
        exchange(agents, neighbours, t)
        problems = [a.problem(t) for a in agents]
        penalties = [
            _no_fly_at(setup, p, p.warm_start) if p.warm_start is not None else 0.0
            for p in problems
        ]
        if t > 0 and max(penalties) >= min_no_fly:
            note = (
                f"example3-line-nofly-v1 closed loop at step {t} (t = {t * setup.model.dt:g} s), "
                f"the first step where a stored plan's no-fly term is >= {min_no_fly:g} "
                f"(per UAV: {', '.join(f'{v:.3g}' for v in penalties)})"
            )
            return Snapshot(f"Example 3, step {t}, zone 1", note, setup, problems)
        solving = [a for a in agents if a.decide(t).solve]
        if solving:
            chosen = [a.problem(t) for a in solving]
            warm = [p.warm_start for p in chosen] if setup.warm_start else None
            rngs = [a.rng(setup.seed, t) for a in solving]
            results = minimize_many(
                setup.optimizer, setup.objective(chosen), setup.bounds, rngs, warm
            )
            for a, r in zip(solving, results, strict=True):
                a.adopt(t, r)
        controls = np.zeros((len(agents), 2))
        for a in agents:
            controls[col[a.name]] = a.next_control(t)
        states = setup.model.step(states, controls)
    return None


def synthetic_zone_snapshot() -> Snapshot:
    """Three UAVs line abreast on a straight line at 30°, in their slots, with a zone (R = 1500 m,
    safe ring 2250 m) centred 2300 m straight ahead of UAV 1's slot: within the horizon
    (10 × 0.5 s at 135 m/s ≈ 675 m) UAV 1 and UAV 2 fly deep into the safe ring unless they turn.
    The initial states are a few tens of metres off the slots (see ``line_scenario``). Used when
    Example 3 is not shipped, and by the smoke test (it is quick to build)."""
    heading = math.radians(30.0)
    ahead = np.array([math.cos(heading), math.sin(heading)])
    left = np.array([-math.sin(heading), math.cos(heading)])
    centre = 1000.0 * left + 2300.0 * ahead
    zone = {
        "center_m": [float(centre[0]), float(centre[1])],
        "radius_m": 1500.0,
        "safe_factor": 1.5,
    }
    data = line_scenario(3, name="bench-zone-snapshot-v1", steps=1, heading_deg=30.0, zones=[zone])
    setup, problems = step_zero_problems(parse_scenario(data))
    return Snapshot(
        "Synthetic zone ahead, step 0", "constructed: zone 2300 m ahead of UAV 1", setup, problems
    )


def yardstick_gwo(
    objective: Callable[[np.ndarray], np.ndarray],
    lower: np.ndarray,
    upper: np.ndarray,
    rng: np.random.Generator,
    warm_start: np.ndarray | None = None,
    evaluations: int = YARDSTICK_EVALUATIONS,
    wolves: int = YARDSTICK_WOLVES,
) -> tuple[np.ndarray, float, int]:
    """Plain vectorised GWO (Mirjalili 2014): one batched cost call of all wolves per iteration.

    The warm start (if any) replaces the first random wolf. Runs ``(evaluations − wolves) //
    wolves`` iterations after the initial pack, so it uses exactly ``evaluations`` rows when
    ``wolves`` divides it. Returns best x, its cost and the evaluations used.
    """
    dim = lower.shape[0]
    width = upper - lower
    pack = lower + rng.random((wolves, dim)) * width
    if warm_start is not None:
        pack[0] = warm_start
    cost = objective(pack)
    used = wolves
    order = np.argsort(cost)[:3]
    leaders, leader_cost = pack[order], cost[order]
    iterations = (evaluations - wolves) // wolves
    for t in range(iterations):
        a = 2.0 * (1.0 - t / iterations)
        r1 = rng.random((3, wolves, dim))
        r2 = rng.random((3, wolves, dim))
        gap = np.abs(2.0 * r2 * leaders[:, None, :] - pack)
        pack = np.clip((leaders[:, None, :] - (2.0 * a * r1 - a) * gap).mean(axis=0), lower, upper)
        cost = objective(pack)
        used += wolves
        pool_x = np.concatenate((leaders, pack))
        pool_f = np.concatenate((leader_cost, cost))
        order = np.argsort(pool_f, kind="stable")[:3]
        leaders, leader_cost = pool_x[order], pool_f[order]
    return leaders[0], float(leader_cost[0]), used


def reference_solutions(
    snapshot: Snapshot, starts: int = 32, screening: int = 512, seed: int = 12345
) -> list[tuple[np.ndarray, float]]:
    """J_ref of every problem: best point and cost of a many-start IPOPT solve (needs casadi)."""
    from swarmpc.control.solver import IpoptSolver
    from swarmpc.optimizers.ipopt import IPOPT, IpoptParams

    params = IpoptParams(multi_starts=starts, max_iter=1000, tol=1e-10, later_starts="screened")
    s = snapshot.setup
    solver = IpoptSolver(IPOPT(screening, params=params), s.model, s.cost, s.bounds, s.objective)
    out = []
    for k, p in enumerate(snapshot.problems):
        (r,) = solver.solve([p], [np.random.default_rng([seed, k])])
        out.append((np.asarray(r.x), float(r.cost)))
    return out


@dataclass
class SolverRow:
    """Measurements of one optimizer on one snapshot (all UAVs × seeds)."""

    snapshot: str
    optimizer: str
    budget: str
    ms: Spread
    evaluations: Spread
    evals_per_s: Spread
    ratio: Spread
    ratio_per_uav: dict[str, float] = field(default_factory=dict)


def _solve_once(
    name: str, optimizer: Optimizer[Any] | None, snap: Snapshot, k: int, seed: int
) -> tuple[float, int, float]:
    """(seconds, evaluations, cost) of one solve of problem k."""
    p = snap.problems[k]
    f = snap.objective(k)
    rng = np.random.default_rng([seed, k])
    bounds = snap.setup.bounds
    if optimizer is None:  # the yardstick: plain numpy GWO, on the numpy cost unless named
        f = snap.objective(k, numpy_cost=name != YARDSTICK_COMPILED)
        t0 = time.perf_counter()
        _, cost, used = yardstick_gwo(f, bounds.lower, bounds.upper, rng, p.warm_start)
        return time.perf_counter() - t0, used, cost
    t0 = time.perf_counter()
    result: OptimizeResult
    if getattr(optimizer, "requires_problem", False):  # IPOPT: through the MPC layer's seam
        s = snap.setup
        solver = problem_solver(optimizer, s.model, s.cost, bounds, s.objective, s.warm_start)
        (result,) = solver.solve([p], [rng])
    else:
        result = minimize(optimizer, f, bounds, rng, p.warm_start)
    return time.perf_counter() - t0, result.evaluations, result.cost


def yardstick_burst_ms(snapshot: Snapshot, seeds: int = 4) -> float:
    """Median ms per yardstick solve over every UAV of ``snapshot`` × ``seeds`` seeds (numpy
    cost): a short burst, run between the closed-loop rounds to pair each round with a
    yardstick time measured under the same machine load."""
    times = [
        _solve_once(YARDSTICK, None, snapshot, k, seed)[0]
        for k in range(len(snapshot.problems))
        for seed in range(seeds)
    ]
    return 1e3 * float(np.median(times))


def _budget(name: str, optimizer: Optimizer[Any] | None) -> str:
    if optimizer is None:
        return f"{YARDSTICK_WOLVES} wolves, {YARDSTICK_EVALUATIONS} evaluations"
    params: Any = getattr(optimizer, "params", None)
    text = f"P={optimizer.population_size}"
    if name == "ipopt":
        return f"{text} screened, {params.multi_starts} starts, max_iter {params.max_iter}"
    text += f", {optimizer.iterations} it"
    steps = getattr(params, "chaotic_search_steps", None)
    if steps is not None:
        text += f", C_max {steps}"
    return text


def fhocp_benchmark(
    snapshots: Sequence[Snapshot],
    seeds: int,
    optimizers: dict[str, Optimizer[Any] | None] | None = None,
    references: dict[str, list[tuple[np.ndarray, float]]] | None = None,
) -> list[SolverRow]:
    """Time every optimizer on every snapshot.

    Parameters
    ----------
    snapshots
        The snapshots.
    seeds
        Solves per UAV and optimizer (seeds 0..seeds−1).
    optimizers
        Name → optimizer (``None`` is the yardstick). Default: every registered optimizer at
        its default budget, then the yardstick.
    references
        Snapshot label → J_ref per UAV, from :func:`reference_solutions` (computed if missing).

    Returns
    -------
    list of SolverRow
    """
    if optimizers is None:
        optimizers = {n: registry.make(n) for n in registry.available()}
        optimizers[YARDSTICK] = None
        optimizers[YARDSTICK_COMPILED] = None
    references = dict(references or {})
    rows = []
    for snap in snapshots:
        ref = references.get(snap.label)
        if ref is None:
            ref = references[snap.label] = reference_solutions(snap)
        for name, opt in optimizers.items():
            _solve_once(name, opt, snap, 0, 10_000)  # warm-up: caches, compiled solvers
            ms, evals, rate, ratio = [], [], [], []
            per_uav: dict[str, list[float]] = {}
            for k, p in enumerate(snap.problems):
                for seed in range(seeds):
                    seconds, used, cost = _solve_once(name, opt, snap, k, seed)
                    ms.append(1e3 * seconds)
                    evals.append(used)
                    rate.append(used / seconds)
                    ratio.append(cost / ref[k][1])
                    per_uav.setdefault(p.name, []).append(cost / ref[k][1])
            rows.append(
                SolverRow(
                    snapshot=snap.label,
                    optimizer=name,
                    budget=_budget(name, opt),
                    ms=spread(ms),
                    evaluations=spread(evals),
                    evals_per_s=spread(rate),
                    ratio=spread(ratio),
                    ratio_per_uav={u: float(np.median(v)) for u, v in per_uav.items()},
                )
            )
    return rows
