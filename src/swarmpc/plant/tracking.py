"""How far a plant flies from the controller's model: the bound behind ``tracking_margin_m``.

The controller plans with its own mass point, whose yaw rate and acceleration change the
instant they are commanded; an aircraft needs time to roll into a turn or out of it, and to
spool its engine. Near a no-fly zone the controller re-plans from the measured state at every
step (the stored plan no longer keeps the zone's margin), so what it must allow for is how far
the aircraft drifts from the model's prediction before a new command takes effect: about the
time to reverse a full-rate turn (a roll of 120° at about 60°/s, 2 s, four steps of 0.5 s).

:func:`tracking_deviation` measures that on a fixed set of manoeuvres (:func:`manoeuvres`: a
full-rate turn, its reversal at full and half rate, full braking, and a braking turn reversed
into an accelerating one, each at the low, middle and high speeds of the box): from every step
of each, the model is started at the plant's state and flown under the same commands, and the
largest distance between the two within the window is the deviation. A plant's
``tracking_margin_m`` (the f16: :data:`swarmpc.plant.jsbsim_plant.AIRFRAMES`) is that bound,
rounded up; ``tests/test_jsbsim.py`` checks that it still bounds the measurement.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from swarmpc.core.model import UAVModel
from swarmpc.plant.base import Plant

__all__ = ["Manoeuvre", "manoeuvres", "tracking_deviation"]

Manoeuvre = tuple[str, float, np.ndarray]
"""``(name, start speed m/s, commands (T, 2))``: acceleration m/s² and yaw rate rad/s per step."""


def manoeuvres(
    accel_mps2: float, yaw_rate_radps: float, speeds_mps: tuple[float, ...], dt: float
) -> list[Manoeuvre]:
    """The manoeuvre set at the limits ``accel_mps2`` and ``yaw_rate_radps`` (magnitudes),
    started at each of ``speeds_mps``, with sampling period ``dt`` (s)."""
    a, w = accel_mps2, yaw_rate_radps
    n = round(8.0 / dt)  # 8 s of each phase

    def seq(*parts: tuple[int, float, float]) -> np.ndarray:
        return np.concatenate([np.tile([acc, yaw], (k, 1)) for k, acc, yaw in parts])

    shapes = {
        "turn": seq((2 * n, 0.0, w)),
        "reversal": seq((n, 0.0, w), (2 * n, 0.0, -w)),
        "half reversal": seq((n, 0.0, w / 2), (2 * n, 0.0, -w / 2)),
        "braking": seq((n // 2, -a, 0.0), (n, 0.0, 0.0)),
        "braking turn reversed": seq((n, -a, w), (n, a, -w)),
    }
    return [(name, v, u) for v in speeds_mps for name, u in shapes.items()]


def tracking_deviation(
    new_plant: Callable[[], Plant],
    model: UAVModel,
    moves: list[Manoeuvre],
    window_steps: int,
) -> dict[str, float]:
    """The largest distance (m) between the plant and the model within ``window_steps`` steps
    of any step of each manoeuvre, keyed ``"<name> at <speed> m/s"``.

    Parameters
    ----------
    new_plant
        A fresh one-UAV plant per manoeuvre.
    model
        The controller's model (its integrator and speed box).
    moves
        :func:`manoeuvres`.
    window_steps
        The window (steps).
    """
    out: dict[str, float] = {}
    for name, speed, commands in moves:
        plant = new_plant()
        plant.reset(np.array([[0.0, 0.0, 0.0, speed]]))
        states = [plant.state()[0]]
        for t, u in enumerate(commands):
            plant.step(t, u[None, :])
            states.append(plant.state()[0])
        flown = np.array(states)  # (T+1, 4)
        worst = 0.0
        for t in range(len(commands) - window_steps + 1):
            predicted = model.rollout(flown[t], commands[t : t + window_steps])  # (W+1, 4)
            gap = np.hypot(*(flown[t : t + window_steps + 1, :2] - predicted[:, :2]).T)
            worst = max(worst, float(gap.max()))
        out[f"{name} at {speed:g} m/s"] = worst
    return out
