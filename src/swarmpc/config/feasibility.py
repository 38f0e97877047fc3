"""Warnings before a run: set-ups that validate but cannot work as asked (``swarmpc validate``).

Each check is cheap (geometry only, no simulation) and returns :class:`SetupWarning` records;
the CLI prints them as ``WARNING:`` lines. They are necessary conditions: a set-up that passes
them can still fail, one that fails them will.

- **spacing**: the two closest formation slots are nearer than ``safety.min_separation_m``, so
  holding the formation means breaking the separation.
- **spacing margin**: the two closest slots are at least ``min_separation_m`` but less than
  ``min_separation_m + margin_m`` apart, so the separation term pushes against the formation;
  on a JSBSim aircraft, less than the keep-out between plans, which adds the aircraft's
  tracking margin twice (the slots cannot be held).
- **start separation**: two UAVs start nearer than ``safety.min_separation_m``.
- **converging starts**: two UAVs start apart but on paths that bring them nearer than
  ``min_separation_m`` whatever they do. A UAV's displacement from its straight start path at
  its start speed v₀ is at most ``b(t) = (a + v₀ ω) t²/2 + a ω t³/3`` after t seconds, with
  a and ω the largest magnitudes of ``limits.accel_mps2`` and ``limits.yaw_rate_radps``
  (|Δ(v e(θ))| ≤ |Δv| + v |Δθ|, integrated). If for some t in the run (at most
  :data:`CONVERGE_HORIZON_S`) the straight paths' distance plus both bounds is below the
  minimum, the pair is certain to come nearer than it.
- **zone look-ahead**: a UAV flying straight at a zone must turn before it. Flying at the cruise
  speed v (the fastest of the reference speed and the UAVs' start speeds) its tightest turn
  has radius r = v / ω_max. Turning away at once from heading straight at the centre of a zone
  of radius R, it misses the zone only if it starts turning at least
  ``D = sqrt(R² + 2 R r) − R`` before the zone's edge. A plan that enters a zone is refused
  (a constraint) only once the end of its horizon reaches the edge, ``L = horizon · dt_s · v``
  before it; the safe ring's approach term acts earlier but is a cost the formation's pull can
  outweigh. The check warns when ``L < D`` (the paper's 10-step horizon at 135 m/s sees 675 m
  ahead, against the 1010 m a 1500 m zone needs).
- **zone speed**: a moving zone at least as fast as the UAVs' top speed.
- **slot in a zone**: a UAV starts inside a zone, or a formation slot is inside a zone at the
  end of the run (where the reference leaves it), so the formation cannot end in its shape.
- **circle speeds**: on a circle reference the slots off the centre line fly faster (outside)
  or slower (inside) than the reference: slot speed ``v · ρ / R_c`` with ρ the slot's distance
  from the circle's centre; a slot whose speed is outside ``limits.speed_mps``, or a circle
  needing a yaw rate ``v / R_c`` beyond ``limits.yaw_rate_radps``, cannot be held.
- **speed margin**: a slot (on a line, every slot flies the reference speed) whose speed is
  inside ``limits.speed_mps`` but less than :data:`SPEED_MARGIN` of its width from an end of
  it: a UAV behind (or ahead of) such a slot has almost no speed left to catch up, so the
  formation may never converge. Not a necessary condition: a warning that the set-up has no
  room. (A 15-UAV V on a circle whose outer slot had to fly 198.2 m/s under a 200 m/s limit
  never converged; with a 230 m/s limit the same file converged by 54 s.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from swarmpc.config.generators import closest_pair
from swarmpc.config.mission import reference_speeds
from swarmpc.config.mission_checks import mission_warnings
from swarmpc.config.schema import CircleReferenceConfig, LineReferenceConfig, Scenario

__all__ = [
    "CONVERGE_HORIZON_S", "SPEED_MARGIN", "SetupWarning", "check_setup", "cruise_speed",
    "look_ahead_m", "zone_turn_distance_m",
]  # fmt: skip

#: Fraction of the width of ``limits.speed_mps`` a slot's speed must keep from either end of it.
SPEED_MARGIN = 0.05

#: How far ahead (s) the converging-starts check looks: its bound grows as t², so a pair it
#: could flag later than this is far apart at the start.
CONVERGE_HORIZON_S = 60.0


@dataclass(frozen=True)
class SetupWarning:
    """A set-up problem: ``kind`` (``spacing``, ``spacing_margin``, ``start_separation``,
    ``converging_starts``, ``zone_look_ahead``, ``zone_speed``, ``slot_in_zone``, ``circle_speed``,
    ``speed_margin``, ``route_speed``) and a
    one-line ``message`` naming the fields and numbers."""

    kind: str
    message: str


def cruise_speed(s: Scenario) -> float:
    """The speed v (m/s) the checks assume: the reference speed or the fastest start speed."""
    speeds = [u.speed_mps for u in s.uavs]
    return max([*speeds, *reference_speeds(s.reference)])


def look_ahead_m(s: Scenario, speed_mps: float) -> float:
    """How far ahead the local problem sees (m): ``horizon · dt_s · v`` (the horizon counts
    steps, whatever the blocks its decisions are held over)."""
    return s.mpc.horizon * s.simulation.dt_s * speed_mps


def zone_turn_distance_m(radius_m: float, turn_radius_m: float) -> float:
    """Distance before a zone's edge (m) at which a UAV heading at its centre must start a
    turn of radius ``turn_radius_m`` to miss it: ``sqrt(R² + 2 R r) − R``."""
    return math.sqrt(radius_m**2 + 2.0 * radius_m * turn_radius_m) - radius_m


def _spacing(s: Scenario, plant_margin_m: float = 0.0) -> list[SetupWarning]:
    minimum = s.safety.min_separation_m
    out = []
    slots = [o for _, o in s.formation.offsets_m]
    closest = closest_pair(slots)
    reach = s.safety.term_distance_m
    aircraft = reach > 0.0 and plant_margin_m > 0.0
    if aircraft:
        reach += 2.0 * plant_margin_m
    if closest is not None and closest[0] < max(minimum, reach):
        d, i, j = closest
        a, b = s.formation.offsets_m[i][0], s.formation.offsets_m[j][0]
        if d < minimum:
            kind, why = "spacing", (
                f"below safety.min_separation_m = {minimum:g} m: the formation cannot be held "
                "without breaking the separation"
            )
        elif aircraft:
            kind, why = "spacing_margin", (
                f"inside the aircraft's keep-out of {reach:g} m (safety.min_separation_m + "
                f"safety.margin_m + twice the plant's tracking margin of {plant_margin_m:g} m): "
                "the separation constraint keeps them off their slots"
            )
        else:
            kind, why = "spacing_margin", (
                "inside the separation term's reach safety.min_separation_m + "
                f"safety.margin_m = {reach:g} m: the term pushes them off their slots"
            )
        out.append(
            SetupWarning(kind, f"spacing: the slots of {a} and {b} are {d:.1f} m apart, {why}")
        )
    starts = closest_pair([u.position_m for u in s.uavs])
    if starts is not None and starts[0] < minimum:
        d, i, j = starts
        out.append(
            SetupWarning(
                "start_separation",
                f"start separation: {s.uavs[i].name} and {s.uavs[j].name} start {d:.1f} m "
                f"apart, below safety.min_separation_m = {minimum:g} m",
            )
        )
    return out + _converging(s)


def _converging(s: Scenario) -> list[SetupWarning]:
    """The ``converging_starts`` warnings (module docstring); one per UAV pair, at most 5 (and a
    count of the others)."""
    minimum = s.safety.min_separation_m
    if minimum <= 0.0 or len(s.uavs) < 2:
        return []
    dt = s.simulation.dt_s
    t = np.arange(1, int(min(CONVERGE_HORIZON_S, s.simulation.steps * dt) / dt) + 1) * dt
    if t.size == 0:  # a first step after the horizon (dt_s > 60 s): nothing to look at
        return []
    accel = max(abs(a) for a in s.limits.accel_mps2)
    omega = max(abs(w) for w in s.limits.yaw_rate_radps)
    p = np.array([u.position_m for u in s.uavs], dtype=float)
    speed = np.array([u.speed_mps for u in s.uavs], dtype=float)
    heading = np.radians([u.heading_deg for u in s.uavs])
    v = speed[:, None] * np.stack((np.cos(heading), np.sin(heading)), axis=1)
    i, j = np.triu_indices(len(s.uavs), 1)
    r0, u = p[j] - p[i], v[j] - v[i]
    start = np.hypot(r0[:, 0], r0[:, 1])
    keep = start >= minimum  # nearer at the start: the start-separation warning
    i, j, r0, u = i[keep], j[keep], r0[keep], u[keep]

    def bound(v0: np.ndarray) -> np.ndarray:  # (pairs, T): b(t) of the module docstring
        return (accel + v0[:, None] * omega) * t**2 / 2 + accel * omega * t**3 / 3

    rel = r0[:, None, :] + u[:, None, :] * t[None, :, None]
    upper = np.hypot(rel[..., 0], rel[..., 1]) + bound(speed[i]) + bound(speed[j])
    worst = upper.argmin(axis=1)
    nearest = upper[np.arange(len(i)), worst]
    flagged = np.flatnonzero(nearest < minimum)
    flagged = flagged[np.argsort(nearest[flagged], kind="stable")]
    out = []
    for k in flagged[:5]:
        a, b = s.uavs[i[k]], s.uavs[j[k]]
        d0 = float(np.hypot(*r0[k]))
        out.append(
            SetupWarning(
                "converging_starts",
                f"converging starts: {a.name} and {b.name} start {d0:.1f} m apart on paths "
                f"that bring them within {nearest[k]:.1f} m of each other by t = "
                f"{t[worst[k]]:.1f} s whatever they do (limits.accel_mps2, "
                f"limits.yaw_rate_radps), below safety.min_separation_m = {minimum:g} m",
            )
        )
    if len(flagged) > 5:
        out.append(
            SetupWarning(
                "converging_starts",
                f"converging starts: {len(flagged) - 5} more pairs of UAVs like these",
            )
        )
    return out


def _zones(s: Scenario) -> list[SetupWarning]:
    v = cruise_speed(s)
    omega = max(abs(w) for w in s.limits.yaw_rate_radps)
    turn = v / omega
    ahead = look_ahead_m(s, v)
    out = []
    for k, z in enumerate(s.no_fly_zones):
        # A polygon as its enclosing circle: the larger the circle, the longer the turn.
        need = zone_turn_distance_m(z.outer_radius_m, turn)
        if ahead < need:
            out.append(
                SetupWarning(
                    "zone_look_ahead",
                    f"zone look-ahead: plans see {ahead:.0f} m ahead (mpc.horizon "
                    f"{s.mpc.horizon} x {s.simulation.dt_s:g} s x {v:g} m/s), but a UAV heading "
                    f"at no_fly_zone[{k}] must start turning {need:.0f} m before its edge (turn "
                    f"radius {turn:.0f} m); raise mpc.horizon to at least "
                    f"{math.ceil(need / (s.simulation.dt_s * v))}",
                )
            )
        speed = math.hypot(*z.velocity_mps)
        top = s.limits.speed_mps[1]
        if speed >= top:
            out.append(
                SetupWarning(
                    "zone_speed",
                    f"zone speed: no_fly_zone[{k}] moves at {speed:g} m/s, not slower than the "
                    f"UAVs' top speed limits.speed_mps[1] = {top:g} m/s: it can catch a UAV "
                    "that cannot outrun it",
                )
            )
    return out + _slots_in_zones(s)


def _slots_in_zones(s: Scenario) -> list[SetupWarning]:
    """``slot_in_zone``: a start inside a zone, or a slot inside one at the end of the run."""
    from swarmpc.core.reference import make_reference

    if not s.no_fly_zones:
        return []
    out = []
    end = s.simulation.steps * s.simulation.dt_s
    reference = make_reference(s.reference)
    centre = reference.position(np.array([end]))[0]
    heading = float(reference.heading(np.array([end]))[0])
    c, n = np.array([math.cos(heading), math.sin(heading)]), np.array(
        [-math.sin(heading), math.cos(heading)]
    )
    for k, z in enumerate(s.no_fly_zones):
        for u in s.uavs:
            if z.signed_distance_m(u.position_m) > 0.0:
                out.append(SetupWarning(
                    "slot_in_zone", f"slot in a zone: {u.name} starts inside no_fly_zone[{k}]"
                ))  # fmt: skip
        for name, (along, left) in s.formation.offsets_m:
            slot = centre + along * c + left * n
            if z.signed_distance_m(slot, end) > 0.0:
                out.append(SetupWarning(
                    "slot_in_zone",
                    f"slot in a zone: the slot of {name} is inside no_fly_zone[{k}] at the end "
                    f"of the run (t = {end:g} s): the formation cannot end in its shape",
                ))  # fmt: skip
    return out


def _speed_margin(s: Scenario, subject: str, speed: float) -> list[SetupWarning]:
    """A ``speed_margin`` warning when ``speed`` is inside the limits but near an end of them;
    ``subject`` opens the message (what must fly ``speed``)."""
    low, high = s.limits.speed_mps
    room = SPEED_MARGIN * (high - low)
    if not low <= speed <= high or low + room <= speed <= high - room:
        return []
    end, gap = (high, high - speed) if high - speed < speed - low else (low, speed - low)
    return [
        SetupWarning(
            "speed_margin",
            f"speed margin: {subject} {speed:.1f} m/s, within {gap:.1f} m/s of {end:g} m/s, an "
            f"end of limits.speed_mps [{low:g}, {high:g}] (less than {SPEED_MARGIN:.0%} of its "
            "width): a UAV off its slot has almost no speed left to catch up, and the formation "
            "may never converge; widen limits.speed_mps or change reference.speed_mps",
        )
    ]


def _line(s: Scenario) -> list[SetupWarning]:
    if not isinstance(s.reference, LineReferenceConfig):
        return []
    return _speed_margin(s, "every slot flies the reference speed", s.reference.speed_mps)


def _circle(s: Scenario) -> list[SetupWarning]:
    ref = s.reference
    if not isinstance(ref, CircleReferenceConfig):
        return []
    out = []
    low, high = s.limits.speed_mps
    omega = max(abs(w) for w in s.limits.yaw_rate_radps)
    if ref.speed_mps / ref.radius_m > omega:
        out.append(
            SetupWarning(
                "circle_speed",
                f"circle: flying reference.radius_m = {ref.radius_m:g} m at {ref.speed_mps:g} m/s "
                f"needs a yaw rate of {ref.speed_mps / ref.radius_m:.4f} rad/s, beyond "
                f"limits.yaw_rate_radps ({omega:g})",
            )
        )
    # The centre of a clockwise circle lies to the right of the heading: a left offset is outside.
    side = 1.0 if ref.clockwise else -1.0
    for name, (along, left) in s.formation.offsets_m:
        rho = math.hypot(ref.radius_m + side * left, along)
        speed = ref.speed_mps * rho / ref.radius_m
        if not low <= speed <= high:
            out.append(
                SetupWarning(
                    "circle_speed",
                    f"circle: the slot of {name} is {rho:.0f} m from the circle's centre and "
                    f"must fly {speed:.1f} m/s, outside limits.speed_mps [{low:g}, {high:g}]",
                )
            )
        subject = f"the slot of {name} is {rho:.0f} m from the circle's centre and must fly"
        out += _speed_margin(s, subject, speed)
    return out


def check_setup(s: Scenario, plant_margin_m: float = 0.0) -> tuple[SetupWarning, ...]:
    """Every set-up warning of scenario ``s`` (empty when none applies).

    ``plant_margin_m``: how far the plant may fly wide of its plan (m; the JSBSim aircraft's
    tracking margin, :func:`swarmpc.plant.build.tracking_margin`, which this layer cannot
    see): the keep-out between two plans adds it twice, so slots closer than that are
    warned of."""
    mission = [SetupWarning(kind, message) for kind, message in mission_warnings(s)]
    return (*_spacing(s, plant_margin_m), *_zones(s), *_line(s), *_circle(s), *mission)
