"""A mixed fleet: UAVs with limits of their own (``[[uav]] limits``).

UAVs that share their limits form one group with its own prediction model (speed box), cost
(the effort and rate terms are fractions of the UAV's own input box), compiled kernel, decision
box and optimizer. The plant clips each UAV's speed to its own box. Without per-UAV limits
there is no fleet (``None``) and nothing changes.

Approximation: a UAV rolls out the messages it receives with its own model, so another UAV's
estimated speed is clipped to the receiver's speed box (exact when the sender's plan stays
inside both, as it does once the sender holds the reference speed, which every UAV's box
contains).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from swarmpc.config.load import Scenario
from swarmpc.config.mission import uav_limits
from swarmpc.config.tables import LimitsConfig
from swarmpc.control.grouped_solver import GroupedSolver
from swarmpc.control.mpc import LocalProblem, batched_objective, control_bounds
from swarmpc.control.solver import ProblemSolver, problem_solver
from swarmpc.core.model import UAVModel, V
from swarmpc.cost.constraints import Constraints
from swarmpc.cost.kernel import KernelCost, KernelUnsupported
from swarmpc.cost.terms import CostFunction, NoFlyZones
from swarmpc.errors import ScenarioError
from swarmpc.optimizers import registry
from swarmpc.optimizers.base import Bounds, Optimizer

__all__ = ["Fleet", "LimitGroup", "build_fleet", "envelope"]


@dataclass(frozen=True, eq=False)
class LimitGroup:
    """The UAVs that share ``limits``, and what is built from them."""

    names: tuple[str, ...]
    limits: LimitsConfig
    model: UAVModel
    cost: CostFunction
    kernel_cost: KernelCost | None
    bounds: Bounds
    optimizer: Optimizer

    def objective(
        self, horizon: int, constraints: Constraints | None
    ) -> Callable[[Sequence[LocalProblem]], Callable[..., np.ndarray]]:
        """``objective_of(problems)``: the batched objective of this group's problems on its
        own model, cost and kernel (``f(X (A, B, 2H)) -> ranks (A, B)``)."""

        def objective_of(problems: Sequence[LocalProblem]) -> Callable[..., np.ndarray]:
            return batched_objective(self.model, self.cost, problems, horizon, self.kernel_cost,
                                     constraints)  # fmt: skip

        return objective_of


@dataclass(frozen=True, eq=False)
class Fleet:
    """The limit groups of a mixed fleet; ``speed_low``/``speed_high`` ``(A,)`` (m/s) the speed
    box of each UAV in scenario order."""

    groups: tuple[LimitGroup, ...]
    group_of: dict[str, int]
    speed_low: np.ndarray
    speed_high: np.ndarray

    def group(self, name: str) -> LimitGroup:
        """The group of UAV ``name``."""
        return self.groups[self.group_of[name]]

    def solver(
        self, horizon: int, warm_start: bool, constraints: Constraints | None = None
    ) -> ProblemSolver:
        """One solver per group, each on its own model, cost, kernel and box (and the run's
        ``constraints``: its kernels were built with their look-ahead)."""

        def solver_of(g: LimitGroup) -> ProblemSolver:
            return problem_solver(g.optimizer, g.model, g.cost, g.bounds,
                                  g.objective(horizon, constraints), warm_start,
                                  constraints)  # fmt: skip

        return GroupedSolver(tuple(solver_of(g) for g in self.groups), self.group_of)

    def step_plant(self, model: UAVModel, states: np.ndarray, controls: np.ndarray) -> np.ndarray:
        """``model.step`` (the envelope's speed box), then each UAV's speed clipped to its own
        box: the same as stepping each with its own box, since the speed clip comes last."""
        nxt = model.step(states, controls)
        nxt[..., V] = np.clip(nxt[..., V], self.speed_low, self.speed_high)
        return nxt


def envelope(limits: Sequence[LimitsConfig]) -> LimitsConfig:
    """The smallest limits containing every one of ``limits``."""

    def wide(name: str) -> tuple[float, float]:
        boxes = [getattr(lim, name) for lim in limits]
        return (min(b[0] for b in boxes), max(b[1] for b in boxes))

    return LimitsConfig(accel_mps2=wide("accel_mps2"), yaw_rate_radps=wide("yaw_rate_radps"),
                        speed_mps=wide("speed_mps"))  # fmt: skip


def build_fleet(
    scenario: Scenario,
    zones: NoFlyZones,
    kernel: str,
    build_cost: Callable[[Scenario, NoFlyZones, LimitsConfig], CostFunction],
    separation_steps: int = 1_000_000,
    zone_margin: float = 0.0,
) -> Fleet | None:
    """The fleet of ``scenario``, or ``None`` when no UAV has limits of its own;
    ``separation_steps`` is the separation constraint's look-ahead of its kernels."""
    if all(u.limits is None for u in scenario.uavs):
        return None
    per_uav = uav_limits(scenario)
    distinct: list[LimitsConfig] = []
    for lim in per_uav:
        if lim not in distinct:
            distinct.append(lim)
    names = scenario.uav_names
    mpc, sv = scenario.mpc, scenario.solver
    groups = []
    for lim in distinct:
        model = UAVModel(scenario.simulation.dt_s, lim.speed_mps[0], lim.speed_mps[1],
                         mpc.integrator)  # fmt: skip
        cost = build_cost(scenario, zones, lim)
        kernel_cost = None
        if kernel == "numba":
            try:
                kernel_cost = KernelCost.from_cost(model, cost, separation_steps, zone_margin)
            except KernelUnsupported as error:
                raise ScenarioError("mpc.kernel", mpc.kernel, str(error)) from None
        groups.append(LimitGroup(
            names=tuple(n for n, own in zip(names, per_uav, strict=True) if own == lim),
            limits=lim, model=model, cost=cost, kernel_cost=kernel_cost,
            bounds=control_bounds(lim.accel_mps2, lim.yaw_rate_radps, mpc.horizon,
                                  mpc.block_steps),
            optimizer=registry.make(sv.algorithm, sv.population, sv.iterations, sv.params),
        ))  # fmt: skip
    group_of = {n: distinct.index(lim) for n, lim in zip(names, per_uav, strict=True)}
    return Fleet(
        tuple(groups),
        group_of,
        np.array([lim.speed_mps[0] for lim in per_uav], dtype=float),
        np.array([lim.speed_mps[1] for lim in per_uav], dtype=float),
    )
