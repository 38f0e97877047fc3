"""What the controller measures: the true state plus seeded noise, optionally delayed.

At step t each UAV's sensors read its true state (the plant's projection onto the controller's
state) with independent Gaussian errors: position (m, per axis), heading (rad) and speed (m/s),
drawn from a generator keyed by (seed, UAV, step, purpose). With ``delay_steps = d`` the
controller acts at step t on the reading taken at step t − d (the first reading until then), as a
slow link from the sensors would deliver it. Without noise and delay the measured state is the
true state itself (same array values).
"""

from __future__ import annotations

import math
import zlib
from collections import deque
from collections.abc import Sequence

import numpy as np

__all__ = ["SENSE_PURPOSE", "Sensors"]

SENSE_PURPOSE = 0x7365  # "se": the purpose key of the measurement-noise streams


class Sensors:
    """Noisy, delayed measurement of the true states; see the module docstring.

    Parameters
    ----------
    names
        UAV names (agent axis).
    position_noise_m, heading_noise_deg, speed_noise_mps
        Standard deviations.
    delay_steps
        Measurement delay in steps.
    seed
        The run's master seed.
    """

    def __init__(
        self,
        names: Sequence[str],
        position_noise_m: float,
        heading_noise_deg: float,
        speed_noise_mps: float,
        delay_steps: int,
        seed: int,
    ) -> None:
        self.keys = [zlib.crc32(n.encode("utf-8")) for n in names]
        self.sigma = np.array(
            [position_noise_m, position_noise_m, math.radians(heading_noise_deg), speed_noise_mps]
        )
        self.delay = delay_steps
        self.seed = seed
        self.noisy = bool(np.any(self.sigma > 0.0))
        self.readings: deque[np.ndarray] = deque(maxlen=delay_steps + 1)

    def measure(self, step: int, true: np.ndarray) -> np.ndarray:
        """The state ``(A, 4)`` the controllers hold at step ``step`` from ``true (A, 4)``."""
        reading = np.array(true, dtype=float)
        if self.noisy:
            noise = np.array(
                [
                    np.random.default_rng([self.seed, key, step, SENSE_PURPOSE]).standard_normal(4)
                    for key in self.keys
                ]
            )
            reading += self.sigma * noise
        if not self.readings:
            self.readings.extend([reading] * (self.delay + 1))
        else:
            self.readings.append(reading)
        return self.readings[0].copy()
