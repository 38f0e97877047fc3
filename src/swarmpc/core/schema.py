"""The names of the controller's states and inputs, written once (and the plant's extra columns).

Every file, payload and figure that names a state or an input takes the name from here:
``trajectory.csv``'s columns (:mod:`swarmpc.io.write` and the reader), the plant columns a plant
adds, and the figure panels. The position of a name in :data:`STATE_NAMES` is its index in a
state vector ``z (..., 4)`` (:data:`swarmpc.core.model.X` ... :data:`~swarmpc.core.model.V`),
and likewise for :data:`INPUT_NAMES` and ``u (..., 2)``.
"""

from __future__ import annotations

__all__ = [
    "ACHIEVED_COLUMNS",
    "INPUT_LABELS",
    "INPUT_NAMES",
    "MEASURED_COLUMNS",
    "PLANT_COLUMNS",
    "PLANT_EXTRA_COLUMNS",
    "STATE_LABELS",
    "STATE_NAMES",
    "achieved",
    "measured",
]

STATE_NAMES = ("x_m", "y_m", "heading_rad", "speed_mps")
"""The controller's state z = [x, y, θ, v]: east (m), north (m), heading from the x axis towards
y (rad) and speed (m/s)."""

INPUT_NAMES = ("accel_mps2", "yaw_rate_radps")
"""The controller's input u = [a, ω]: acceleration (m/s²) and yaw rate (rad/s)."""

STATE_LABELS = dict(
    zip(STATE_NAMES, ("x (m)", "y (m)", "heading (rad)", "speed (m/s)"), strict=True)
)
INPUT_LABELS = dict(zip(INPUT_NAMES, ("acceleration (m/s²)", "yaw rate (rad/s)"), strict=True))


def measured(name: str) -> str:
    """The column of what the controller measured of state ``name`` (``measured_x_m``)."""
    return f"measured_{name}"


def achieved(name: str) -> str:
    """The column of the input ``name`` the plant achieved (``achieved_yaw_rate_radps``)."""
    return f"achieved_{name}"


MEASURED_COLUMNS = tuple(measured(n) for n in STATE_NAMES)
ACHIEVED_COLUMNS = tuple(achieved(n) for n in INPUT_NAMES)

PLANT_EXTRA_COLUMNS = (
    "altitude_m", "airspeed_mps", "bank_deg", "pitch_deg", "sideslip_deg", "throttle",
)  # fmt: skip
"""States a flight-dynamics plant adds to ``trajectory.csv`` (m, m/s, degrees, 0-1)."""

PLANT_COLUMNS = (*MEASURED_COLUMNS, *ACHIEVED_COLUMNS, *PLANT_EXTRA_COLUMNS)
"""Every optional column of ``trajectory.csv``, in the order they are written."""
