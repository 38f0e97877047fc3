"""The autopilot that turns the controller's commands into throttle and control surfaces.

The controller commands an acceleration a (m/s²) and a yaw rate ω (rad/s, positive to the
left, as its heading θ counts from east towards north). Five loops fly them, each run at the
flight-dynamics rate; the gains are :class:`Gains` (tuned for the JSBSim f16, whose fly-by-wire
system takes a roll-rate demand on the aileron channel and a load-factor demand on the elevator
channel; the step responses are tested in ``tests/test_plant.py``):

* **speed → throttle** (total energy): the airspeed reference v_r integrates a (kept within
  ``speed_lead_mps`` of the airspeed and inside the speed limits); an altitude deficit Δh counts
  as the speed deficit g Δh / v it is worth in energy, weighted by ``energy_gain``;
  throttle = PI(v_r − v + k_E g Δh / v) about the trim throttle, clipped to [0, 1]; the
  speedbrake opens when the throttle is at 0 and the aircraft is more than ``brake_mps`` too
  fast. (Without the energy term an aircraft turning at full rate at the bottom of the speed box,
  still asked to slow down, kept its throttle near idle while the elevator alone could not hold
  its altitude, and sank out of its band.)
* **yaw rate → bank**: the course reference χ_r integrates ω (kept within ``course_lead_rad`` of
  the course); the turn rate asked of the aircraft is ω_c = ω + k_χ (χ_r − χ) + k_χi ∫(χ_r − χ),
  and the bank angle is the coordinated-turn relation tan φ_r = −v ω_c / g (a left turn banks the
  left wing down, φ < 0), clipped to ±``bank_max_deg``.
* **bank → aileron**: aileron = k_φ (φ_r − φ), clipped to [−1, 1].
* **altitude hold → elevator**: the vertical acceleration asked is
  a_h = k_h (h_r − h) − k_ḣ ḣ + k_hi ∫(h_r − h); the load factor n = (1 + a_h / g) / cos φ, and
  elevator = −k_n (n − cos θ cos φ) (the fly-by-wire's corrected load factor), clipped to
  [−1, 0.44] (9 g up, 4 g down).
* **zero sideslip → rudder**: rudder = −k_β (β + k_βi ∫β), clipped to [−1, 1].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["Autopilot", "Gains", "Reading", "Surfaces", "wrap"]

G = 9.80665


def wrap(angle: float) -> float:
    """``angle`` wrapped to [−π, π)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True)
class Gains:
    """The autopilot's gains (SI units: m, s, rad; surfaces normalised to [−1, 1])."""

    throttle_p: float = 0.05  # per m/s
    throttle_i: float = 0.01  # per m (per m/s per s)
    energy_gain: float = 2.0  # weight of an altitude deficit, as its speed deficit g Δh / v
    speed_lead_mps: float = 10.0
    brake_mps: float = 3.0
    course_p: float = 0.5  # 1/s
    course_i: float = 0.05  # 1/s²
    course_lead_rad: float = math.radians(20.0)
    bank_max_deg: float = 70.0
    bank_p: float = 2.0  # per rad
    altitude_p: float = 0.3  # 1/s²
    altitude_d: float = 0.8  # 1/s
    altitude_i: float = 0.01  # 1/s³
    altitude_i_max_ms: float = 200.0  # clamp of ∫(h_r − h), m·s
    load_p: float = 0.3  # per g
    sideslip_p: float = 5.0  # per rad
    sideslip_i: float = 1.0  # 1/s


@dataclass
class Reading:
    """What the autopilot reads of its aircraft (SI units, angles in rad, course from east
    towards north)."""

    airspeed: float
    course: float
    bank: float
    pitch: float
    altitude: float
    climb_rate: float
    sideslip: float


@dataclass
class Surfaces:
    """The autopilot's outputs, normalised: throttle [0, 1], aileron, elevator, rudder [−1, 1],
    speedbrake 0 or 1."""

    throttle: float
    aileron: float
    elevator: float
    rudder: float
    speedbrake: float


