"""The optional columns of ``trajectory.csv``: what the controller measured, the inputs the plant
achieved and the plant's extra states (names from :mod:`swarmpc.core.schema`).

A run of the paper's plant with exact sensing and no wind has none of them, so its file is the
same as before they existed. With ``[sensing]`` the ``measured_*`` columns appear; with another
plant or wind the ``achieved_*`` inputs (the change of the true speed and heading over the step,
divided by the step); a plant with extra states adds them (``altitude_m``, ``bank_deg``, ...).
"""

from __future__ import annotations

import numpy as np

from swarmpc.core.model import THETA, V
from swarmpc.core.schema import ACHIEVED_COLUMNS, MEASURED_COLUMNS
from swarmpc.sim.loop import SimulationLog

__all__ = ["achieved_inputs", "plant_columns"]


def achieved_inputs(states: np.ndarray, dt: float) -> np.ndarray:
    """The inputs ``(T, A, 2)`` the true states ``(T+1, A, 4)`` show: Δspeed / dt (m/s²) and
    Δheading / dt (rad/s)."""
    diff = np.diff(states, axis=0)
    return np.stack((diff[..., V], diff[..., THETA]), axis=-1) / dt


def plant_columns(log_: SimulationLog) -> dict[str, np.ndarray]:
    """Column name → values ``(T+1, A)`` (NaN where a row has no value: the achieved inputs of
    the final state), in the order they are written."""
    out: dict[str, np.ndarray] = {}
    if log_.measured is not None:
        for k, name in enumerate(MEASURED_COLUMNS):
            out[name] = log_.measured[..., k]
    sc = log_.scenario
    if log_.plant != "prediction" or sc.disturbance.active:
        achieved = achieved_inputs(log_.states, log_.dt)
        for k, name in enumerate(ACHIEVED_COLUMNS):
            column = np.full(log_.states.shape[:2], np.nan)
            column[:-1] = achieved[..., k]
            out[name] = column
    out.update(log_.plant_columns)
    return out
