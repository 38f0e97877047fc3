"""The waypoint route: constant speed per leg, turns within k ω_max, continuity, loops, and the
validation of routes that cannot be flown."""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest

from swarmpc.config.load import dump_scenario, parse_scenario
from swarmpc.config.mission import TURN_FRACTION
from swarmpc.core.reference import RouteError, WaypointsReference, make_reference
from swarmpc.errors import ScenarioError

SQUARE = ((0.0, 0.0), (20000.0, 0.0), (20000.0, 20000.0), (0.0, 20000.0))


def _kinematics(ref: WaypointsReference, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    p, h = ref.position(t), ref.heading(t)
    dt = t[1] - t[0]
    return np.hypot(*np.diff(p, axis=0).T) / dt, np.diff(h) / dt


@pytest.mark.parametrize("loop", [False, True])
def test_route_flies_each_leg_at_its_speed_and_turns_at_v_over_r(loop):
    speeds = (120.0, 150.0, 135.0, 140.0)[: 4 if loop else 3]
    radius = 4000.0
    ref = WaypointsReference(SQUARE, speeds, radius, loop)
    t = np.arange(0.0, 2 * ref.duration if loop else ref.duration + 50, 0.05)
    speed, yaw = _kinematics(ref, t)
    inside = np.isin(np.round(speed), np.round(speeds))  # finite differences of a constant speed
    assert inside.mean() > 0.995  # only the steps across a speed change differ
    assert np.abs(yaw).max() <= max(speeds) / radius * (1 + 1e-6)
    # Continuous position (no jump larger than the fastest leg's step) and heading.
    assert np.hypot(*np.diff(ref.position(t), axis=0).T).max() <= max(speeds) * 0.05 * 1.001
    # The heading matches the direction of motion.
    motion = np.arctan2(*np.diff(ref.position(t), axis=0).T[::-1])
    mismatch = np.angle(np.exp(1j * (motion - ref.heading(t[:-1] + 0.025))))
    assert np.abs(mismatch).max() < 1e-3


def test_route_passes_near_every_corner_and_runs_on_after_the_last_point():
    ref = WaypointsReference(SQUARE, (135.0,) * 3, 3000.0)
    assert np.allclose(ref.position(0.0), SQUARE[0])
    assert ref.heading(0.0) == 0.0
    end = ref.position(ref.duration)
    assert np.allclose(end, SQUARE[-1], atol=1e-6)
    later = ref.position(ref.duration + 10.0)
    assert np.allclose(later, (SQUARE[-1][0] - 1350.0, SQUARE[-1][1]), atol=1e-6)
    # A 90° corner is cut by R (1 - 1/√2)·√2 ... the route's closest approach is R(√2 - 1).
    t = np.arange(0.0, ref.duration, 0.5)
    gap = np.hypot(*(ref.position(t) - SQUARE[1]).T).min()
    assert gap == pytest.approx(3000.0 * (math.sqrt(2) - 1), rel=1e-3)
    before = ref.position(-10.0)  # times before 0 extend the first leg backwards
    assert np.allclose(before, (-1350.0, 0.0))


def test_a_loop_repeats():
    ref = WaypointsReference(SQUARE, (135.0,) * 4, 3000.0, loop=True)
    t = np.linspace(0.0, 300.0, 7)
    assert np.allclose(ref.position(t), ref.position(t + ref.duration))
    assert np.allclose(np.cos(ref.heading(t)), np.cos(ref.heading(t + 3 * ref.duration)))


def test_position_and_heading_broadcast_over_any_shape():
    ref = WaypointsReference(SQUARE, (135.0,) * 3, 3000.0)
    t = np.arange(12.0).reshape(3, 4) * 20.0
    assert ref.position(t).shape == (3, 4, 2)
    assert ref.heading(t).shape == (3, 4)
    assert np.allclose(ref.position(t)[1, 2], ref.position(float(t[1, 2])))


@pytest.mark.parametrize(
    ("points", "speeds", "radius", "loop", "fragment"),
    [
        (((0, 0),), (135.0,), 3000.0, False, "at least 2 points"),
        (((0, 0), (1, 0)), (135.0,), 3000.0, True, "at least 3 points"),
        (((0, 0), (0, 0), (5, 5)), (135.0, 135.0), 3000.0, False, "distinct consecutive"),
        (((0, 0), (5000, 0), (0, 0)), (135.0, 135.0), 300.0, False, "no turn back"),
        (((0, 0), (3000, 0), (3000, 3000)), (135.0, 135.0), 3500.0, False, "long enough"),
        (((0, 0), (3000, 0)), (135.0, 140.0), 3000.0, False, "one per leg"),
    ],
)
def test_routes_that_cannot_be_flown_are_refused(points, speeds, radius, loop, fragment):
    with pytest.raises(RouteError, match=fragment):
        WaypointsReference(points, speeds, radius, loop)


def _scenario(**reference) -> dict:
    return {
        "name": "route-v1",
        "simulation": {"steps": 10},
        "uav": [
            {"name": "a", "position_m": [0, 200], "heading_deg": 0, "speed_mps": 135},
            {"name": "b", "position_m": [0, -200], "heading_deg": 0, "speed_mps": 135},
        ],
        "communication": {"links": [["a", "b"]]},
        "reference": {"kind": "waypoints", **reference},
        "formation": {"shape": "line", "spacing_m": 400},
    }


def test_the_scenario_resolves_the_turn_radius_from_the_yaw_rate_limit_and_round_trips():
    s = parse_scenario(_scenario(points_m=[[0, 0], [30000, 0], [30000, 30000]], speed_mps=135))
    assert s.reference.speed_mps == (135.0, 135.0)
    assert s.reference.turn_radius_m == pytest.approx(135.0 / (TURN_FRACTION * 0.1))
    assert parse_scenario(tomllib.loads(dump_scenario(s))) == s
    ref = make_reference(s.reference)
    t = np.arange(0.0, 600.0, 0.5)
    assert np.abs(np.diff(ref.heading(t))).max() / 0.5 <= TURN_FRACTION * 0.1 * (1 + 1e-9)


@pytest.mark.parametrize(
    ("reference", "field", "fragment"),
    [
        ({"points_m": [[0, 0]], "speed_mps": 135}, "reference.points_m", "at least 2 points"),
        ({"points_m": [[0, 0], [9000, 0], [0, 0]], "speed_mps": 135}, "reference.points_m[2]",
         "not repeated"),
        ({"points_m": [[0, 0], [9000, 0]], "speed_mps": [135, 140]}, "reference.speed_mps",
         "one per leg"),
        ({"points_m": [[0, 0], [9000, 0]], "speed_mps": 300}, "reference.speed_mps",
         "inside limits.speed_mps"),
        ({"points_m": [[0, 0], [4000, 0], [4000, 4000], [0, 4000]], "speed_mps": 135},
         "reference.points_m",
         "long enough for their turns"),
        ({"points_m": [[0, 0], [40000, 0], [40000, 40000]], "speed_mps": 135,
          "turn_radius_m": 1000}, "reference.turn_radius_m", "at least 2700.0 m"),
    ],
)  # fmt: skip
def test_bad_routes_name_the_field(reference, field, fragment):
    with pytest.raises(ScenarioError) as info:
        parse_scenario(_scenario(**reference))
    assert info.value.field == field, str(info.value)
    assert fragment in str(info.value)


def test_validate_warns_when_a_turn_pushes_a_slot_outside_its_speed_box():
    from swarmpc.config.feasibility import check_setup

    data = _scenario(points_m=[[0, 0], [30000, 0], [30000, 30000]], speed_mps=135)
    data["formation"]["spacing_m"] = 3000  # slots 1.5 km each side; the turn's radius 2.7 km
    data["uav"][0]["position_m"], data["uav"][1]["position_m"] = [0, 1500], [0, -1500]
    warnings = [w for w in check_setup(parse_scenario(data)) if w.kind == "route_speed"]
    assert len(warnings) == 1
    assert "a 60.0 m/s outside [80, 200]" in warnings[0].message  # 135 (2700 - 1500) / 2700
    data["reference"]["turn_radius_m"] = 6000.0
    assert not [w for w in check_setup(parse_scenario(data)) if w.kind == "route_speed"]


def test_validate_warns_on_a_phase_formation_nearer_than_the_minimum():
    from swarmpc.config.feasibility import check_setup

    data = _scenario(points_m=[[0, 0], [30000, 0]], speed_mps=135)
    data["phase"] = [{"name": "tight", "start_s": 5.0,
                      "formation": {"shape": "column", "spacing_m": 60}}]  # fmt: skip
    found = [w.message for w in check_setup(parse_scenario(data)) if w.kind == "spacing"]
    assert found == ["spacing: in phase[0].formation the slots of a and b are 60.0 m apart, "
                     "below safety.min_separation_m = 100 m"]  # fmt: skip
