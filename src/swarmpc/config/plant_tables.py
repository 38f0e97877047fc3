"""The plant, disturbance and sensing tables: ``[plant]``, ``[plant.jsbsim]``, ``[disturbance]``,
``[sensing]``.

All default to the paper: the plant is the controller's own prediction model, there is no wind,
and the controller measures the true state. A scenario that leaves them out is written back
without them, so its run folder is the same as before they existed.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import Any

from swarmpc.config.checks import _checked, _float, _int, _Table, check_choice
from swarmpc.errors import ScenarioError

__all__ = [
    "AIRCRAFT",
    "PLANT_MODELS",
    "DisturbanceConfig",
    "JSBSimConfig",
    "PlantConfig",
    "SensingConfig",
    "check_plant_across",
]

PLANT_MODELS = ("prediction", "jsbsim")
AIRCRAFT = ("f16",)
"""The JSBSim aircraft whose autopilot gains are tuned (see docs/plants.md to add one)."""


@dataclass(frozen=True, slots=True, kw_only=True)
class JSBSimConfig(_Table):
    """``[plant.jsbsim]``: the ``aircraft`` (a JSBSim model shipped with the package whose
    autopilot is tuned, :data:`AIRCRAFT`), the ``altitude_m`` it holds (m above sea level) and the
    flight-dynamics rate ``rate_hz`` (Hz; ``simulation.dt_s · rate_hz`` must be a whole number).
    """

    _where = "plant.jsbsim"
    _checks = _checked(
        aircraft=functools.partial(check_choice, choices=AIRCRAFT),
        altitude_m=_float(ge=100.0, le=12_000.0),
        rate_hz=_int(ge=20, le=2000),
    )
    aircraft: str = "f16"
    altitude_m: float = 914.4  # 3000 ft
    rate_hz: int = 120


@dataclass(frozen=True, slots=True, kw_only=True)
class PlantConfig(_Table):
    """``[plant]``: ``model`` is ``"prediction"`` (the controller's own model, the paper) or
    ``"jsbsim"`` (a JSBSim aircraft under an autopilot, ``[plant.jsbsim]``)."""

    _where = "plant"
    _checks = _checked(model=functools.partial(check_choice, choices=PLANT_MODELS))
    model: str = "prediction"
    jsbsim: JSBSimConfig = field(default_factory=JSBSimConfig)

    def _validate(self) -> None:
        if not isinstance(self.jsbsim, JSBSimConfig):
            raise ScenarioError("plant.jsbsim", self.jsbsim, "a table [plant.jsbsim]")


@dataclass(frozen=True, slots=True, kw_only=True)
class DisturbanceConfig(_Table):
    """``[disturbance]``: a steady wind of ``wind_mps`` (m/s) blowing from ``wind_from_deg``
    (degrees clockwise from north, as a weather report gives it) plus gusts: a first-order
    Gauss-Markov process per UAV and axis with standard deviation ``gust_mps`` (m/s) and
    correlation time ``gust_time_s`` (s), seeded from the run's seed."""

    _where = "disturbance"
    _checks = _checked(
        wind_mps=_float(ge=0.0, le=100.0),
        wind_from_deg=_float(ge=-360.0, le=360.0),
        gust_mps=_float(ge=0.0, le=50.0),
        gust_time_s=_float(gt=0.0, le=3600.0),
    )
    wind_mps: float = 0.0
    wind_from_deg: float = 0.0
    gust_mps: float = 0.0
    gust_time_s: float = 4.0

    @property
    def active(self) -> bool:
        """Whether any wind or gust blows."""
        return self.wind_mps > 0.0 or self.gust_mps > 0.0


@dataclass(frozen=True, slots=True, kw_only=True)
class SensingConfig(_Table):
    """``[sensing]``: Gaussian measurement noise (standard deviations ``position_noise_m`` per
    axis in m, ``heading_noise_deg`` in degrees, ``speed_noise_mps`` in m/s) and a measurement
    delay of ``delay_steps`` steps; the controller plans from the measured state."""

    _where = "sensing"
    _checks = _checked(
        position_noise_m=_float(ge=0.0, le=10_000.0),
        heading_noise_deg=_float(ge=0.0, le=180.0),
        speed_noise_mps=_float(ge=0.0, le=1000.0),
        delay_steps=_int(ge=0, le=1000),
    )
    position_noise_m: float = 0.0
    heading_noise_deg: float = 0.0
    speed_noise_mps: float = 0.0
    delay_steps: int = 0

    @property
    def active(self) -> bool:
        """Whether the measurement differs from the true state."""
        return bool(
            self.position_noise_m or self.heading_noise_deg or self.speed_noise_mps
            or self.delay_steps
        )  # fmt: skip


def check_plant_across(plant: PlantConfig, dt_s: float, speed_mps: Any) -> None:
    """What needs other tables: the flight-dynamics rate fits the step, the speeds fit the
    aircraft."""
    if plant.model != "jsbsim":
        return
    sub = dt_s * plant.jsbsim.rate_hz
    if abs(sub - round(sub)) > 1e-9 or round(sub) < 1:
        raise ScenarioError(
            "plant.jsbsim.rate_hz",
            plant.jsbsim.rate_hz,
            f"a rate that makes simulation.dt_s ({dt_s:g} s) a whole number of steps",
        )
    low, high = speed_mps
    if low < 60.0 or high > 260.0:
        raise ScenarioError(
            "limits.speed_mps",
            [low, high],
            f"speeds the {plant.jsbsim.aircraft} flies at low altitude (within [60, 260] m/s)",
        )
