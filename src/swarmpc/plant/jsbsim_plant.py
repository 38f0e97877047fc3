"""A JSBSim aircraft per UAV, flown by :mod:`swarmpc.plant.autopilot` (optional ``jsbsim``).

Each UAV is one ``jsbsim.FGFDMExec`` with a model shipped in the ``jsbsim`` package, started at
its ``[[uav]]`` position, heading and speed at ``[plant.jsbsim] altitude_m``, trimmed for level
flight (``do_trim(1)``) and stepped at ``rate_hz``; the autopilot runs at the same rate. The
controller's plane is tangent to the Earth at latitude 0, longitude 0: x (m) is east and y (m)
north, converted from geodetic latitude and longitude with the WGS-84 radii of curvature there
(errors below 1e-4 of the distance over the tens of kilometres of a run). The controller measures
the course and the ground speed. The wind of each step blows through the atmosphere's wind
properties. A step that leaves the aircraft stalled, overspeeding, out of fuel, far off its
altitude or non-finite raises :class:`~swarmpc.plant.base.PlantFailure` naming the UAV and step.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from swarmpc.core.schema import PLANT_EXTRA_COLUMNS
from swarmpc.errors import ScenarioError
from swarmpc.plant.autopilot import Autopilot, Gains, Reading, wrap
from swarmpc.plant.base import PlantFailure

__all__ = ["AIRFRAMES", "Airframe", "JSBSimPlant"]

FT = 0.3048
# WGS-84 at the equator: semi-major axis a (the prime-vertical radius N) and the meridional
# radius M = a (1 − e²).
_A = 6378137.0
_M = _A * (1.0 - 6.69437999014e-3)


@dataclass(frozen=True)
class Airframe:
    """The limits an aircraft is held to and the autopilot gains tuned for it.

    ``stall_mps`` and ``overspeed_mps`` bound the true airspeed (m/s), ``alpha_max_deg`` the
    angle of attack, ``altitude_band_m`` the distance from the altitude to hold (m).
    ``tracking_margin_m`` (m) is how far the aircraft flies from the controller's model within
    2 s of any command at yaw rates up to 0.1 rad/s, accelerations up to 5 m/s² and 90-180 m/s
    (:mod:`swarmpc.plant.tracking`, rounded up): the zones' constraint keeps it beyond
    ``safety.margin_m``.
    """

    gains: Gains
    stall_mps: float
    overspeed_mps: float
    alpha_max_deg: float
    tracking_margin_m: float
    altitude_band_m: float = 300.0


AIRFRAMES = {
    # The F-16's fly-by-wire (roll-rate and load-factor demands) makes the loops well behaved at
    # every speed of the scenarios (80-200 m/s); it trims at 135 m/s and 3000 ft. Its tracking
    # bound: 46.6 m (a full-rate turn reversed at 180 m/s; tests/test_jsbsim.py measures it).
    "f16": Airframe(
        Gains(), stall_mps=60.0, overspeed_mps=300.0, alpha_max_deg=25.0, tracking_margin_m=50.0
    ),
}

_PROPS = (
    "velocities/vt-fps", "attitude/phi-rad", "attitude/theta-rad", "position/h-sl-ft",
    "velocities/v-down-fps", "velocities/v-north-fps", "velocities/v-east-fps", "aero/beta-rad",
    "position/lat-geod-rad", "position/long-gc-rad", "aero/alpha-deg",
    "propulsion/total-fuel-lbs",
)  # fmt: skip


def _jsbsim() -> Any:
    try:
        import jsbsim
    except ImportError:
        raise ScenarioError(
            "plant.model", "jsbsim", "an installed jsbsim package (pip install 'swarmpc[jsbsim]')"
        ) from None
    # JSBSim prints a banner and its progress on stdout unless told not to before the first
    # FGFDMExec (a library never prints: the CLI owns the terminal).
    jsbsim.FGJSBBase().debug_lvl = 0
    return jsbsim


class JSBSimPlant:
    """One JSBSim aircraft per UAV under the autopilot; see the module docstring.

    Parameters
    ----------
    names
        UAV names (agent axis).
    aircraft
        A key of :data:`AIRFRAMES` (a model shipped with jsbsim).
    altitude_m, rate_hz
        Altitude to hold (m) and the flight-dynamics rate (Hz).
    dt
        The controller's sampling period (s); ``dt · rate_hz`` flight-dynamics steps a step.
    speed_limits
        The controller's speed box (m/s).
    """

    name = "jsbsim"
    # Named in the state schema; extras() gives them in this order.
    extra_columns: tuple[str, ...] = PLANT_EXTRA_COLUMNS

    def __init__(
        self,
        names: Sequence[str],
        aircraft: str,
        altitude_m: float,
        rate_hz: int,
        dt: float,
        speed_limits: tuple[float, float],
    ) -> None:
        self.jsbsim = _jsbsim()
        self.names = tuple(names)
        self.aircraft = aircraft
        self.frame = AIRFRAMES[aircraft]
        self.altitude = altitude_m
        self.rate = rate_hz
        self.substeps = round(dt * rate_hz)
        self.dt = dt
        self.speed_limits = speed_limits
        self.fdms: list[Any] = []
        self.pilots: list[Autopilot] = []
        self.throttle = np.zeros(len(self.names))
        self.heading = np.zeros(len(self.names))

    def _new(self, z: np.ndarray) -> Any:
        fdm = self.jsbsim.FGFDMExec(None)
        fdm.set_debug_level(0)
        if not fdm.load_model(self.aircraft):
            raise ScenarioError("plant.jsbsim.aircraft", self.aircraft, "a model jsbsim can load")
        fdm.set_dt(1.0 / self.rate)
        fdm["ic/h-sl-ft"] = self.altitude / FT
        fdm["ic/vt-fps"] = float(z[3]) / FT
        fdm["ic/psi-true-deg"] = 90.0 - math.degrees(float(z[2]))
        fdm["ic/lat-geod-rad"] = float(z[1]) / (_M + self.altitude)
        fdm["ic/long-gc-rad"] = float(z[0]) / (_A + self.altitude)
        fdm.run_ic()
        fdm["propulsion/set-running"] = -1
        fdm.do_trim(1)
        return fdm

    def reset(self, initial: np.ndarray) -> None:
        self.fdms = [self._new(z) for z in np.asarray(initial, dtype=float)]
        self.pilots = [
            Autopilot(self.frame.gains, self.altitude, self.speed_limits,
                      float(f["fcs/throttle-cmd-norm"]), self._reading(f))
            for f in self.fdms
        ]  # fmt: skip
        self.throttle = np.array([float(f["fcs/throttle-cmd-norm"]) for f in self.fdms])
        self.heading = np.asarray(initial, dtype=float)[:, 2].copy()

    @staticmethod
    def _reading(fdm: Any) -> Reading:
        return Reading(
            airspeed=fdm["velocities/vt-fps"] * FT,
            course=math.atan2(fdm["velocities/v-north-fps"], fdm["velocities/v-east-fps"]),
            bank=fdm["attitude/phi-rad"],
            pitch=fdm["attitude/theta-rad"],
            altitude=fdm["position/h-sl-ft"] * FT,
            climb_rate=-fdm["velocities/v-down-fps"] * FT,
            sideslip=fdm["aero/beta-rad"],
        )

    def step(self, step: int, controls: np.ndarray, wind: np.ndarray | None = None) -> None:
        h = 1.0 / self.rate
        for k, (fdm, pilot) in enumerate(zip(self.fdms, self.pilots, strict=True)):
            accel, yaw_rate = float(controls[k, 0]), float(controls[k, 1])
            if wind is not None:
                fdm["atmosphere/wind-east-fps"] = float(wind[k, 0]) / FT
                fdm["atmosphere/wind-north-fps"] = float(wind[k, 1]) / FT
            for _ in range(self.substeps):
                s = pilot.command(accel, yaw_rate, self._reading(fdm), h)
                fdm["fcs/throttle-cmd-norm"] = s.throttle
                fdm["fcs/aileron-cmd-norm"] = s.aileron
                fdm["fcs/elevator-cmd-norm"] = s.elevator
                fdm["fcs/rudder-cmd-norm"] = s.rudder
                fdm["fcs/speedbrake-cmd-norm"] = s.speedbrake
                fdm.run()
            self.throttle[k] = s.throttle
            self._check(k, step, fdm)

    def _check(self, k: int, step: int, fdm: Any) -> None:
        values = [float(fdm[p]) for p in _PROPS]
        bad = [p for p, v in zip(_PROPS, values, strict=True) if not math.isfinite(v)]
        if bad:
            raise PlantFailure(self.names[k], step, f"the flight model gave non-finite {bad[0]}")
        frame = self.frame
        v = values[0] * FT
        if v < frame.stall_mps or values[10] > frame.alpha_max_deg:
            raise PlantFailure(
                self.names[k], step,
                f"stalled (airspeed {v:.1f} m/s, angle of attack {values[10]:.1f} deg; the "
                f"{self.aircraft} is held above {frame.stall_mps:g} m/s and below "
                f"{frame.alpha_max_deg:g} deg)",
            )  # fmt: skip
        if v > frame.overspeed_mps:
            raise PlantFailure(
                self.names[k], step,
                f"overspeed (airspeed {v:.1f} m/s > {frame.overspeed_mps:g} m/s)",
            )  # fmt: skip
        off = values[3] * FT - self.altitude
        if abs(off) > frame.altitude_band_m:
            raise PlantFailure(
                self.names[k], step,
                f"left its altitude by {off:+.0f} m (band ±{frame.altitude_band_m:g} m)",
            )  # fmt: skip
        if values[11] <= 0.0:
            raise PlantFailure(self.names[k], step, "out of fuel")

    def state(self) -> np.ndarray:
        out = np.empty((len(self.fdms), 4))
        for k, fdm in enumerate(self.fdms):
            ve, vn = fdm["velocities/v-east-fps"] * FT, fdm["velocities/v-north-fps"] * FT
            # The course continues the last one (no jump at ±π), as the model's heading does.
            course = self.heading[k] + wrap(math.atan2(vn, ve) - self.heading[k])
            self.heading[k] = course
            out[k] = (
                fdm["position/long-gc-rad"] * (_A + self.altitude),
                fdm["position/lat-geod-rad"] * (_M + self.altitude),
                course,
                math.hypot(ve, vn),
            )
        return out

    def extras(self) -> np.ndarray:
        out = np.empty((len(self.fdms), len(self.extra_columns)))
        for k, fdm in enumerate(self.fdms):
            out[k] = (
                fdm["position/h-sl-ft"] * FT,
                fdm["velocities/vt-fps"] * FT,
                fdm["attitude/phi-deg"],
                fdm["attitude/theta-deg"],
                fdm["aero/beta-deg"],
                self.throttle[k],
            )
        return out
