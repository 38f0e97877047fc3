"""Reference trajectories of the formation centre (docs/method.md).

A reference gives the desired centre position ``r_p(t)`` and heading ``θ_ref(t)``. Adding a
kind is one new subclass registered in :data:`REFERENCE_TYPES`.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

__all__ = ["REFERENCE_TYPES", "CircleReference", "LineReference", "Reference", "make_reference"]


class Reference(ABC):
    """Formation-centre reference; times in seconds, broadcast over any shape."""

    kind: ClassVar[str]

    @abstractmethod
    def position(self, t: np.ndarray | float) -> np.ndarray:
        """Centre position in m, shape ``(*t.shape, 2)``."""

    @abstractmethod
    def heading(self, t: np.ndarray | float) -> np.ndarray:
        """Reference heading in rad (counter-clockwise from +x), shape ``t.shape``."""

    @classmethod
    @abstractmethod
    def from_config(cls, config: Any) -> Reference:
        """Build from the scenario's reference table."""


@dataclass(frozen=True)
class CircleReference(Reference):
    """Uniform motion on a circle.

    ``center`` (m), ``radius`` (m), ``speed`` (m/s), ``clockwise``; the start point is at polar
    angle ``start_angle`` (rad) of the circle.
    """

    center: tuple[float, float]
    radius: float
    speed: float
    clockwise: bool
    start_angle: float
    kind: ClassVar[str] = "circle"

    def _angle(self, t: np.ndarray | float) -> np.ndarray:
        sign = -1.0 if self.clockwise else 1.0
        return self.start_angle + sign * (self.speed / self.radius) * np.asarray(t, dtype=float)

    def position(self, t: np.ndarray | float) -> np.ndarray:
        phi = self._angle(t)
        return np.stack(
            (
                self.center[0] + self.radius * np.cos(phi),
                self.center[1] + self.radius * np.sin(phi),
            ),
            axis=-1,
        )

    def heading(self, t: np.ndarray | float) -> np.ndarray:
        offset = -0.5 * math.pi if self.clockwise else 0.5 * math.pi
        return self._angle(t) + offset

    @classmethod
    def from_config(cls, config: Any) -> CircleReference:
        return cls(
            center=(float(config.center_m[0]), float(config.center_m[1])),
            radius=float(config.radius_m),
            speed=float(config.speed_mps),
            clockwise=bool(config.clockwise),
            start_angle=math.radians(config.start_angle_deg),
        )


@dataclass(frozen=True)
class LineReference(Reference):
    """Uniform motion on a straight line from ``start`` (m) at ``heading_rad`` and ``speed``."""

    start: tuple[float, float]
    heading_rad: float
    speed: float
    kind: ClassVar[str] = "line"

    def position(self, t: np.ndarray | float) -> np.ndarray:
        dist = self.speed * np.asarray(t, dtype=float)
        return np.stack(
            (
                self.start[0] + dist * math.cos(self.heading_rad),
                self.start[1] + dist * math.sin(self.heading_rad),
            ),
            axis=-1,
        )

    def heading(self, t: np.ndarray | float) -> np.ndarray:
        return np.full(np.shape(t), self.heading_rad, dtype=float)

    @classmethod
    def from_config(cls, config: Any) -> LineReference:
        return cls(
            start=(float(config.start_m[0]), float(config.start_m[1])),
            heading_rad=math.radians(config.heading_deg),
            speed=float(config.speed_mps),
        )


REFERENCE_TYPES: dict[str, type[Reference]] = {
    CircleReference.kind: CircleReference,
    LineReference.kind: LineReference,
}


def make_reference(config: Any) -> Reference:
    """Build the reference described by a scenario reference config (dispatch on ``kind``)."""
    try:
        cls = REFERENCE_TYPES[config.kind]
    except KeyError:
        raise ValueError(
            f"reference.kind: got {config.kind!r}, expected one of {sorted(REFERENCE_TYPES)}"
        ) from None
    return cls.from_config(config)
