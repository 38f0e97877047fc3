"""The frozen config classes of the scenario tables (``[simulation]``, ``[[uav]]``, ...).

Every class validates itself on construction, so :func:`dataclasses.replace` re-validates too;
the whole :class:`~swarmpc.config.schema.Scenario` and its cross-table checks are in
:mod:`swarmpc.config.schema`.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from swarmpc.config.checks import (
    MAX_COORDINATE_M,
    MAX_DESCENT_ITERATIONS,
    MAX_DT_S,
    MAX_HORIZON,
    MAX_ITERATIONS,
    MAX_LIMIT,
    MAX_POPULATION,
    MAX_REPAIR_SOLVES,
    MAX_SCALE_M,
    MAX_SCALE_RAD,
    MAX_STEPS,
    MAX_WEIGHT,
    MIN_DT_S,
    MIN_SCALE_M,
    MIN_SCALE_RAD,
    _checked,
    _expect,
    _float,
    _int,
    _set,
    _Table,
    check_angle_deg,
    check_bool,
    check_choice,
    check_float,
    check_interval,
    check_name,
    check_position,
    check_str,
    check_uav_name,
)
from swarmpc.config.references import (
    REFERENCE_KINDS,
    CircleReferenceConfig,
    LineReferenceConfig,
    ReferenceConfig,
    WaypointsReferenceConfig,
)
from swarmpc.config.zones import NoFlyZoneConfig
from swarmpc.control.rules import Rule, parse_rule
from swarmpc.control.triggers import TriggerThresholds
from swarmpc.cost.terms import TERMS
from swarmpc.errors import ScenarioError

__all__ = [
    "INTEGRATORS",
    "KERNELS",
    "REFERENCE_KINDS",
    "CircleReferenceConfig",
    "CommunicationConfig",
    "CostConfig",
    "FormationConfig",
    "LimitsConfig",
    "LineReferenceConfig",
    "MPCConfig",
    "NoFlyZoneConfig",
    "ReferenceConfig",
    "SafetyConfig",
    "SimulationConfig",
    "SolverConfig",
    "TriggerConfig",
    "UAVConfig",
    "WaypointsReferenceConfig",
    "registry",
]


INTEGRATORS = ("euler", "rk4")
KERNELS = ("auto", "numpy", "numba")


@dataclass(frozen=True, slots=True, kw_only=True)
class SimulationConfig(_Table):
    """``[simulation]``: sampling period ``dt_s`` (s), number of ``steps``, master ``seed``."""

    _where = "simulation"
    _checks = _checked(dt_s=_float(gt=0, le=MAX_DT_S), steps=_int(ge=1), seed=_int(ge=0))
    dt_s: float = 0.5
    steps: int
    seed: int = 0

    def _validate(self) -> None:
        if self.dt_s < MIN_DT_S:  # phase times / dt_s must stay finite
            raise ScenarioError("simulation.dt_s", self.dt_s, f"at least {MIN_DT_S:g} s")
        if self.steps > MAX_STEPS:
            raise ScenarioError("simulation.steps", self.steps, f"at most {MAX_STEPS:,} steps")


# Zero input must be feasible: with u = 0 a UAV holds its speed and heading.
_input_box = functools.partial(check_interval, around_zero=True)


@dataclass(frozen=True, slots=True, kw_only=True)
class LimitsConfig(_Table):
    """``[limits]``: ``[min, max]`` of acceleration (m/s²), yaw rate (rad/s) and speed (m/s)."""

    _where = "limits"
    _checks = _checked(
        accel_mps2=_input_box,
        yaw_rate_radps=_input_box,
        speed_mps=functools.partial(check_interval, min_ge=0.0),
    )

    def _validate(self) -> None:
        for name, bound in MAX_LIMIT.items():
            low, high = getattr(self, name)
            if max(abs(low), abs(high)) > bound:
                raise ScenarioError(f"limits.{name}", [low, high], f"values within ±{bound:g}")

    accel_mps2: tuple[float, float] = (-5.0, 5.0)
    yaw_rate_radps: tuple[float, float] = (-0.1, 0.1)
    speed_mps: tuple[float, float] = (80.0, 200.0)


@dataclass(frozen=True, slots=True, kw_only=True)
class UAVConfig(_Table):
    """One ``[[uav]]``: ``name`` and initial state (heading from +x, counter-clockwise, deg);
    ``limits`` this UAV's own ``[limits]`` (a file's partial table is completed from the
    scenario's by the reader; ``None``: the scenario's)."""

    _where = "uav"
    _checks = _checked(
        name=check_uav_name,
        position_m=check_position,
        heading_deg=check_angle_deg,
        speed_mps=_float(ge=0),
    )
    name: str
    position_m: tuple[float, float]
    heading_deg: float
    speed_mps: float
    limits: LimitsConfig | None = None

    def _validate(self) -> None:
        if self.limits is not None and not isinstance(self.limits, LimitsConfig):
            raise ScenarioError("uav.limits", self.limits, "a LimitsConfig (a table of limits)")


@dataclass(frozen=True, slots=True, kw_only=True)
class CommunicationConfig(_Table):
    """``[communication]``: undirected ``links`` [name, name]; ``relay_delay_steps`` per hop."""

    _where = "communication"
    _checks = _checked(relay_delay_steps=_int(ge=0))
    links: tuple[tuple[str, str], ...]
    relay_delay_steps: int = 0

    def _validate(self) -> None:
        if not isinstance(self.links, list | tuple):
            expected = "a list of [name, name] pairs"
            raise ScenarioError("communication.links", self.links, _expect(self.links, expected))
        links: list[tuple[str, str]] = []
        seen: dict[frozenset[str], int] = {}
        for k, link in enumerate(self.links):
            where = f"communication.links[{k}]"
            if not isinstance(link, list | tuple) or len(link) != 2:
                raise ScenarioError(where, link, "a pair of UAV names [name, name]")
            a, b = (check_name(where, name) for name in link)
            if a == b:
                raise ScenarioError(where, link, "two different UAV names (no self-links)")
            if frozenset(link) in seen:
                expected = f"each link once, but links[{seen[frozenset(link)]}] joins them too"
                raise ScenarioError(where, link, expected)
            seen[frozenset(link)] = k
            links.append((a, b))
        _set(self, "links", tuple(links))


@dataclass(frozen=True, slots=True, kw_only=True)
class FormationConfig(_Table):
    """``[formation]``: slot offsets ``(along, left)`` in m per UAV name, and tolerance bands.

    Offsets are ``(name, (along, left))`` pairs in file order (a mapping is accepted too);
    :class:`Scenario` re-centres them so that they average to zero.
    """

    _where = "formation"
    _checks = _checked(distance_band_m=_float(ge=0), angle_band_deg=_float(ge=0, lt=180))
    offsets_m: tuple[tuple[str, tuple[float, float]], ...]
    distance_band_m: float = 0.0
    angle_band_deg: float = 0.0

    def _validate(self) -> None:
        raw = self.offsets_m
        raw = tuple(raw.items()) if isinstance(raw, Mapping) else raw
        if not isinstance(raw, list | tuple) or not all(
            isinstance(item, list | tuple) and len(item) == 2 for item in raw
        ):
            expected = _expect(raw, "a table of UAV name = [along, left]")
            raise ScenarioError("formation.offsets_m", raw, expected)
        offsets: dict[str, tuple[float, float]] = {}
        for name, offset in raw:
            if check_name("formation.offsets_m", name) in offsets:
                raise ScenarioError("formation.offsets_m", name, "each UAV name once")
            offsets[name] = check_position(f"formation.offsets_m.{name}", offset)
        _set(self, "offsets_m", tuple(offsets.items()))

    @property
    def names(self) -> tuple[str, ...]:
        """UAV names that have an offset, in stored order."""
        return tuple(name for name, _ in self.offsets_m)

    def offset(self, name: str) -> tuple[float, float]:
        """Offset ``(along, left)`` in m of UAV ``name``; ``KeyError`` if it has none."""
        for other, offset in self.offsets_m:
            if other == name:
                return offset
        raise KeyError(f"formation has no offset for UAV {name!r}")

    def mean_offset(self) -> tuple[float, float]:
        """Mean ``(along, left)`` of the offsets in m (zero once re-centred)."""
        n = max(len(self.offsets_m), 1)
        return (
            math.fsum(o[0] for _, o in self.offsets_m) / n,
            math.fsum(o[1] for _, o in self.offsets_m) / n,
        )


@dataclass(frozen=True, slots=True, kw_only=True)
class CostConfig(_Table):
    """``[cost]``: weights w_1..w_4, w_u, w_r, γ, the slot and separation weights (≥ 0), the
    zone penalty's step and growth inside a zone (``no_fly_depth`` g: M (1 + g (1 + depth/R));
    0: the paper's flat penalty) and scales s_d (m), s_β (rad), s_p (m), s_o (``slot_scale_m``)."""

    _where = "cost"
    _checks = _checked(
        # A weight per registered cost term (cost.terms.TERMS, by name) and the zone growth.
        **dict.fromkeys((*TERMS, "no_fly_depth"), _float(ge=0, le=MAX_WEIGHT)),
        **dict.fromkeys(
            ("distance_scale_m", "tracking_scale_m", "slot_scale_m"),
            _float(ge=MIN_SCALE_M, le=MAX_SCALE_M),
        ),
        angle_scale_rad=_float(ge=MIN_SCALE_RAD, le=MAX_SCALE_RAD),
    )  # fmt: skip
    # Defaults chosen by measurement (docs/method.md, "Defaults for any swarm"); the paper's
    # values (angle 1, rate 0, slot 0, no_fly_depth 0) are stated in its scenario files.
    distance: float = 1.0
    angle: float = 0.1
    tracking: float = 1.0
    no_fly: float = 1.0
    effort: float = 0.0
    rate: float = 10.0
    terminal: float = 5.0
    slot: float = 1.0
    separation: float = 1.0e5
    no_fly_depth: float = 1.0
    distance_scale_m: float = 100.0
    angle_scale_rad: float = 0.1
    tracking_scale_m: float = 100.0
    slot_scale_m: float = 100.0


