"""Wind on any plant: a steady wind plus seeded gusts, the same for every plant.

The steady part blows ``wind_mps`` from ``wind_from_deg`` (degrees clockwise from north, as a
weather report gives it; 270 blows from the west, towards +x). The gust of each UAV and axis is a
first-order Gauss-Markov process (the low-order core of the Dryden model),

    g(k+1) = φ g(k) + σ √(1 − φ²) n(k),   φ = exp(−dt / τ),   n(k) ~ N(0, 1),

started from its stationary distribution N(0, σ²): its standard deviation is ``gust_mps`` = σ at
every step and its correlation time ``gust_time_s`` = τ (4 s by default, Dryden's length scale of
533 m at low altitude over the paper's 135 m/s). Every draw comes from a generator keyed by
(seed, UAV, step, purpose), so a run's gusts depend on nothing but the seed.
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Sequence

import numpy as np

__all__ = ["GUST_PURPOSE", "Wind", "wind_vector"]

GUST_PURPOSE = 0x6775  # "gu": the purpose key of the gust streams


def wind_vector(speed_mps: float, from_deg: float) -> np.ndarray:
    """The steady wind ``(2,)`` in m/s (east, north) blowing from ``from_deg``."""
    rad = math.radians(from_deg)
    return np.array([-speed_mps * math.sin(rad), -speed_mps * math.cos(rad)])


class Wind:
    """The wind each UAV meets, step by step.

    Parameters
    ----------
    names
        UAV names (agent axis).
    speed_mps, from_deg
        Steady wind.
    gust_mps, gust_time_s
        Gust standard deviation (m/s) and correlation time (s).
    dt
        Sampling period (s).
    seed
        The run's master seed.
    """

    def __init__(
        self,
        names: Sequence[str],
        speed_mps: float,
        from_deg: float,
        gust_mps: float,
        gust_time_s: float,
        dt: float,
        seed: int,
    ) -> None:
        self.names = tuple(names)
        self.steady = wind_vector(speed_mps, from_deg)
        self.sigma = gust_mps
        self.phi = math.exp(-dt / gust_time_s)
        self.seed = seed
        self.keys = [zlib.crc32(n.encode("utf-8")) for n in self.names]
        self.gust = np.zeros((len(self.names), 2))
        self.step_index = -1

    def _draw(self, step: int) -> np.ndarray:
        return np.array(
            [
                np.random.default_rng([self.seed, key, step, GUST_PURPOSE]).standard_normal(2)
                for key in self.keys
            ]
        )

    def at(self, step: int) -> np.ndarray:
        """Wind ``(A, 2)`` in m/s during step ``step`` (steps are asked for in order)."""
        if step != self.step_index + 1:
            raise ValueError(f"wind steps are drawn in order: asked {step} after {self.step_index}")
        self.step_index = step
        if self.sigma > 0.0:
            noise = self._draw(step)
            if step == 0:
                self.gust = self.sigma * noise
            else:
                self.gust = self.phi * self.gust + self.sigma * math.sqrt(1 - self.phi**2) * noise
        return self.steady + self.gust
