"""The plant seam: what the simulator advances, and how the controller sees it.

A :class:`Plant` owns its own states (a mass point, a six-degree-of-freedom aircraft, ...). Per
step the simulator hands it the controls ``(A, 2)`` the controllers chose (acceleration m/s²,
yaw rate rad/s, :data:`swarmpc.core.schema.INPUT_NAMES`) and the wind ``(A, 2)`` (m/s, east and
north) and asks for its projection onto the controller's state ``(A, 4)``
(:data:`swarmpc.core.schema.STATE_NAMES`). A plant with more states names them in
``extra_columns`` and gives them with :meth:`Plant.extras`; they become columns of
``trajectory.csv`` without the controller knowing about them.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

from swarmpc.errors import SwarmpcError

__all__ = ["Plant", "PlantFailure", "course_and_ground_speed"]


class PlantFailure(SwarmpcError):
    """An aircraft could not follow its commands (stall, overspeed, out of fuel, non-finite).

    Parameters
    ----------
    uav
        Name of the UAV.
    step
        The step during which it failed (its state at the start of that step is the last one
        logged).
    reason
        What happened, with the numbers.
    """

    def __init__(self, uav: str, step: int, reason: str) -> None:
        self.uav, self.step, self.reason = uav, step, reason
        self.log: Any = None  # the simulator's log of the steps before (set by simulate)
        super().__init__(f"plant: {uav} could not follow its commands at step {step}: {reason}")


class Plant(Protocol):
    """What the simulator flies; see the module docstring."""

    name: str
    """``"prediction"`` or ``"jsbsim"``."""
    extra_columns: tuple[str, ...]
    """Names of the states beyond the controller's (columns of ``trajectory.csv``)."""

    def reset(self, initial: np.ndarray) -> None:
        """Start every UAV at ``initial (A, 4)`` (the controller's state of each)."""
        ...

    def step(self, step: int, controls: np.ndarray, wind: np.ndarray | None = None) -> None:
        """Fly step ``step``: hold ``controls (A, 2)`` for one sampling period in ``wind (A, 2)``
        (m/s east and north; ``None`` is still air). Raises :class:`PlantFailure`."""
        ...

    def state(self) -> np.ndarray:
        """The true state projected onto the controller's ``(A, 4)``: position (m), the
        direction of the velocity over ground (rad, from east towards north) and its speed
        (m/s)."""
        ...

    def extras(self) -> np.ndarray:
        """The extra states ``(A, len(extra_columns))`` now."""
        ...


def course_and_ground_speed(
    heading: np.ndarray, airspeed: np.ndarray, wind: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Course (rad, kept within π of ``heading``) and ground speed (m/s) of air velocity
    ``airspeed (A,)`` along ``heading (A,)`` plus ``wind (A, 2)``."""
    vx = airspeed * np.cos(heading) + wind[:, 0]
    vy = airspeed * np.sin(heading) + wind[:, 1]
    course = np.arctan2(vy, vx)
    course = heading + (course - heading + np.pi) % (2.0 * np.pi) - np.pi
    return course, np.hypot(vx, vy)