@dataclass(frozen=True, slots=True, kw_only=True)
class SafetyConfig(_Table):
    """``[safety]``: ``min_separation_m`` (m, ≥ 0; 0 turns separation off), ``margin_m``
    (m, ≥ 0): plans keep ``min_separation_m + margin_m`` from each other (a hard constraint,
    the separating half-planes of :mod:`swarmpc.control.safety`; the separation term acts
    within the same distance), ``sense_range_m`` (m, > 0):
    UAVs within it hear each other's messages directly, ``collision_m`` (m, ≥ 0): closer than
    this counts as a collision in the summary, ``repair_solves`` (0–10): a solve that finds no
    plan keeping the constraints is run again from its best plan, with a fresh random stream,
    up to that many times (:func:`swarmpc.control.safety.repair_solves`),
    ``descent_iterations`` (0–1000): a solve still without one after its repairs takes at most
    that many iterations of a local descent on its violation
    (:func:`swarmpc.control.descent.descend_violation`).

    ``margin_m = None`` and ``sense_range_m = None`` (not given) are resolved by the reader —
    to :func:`swarmpc.cost.separation.replan_margin` of the scenario's limits (25 m with the
    default limits) and to what two UAVs at top speed close in one horizon (2 v_max H dt:
    8 km with the defaults) — and written out as those numbers.
    """

    _where = "safety"
    _checks = _checked(
        min_separation_m=_float(ge=0, le=MAX_COORDINATE_M),
        collision_m=_float(ge=0, le=MAX_COORDINATE_M),
        repair_solves=_int(ge=0, le=MAX_REPAIR_SOLVES),
        descent_iterations=_int(ge=0, le=MAX_DESCENT_ITERATIONS),
    )
    min_separation_m: float = 100.0
    margin_m: float | None = None
    sense_range_m: float | None = None
    collision_m: float = 30.0
    repair_solves: int = 2
    descent_iterations: int = 40

    def _validate(self) -> None:
        if self.margin_m is not None:
            _set(self, "margin_m", check_float("safety.margin_m", self.margin_m, ge=0,
                                               le=MAX_COORDINATE_M))  # fmt: skip
        if self.sense_range_m is not None:
            _set(self, "sense_range_m", check_float("safety.sense_range_m", self.sense_range_m,
                                                    gt=0, le=MAX_COORDINATE_M))  # fmt: skip

    @property
    def term_distance_m(self) -> float:
        """Distance (m) within which the separation term acts: ``min_separation_m + margin_m``
        (0: off). A scenario always holds a resolved margin; a bare table's ``None`` adds 0."""
        if self.min_separation_m <= 0.0:
            return 0.0
        return self.min_separation_m + (self.margin_m or 0.0)


