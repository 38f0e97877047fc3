"""Closed loops past polygonal and moving no-fly zones: a formation passes a concave polygon
on its path and a zone that drifts across it without entering either; the summary, the checks
and validate's start check see polygons and moving zones."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from swarmpc.config.load import parse_scenario
from swarmpc.errors import ScenarioError
from swarmpc.io.metrics import zone_metrics
from swarmpc.sim.loop import simulate

# A chevron pointing west (concave: its notch opens east), across the track 1.5 km ahead.
CHEVRON = [[1500, -100], [2300, -700], [2500, -500], [1900, 0], [2500, 500], [2300, 700]]


def scenario(**tables: Any) -> dict[str, Any]:
    """Three UAVs in a line abreast 200 m apart flying east at 135 m/s, defaults otherwise."""
    data: dict[str, Any] = {
        "name": "zone-runs-v1",
        "simulation": {"steps": 120},
        "uav": [
            {"name": f"uav{k}", "position_m": [0, 200 * (k - 1)], "heading_deg": 0,
             "speed_mps": 135}
            for k in range(3)
        ],
        "communication": {"topology": "chain"},
        "reference": {"kind": "line", "start_m": [0, 0], "heading_deg": 0, "speed_mps": 135},
        "formation": {"shape": "line", "spacing_m": 200},
    }
    data.update(tables)
    return data


def entries(log: Any) -> tuple[int, float]:
    """UAV-steps inside any zone and the closest approach to a zone edge (m) of a run."""
    metrics = zone_metrics(log.scenario, log)
    return sum(z.violations for z in metrics), min(z.min_clearance_m for z in metrics)


@pytest.mark.slow  # about 4 s: two closed loops of 60 and 80 s with the default solver
def test_a_formation_passes_a_concave_polygon_and_a_moving_zone_without_entering():
    log = simulate(parse_scenario(scenario(no_fly_zone=[{"polygon_m": CHEVRON}])))
    inside, clearance = entries(log)
    assert inside == 0 and clearance >= 0.0
    # the zone was on the way: the reference (and the middle UAV's slot) runs through it
    zone = log.scenario.no_fly_zones[0]
    track = np.stack((np.linspace(0.0, 8000.0, 801), np.zeros(801)), axis=-1)
    assert zone.signed_distance_m(track).max() > 100.0
    # a circle of 200 m drifting south at 20 m/s from 1.6 km north of the track: at t = 60 s,
    # when the formation would reach x = 8 km, it is on the track
    moving = {"center_m": [8000, 1200], "radius_m": 200, "velocity_mps": [0, -20]}
    log = simulate(parse_scenario(scenario(no_fly_zone=[moving], simulation={"steps": 160})))
    inside, clearance = entries(log)
    assert inside == 0 and clearance >= 0.0
    positions = log.states[:, :, :2]
    times = np.arange(positions.shape[0])[:, None] * log.scenario.simulation.dt_s
    static = log.scenario.no_fly_zones[0].signed_distance_m(positions, 0.0 * times)
    moved = log.scenario.no_fly_zones[0].signed_distance_m(positions, times)
    # where the zone was at each step mattered: its place at t = 0 was far from every UAV
    assert static.max() < -500.0 and moved.max() > -log.scenario.no_fly_zones[0].ring_m


def test_a_start_inside_a_polygon_is_refused_naming_the_uav():
    with pytest.raises(ScenarioError, match=r"uav\[1\].position_m.*no_fly_zone\[0\]"):
        parse_scenario(scenario(no_fly_zone=[{"polygon_m": [[-50, -50], [50, -50], [0, 50]]}]))
    # inside the chevron's notch is outside the zone
    notch = [[p[0] - 2200, p[1]] for p in CHEVRON]
    parse_scenario(scenario(no_fly_zone=[{"polygon_m": notch}]))


@pytest.mark.parametrize(
    ("zone", "field", "expected"),
    [
        ({"polygon_m": [[0, 9000], [900, 9900], [900, 9000], [0, 9900]]},
         "no_fly_zone[0].polygon_m", "a simple polygon"),
        ({"polygon_m": [[0, 9000], [900, 9000]]}, "no_fly_zone[0].polygon_m", "at least 3"),
        ({"polygon_m": [[0, 9000], [900, "x"], [0, 9900]]}, "no_fly_zone[0].polygon_m[1]",
         "finite numbers"),
        ({"polygon_m": [[0, 9000], [900, 9000], [0, 9900]], "center_m": [0, 9000]},
         "no_fly_zone[0].center_m", "not both"),
        ({"center_m": [0, 9000], "radius_m": 100, "velocity_mps": [1e9, 0]},
         "no_fly_zone[0].velocity_mps", "within"),
        ({"center_m": [0, 9000]}, "no_fly_zone[0].radius_m", "required"),
    ],
)  # fmt: skip
def test_a_bad_zone_is_one_message_naming_the_field_and_exit_2(tmp_path, capsys, zone, field,
                                                               expected):  # fmt: skip
    import tomli_w

    from swarmpc.cli import main

    path = tmp_path / "s.toml"
    path.write_text(tomli_w.dumps(scenario(no_fly_zone=[zone])), encoding="utf-8")
    assert main(["validate", str(path)]) == 2
    err = capsys.readouterr().err
    assert field in err and expected in err and "Traceback" not in err


def test_validate_warns_of_a_zone_faster_than_the_uavs_and_a_moving_zone_over_an_end_slot():
    from swarmpc.config.feasibility import check_setup

    # 120 steps of 0.5 s: at t = 60 s the reference is at x = 8.1 km; a zone starting 2.4 km
    # north of there drifting south at 40 m/s sits on the end slots then.
    fast = {"center_m": [8100, 2400], "radius_m": 300, "velocity_mps": [0, -40]}
    kinds = {w.kind for w in check_setup(parse_scenario(scenario(no_fly_zone=[fast])))}
    assert "slot_in_zone" in kinds and "zone_speed" not in kinds
    faster = {"center_m": [8100, 90000], "radius_m": 300, "velocity_mps": [0, -250]}
    warnings = check_setup(parse_scenario(scenario(no_fly_zone=[faster])))
    (speed,) = [w for w in warnings if w.kind == "zone_speed"]
    assert "no_fly_zone[0] moves at 250 m/s" in speed.message
