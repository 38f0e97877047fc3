"""The JSBSim plant: the f16 under the autopilot follows steps of speed and yaw rate and holds
its altitude without sideslip (the gains of ``swarmpc.plant.autopilot``); a run flies it and
logs its extra states; an aircraft that cannot follow stops the run, naming UAV and step, and the
run folder is still written."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

pytest.importorskip("jsbsim")

from swarmpc.cli import main
from swarmpc.config.load import load_scenario
from swarmpc.io.read import RunData
from swarmpc.plant import jsbsim_plant
from swarmpc.plant.base import PlantFailure
from swarmpc.plant.jsbsim_plant import JSBSimPlant
from swarmpc.sim.loop import simulate

DT = 0.5


def fly(commands: list[tuple[float, float]], speed: float = 135.0) -> tuple[np.ndarray, ...]:
    """Fly one f16 through ``commands`` (one per 0.5 s step); states (T+1, 4), extras."""
    plant = JSBSimPlant(["a"], "f16", 914.4, 120, DT, (80.0, 200.0))
    plant.reset(np.array([[0.0, 0.0, 0.0, speed]]))
    states, extras = [plant.state()[0]], [plant.extras()[0]]
    for t, u in enumerate(commands):
        plant.step(t, np.array([u]))
        states.append(plant.state()[0])
        extras.append(plant.extras()[0])
    return np.array(states), np.array(extras)


def test_trimmed_start_is_the_scenario_state() -> None:
    states, extras = fly([(0.0, 0.0)] * 4)
    assert np.allclose(states[0], [0.0, 0.0, 0.0, 135.0], atol=1e-6)
    assert np.allclose(states[-1, 2:], [0.0, 135.0], atol=0.05)  # level, straight, same speed
    assert abs(extras[-1, 0] - 914.4) < 2.0


def test_speed_step_response() -> None:
    # +2 m/s² for 5 s asks 10 m/s more; the speed loop gets there within 1 m/s in 10 s more.
    states, _ = fly([(2.0, 0.0)] * 10 + [(0.0, 0.0)] * 20)
    assert abs(states[-1, 3] - 145.0) < 1.0
    assert abs(states[10, 3] - 145.0) < 4.0  # mostly achieved by the end of the ramp


def test_yaw_rate_step_response_holds_altitude_and_no_sideslip() -> None:
    states, extras = fly([(0.0, 0.05)] * 40)
    achieved = np.diff(states[:, 2]) / DT
    assert abs(achieved[-10:].mean() - 0.05) < 0.003  # the steady turn rate is the command
    assert achieved[4] > 0.03  # most of it within 2.5 s
    bank = np.degrees(np.arctan(135.0 * 0.05 / 9.80665))
    assert abs(-extras[-1, 2] - bank) < 5.0  # a left turn banks left, as tan φ = v ω / g
    assert np.max(np.abs(extras[:, 0] - 914.4)) < 30.0  # altitude hold through the roll-in
    assert np.max(np.abs(extras[:, 4])) < 3.0  # sideslip (deg)


def test_a_run_on_jsbsim_logs_the_aircraft(tmp_path) -> None:
    scenario = load_scenario(
        "example1-circle-cgwo-v1",
        ['plant.model="jsbsim"', "simulation.steps=8", "solver.population=8",
         "solver.iterations=4"],
    )  # fmt: skip
    code = main(["-q", "run", "example1-circle-cgwo-v1", "--out", str(tmp_path / "run"),
                 "--no-figures", "--set", 'plant.model="jsbsim"', "--set", "simulation.steps=8",
                 "--set", "solver.population=8", "--set", "solver.iterations=4"])  # fmt: skip
    assert code == 0
    run = RunData.load(tmp_path / "run")
    for column in ("altitude_m", "bank_deg", "throttle", "achieved_yaw_rate_radps"):
        assert column in run.plant_columns
    again = simulate(scenario)  # deterministic: the same seed flies the same
    assert np.array_equal(again.states[:-1, :, :2], run.positions)


def test_an_aircraft_that_cannot_follow_stops_the_run(tmp_path, monkeypatch, capsys) -> None:
    frame = jsbsim_plant.AIRFRAMES["f16"]
    monkeypatch.setitem(
        jsbsim_plant.AIRFRAMES, "f16", dataclasses.replace(frame, altitude_band_m=3.0)
    )
    args = ["-q", "run", "example1-circle-cgwo-v1", "--out", str(tmp_path / "run"),
            "--no-figures", "--set", 'plant.model="jsbsim"', "--set", "simulation.steps=40",
            "--set", "solver.population=8", "--set", "solver.iterations=4"]  # fmt: skip
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "could not follow its commands at step" in err and "left its altitude" in err
    assert "holds its first" in err
    run = RunData.load(tmp_path / "run")  # the steps before the failure, a readable folder
    assert 0 < run.steps < 40
    with pytest.raises(PlantFailure, match=r"uav\d"):
        simulate(load_scenario("example1-circle-cgwo-v1",
                               ['plant.model="jsbsim"', "simulation.steps=40",
                                "solver.population=8", "solver.iterations=4"]))  # fmt: skip


def test_the_networked_world_flies_the_same_aircraft() -> None:
    pytest.importorskip("zenoh")
    from swarmpc.sim.world import run_networked

    scenario = load_scenario(
        "example1-circle-cgwo-v1",
        ['plant.model="jsbsim"', "simulation.steps=5", "solver.population=8",
         "solver.iterations=4"],
    )  # fmt: skip
    local, networked = simulate(scenario), run_networked(scenario)
    assert np.array_equal(networked.states, local.states)
    assert np.array_equal(networked.plant_columns["bank_deg"], local.plant_columns["bank_deg"])


def test_the_f16_tracking_margin_bounds_its_deviation_from_the_model() -> None:
    from swarmpc.core.model import UAVModel
    from swarmpc.plant.tracking import manoeuvres, tracking_deviation

    moves = manoeuvres(5.0, 0.1, (90.0, 135.0, 180.0), DT)
    deviation = tracking_deviation(
        lambda: JSBSimPlant(["a"], "f16", 914.4, 120, DT, (80.0, 200.0)),
        UAVModel(DT, 80.0, 200.0, "euler"), moves, window_steps=4,
    )  # fmt: skip
    worst = max(deviation.values())
    margin = jsbsim_plant.AIRFRAMES["f16"].tracking_margin_m
    assert worst <= margin, deviation  # the margin still bounds what the aircraft does
    assert worst > 0.6 * margin  # and is not far above it (the bound is measured, not a guess)
    # A reversal is the hardest to follow, a steady braking the easiest.
    assert deviation["reversal at 180 m/s"] > deviation["braking at 180 m/s"]


def test_zones_keep_the_aircraft_tracking_margin_beyond_the_safety_margin() -> None:
    from swarmpc.sim.build import build_setup

    base = ["safety.margin_m=25.0"]
    on_model = build_setup(load_scenario("example3-line-nofly-v1", base))
    on_f16 = build_setup(load_scenario("example3-line-nofly-v1", [*base, 'plant.model="jsbsim"']))
    assert on_model.constraints is not None and on_f16.constraints is not None
    assert on_model.constraints.zone_margin == 25.0  # the model flies its plan: nothing added
    margin = jsbsim_plant.AIRFRAMES["f16"].tracking_margin_m
    assert on_f16.constraints.zone_margin == 25.0 + margin
    # Between two aircraft each may fly the margin wide of its plan: the planes keep it twice.
    sep = ["safety.min_separation_m=100.0"]
    model_keep = build_setup(load_scenario("example3-line-nofly-v1", [*base, *sep]))
    f16_keep = build_setup(load_scenario("example3-line-nofly-v1",
                                         [*base, *sep, 'plant.model="jsbsim"']))  # fmt: skip
    assert model_keep.safety is not None and f16_keep.safety is not None
    assert model_keep.safety.keepout_m == 125.0
    assert f16_keep.safety.keepout_m == 125.0 + 2.0 * margin


def test_a_full_rate_turn_at_the_speed_floor_holds_its_altitude() -> None:
    # Braking into a full-rate turn, then reversing it while still asked to slow down (a UAV of
    # a head-on crossing did this): the throttle makes up the altitude lost (total energy).
    states, extras = fly([(-5.0, 0.1)] * 16 + [(-2.0, -0.1)] * 60)
    assert states[:, 3].min() > 80.0
    assert np.max(np.abs(extras[:, 0] - 914.4)) < 120.0  # without the energy term: > 300 m