class Autopilot:
    """The five loops of one aircraft; see the module docstring.

    Parameters
    ----------
    gains
        Loop gains.
    altitude_m
        The altitude to hold (m).
    speed_limits
        The controller's speed box ``(min, max)`` (m/s); the airspeed reference stays inside it.
    trim_throttle
        Throttle of the trimmed aircraft (the integrator's start).
    first
        The aircraft's first reading (the references start there).
    """

    def __init__(
        self,
        gains: Gains,
        altitude_m: float,
        speed_limits: tuple[float, float],
        trim_throttle: float,
        first: Reading,
    ) -> None:
        self.k = gains
        self.altitude = altitude_m
        self.v_min, self.v_max = speed_limits
        self.throttle_i = trim_throttle
        self.speed_ref = first.airspeed
        self.course_ref = first.course
        self.course_int = 0.0
        self.altitude_int = 0.0
        self.sideslip_int = 0.0
        self.bank_max = math.radians(gains.bank_max_deg)

    def command(self, accel: float, yaw_rate: float, r: Reading, dt: float) -> Surfaces:
        """Surfaces for the next ``dt`` seconds under the command (``accel`` m/s², ``yaw_rate``
        rad/s) from the reading ``r``."""
        k = self.k
        # speed -> throttle
        lead = k.speed_lead_mps
        ref = self.speed_ref + accel * dt
        ref = min(max(ref, r.airspeed - lead, self.v_min), r.airspeed + lead, self.v_max)
        self.speed_ref = ref
        error = ref - r.airspeed
        # Total energy: an altitude deficit Δh is a speed deficit g Δh / v the engine makes up.
        energy = k.energy_gain * G * (self.altitude - r.altitude) / max(r.airspeed, 1.0)
        error += energy
        self.throttle_i = min(max(self.throttle_i + k.throttle_i * error * dt, 0.0), 1.0)
        throttle = min(max(self.throttle_i + k.throttle_p * error, 0.0), 1.0)
        brake = 1.0 if throttle <= 0.0 and error < -k.brake_mps else 0.0
        # yaw rate -> bank (coordinated turn)
        self.course_ref += yaw_rate * dt
        course_error = wrap(self.course_ref - r.course)
        if abs(course_error) > k.course_lead_rad:
            course_error = math.copysign(k.course_lead_rad, course_error)
            self.course_ref = r.course + course_error
        self.course_int += course_error * dt
        limit = 10.0 * k.course_lead_rad  # anti-windup clamp of the integral, rad·s
        self.course_int = min(max(self.course_int, -limit), limit)
        turn = yaw_rate + k.course_p * course_error + k.course_i * self.course_int
        bank_ref = min(max(-math.atan(r.airspeed * turn / G), -self.bank_max), self.bank_max)
        # bank -> aileron
        aileron = min(max(k.bank_p * (bank_ref - r.bank), -1.0), 1.0)
        # altitude hold -> elevator
        h_error = self.altitude - r.altitude
        cap = k.altitude_i_max_ms
        self.altitude_int = min(max(self.altitude_int + h_error * dt, -cap), cap)
        vertical = k.altitude_p * h_error - k.altitude_d * r.climb_rate
        vertical += k.altitude_i * self.altitude_int
        cos_bank = max(math.cos(r.bank), 0.2)
        load = (1.0 + vertical / G) / cos_bank
        elevator = -k.load_p * (load - math.cos(r.pitch) * math.cos(r.bank))
        elevator = min(max(elevator, -1.0), 0.44)
        # zero sideslip -> rudder
        self.sideslip_int = min(max(self.sideslip_int + r.sideslip * dt, -0.5), 0.5)
        rudder = -k.sideslip_p * (r.sideslip + k.sideslip_i * self.sideslip_int)
        rudder = min(max(rudder, -1.0), 1.0)
        return Surfaces(throttle, aileron, elevator, rudder, brake)
