"""Checks and resolutions of the mission fields: waypoint routes, per-UAV limits, phase
formations.

Called by :class:`~swarmpc.config.schema.Scenario` on construction (so a scenario built in code
is checked exactly like a file): a waypoint route's turn radius is resolved from the limits and
the route checked; each UAV's own limits are checked against its start and the reference; each
phase's formation is checked against the UAVs and re-centred.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from swarmpc.config.checks import _set, listing
from swarmpc.config.tables import FormationConfig, LimitsConfig, WaypointsReferenceConfig
from swarmpc.core.reference import min_turn_radius
from swarmpc.errors import ScenarioError

# ``Scenario`` is not imported (the record calls these checks while it is being built): the
# functions take it as ``Any`` and use its documented attributes.
Scenario = Any

__all__ = [
    "TURN_FRACTION",
    "check_mission",
    "reference_speeds",
    "uav_limits",
    "yaw_rate_limit",
]

TURN_FRACTION = 0.5
"""k of the waypoint turns: the reference turns at ``k · ω_max``, the rest of the yaw-rate box
is left to the formation (its UAVs off the centre line, and the corrections)."""

# Offsets whose mean is below this count as centred (as for [formation]).
_CENTRE_TOLERANCE_M = 1e-6


def reference_speeds(reference: Any) -> tuple[float, ...]:
    """Every speed (m/s) the reference flies: one, or one per leg of a route."""
    speed = getattr(reference, "speed_mps", None)
    if speed is None:
        return ()
    return tuple(speed) if isinstance(speed, tuple | list) else (float(speed),)


def uav_limits(s: Scenario) -> tuple[LimitsConfig, ...]:
    """The limits of each UAV in ``[[uav]]`` order: its own, or the scenario's."""
    return tuple(u.limits if u.limits is not None else s.limits for u in s.uavs)


def yaw_rate_limit(limits: LimitsConfig) -> float:
    """ω_max (rad/s) for turns either way: the smaller magnitude of the yaw-rate box."""
    return min(-limits.yaw_rate_radps[0], limits.yaw_rate_radps[1])


def check_mission(s: Scenario) -> None:
    """Check and resolve the mission fields of ``s`` in place (a frozen record being built)."""
    _check_uav_limits(s)
    _resolve_route(s)
    _check_phase_formations(s)


def _check_uav_limits(s: Scenario) -> None:
    speeds = reference_speeds(s.reference)
    for i, (uav, lim) in enumerate(zip(s.uavs, uav_limits(s), strict=True)):
        low, high = lim.speed_mps
        where = "limits.speed_mps" if uav.limits is None else f"uav[{i}].limits.speed_mps"
        if not low <= uav.speed_mps <= high:
            raise ScenarioError(f"uav[{i}].speed_mps", uav.speed_mps,
                                f"a value inside {where} [{low!r}, {high!r}]")  # fmt: skip
        for v in speeds:
            if not low <= v <= high:
                raise ScenarioError(
                    "reference.speed_mps", v,
                    f"a value inside {where} [{low!r}, {high!r}] (of {uav.name}: every UAV must "
                    "be able to fly the reference speed)")  # fmt: skip


def _resolve_route(s: Scenario) -> None:
    ref = s.reference
    if not isinstance(ref, WaypointsReferenceConfig):
        return
    omega = min(yaw_rate_limit(lim) for lim in uav_limits(s))
    need = min_turn_radius(max(ref.speed_mps), omega, TURN_FRACTION)
    if ref.turn_radius_m is None:
        _set(s, "reference", dataclasses.replace(ref, turn_radius_m=need))
    elif ref.turn_radius_m < need * (1 - 1e-9):
        raise ScenarioError(
            "reference.turn_radius_m", ref.turn_radius_m,
            f"at least {need:.1f} m: v / (k ω_max) with the fastest leg's {max(ref.speed_mps):g} "
            f"m/s, ω_max = {omega:g} rad/s and k = {TURN_FRACTION:g} (the turns leave half the "
            "yaw-rate box to the formation)")  # fmt: skip


def _check_phase_formations(s: Scenario) -> None:
    names = [u.name for u in s.uavs]
    phases = []
    for k, phase in enumerate(s.phases):
        f = phase.formation
        if f is None:
            phases.append(phase)
            continue
        where = f"phase[{k}].formation.offsets_m"
        for name in f.names:
            if name not in names:
                raise ScenarioError(f"{where}.{name}", name,
                                    f"the name of a [[uav]] entry ({listing(names)})")  # fmt: skip
        missing = [n for n in names if n not in f.names]
        if missing:
            raise ScenarioError(where, list(f.names),
                                f"an offset for every UAV; missing {listing(missing)}")  # fmt: skip
        dx, dy = f.mean_offset()
        if max(abs(dx), abs(dy)) > _CENTRE_TOLERANCE_M:
            centred = tuple((n, (o[0] - dx, o[1] - dy)) for n, o in f.offsets_m)
            f = dataclasses.replace(f, offsets_m=centred)
            note = (f"{where}: offsets re-centred by subtracting their mean ({dx:g}, {dy:g}) m "
                    "so they average to zero")  # fmt: skip
            _set(s, "notes", (*s.notes, note))
        phases.append(dataclasses.replace(phase, formation=f))
    _set(s, "phases", tuple(phases))


def formation_checked(value: Any, where: str) -> FormationConfig | None:
    """``value`` if it is a FormationConfig or None, else a ScenarioError naming ``where``."""
    if value is not None and not isinstance(value, FormationConfig):
        raise ScenarioError(where, value, "a formation table {shape, spacing_m} or {offsets_m}")
    return value
