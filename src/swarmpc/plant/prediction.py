"""The paper's plant: the controller's own prediction model, flown through the air.

Without wind the plant *is* the model: its state is the controller's state and every step is
:meth:`swarmpc.core.model.UAVModel.step` on the controls, bit for bit. With wind the model's state
is the air-relative one (position, heading, airspeed) and the air mass carries the UAV: after
each step the position moves by ``wind · dt``. The controller then measures the velocity over
ground (course and ground speed), as a satellite receiver gives it.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from swarmpc.core.model import THETA, UAVModel, V
from swarmpc.errors import StateError
from swarmpc.plant.base import course_and_ground_speed

__all__ = ["PredictionPlant"]


class PredictionPlant:
    """The controller's model as the plant; see the module docstring.

    Parameters
    ----------
    model
        The controller's :class:`~swarmpc.core.model.UAVModel`.
    advance
        ``advance(states (A, 4), controls (A, 2)) -> (A, 4)``, one step of every UAV (default
        ``model.step``; a fleet of UAVs with speed boxes of their own clips each to its own).
    """

    name = "prediction"
    extra_columns: tuple[str, ...] = ()

    def __init__(
        self,
        model: UAVModel,
        advance: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None,
    ) -> None:
        self.model = model
        self.advance = advance or model.step
        self.z = np.zeros((0, 4))
        self.wind: np.ndarray | None = None

    def reset(self, initial: np.ndarray) -> None:
        self.z = np.array(initial, dtype=float)
        self.wind = None

    def step(self, step: int, controls: np.ndarray, wind: np.ndarray | None = None) -> None:
        nxt = self.advance(self.z, controls)
        if wind is not None:
            nxt[:, :2] += self.model.dt * wind
        if not np.all(np.isfinite(nxt)):
            raise StateError(f"non-finite state at step {step + 1}: {nxt.tolist()}")
        self.z = nxt
        self.wind = wind

    def state(self) -> np.ndarray:
        if self.wind is None:
            return self.z.copy()
        out = self.z.copy()
        out[:, THETA], out[:, V] = course_and_ground_speed(
            self.z[:, THETA], self.z[:, V], self.wind
        )
        return out

    def extras(self) -> np.ndarray:
        return np.zeros((len(self.z), 0))
