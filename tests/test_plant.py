"""The plant seam: the prediction plant is the model (same bits), the stepper is the loop, wind,
gusts and sensors are seeded and do what their docs say, and the JSBSim f16's autopilot follows
steps of speed and yaw rate (each loop's gains, ``swarmpc.plant.autopilot``)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from swarmpc.config.load import load_scenario
from swarmpc.core.model import UAVModel
from swarmpc.errors import ScenarioError
from swarmpc.io.read import RunData
from swarmpc.io.write import write_run
from swarmpc.plant.disturbance import Wind, wind_vector
from swarmpc.plant.prediction import PredictionPlant
from swarmpc.plant.sensing import Sensors
from swarmpc.sim.loop import simulate
from swarmpc.sim.stepper import Stepper

QUICK = ("simulation.steps=12", "solver.population=8", "solver.iterations=4")


def quick(*extra: str, name: str = "example1-circle-cgwo-v1"):
    return load_scenario(name, [*QUICK, *extra])


def test_prediction_plant_is_the_model_bit_for_bit() -> None:
    model = UAVModel(0.5, 80.0, 200.0)
    z = np.array([[0.0, 0.0, 0.3, 130.0], [100.0, -50.0, -1.0, 199.0]])
    u = np.array([[5.0, 0.1], [5.0, -0.1]])
    plant = PredictionPlant(model)
    plant.reset(z)
    assert np.array_equal(plant.state(), z)
    plant.step(0, u)
    assert np.array_equal(plant.state(), model.step(z, u))


def test_prediction_plant_in_wind_drifts_and_measures_over_ground() -> None:
    model = UAVModel(0.5, 80.0, 200.0)
    z = np.array([[0.0, 0.0, 0.0, 100.0]])
    plant = PredictionPlant(model)
    plant.reset(z)
    wind = np.array([[0.0, 10.0]])  # blowing north
    plant.step(0, np.zeros((1, 2)), wind)
    s = plant.state()
    assert s[0, 0] == pytest.approx(50.0) and s[0, 1] == pytest.approx(5.0)
    assert s[0, 2] == pytest.approx(math.atan2(10.0, 100.0))
    assert s[0, 3] == pytest.approx(math.hypot(10.0, 100.0))


def test_the_stepper_is_simulate_and_reset_starts_over() -> None:
    scenario = quick()
    log_ = simulate(scenario)
    stepper = Stepper(scenario)
    first = stepper.reset()
    assert np.array_equal(first, log_.states[0])
    while not stepper.done:
        stepper.step()
    stepper.close()
    assert np.array_equal(stepper.states, log_.states)
    assert np.array_equal(stepper.controls, log_.controls)
    stepper.reset(seed=5)  # another seed: another run, same start
    assert np.array_equal(stepper.measured, log_.states[0])
    stepper.step()
    assert not np.array_equal(stepper.controls[0], log_.controls[0])
    stepper.close()


def test_wind_comes_from_where_the_report_says_and_gusts_are_seeded() -> None:
    assert np.allclose(wind_vector(10.0, 270.0), [10.0, 0.0])  # from the west: towards +x
    assert np.allclose(wind_vector(10.0, 0.0), [0.0, -10.0])  # from the north: towards −y
    names = [f"u{k}" for k in range(200)]
    a = Wind(names, 0.0, 0.0, 3.0, 4.0, 0.5, seed=1)
    b = Wind(names, 0.0, 0.0, 3.0, 4.0, 0.5, seed=1)
    draws = np.array([a.at(t) for t in range(40)])
    assert np.array_equal(draws, np.array([b.at(t) for t in range(40)]))
    assert np.std(draws) == pytest.approx(3.0, rel=0.05)  # stationary at every step
    lag = np.corrcoef(draws[:-1].ravel(), draws[1:].ravel())[0, 1]
    assert lag == pytest.approx(math.exp(-0.5 / 4.0), abs=0.03)  # correlation time 4 s
    with pytest.raises(ValueError, match="in order"):
        a.at(100)


def test_sensors_add_seeded_noise_and_delay() -> None:
    names = [f"u{k}" for k in range(400)]
    sensors = Sensors(names, 5.0, 2.0, 1.0, 0, seed=3)
    true = np.zeros((400, 4))
    noisy = sensors.measure(0, true)
    assert np.std(noisy[:, 0]) == pytest.approx(5.0, rel=0.1)
    assert np.std(noisy[:, 2]) == pytest.approx(math.radians(2.0), rel=0.1)
    delayed = Sensors(["a"], 0.0, 0.0, 0.0, 2, seed=0)
    seen = [delayed.measure(t, np.full((1, 4), float(t)))[0, 0] for t in range(5)]
    assert seen == [0.0, 0.0, 0.0, 1.0, 2.0]


def test_measured_and_achieved_columns_round_trip(tmp_path) -> None:
    scenario = quick("sensing.position_noise_m=5", "sensing.delay_steps=1",
                     "disturbance.wind_mps=15", "disturbance.gust_mps=3")  # fmt: skip
    log_ = simulate(scenario)
    assert log_.measured is not None
    assert not np.array_equal(log_.measured, log_.states)
    write_run(log_, tmp_path / "run")
    run = RunData.load(tmp_path / "run")
    assert np.array_equal(run.plant_columns["measured_x_m"], log_.measured[:-1, :, 0])
    achieved = run.plant_columns["achieved_accel_mps2"]
    assert np.allclose(achieved, np.diff(log_.states[..., 3], axis=0) / 0.5)


def test_default_scenario_writes_no_plant_columns(tmp_path) -> None:
    log_ = simulate(quick())
    assert log_.measured is None and log_.plant_columns == {}
    write_run(log_, tmp_path / "run")
    header = (tmp_path / "run" / "trajectory.csv").read_text().splitlines()[0]
    assert "measured" not in header and "achieved" not in header
    assert "[plant]" not in (tmp_path / "run" / "scenario.toml").read_text()


def test_plant_fields_are_checked() -> None:
    with pytest.raises(ScenarioError, match=r"plant\.model"):
        quick('plant.model="xplane"')
    with pytest.raises(ScenarioError, match="whole number"):
        quick('plant.model="jsbsim"', "plant.jsbsim.rate_hz=25", "simulation.dt_s=0.1")
    with pytest.raises(ScenarioError, match=r"disturbance\.gust_mps"):
        quick("disturbance.gust_mps=-1")
    with pytest.raises(ScenarioError, match=r"sensing\.delay_steps"):
        quick("sensing.delay_steps=1.5")
