"""Saying when it failed: run tolerances (WARNING lines, --strict exit 3), set-up warnings from
``swarmpc validate``, and the ``swarmpc init`` template (SPEC section 10)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import tomli_w

from swarmpc.cli import main
from swarmpc.config.feasibility import check_setup, zone_turn_distance_m
from swarmpc.config.load import load_scenario, parse_scenario
from swarmpc.config.template import TEMPLATE
from swarmpc.io.checks import check_tolerances
from swarmpc.io.summary import read_summary


def two_uavs(**tables: Any) -> dict[str, Any]:
    """Two UAVs 300 m apart flying east; a short, cheap run."""
    data: dict[str, Any] = {
        "name": "checks-v1",
        "simulation": {"steps": 4},
        "uav": [
            {"name": "uav1", "position_m": [0, 150], "heading_deg": 0, "speed_mps": 135},
            {"name": "uav2", "position_m": [0, -150], "heading_deg": 0, "speed_mps": 135},
        ],
        "communication": {"topology": "chain"},
        "reference": {"kind": "line", "start_m": [0, 0], "heading_deg": 0, "speed_mps": 135},
        "formation": {"shape": "line", "spacing_m": 300},
        "mpc": {"horizon": 3, "kernel": "numpy"},
        "solver": {"population": 6, "iterations": 2},
    }
    data.update(tables)
    return data


def write(tmp_path: Path, data: dict[str, Any], name: str = "s.toml") -> Path:
    path = tmp_path / name
    path.write_text(tomli_w.dumps(data), encoding="utf-8")
    return path


def run(capsys, tmp_path, data, *flags):
    out = tmp_path / "out"
    code = main(
        ["-q", "run", str(write(tmp_path, data)), "--out", str(out), "--no-figures", *flags]
    )
    captured = capsys.readouterr()
    warnings = [line for line in captured.err.splitlines() if line.startswith("WARNING: ")]
    return code, warnings, out


def test_a_separation_violating_run_warns_and_exits_3_with_strict(tmp_path, capsys):
    data = two_uavs(safety={"min_separation_m": 1000})
    code, warnings, out = run(capsys, tmp_path, data)
    assert code == 0
    (line,) = (w for w in warnings if w.startswith("WARNING: separation: "))
    assert "uav1-uav2 came within" in line and "(minimum 1000 m) at t = " in line
    sep = read_summary(out).separation
    assert sep is not None and sep.steps_below == 5  # every recorded state, 4 steps + the end
    code, warnings, _ = run(capsys, tmp_path, data, "--strict", "--force")
    assert code == 3
    assert any(w.startswith("WARNING: separation: ") for w in warnings)


def test_a_zone_violating_run_warns_and_exits_3_with_strict(tmp_path, capsys):
    # 150 m straight ahead of uav1 with a 100 m radius: at 135 m/s it is inside within a step.
    data = two_uavs(no_fly_zone=[{"center_m": [150, 150], "radius_m": 100}])
    code, warnings, out = run(capsys, tmp_path, data, "--strict")
    assert code == 3
    (line,) = (w for w in warnings if w.startswith("WARNING: zone: "))
    assert "uav1 entered no_fly_zone[0] (centre [150, 150] m, radius 100 m) at t = 0.5 s" in line
    assert read_summary(out).no_fly_zones[0].violations > 0


def test_a_run_whose_formation_does_not_hold_warns_and_exits_3_with_strict(tmp_path, capsys):
    # Slots 300 m apart, the UAVs started 500 m apart: 4 steps cannot close the gap, while
    # the centre (between them) tracks the reference from the start.
    data = two_uavs(trigger={"tracking_m": 500}, metrics={"slot_m": 50})
    data["uav"][0]["position_m"], data["uav"][1]["position_m"] = [0, 250], [0, -250]
    code, warnings, out = run(capsys, tmp_path, data, "--strict")
    assert code == 3
    (line,) = warnings
    summary = read_summary(out)
    worst = max(e.max_last_quarter_m for e in summary.slots.values())
    assert worst > 50 and summary.slot_tolerance_m == 50
    assert line.startswith("WARNING: formation: uav")
    assert f"was up to {worst:.1f} m from its slot in the last quarter (t >= 1.5 s)" in line
    assert "beyond metrics.slot_m = 50 m; 2 of 2 UAVs beyond it" in line
    data["metrics"]["slot_m"] = worst + 1.0  # the same run within a wider tolerance
    code, warnings, _ = run(capsys, tmp_path, data, "--strict", "--force")
    assert (code, warnings) == (0, [])


def test_a_run_within_its_tolerances_has_no_warnings(tmp_path, capsys):
    # Start on the slots, tolerance wide: converged from the start, far apart, no zone.
    data = two_uavs(trigger={"tracking_m": 500})
    code, warnings, _ = run(capsys, tmp_path, data, "--strict")
    assert (code, warnings) == (0, [])


def test_tolerance_checks_name_what_and_when(tmp_path, capsys):
    # The reference runs 400 m to the side: 4 steps cannot bring the centre within 6 m.
    reference = {"kind": "line", "start_m": [0, 400], "heading_deg": 0, "speed_mps": 135}
    data = two_uavs(safety={"min_separation_m": 1000}, reference=reference)
    run(capsys, tmp_path, data)
    warnings = check_tolerances(read_summary(tmp_path / "out"))
    assert [w.kind for w in warnings] == ["convergence", "separation"]
    assert "never settled below 6 m (metrics.convergence_m)" in warnings[0].message
    assert warnings[1].time_s == 0.0


# --- before the run: swarmpc validate ----------------------------------------------------------


def kinds(data: dict[str, Any]) -> list[str]:
    return [w.kind for w in check_setup(parse_scenario(data))]


def test_spacing_below_the_minimum_separation_warns():
    assert kinds(two_uavs()) == []
    assert kinds(two_uavs(safety={"min_separation_m": 350})) == ["spacing", "start_separation"]
    moved = two_uavs(safety={"min_separation_m": 50})
    moved["uav"][1]["position_m"] = [0, 120]
    assert kinds(moved) == ["start_separation"]


def crossing(angle_deg: float, gap_m: float = 150.0) -> dict[str, Any]:
    """Two UAVs ``gap_m`` apart across the track, each turned ``angle_deg`` towards the other
    (negative: away), at 150 m/s, for 20 s."""
    data = two_uavs(simulation={"steps": 40})
    data["uav"][0].update(position_m=[0, gap_m / 2], heading_deg=-angle_deg, speed_mps=150)
    data["uav"][1].update(position_m=[0, -gap_m / 2], heading_deg=angle_deg, speed_mps=150)
    return data


def test_starts_on_converging_paths_warn_when_no_input_can_keep_them_apart():
    # 150 m apart, converging by 27 degrees in all: they meet in 1.1 s, the inputs can move
    # each at most about 9 m from its straight path by then (the earlier exploration's case).
    assert kinds(crossing(13.5)) == ["converging_starts"]
    (warning,) = check_setup(parse_scenario(crossing(13.5)))
    assert "uav1 and uav2 start 150.0 m apart" in warning.message
    assert "safety.min_separation_m = 100 m" in warning.message
    # Parallel, diverging, or converging slowly enough for the turn: no warning.
    assert kinds(crossing(0.0)) == kinds(crossing(-10.0)) == kinds(crossing(1.0)) == []
    # Starting nearer than the minimum is the start-separation warning alone.
    assert kinds(crossing(13.5, gap_m=90.0)) == ["start_separation"]


def test_the_converging_bound_holds_for_any_inputs():
    """b(t) bounds the displacement from the straight start path of the model's own rollout,
    for random inputs within the limits (bang-bang and uniform), so the warning is certain."""
    from swarmpc.core.model import UAVModel

    rng = np.random.default_rng(0)
    model = UAVModel(0.5, 80.0, 200.0)
    a, w = 5.0, 0.1
    steps = 80
    t = np.arange(1, steps + 1) * 0.5
    for v0 in (80.0, 140.0, 200.0):
        z0 = np.array([0.0, 0.0, 0.3, v0])
        controls = np.concatenate(
            (
                rng.choice([-1.0, 1.0], (300, steps, 2)) * [a, w],
                rng.uniform(-1.0, 1.0, (300, steps, 2)) * [a, w],
                np.tile([a, w], (1, steps, 1)),
                np.tile([-a, -w], (1, steps, 1)),
            )
        )
        path = model.rollout(np.broadcast_to(z0, (controls.shape[0], 4)), controls)
        straight = z0[:2] + v0 * t[:, None] * [np.cos(0.3), np.sin(0.3)]
        moved = np.hypot(*(path[:, 1:, :2] - straight).transpose(2, 0, 1))
        bound = (a + v0 * w) * t**2 / 2 + a * w * t**3 / 3
        assert np.all(moved <= bound + 1e-9), (v0, float((moved - bound).max()))
        assert moved.max() > 0.5 * bound[5]  # and it is not loose by orders of magnitude


def test_spacing_inside_the_separation_margin_warns():
    # Slots 300 m apart: the term acts within 290 + 25 m (margin resolved from the limits).
    assert kinds(two_uavs(safety={"min_separation_m": 290})) == ["spacing_margin"]
    assert kinds(two_uavs(safety={"min_separation_m": 290, "margin_m": 5})) == []
    assert kinds(two_uavs(safety={"min_separation_m": 270})) == []


def test_spacing_inside_an_aircrafts_keep_out_warns():
    # On an aircraft that may fly 50 m wide of its plan the keep-out between plans is
    # 200 + 25 + 2 x 50 = 325 m: slots 300 m apart cannot be held, and the warning says why.
    scenario = parse_scenario(two_uavs(safety={"min_separation_m": 200}))
    assert [w.kind for w in check_setup(scenario)] == []
    (warning,) = check_setup(scenario, plant_margin_m=50.0)
    assert warning.kind == "spacing_margin"
    assert "aircraft's keep-out of 325 m" in warning.message
    assert "tracking margin of 50 m" in warning.message
    assert [w.kind for w in check_setup(scenario, plant_margin_m=10.0)] == []  # 265 m < 300 m


def test_zone_look_ahead_warns_when_the_horizon_is_shorter_than_the_turn():
    # H = 10 at 0.5 s and 135 m/s looks 675 m ahead; the turn radius is 1350 m.
    zone = {"center_m": [30000, 0], "radius_m": 600, "safe_factor": 1.1}
    data = two_uavs(mpc={"horizon": 10, "block_steps": 1}, no_fly_zone=[zone])
    need = zone_turn_distance_m(600, 1350)
    assert 675 < need < 2700
    assert kinds(data) == ["zone_look_ahead"]
    (warning,) = check_setup(parse_scenario(data))
    assert f"must start turning {need:.0f} m before its edge (turn radius 1350 m)" in (
        warning.message
    )
    data["mpc"]["block_steps"] = 2  # blocks do not lengthen the look-ahead
    assert kinds(data) == ["zone_look_ahead"]
    data["mpc"] = {"horizon": 40, "block_steps": 4}  # the defaults: 2700 m
    assert kinds(data) == []


def test_the_paper_horizon_with_a_zone_on_the_path_warns_and_a_slot_in_a_zone_too():
    # The case: the template's old 10-step horizon with a 1500 m zone on the path.
    zone = {"center_m": [20000, 0], "radius_m": 1500}
    data = two_uavs(mpc={"horizon": 10, "block_steps": 1}, no_fly_zone=[zone])
    assert "zone_look_ahead" in kinds(data)
    # The reference ends (t = 2 s, 270 m on) inside a zone that the UAVs start outside of.
    data = two_uavs(no_fly_zone=[{"center_m": [1000, 0], "radius_m": 800}])
    assert "slot_in_zone" in kinds(data)


def test_turn_distance_is_the_tangent_geometry():
    # Turning on radius r from heading at the centre, the path circle just touches the zone.
    r, radius = 1000.0, 500.0
    d = zone_turn_distance_m(radius, r)
    centre_distance = math.hypot(radius + d, r)
    assert centre_distance == pytest.approx(radius + r)


def test_a_circle_whose_outer_slot_would_exceed_the_speed_limit_warns():
    circle = {"kind": "circle", "center_m": [0, 0], "radius_m": 2000, "speed_mps": 135,
              "clockwise": True, "start_angle_deg": 90}  # fmt: skip
    data = two_uavs(reference=circle, formation={"shape": "line", "spacing_m": 1000})
    data["uav"][0]["position_m"], data["uav"][1]["position_m"] = [0, 2500], [0, 1500]
    scenario = parse_scenario(data)
    # Slots 2500 m and 1500 m from the centre: 168.75 and 101.25 m/s, inside [80, 200].
    assert check_setup(scenario) == ()
    data["formation"]["spacing_m"] = 3000  # 3500 m and 500 m: 236.25 and 33.75 m/s
    outer, inner = check_setup(parse_scenario(data))
    assert "slot of uav1 is 3500 m from the circle's centre and must fly 236.2 m/s" in outer.message
    assert "uav2" in inner.message and "33.8 m/s" in inner.message


def test_a_slot_speed_near_an_end_of_the_speed_limits_warns():
    # The limits [80, 200] leave a 6 m/s margin (5 % of their width) at each end.
    circle = {"kind": "circle", "center_m": [0, 0], "radius_m": 2000, "speed_mps": 155,
              "clockwise": True, "start_angle_deg": 90}  # fmt: skip
    data = two_uavs(reference=circle, formation={"shape": "line", "spacing_m": 1000})
    data["uav"][0]["position_m"], data["uav"][1]["position_m"] = [0, 2500], [0, 1500]
    assert kinds(data) == []  # slots at 193.75 and 116.25 m/s
    circle["speed_mps"] = 156  # 195.0 m/s: 5 m/s from 200
    (warning,) = check_setup(parse_scenario(data))
    assert warning.kind == "speed_margin"
    assert "slot of uav1 is 2500 m from the circle's centre and must fly 195.0 m/s" in (
        warning.message
    )
    assert "within 5.0 m/s of 200 m/s" in warning.message
    circle["speed_mps"], data["formation"]["spacing_m"] = 100, 680  # inner slot 83 m/s
    data["uav"][0]["position_m"], data["uav"][1]["position_m"] = [0, 2340], [0, 1660]
    (warning,) = check_setup(parse_scenario(data))
    assert "slot of uav2 is 1660 m" in warning.message
    assert "83.0 m/s, within 3.0 m/s of 80 m/s" in warning.message
    line = two_uavs()
    line["reference"]["speed_mps"] = 195
    line["uav"][0]["speed_mps"] = line["uav"][1]["speed_mps"] = 195
    (warning,) = check_setup(parse_scenario(line))
    assert warning.message.startswith("speed margin: every slot flies the reference speed 195.0")
    line["reference"]["speed_mps"] = 193.9
    assert kinds(line) == []


def test_validate_prints_setup_warnings_and_still_exits_0(tmp_path, capsys):
    path = write(tmp_path, two_uavs(safety={"min_separation_m": 350}))
    assert main(["validate", str(path)]) == 0
    err = capsys.readouterr().err
    assert err.startswith("WARNING: spacing: the slots of uav1 and uav2 are 300.0 m apart")


# --- swarmpc init ------------------------------------------------------------------------------


def test_init_writes_a_template_that_validates_without_warnings(tmp_path, capsys):
    target = tmp_path / "mine.toml"
    assert main(["init", str(target)]) == 0
    assert target.read_text(encoding="utf-8") == TEMPLATE
    scenario = load_scenario(target)
    assert check_setup(scenario) == ()
    assert len(scenario.uavs) == 6 and scenario.solver.algorithm == "cgwo"
    assert "shape = " in TEMPLATE and "topology = " in TEMPLATE
    assert "[cost]" not in TEMPLATE and "[solver]" not in TEMPLATE
    assert main(["validate", str(target)]) == 0
    assert "WARNING" not in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == [target]  # no temporary file left


def test_init_never_overwrites(tmp_path, capsys):
    target = tmp_path / "mine.toml"
    target.write_text("keep me", encoding="utf-8")
    assert main(["init", str(target)]) == 2
    assert "exists" in capsys.readouterr().err
    assert target.read_text(encoding="utf-8") == "keep me"


def test_init_into_a_missing_folder_is_an_input_error(tmp_path, capsys):
    assert main(["init", str(tmp_path / "no" / "such" / "dir.toml")]) == 2
    assert capsys.readouterr().err.startswith("error: cannot write")
