"""The scenario schema: the :class:`Scenario` record and its checks across tables.

docs/scenario.md describes every field.

The field checks live in :mod:`swarmpc.config.checks` and the table records in
:mod:`swarmpc.config.tables`; both are re-exported here, so ``from swarmpc.config.schema import
X`` keeps working. The run-level tables (``[metrics]``, ``[[phase]]``, ``[network]``) are here
with the record. Reading and writing files lives in :mod:`swarmpc.config.load`, which re-exports
these classes.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from swarmpc.config import checks as _checks
from swarmpc.config import tables as _tables
from swarmpc.config.checks import *  # noqa: F403
from swarmpc.config.checks import (
    MAX_TIME_S,
    _checked,
    _float,
    _set,
    _Table,
    check_float,
    check_int,
    check_name,
    check_str,
    listing,
)
from swarmpc.config.mission import check_mission, formation_checked
from swarmpc.config.plant_tables import (
    DisturbanceConfig,
    PlantConfig,
    SensingConfig,
    check_plant_across,
)
from swarmpc.config.tables import *  # noqa: F403
from swarmpc.config.tables import (
    CommunicationConfig,
    CostConfig,
    FormationConfig,
    LimitsConfig,
    MPCConfig,
    NoFlyZoneConfig,
    ReferenceConfig,
    SafetyConfig,
    SimulationConfig,
    SolverConfig,
    TriggerConfig,
    UAVConfig,
)
from swarmpc.core.topology import components
from swarmpc.cost.separation import replan_margin
from swarmpc.errors import ScenarioError

# The field checks and the table records are re-exported (``from swarmpc.config.schema import X``
# keeps working for every X of :mod:`swarmpc.config.checks` and :mod:`swarmpc.config.tables`).
__all__ = [
    "CrashConfig", "DisturbanceConfig", "MetricsConfig", "NetworkConfig", "PhaseConfig",
    "PlantConfig", "Scenario", "SensingConfig",
]  # fmt: skip
__all__ += _checks.__all__
__all__ += _tables.__all__


@dataclass(frozen=True, slots=True, kw_only=True)
class MetricsConfig(_Table):
    """``[metrics]``: how the summary judges a run (never changes the control).

    ``convergence_m``: the centre error (m) below which the formation counts as converged;
    the convergence time is the time after which the error stays at or below it. Independent
    of the trigger thresholds; the default 6 m is the paper's ε_p. ``slot_m``: how far (m) a
    UAV may be from its slot over the last quarter of the run before the run counts as not
    holding its formation (default 20 m).
    """

    _where = "metrics"
    _checks = _checked(convergence_m=_float(gt=0), slot_m=_float(gt=0))
    convergence_m: float = 6.0
    slot_m: float = 20.0


@dataclass(frozen=True, slots=True, kw_only=True)
class PhaseConfig(_Table):
    """One ``[[phase]]``: a ``name``, the time ``start_s`` (s) it starts at and, optionally,
    the ``formation`` flown from then on (``None``: the one in force goes on)."""

    _where = "phase"
    _checks = _checked(name=check_name, start_s=_float(ge=0, le=MAX_TIME_S))
    name: str
    start_s: float
    formation: FormationConfig | None = None

    def _validate(self) -> None:
        _set(self, "formation", formation_checked(self.formation, "phase.formation"))


@dataclass(frozen=True, slots=True, kw_only=True)
class CrashConfig(_Table):
    """One ``[[network.crash]]``: the agent of ``uav`` dies at ``at_s`` (s) and, when
    ``restart_s`` (s) is given, is started again then (it rejoins from its next measured state).
    """

    _where = "network.crash"
    _checks = _checked(uav=check_name, at_s=_float(ge=0))
    uav: str
    at_s: float
    restart_s: float | None = None

    def _validate(self) -> None:
        if self.restart_s is not None:
            restart = check_float("network.crash.restart_s", self.restart_s, ge=0)
            if not restart > self.at_s:
                raise ScenarioError(
                    "network.crash.restart_s", restart, f"a time after at_s ({self.at_s:g} s)"
                )
            _set(self, "restart_s", restart)


@dataclass(frozen=True, slots=True, kw_only=True)
class NetworkConfig(_Table):
    """``[network]``: the message faults and the step deadline (docs/networking.md).

    ``loss`` is the probability (0-1) that one message is lost; ``delay_ms`` and ``jitter_ms``
    (ms) delay each message by ``delay + U(-jitter, jitter)`` (at least 0); ``deadline_ms`` (ms)
    is how long the world waits for a control; estimates older than ``stale_steps`` steps leave
    the cost (``None``: ``mpc.horizon``). ``crash`` lists agent crashes.
    """

    _where = "network"
    _checks = _checked(
        loss=_float(ge=0, le=1),
        delay_ms=_float(ge=0, le=60_000),
        jitter_ms=_float(ge=0, le=60_000),
        deadline_ms=_float(gt=0, le=3_600_000),
    )
    loss: float = 0.0
    delay_ms: float = 0.0
    jitter_ms: float = 0.0
    deadline_ms: float = 1000.0
    stale_steps: int | None = None
    crash: tuple[CrashConfig, ...] = ()

    def _validate(self) -> None:
        if self.stale_steps is not None:
            _set(self, "stale_steps", check_int("network.stale_steps", self.stale_steps, ge=0))
        if not isinstance(self.crash, list | tuple) or not all(
            isinstance(c, CrashConfig) for c in self.crash
        ):
            raise ScenarioError("network.crash", self.crash, "an array of tables [[network.crash]]")
        _set(self, "crash", tuple(self.crash))

    @property
    def faulty(self) -> bool:
        """Whether any fault (loss, delay, jitter or crash) is set."""
        return bool(self.loss or self.delay_ms or self.jitter_ms or self.crash)


# Offsets whose mean is below this count as centred (so re-reading a dump changes nothing).
_CENTRE_TOLERANCE_M = 1e-6


@dataclass(frozen=True, slots=True, kw_only=True)
class Scenario(_Table):
    """A whole run, validated within and across its tables.

    ``notes`` are remarks on how the scenario was resolved (e.g. re-centred offsets); they
    are written to the resolved file and read back.
    """

    _checks = _checked(name=functools.partial(check_name, max_length=128), description=check_str)
    name: str
    description: str = ""
    simulation: SimulationConfig
    limits: LimitsConfig = field(default_factory=LimitsConfig)
    uavs: tuple[UAVConfig, ...]
    communication: CommunicationConfig
    reference: ReferenceConfig
    formation: FormationConfig
    cost: CostConfig = field(default_factory=CostConfig)
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    no_fly_zones: tuple[NoFlyZoneConfig, ...] = ()
    mpc: MPCConfig = field(default_factory=MPCConfig)
    solver: SolverConfig = field(default_factory=SolverConfig)
    trigger: TriggerConfig
    phases: tuple[PhaseConfig, ...] = ()
    network: NetworkConfig = field(default_factory=NetworkConfig)
    plant: PlantConfig = field(default_factory=PlantConfig)
    disturbance: DisturbanceConfig = field(default_factory=DisturbanceConfig)
    sensing: SensingConfig = field(default_factory=SensingConfig)
    notes: tuple[str, ...] = ()
    metrics: MetricsConfig = field(default_factory=MetricsConfig)

    def _validate(self) -> None:
        for name in ("uavs", "no_fly_zones", "phases", "notes"):
            value = getattr(self, name)
            if not isinstance(value, list | tuple):
                raise ScenarioError(name, value, "a tuple")
            _set(self, name, tuple(value))
        for name, cls in _PARTS.items():
            value = getattr(self, name)
            items = enumerate(value) if isinstance(cls, tuple) else [(None, value)]
            kind = cls[0] if isinstance(cls, tuple) else cls
            for k, item in items:
                if not isinstance(item, kind):
                    where = name if k is None else f"{name}[{k}]"
                    raise ScenarioError(
                        where, item, "a string" if kind is str else f"a {kind.__name__}"
                    )
        _check_across(self)
        check_mission(self)  # per-UAV limits, the route's turns, the phases' formations
        if self.safety.margin_m is None:  # resolved here, so a run's scenario.toml states it
            # With per-UAV limits, the most agile UAV's (the largest margin).
            margin = max(
                replan_margin(lim.accel_mps2, lim.yaw_rate_radps, lim.speed_mps,
                              self.simulation.dt_s, self.mpc.integrator == "rk4")
                for lim in {self.limits, *(u.limits for u in self.uavs if u.limits)}
            )  # fmt: skip
            _set(self, "safety", dataclasses.replace(self.safety, margin_m=margin))
        if self.safety.sense_range_m is None:  # what two UAVs at top speed close in a horizon
            reach = 2.0 * self.limits.speed_mps[1] * self.mpc.horizon * self.simulation.dt_s
            _set(self, "safety", dataclasses.replace(self.safety, sense_range_m=reach))
        dx, dy = self.formation.mean_offset()
        if max(abs(dx), abs(dy)) > _CENTRE_TOLERANCE_M:
            centred = tuple((n, (o[0] - dx, o[1] - dy)) for n, o in self.formation.offsets_m)
            _set(self, "formation", dataclasses.replace(self.formation, offsets_m=centred))
            note = (
                f"formation.offsets_m: offsets re-centred by subtracting their mean "
                f"({dx:g}, {dy:g}) m so they average to zero"
            )
            _set(self, "notes", (*self.notes, note))

    @property
    def uav_names(self) -> tuple[str, ...]:
        """UAV names in ``[[uav]]`` order."""
        return tuple(u.name for u in self.uavs)

    @property
    def duration_s(self) -> float:
        """Simulated time ``steps · dt_s`` in s."""
        return self.simulation.steps * self.simulation.dt_s


# Class of each part of a Scenario; a 1-tuple marks a tuple of that class.
_PARTS: dict[str, type | tuple[type]] = {
    "simulation": SimulationConfig,
    "limits": LimitsConfig,
    "uavs": (UAVConfig,),
    "communication": CommunicationConfig,
    "reference": ReferenceConfig,
    "formation": FormationConfig,
    "cost": CostConfig,
    "safety": SafetyConfig,
    "no_fly_zones": (NoFlyZoneConfig,),
    "mpc": MPCConfig,
    "solver": SolverConfig,
    "trigger": TriggerConfig,
    "phases": (PhaseConfig,),
    "network": NetworkConfig,
    "plant": PlantConfig,
    "disturbance": DisturbanceConfig,
    "sensing": SensingConfig,
    "notes": (str,),
    "metrics": MetricsConfig,
}


# --- checks across tables ----------------------------------------------------------------------


def _check_across(s: Scenario) -> None:
    """Check what no single table can: names that must match, limits, zones, horizon, phases."""
    names = [u.name for u in s.uavs]
    if len(names) < 2:
        # One UAV has no formation to keep; the formation terms and link files assume one.
        raise ScenarioError("uav", names, "at least two [[uav]] entries (a formation)")
    first: dict[str, int] = {}
    for i, uav in enumerate(s.uavs):
        if uav.name in first:
            raise ScenarioError(
                f"uav[{i}].name", uav.name, f"a unique name, but uav[{first[uav.name]}] has it"
            )
        first[uav.name] = i
        for k, zone in enumerate(s.no_fly_zones):
            if zone.signed_distance_m(uav.position_m) >= 0.0:
                raise ScenarioError(
                    f"uav[{i}].position_m",
                    uav.position_m,
                    f"a start outside no_fly_zone[{k}] ({zone.describe()})",
                )
    known = listing(names)
    for k, link in enumerate(s.communication.links):
        for name in link:
            if name not in first:
                raise ScenarioError(
                    f"communication.links[{k}]", list(link), f"names of [[uav]] entries ({known})"
                )
    groups = components(names, s.communication.links)
    if len(groups) > 1:
        shown = " | ".join("{" + ", ".join(group) + "}" for group in groups)
        raise ScenarioError(
            "communication.links",
            [list(link) for link in s.communication.links],
            f"links connecting all UAVs, but they split into {len(groups)} groups: {shown}",
        )
    offsets = s.formation.names
    for name in offsets:
        if name not in first:
            raise ScenarioError(
                f"formation.offsets_m.{name}", name, f"the name of a [[uav]] entry ({known})"
            )
    missing = [name for name in names if name not in offsets]
    if missing:
        raise ScenarioError(
            "formation.offsets_m",
            list(offsets),
            f"an offset for every UAV; missing {listing(missing)}",
        )
    horizon = s.mpc.horizon
    for key in ("max_interval_steps", "predict_steps"):
        value = getattr(s.trigger, key)
        if value > horizon:
            raise ScenarioError(
                f"trigger.{key}", value, f"at most mpc.horizon ({horizon}): plans last H steps"
            )
    phase_index: dict[str, int] = {}
    for k, phase in enumerate(s.phases):
        if phase.name in phase_index:
            raise ScenarioError(
                f"phase[{k}].name",
                phase.name,
                f"a unique name, but phase[{phase_index[phase.name]}] has it",
            )
        phase_index[phase.name] = k
        if k > 0 and not phase.start_s > s.phases[k - 1].start_s:
            raise ScenarioError(
                f"phase[{k}].start_s",
                phase.start_s,
                f"a time after phase[{k - 1}].start_s ({s.phases[k - 1].start_s:g} s)",
            )
    _check_network(s, names)
    check_plant_across(s.plant, s.simulation.dt_s, s.limits.speed_mps)


def _check_network(s: Scenario, names: Sequence[str]) -> None:
    """Crashes name a UAV, happen within the run, at most one agent is down at a time each."""
    duration = s.simulation.steps * s.simulation.dt_s
    down: dict[str, float] = {}
    for k, crash in enumerate(s.network.crash):
        if crash.uav not in names:
            raise ScenarioError(
                f"network.crash[{k}].uav",
                crash.uav,
                f"the name of a [[uav]] entry ({listing(names)})",
            )
        if crash.at_s >= duration:
            raise ScenarioError(
                f"network.crash[{k}].at_s", crash.at_s, f"a time before the end ({duration:g} s)"
            )
        if crash.uav in down and crash.at_s < down[crash.uav]:
            raise ScenarioError(
                f"network.crash[{k}].at_s",
                crash.at_s,
                f"a time after {crash.uav}'s previous crash ends ({down[crash.uav]:g} s)",
            )
        down[crash.uav] = math.inf if crash.restart_s is None else crash.restart_s
