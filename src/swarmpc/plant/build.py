"""The plant, wind and sensors a scenario asks for (``[plant]``, ``[disturbance]``,
``[sensing]``)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from swarmpc.config.load import Scenario
from swarmpc.core.model import UAVModel
from swarmpc.plant.base import Plant
from swarmpc.plant.disturbance import Wind
from swarmpc.plant.prediction import PredictionPlant
from swarmpc.plant.sensing import Sensors

__all__ = ["build_plant", "build_sensors", "build_wind", "tracking_margin"]


def build_plant(
    scenario: Scenario,
    model: UAVModel,
    advance: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
) -> Plant:
    """The plant of ``[plant] model``; ``model`` is the controller's and ``advance`` one step of
    every UAV with its own speed box (the prediction plant; default ``model.step``)."""
    if scenario.plant.model == "jsbsim":
        from swarmpc.plant.jsbsim_plant import JSBSimPlant

        cfg = scenario.plant.jsbsim
        return JSBSimPlant(
            scenario.uav_names, cfg.aircraft, cfg.altitude_m, cfg.rate_hz,
            scenario.simulation.dt_s, scenario.limits.speed_mps,
        )  # fmt: skip
    return PredictionPlant(model, advance)


def tracking_margin(scenario: Scenario) -> float:
    """How far (m) the plant of ``[plant] model`` may fly from the controller's plan before a
    new command takes effect: 0 for the prediction plant (it flies the plan), the aircraft's
    ``tracking_margin_m`` for JSBSim (:mod:`swarmpc.plant.tracking`). The zones' constraint
    keeps it beyond ``safety.margin_m``."""
    if scenario.plant.model == "jsbsim":
        from swarmpc.plant.jsbsim_plant import AIRFRAMES

        return AIRFRAMES[scenario.plant.jsbsim.aircraft].tracking_margin_m
    return 0.0


def build_wind(scenario: Scenario) -> Wind | None:
    """The wind of ``[disturbance]``, ``None`` in still air."""
    d = scenario.disturbance
    if not d.active:
        return None
    return Wind(
        scenario.uav_names, d.wind_mps, d.wind_from_deg, d.gust_mps, d.gust_time_s,
        scenario.simulation.dt_s, scenario.simulation.seed,
    )  # fmt: skip


def build_sensors(scenario: Scenario) -> Sensors | None:
    """The sensors of ``[sensing]``, ``None`` when the controller measures the true state."""
    s = scenario.sensing
    if not s.active:
        return None
    return Sensors(
        scenario.uav_names, s.position_noise_m, s.heading_noise_deg, s.speed_noise_mps,
        s.delay_steps, scenario.simulation.seed,
    )  # fmt: skip