@dataclass(frozen=True, slots=True, kw_only=True)
class MPCConfig(_Table):
    """``[mpc]``: prediction ``horizon`` H in steps, the model ``integrator``, the cost
    ``kernel`` (``"auto"``: the compiled kernel when numba is installed and the integrator is
    Euler, else numpy; ``"numpy"``; ``"numba"``; both compute the same cost to 1e-12, the
    resolved choice is recorded in ``summary.json``) and ``block_steps`` (move blocking: each
    decision held that many steps, 2 ceil(H / block_steps) decisions; 1 is the paper)."""

    _where = "mpc"
    _checks = _checked(
        horizon=_int(ge=1, le=MAX_HORIZON),
        integrator=functools.partial(check_choice, choices=INTEGRATORS),
        kernel=functools.partial(check_choice, choices=KERNELS),
        block_steps=_int(ge=1, le=MAX_HORIZON),
    )
    # 40 steps of 0.5 s in blocks of 4: 20 s of look-ahead (a zone straight ahead is seen in
    # time to go round it) with the paper's 20 decision variables (docs/method.md).
    horizon: int = 40
    integrator: str = "euler"
    kernel: str = "auto"
    block_steps: int = 4


def registry() -> Any:
    """The optimizer registry, imported on first use (it pulls in every optimizer)."""
    from swarmpc.optimizers import registry as module

    return module


