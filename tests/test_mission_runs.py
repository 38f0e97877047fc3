"""Formations that change at a phase, and mixed fleets (per-UAV limits), in closed loop."""

from __future__ import annotations

import copy
import itertools

import numpy as np
import pytest

from swarmpc.config.load import dump_scenario, parse_scenario
from swarmpc.errors import ScenarioError
from swarmpc.io.write import series_of
from swarmpc.sim.build import build_setup
from swarmpc.sim.loop import simulate


def _data() -> dict:
    """Four UAVs in a line abreast at 300 m on a line east, turning into a vee at 5 s."""
    return {
        "name": "change-v1",
        "simulation": {"steps": 30},
        "swarm": {"count": 4, "start": "slots"},
        "communication": {"topology": "chain"},
        "reference": {"kind": "line", "start_m": [0, 0], "heading_deg": 0, "speed_mps": 135},
        "formation": {"shape": "line", "spacing_m": 300},
        "phase": [
            {"name": "line", "start_s": 0.0},
            {"name": "vee", "start_s": 5.0,
             "formation": {"shape": "vee", "spacing_m": 300, "vee_angle_deg": 40}},
        ],
        "mpc": {"kernel": "numpy", "horizon": 16},
        "solver": {"population": 12, "iterations": 8},
    }  # fmt: skip


def test_the_agents_targets_switch_at_the_phase_start():
    s = parse_scenario(_data())
    assert s.phases[1].formation is not None
    spec = build_setup(s).specs["uav2"]
    before, after = spec.targets(9), spec.targets(10)
    assert before is spec.targets(0)
    assert np.allclose(before.desired_distance, 300.0)
    # In the vee the links still join neighbours 300 m apart, but the bearings change.
    assert np.allclose(after.desired_distance, 300.0)
    assert not np.allclose(before.desired_bearing, after.desired_bearing)
    assert dict(after.slot_offsets) != dict(before.slot_offsets)


def test_a_phase_formation_round_trips_and_bad_ones_name_the_field():
    s = parse_scenario(_data())
    from tomllib import loads

    assert parse_scenario(loads(dump_scenario(s))) == s
    bad = _data()
    bad["phase"][1]["formation"] = {"offsets_m": {"uav1": [0, 0], "uav2": [0, 300]}}
    with pytest.raises(ScenarioError, match="missing uav3, uav4") as info:
        parse_scenario(bad)
    assert info.value.field == "phase[1].formation.offsets_m"
    bad["phase"][1]["formation"] = {"shape": "vee"}
    with pytest.raises(ScenarioError) as info:
        parse_scenario(bad)
    assert info.value.field == "phase[1].formation.spacing_m"
    bad["phase"][1]["formation"] = {"shape": "vee", "spacing_m": 300, "distance_band_m": 5}
    with pytest.raises(ScenarioError, match="bands hold in every phase"):
        parse_scenario(bad)


def test_the_run_flies_into_the_new_formation_and_keeps_the_separation():
    s = parse_scenario(_data())
    log = simulate(s)
    series = series_of(log)
    # The desired distances per step follow the schedule (the links are the same in both).
    assert np.allclose(series.desired_distance_series, 300.0)
    pos = log.states[:, :, :2]
    pairs = itertools.combinations(range(4), 2)
    gaps = [np.hypot(*(pos[:, i] - pos[:, j]).T).min() for i, j in pairs]
    assert min(gaps) >= s.safety.min_separation_m
    # After the change every UAV closes in on its vee slot (heading east: along = x - x_c).
    target = np.array([o[0] for _, o in s.phases[1].formation.offsets_m])  # along, m
    along = pos[:, :, 0] - pos[:, :, 0].mean(axis=1, keepdims=True)  # (T+1, A)
    error = np.abs(along - target).max(axis=1)
    assert error[10] > 50.0  # the line's slots are far from the vee's
    assert error[-1] < 0.5 * error[10]


def _fleet(limits: dict | None) -> dict:
    data = _data()
    data.pop("phase")
    uavs = parse_scenario(data).uavs
    data.pop("swarm")
    data["uav"] = [{"name": u.name, "position_m": list(u.position_m), "heading_deg": 0.0,
                    "speed_mps": 135.0} for u in uavs]  # fmt: skip
    data["uav"][1]["position_m"][0] += 150.0  # off its slot: it has to slow down
    if limits is not None:
        data["uav"][1]["limits"] = limits
    return data


