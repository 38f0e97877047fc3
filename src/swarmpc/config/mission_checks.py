"""Warnings before a run for the mission fields (``swarmpc validate``, with
:mod:`swarmpc.config.feasibility`'s):

- **route speeds**: on a waypoint route's turns of radius R the slot ``left`` of the centre line
  flies ``v (R − left) / R`` (left turns; ``+`` for right turns): a slot whose speed leaves its
  UAV's speed box on some turn cannot be held through it.
- **phase spacing**: a phase's formation has two slots nearer than
  ``safety.min_separation_m`` (as the spacing check of ``[formation]``).
"""

from __future__ import annotations

from swarmpc.config.generators import closest_pair
from swarmpc.config.mission import uav_limits
from swarmpc.config.schema import Scenario
from swarmpc.config.tables import FormationConfig, WaypointsReferenceConfig
from swarmpc.core.reference import WaypointsReference, make_reference

Warning_ = tuple[str, str]  # (kind, message): feasibility makes them SetupWarnings

__all__ = ["mission_warnings"]


def mission_warnings(s: Scenario) -> list[Warning_]:
    """The route-speed and phase-spacing warnings of ``s`` as (kind, message), empty when none
    applies."""
    return [*_route_speeds(s), *_phase_spacing(s)]


def _formations(s: Scenario) -> list[tuple[str, FormationConfig]]:
    out = [("formation", s.formation)]
    out += [(f"phase[{k}].formation", p.formation) for k, p in enumerate(s.phases) if p.formation]
    return out


def _route_speeds(s: Scenario) -> list[Warning_]:
    ref = s.reference
    if not isinstance(ref, WaypointsReferenceConfig) or ref.turn_radius_m is None:
        return []
    route = make_reference(ref)
    turns = route.turns() if isinstance(route, WaypointsReference) else []
    if not turns:
        return []
    radius = ref.turn_radius_m
    out = []
    limits = dict(zip(s.uav_names, uav_limits(s), strict=True))
    for where, formation in _formations(s):
        bad = []  # (how far outside, name, speed, box)
        for name, (_, left) in formation.offsets_m:
            low, high = limits[name].speed_mps
            speeds = [v * (radius - sign * left) / radius for sign, v in turns]
            worst = max(speeds, key=lambda v: max(low - v, v - high))
            if not low <= worst <= high:
                bad.append((max(low - worst, worst - high), name, worst, (low, high)))
        if bad:
            bad.sort(reverse=True)
            shown = ", ".join(f"{n} {v:.1f} m/s outside [{lo:g}, {hi:g}]"
                              for _, n, v, (lo, hi) in bad[:3])  # fmt: skip
            out.append((
                "route_speed",
                f"route speed: on the turns of reference.turn_radius_m = {radius:g} m, "
                f"{len(bad)} slot(s) of {where} must fly outside their speed box ({shown}): "
                "widen the turns (reference.turn_radius_m) or narrow the formation"))  # fmt: skip
    return out


def _phase_spacing(s: Scenario) -> list[Warning_]:
    minimum = s.safety.min_separation_m
    out = []
    for where, formation in _formations(s)[1:]:
        closest = closest_pair([o for _, o in formation.offsets_m])
        if closest is not None and closest[0] < minimum:
            d, i, j = closest
            a, b = formation.offsets_m[i][0], formation.offsets_m[j][0]
            out.append((
                "spacing",
                f"spacing: in {where} the slots of {a} and {b} are {d:.1f} m apart, below "
                f"safety.min_separation_m = {minimum:g} m"))  # fmt: skip
    return out


