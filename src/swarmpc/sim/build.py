"""Turn a validated :class:`~swarmpc.config.load.Scenario` into model, reference, agents, solver."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, fields

import numpy as np

from swarmpc.config.load import Scenario
from swarmpc.config.tables import LimitsConfig
from swarmpc.control.agent import AgentSpec
from swarmpc.control.mpc import LocalProblem, batched_objective, control_bounds
from swarmpc.control.safety import SafetyPolicy
from swarmpc.control.solver import ProblemSolver, problem_solver
from swarmpc.control.triggers import TriggerPolicy, TriggerThresholds
from swarmpc.core.formation import Formation
from swarmpc.core.model import UAVModel
from swarmpc.core.reference import Reference, make_reference
from swarmpc.core.topology import Topology
from swarmpc.cost.constraints import Constraints
from swarmpc.cost.kernel import KernelCost, KernelUnsupported, resolve_kernel
from swarmpc.cost.separation import SeparationReach, separation_lookahead
from swarmpc.cost.terms import (
    AngleTerm,
    CostFunction,
    DistanceTerm,
    EffortTerm,
    NoFlyTerm,
    NoFlyZones,
    RateTerm,
    SeparationTerm,
    SlotTerm,
    TerminalTerm,
    TrackingTerm,
)
from swarmpc.errors import ScenarioError
from swarmpc.optimizers import registry
from swarmpc.optimizers.base import Bounds, Optimizer
from swarmpc.plant.build import tracking_margin
from swarmpc.sim.fleet import Fleet, build_fleet, envelope
from swarmpc.sim.schedule import formation_schedule, targets_schedule

__all__ = ["Setup", "build_cost", "build_setup", "initial_states"]


def initial_states(scenario: Scenario) -> np.ndarray:
    """Initial states ``(A, 4)`` in scenario-file order."""
    return np.array(
        [
            [u.position_m[0], u.position_m[1], math.radians(u.heading_deg), u.speed_mps]
            for u in scenario.uavs
        ],
        dtype=float,
    )


def build_zones(scenario: Scenario) -> NoFlyZones:
    zones = scenario.no_fly_zones
    if not zones:
        return NoFlyZones.empty()
    polygons = any(z.is_polygon for z in zones)
    moving = any(z.moving for z in zones)
    return NoFlyZones(
        centers=np.array([z.anchor_m for z in zones], dtype=float),
        radii=np.array([z.size_m for z in zones], dtype=float),
        safe_radii=np.array([z.safe_radius_m for z in zones], dtype=float),
        depth_gain=scenario.cost.no_fly_depth,
        polygons=tuple(
            None if z.polygon_m is None else np.array(z.polygon_m, dtype=float) for z in zones
        )
        if polygons
        else (),
        velocities=np.array([z.velocity_mps for z in zones], dtype=float) if moving else None,
    )


def build_formation(scenario: Scenario) -> Formation:
    f = scenario.formation
    return Formation(dict(f.offsets_m), f.distance_band_m, math.radians(f.angle_band_deg))


def build_cost(
    scenario: Scenario, zones: NoFlyZones, limits: LimitsConfig | None = None
) -> CostFunction:
    """The weighted cost J_i (docs/method.md) from the scenario's ``[cost]`` table; the
    effort and rate terms normalised by ``limits`` (default: the scenario's)."""
    c = scenario.cost
    lim = scenario.limits if limits is None else limits
    formation = build_formation(scenario)
    terms = (
        DistanceTerm(c.distance_scale_m, formation.distance_band),
        AngleTerm(c.angle_scale_rad, formation.angle_band),
        TrackingTerm(c.tracking_scale_m),
        NoFlyTerm(zones),
        EffortTerm(max(abs(v) for v in lim.accel_mps2), max(abs(v) for v in lim.yaw_rate_radps)),
        RateTerm(
            lim.accel_mps2[1] - lim.accel_mps2[0], lim.yaw_rate_radps[1] - lim.yaw_rate_radps[0]
        ),
        TerminalTerm(c.tracking_scale_m),
        SlotTerm(c.slot_scale_m),
        SeparationTerm(scenario.safety.term_distance_m),
    )
    # A term's weight is the [cost] field of its registered name (config/tables.py CostConfig).
    weights = {term.name: float(getattr(c, term.name)) for term in terms}
    if scenario.safety.min_separation_m <= 0.0:
        weights["separation"] = 0.0
    return CostFunction(terms, weights)


@dataclass(frozen=True)
class Setup:
    """Everything a simulation needs, built once from a scenario."""

    names: tuple[str, ...]
    initial_states: np.ndarray
    model: UAVModel
    reference: Reference
    cost: CostFunction
    specs: dict[str, AgentSpec]
    optimizer: Optimizer
    bounds: Bounds
    horizon: int
    seed: int
    warm_start: bool
    kernel: str = "numpy"
    kernel_cost: KernelCost | None = None
    constraints: Constraints | None = None
    safety: SafetyPolicy | None = None
    fleet: Fleet | None = None  # UAVs with limits of their own (None: all the scenario's)

    _last: list[tuple[tuple[object, ...], Callable[[np.ndarray], np.ndarray]]] = field(
        default_factory=list, init=False, repr=False, compare=False
    )  # the last batch's objective (a cache, not state: see objective)

    def objective(self, problems: Sequence[LocalProblem]) -> Callable[[np.ndarray], np.ndarray]:
        """Batched objective ``f(X (A, B, 2H)) -> (A, B)`` for the given problems: each
        candidate's rank (its cost, or above every cost by its constraint violation).

        It reads the problems' states and local data, not their warm starts; so the batch that
        screens the warm starts and the solve, its repairs and its descent, which differ only
        in the warm starts, share one objective (the last one built, while the states and the
        data are the same objects)."""
        key = tuple(x for p in problems for x in (p.state, p.data))
        last = self._last[0] if self._last else None
        if last is not None and len(last[0]) == len(key) and all(
            a is b for a, b in zip(last[0], key, strict=True)
        ):
            return last[1]
        made = batched_objective(
            self.model, self.cost, problems, self.horizon, self.kernel_cost, self.constraints
        )
        self._last[:] = [(key, made)]
        return made

    @property
    def solver(self) -> ProblemSolver:
        """The :class:`~swarmpc.control.solver.ProblemSolver` of the optimizer (a light
        wrapper; compiled state lives in the optimizer)."""
        if self.fleet is not None:
            return self.fleet.solver(self.horizon, self.warm_start, self.constraints)
        return problem_solver(
            self.optimizer, self.model, self.cost, self.bounds, self.objective, self.warm_start,
            self.constraints,
        )


    def step_plant(self, states: np.ndarray, controls: np.ndarray) -> np.ndarray:
        """States ``(A, 4)`` after one step under ``controls (A, 2)``, each UAV's speed in its
        own box."""
        if self.fleet is not None:
            return self.fleet.step_plant(self.model, states, controls)
        return self.model.step(states, controls)


def build_setup(scenario: Scenario) -> Setup:
    """Build model, reference, topology, cost, per-agent specs and the optimizer."""
    names = tuple(u.name for u in scenario.uavs)
    lim = scenario.limits
    if any(u.limits is not None for u in scenario.uavs):  # the envelope of a mixed fleet
        lim = envelope([lim, *(u.limits for u in scenario.uavs if u.limits is not None)])
    model = UAVModel(
        scenario.simulation.dt_s, lim.speed_mps[0], lim.speed_mps[1], scenario.mpc.integrator
    )
    reference = make_reference(scenario.reference)
    topology = Topology.from_links(names, scenario.communication.links)
    zones = build_zones(scenario)
    cost = build_cost(scenario, zones)
    horizon = scenario.mpc.horizon
    tr = scenario.trigger
    # [trigger] names every threshold as TriggerThresholds does.
    thresholds = TriggerThresholds(
        **{f.name: getattr(tr, f.name) for f in fields(TriggerThresholds)}
    )
    policy = TriggerPolicy.build(tr.enabled, tr.rule, thresholds)
    kernel = resolve_kernel(scenario.mpc.kernel, scenario.mpc.integrator)
    sf = scenario.safety
    turn = max(abs(v) for v in lim.yaw_rate_radps)
    lookahead = separation_lookahead(sf.term_distance_m, lim.speed_mps[0], turn, model.dt, horizon)
    # Zones keep the separation margin too, and the plant's tracking margin: an aircraft flies
    # wide of the plan while it rolls into a turn (swarmpc.plant.tracking).
    zone_margin = (sf.margin_m or 0.0) + tracking_margin(scenario)
    constraints = Constraints(zones, max(lookahead, 1), zone_margin)
    # Nothing to keep apart or out of (the paper's examples 1 and 2): no safety machinery, so
    # those runs are exactly what they were before it.
    guarded = sf.min_separation_m > 0.0 or len(zones) > 0
    kernel_cost = None
    if kernel == "numba":
        try:
            kernel_cost = KernelCost.from_cost(
                model, cost, constraints.separation_steps, constraints.zone_margin
            )
        except KernelUnsupported as error:
            raise ScenarioError("mpc.kernel", scenario.mpc.kernel, str(error)) from None
    block = scenario.mpc.block_steps
    fleet = build_fleet(scenario, zones, kernel, build_cost, constraints.separation_steps,
                        constraints.zone_margin)  # fmt: skip
    reach = (
        SeparationReach.from_limits(sf.term_distance_m, lim.accel_mps2, lim.yaw_rate_radps,
                                    lim.speed_mps, model.dt, horizon, model.integrator)
        if sf.min_separation_m > 0.0
        else None
    )  # fmt: skip
    # The keep-out takes the plant's tracking margin twice: the planes hold it between the
    # plans, and each of the two aircraft may fly that far wide of its plan while it rolls into
    # a turn (antipodal swaps of 8 F-16s came to 66 and 99 m with the separation margin alone).
    safety = None if not guarded else SafetyPolicy.from_limits(
        sf.min_separation_m, (sf.margin_m or 0.0) + 2.0 * tracking_margin(scenario),
        sf.sense_range_m or math.inf, lim.accel_mps2,
        lim.yaw_rate_radps, lim.speed_mps, model.dt, horizon, block, model.integrator == "rk4",
        sf.repair_solves, sf.descent_iterations,
    )  # fmt: skip
    specs = {}
    schedule = formation_schedule(scenario)
    for name in names:
        nbs = topology.neighbours(name)
        (_, first), *changes = targets_schedule(scenario, name, nbs, schedule)
        group = None if fleet is None else fleet.group(name)
        specs[name] = AgentSpec(
            name=name,
            n_uavs=len(names),
            neighbours=nbs,
            desired_distance=first.desired_distance,
            desired_bearing=first.desired_bearing,
            model=model if group is None else group.model,
            reference=reference,
            cost=cost if group is None else group.cost,
            zones=zones,
            horizon=horizon,
            policy=policy,
            relay_delay_steps=scenario.communication.relay_delay_steps,
            warm_start=scenario.solver.warm_start,
            kernel=kernel_cost if group is None else group.kernel_cost,
            stale_steps=(
                horizon if scenario.network.stale_steps is None else scenario.network.stale_steps
            ),
            slot_offsets=first.slot_offsets,
            separation=reach,
            block_steps=block,
            safety=safety,
            constraints=constraints,
            formation_changes=tuple(changes),
        )
    sv = scenario.solver
    optimizer = registry.make(sv.algorithm, sv.population, sv.iterations, sv.params)
    bounds = control_bounds(lim.accel_mps2, lim.yaw_rate_radps, horizon, block)
    return Setup(
        names=names,
        initial_states=initial_states(scenario),
        model=model,
        reference=reference,
        cost=cost,
        specs=specs,
        optimizer=optimizer,
        bounds=bounds,
        horizon=horizon,
        seed=scenario.simulation.seed,
        warm_start=sv.warm_start,
        kernel=kernel,
        kernel_cost=kernel_cost,
        constraints=constraints,
        safety=safety,
        fleet=fleet,
    )