def test_a_uav_with_the_scenarios_limits_flies_as_without_them():
    plain = simulate(parse_scenario(_fleet(None)))
    same = simulate(parse_scenario(_fleet({"speed_mps": [80.0, 200.0]})))
    assert np.array_equal(plain.states, same.states)


def test_a_uav_with_its_own_limits_keeps_them_and_the_others_do_not():
    s = parse_scenario(_fleet({"accel_mps2": [-1.0, 1.0], "speed_mps": [120.0, 150.0]}))
    assert s.uavs[1].limits.yaw_rate_radps == s.limits.yaw_rate_radps  # completed from [limits]
    log = simulate(s)
    assert np.abs(log.controls[:, 1, 0]).max() <= 1.0
    assert np.abs(log.controls[:, [0, 2, 3], 0]).max() > 1.0
    assert log.states[:, 1, 3].min() >= 120.0 and log.states[:, 1, 3].max() <= 150.0


def test_the_descent_on_the_violation_keeps_each_uav_in_its_own_input_box():
    from dataclasses import replace

    from swarmpc.control.agent import Agent
    from swarmpc.cost.constraints import INFEASIBLE
    from swarmpc.optimizers.base import OptimizeResult
    from swarmpc.sim.transport import _descend

    s = parse_scenario(_fleet({"accel_mps2": [-1.0, 1.0], "yaw_rate_radps": [-0.05, 0.05]}))
    setup = build_setup(s)
    agents = [Agent(setup.specs[n], setup.initial_states[k]) for k, n in enumerate(setup.names)]
    problems = [a.problem(0) for a in agents]
    # Results at the corner of the fleet's envelope, ranked as badly as can be: each descends.
    corner = np.asarray(setup.bounds.upper, dtype=float)
    worst = OptimizeResult(corner, INFEASIBLE + 1e11, 1, np.zeros(1), 0, "iterations")
    results = [replace(worst) for _ in agents]
    out = _descend(setup, list(setup.names), problems, results)
    assert setup.fleet is not None
    for name, r in zip(setup.names, out, strict=True):
        box = setup.fleet.group(name).bounds
        assert r.cost < worst.cost and r.evaluations > 1
        assert np.all(r.x >= box.lower) and np.all(r.x <= box.upper), name
    own = setup.fleet.group("uav2").bounds
    assert np.all(np.abs(out[1].x) <= np.abs(own.upper))  # inside the narrower box
    assert np.any(np.abs(out[0].x) > np.abs(own.upper))  # the others keep the wider one


@pytest.mark.parametrize(
    ("limits", "speed", "field", "fragment"),
    [
        ({"speed_mps": [140.0, 200.0]}, 135.0, "uav[1].speed_mps", "uav[1].limits.speed_mps"),
        ({"speed_mps": [80.0, 130.0]}, 120.0, "reference.speed_mps", "of uav2"),
        ({"accel_mps2": [1.0, 5.0]}, 135.0, "uav[1].limits.accel_mps2", ""),
        ({"top_speed": 3}, 135.0, "uav[1].limits.top_speed", "a key of"),
    ],
)
def test_infeasible_uav_limits_name_the_field(limits, speed, field, fragment):
    data = _fleet(limits)
    data["uav"][1]["speed_mps"] = speed
    with pytest.raises(ScenarioError) as info:
        parse_scenario(copy.deepcopy(data))
    assert info.value.field == field, str(info.value)
    assert fragment in str(info.value)


def test_per_uav_limits_round_trip_through_the_resolved_file():
    from tomllib import loads

    s = parse_scenario(_fleet({"accel_mps2": [-1.0, 1.0]}))
    text = dump_scenario(s)
    assert "[uav.limits]" in text
    again = parse_scenario(loads(text))
    assert again == s and again.uavs[1].limits.accel_mps2 == (-1.0, 1.0)
    assert again.uavs[0].limits is None


def test_the_shipped_mission_is_what_its_name_says_and_validate_is_quiet():
    from swarmpc.config.feasibility import check_setup
    from swarmpc.config.load import load_scenario

    s = load_scenario("mission20-waypoints-line-vee-v1")
    assert len(s.uavs) == 20 and s.notes[0].startswith("uav: generated from [swarm]")
    assert s.reference.kind == "waypoints" and len(s.reference.points_m) >= 4
    changes = [p for p in s.phases if p.formation is not None]
    assert len(changes) == 1 and "shape = 'vee'" in s.notes[3]
    assert len(s.no_fly_zones) == 1
    assert check_setup(s) == ()