@dataclass(frozen=True, slots=True, kw_only=True)
class SolverConfig(_Table):
    """``[solver]`` and its per-algorithm sub-tables ``[solver.<algorithm>]``.

    Attributes
    ----------
    algorithm, population, iterations, warm_start
        Registered optimizer name, population size P (≥ 4), iterations (≥ 1), warm start.
    params
        The Params dataclass of ``algorithm``. ``None``, or another algorithm's Params (as
        ``dataclasses.replace(solver, algorithm=...)`` leaves it), resolves to the ``tables``
        entry of ``algorithm`` or to its defaults.
    tables
        ``(algorithm, Params)`` of every sub-table, sorted by name and always holding
        ``algorithm``; kept so that one file can switch algorithm and round-trip.
    """

    _where = "solver"
    _checks = _checked(
        population=_int(ge=4, le=MAX_POPULATION),
        iterations=_int(ge=1, le=MAX_ITERATIONS),
        warm_start=check_bool,
    )
    algorithm: str = "cgwo"
    population: int = 30
    iterations: int = 30
    warm_start: bool = True
    params: object = None
    tables: tuple[tuple[str, object], ...] = ()

    def _validate(self) -> None:
        reg = registry()
        names = tuple(reg.available())
        algorithm = check_choice("solver.algorithm", self.algorithm, names)
        tables: dict[str, object] = {}
        for entry in self.tables:
            if not isinstance(entry, tuple) or len(entry) != 2:
                raise ScenarioError("solver.tables", entry, "(algorithm, Params) pairs")
            name = check_choice("solver.tables", entry[0], names)
            if type(entry[1]) is not reg.params_type(name):
                raise ScenarioError(f"solver.{name}", entry[1], f"a {name} Params instance")
            tables[name] = entry[1]
        if self.params is not None:
            owner = [n for n in names if type(self.params) is reg.params_type(n)]
            if not owner:
                raise ScenarioError("solver.params", self.params, "a registered Params instance")
            tables[algorithm if algorithm in owner else owner[0]] = self.params
        if algorithm not in tables:
            tables[algorithm] = reg.params_type(algorithm)()
        _set(self, "params", tables[algorithm])
        _set(self, "tables", tuple(sorted(tables.items())))


@dataclass(frozen=True, slots=True, kw_only=True)
class TriggerConfig(_Table):
    """``[trigger]``: event-triggered re-planning (docs/method.md).

    ``enabled = False`` solves every step; an enabled trigger needs a ``rule``. Thresholds:
    ``tracking_m`` ε_p, ``neighbour_state_m`` ε_z, ``distance_m`` ε_d, ``angle_rad`` ε_β,
    ``cost_change`` ε_J (relative), ``max_interval_steps`` K_max (a file defaults it to
    ``mpc.horizon``), ``predict_steps`` k.
    """

    _where = "trigger"
    _checks = _checked(
        enabled=check_bool,
        rule=check_str,
        **dict.fromkeys(
            ("tracking_m", "neighbour_state_m", "distance_m", "angle_rad", "cost_change"),
            _float(ge=0),
        ),
        max_interval_steps=_int(ge=1),
        predict_steps=_int(ge=0),
    )
    # The thresholds' defaults are TriggerThresholds' (one definition).
    enabled: bool = False
    rule: str = ""
    tracking_m: float = TriggerThresholds.tracking_m
    neighbour_state_m: float = TriggerThresholds.neighbour_state_m
    distance_m: float = TriggerThresholds.distance_m
    angle_rad: float = TriggerThresholds.angle_rad
    cost_change: float = TriggerThresholds.cost_change
    max_interval_steps: int
    predict_steps: int = TriggerThresholds.predict_steps

    def _validate(self) -> None:
        # A disabled trigger may keep a rule, but it must parse all the same.
        if self.enabled or self.rule.strip():
            parse_rule(self.rule, field="trigger.rule")

    @property
    def parsed_rule(self) -> Rule | None:
        """The parsed :attr:`rule`, or ``None`` when it is empty."""
        return parse_rule(self.rule, field="trigger.rule") if self.rule.strip() else None
