"""Reference trajectories of the formation centre (docs/method.md).

A reference gives the desired centre position ``r_p(t)`` and heading ``θ_ref(t)``. Adding a
kind is one new subclass registered in :data:`REFERENCE_TYPES`.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

__all__ = [
    "REFERENCE_TYPES",
    "CircleReference",
    "LineReference",
    "Reference",
    "RouteError",
    "WaypointsReference",
    "make_reference",
    "min_turn_radius",
]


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


class RouteError(ValueError):
    """A waypoint route that cannot be built (its message names the field and the problem)."""

    def __init__(self, field: str, value: Any, expected: str) -> None:
        super().__init__(f"{field}: got {value!r}, expected {expected}")
        self.field, self.value, self.expected = field, value, expected


def min_turn_radius(speed_mps: float, yaw_rate_radps: float, fraction: float = 0.5) -> float:
    """Smallest turn radius (m) of a waypoint route flown at ``speed_mps``: ``v / (k ω_max)``.

    The reference turns at ``k = fraction`` of the yaw-rate limit ``ω_max`` (rad/s), so the
    formation keeps the rest to correct errors; every UAV of a rigid formation turns at the
    centre's yaw rate, the outer ones at a higher speed (``v (R + left) / R``).
    """
    return float(speed_mps) / (fraction * float(yaw_rate_radps))


@dataclass(frozen=True)
class WaypointsReference(Reference):
    """A route through waypoints: straight legs joined by circular arcs of one radius.

    Construction (documented in docs/scenario.md): leg k runs from ``points[k]`` to
    ``points[k+1]`` (and, with ``loop``, from the last point back to the first) at the constant
    speed ``speeds[k]`` (m/s). At every interior corner (every corner, with ``loop``) the two
    legs are joined by the arc of radius ``turn_radius`` (m) tangent to both: it starts
    ``R tan(Δ/2)`` before the corner and ends as far after it, Δ the change of heading, and is
    flown at the incoming leg's speed. Each leg's straight part is what its two arcs leave of it;
    a leg too short for them is refused. Without ``loop`` the reference starts at the first
    point and, after the last, goes straight on along the last leg; with ``loop`` it starts where
    the turn at the first point ends and repeats. Times before 0 extend the first leg backwards.

    Parameters
    ----------
    points
        Waypoints ``(N, 2)`` in m, N ≥ 2 (N ≥ 3 with ``loop``).
    speeds
        Speed of each leg in m/s, ``(N − 1,)`` or ``(N,)`` with ``loop``.
    turn_radius
        Radius of every turn in m.
    loop
        Whether the route closes back to the first point and repeats.
    """

    points: tuple[tuple[float, float], ...]
    speeds: tuple[float, ...]
    turn_radius: float
    loop: bool = False
    kind: ClassVar[str] = "waypoints"
    _segments: dict[str, np.ndarray] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        segments = _route_segments(self.points, self.speeds, self.turn_radius, self.loop)
        object.__setattr__(self, "_segments", segments)

    @property
    def duration(self) -> float:
        """Time (s) to fly the route once (to the last point; with ``loop`` one lap)."""
        return float(self._segments["end"])

    def _locate(self, t: np.ndarray | float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Segment index, time into it (s) and completed laps (0 without a loop), all of
        ``t``'s shape."""
        seg = self._segments
        tt = np.asarray(t, dtype=float)
        laps = np.zeros_like(tt)
        if self.loop:
            laps = np.floor(tt / self.duration)
            tt = tt - laps * self.duration
        # Before 0 the first segment (a straight leg) runs backwards; without a loop the last
        # segment is the straight on after the last point, its end time infinite.
        k = np.clip(np.searchsorted(seg["t1"], tt, side="right"), 0, len(seg["t1"]) - 1)
        return k, tt - seg["t0"][k], laps

    def position(self, t: np.ndarray | float) -> np.ndarray:
        seg = self._segments
        k, tau, _ = self._locate(t)
        dist = seg["speed"][k] * tau
        h0 = seg["heading"][k]
        turn = seg["turn"][k]  # +1 left, -1 right, 0 straight
        straight = turn == 0
        r = self.turn_radius
        with np.errstate(invalid="ignore", divide="ignore"):
            phi = np.where(straight, 0.0, dist / r) * turn
            # A left arc turns about the centre R to the left of the start point.
            ax = np.where(straight, dist * np.cos(h0),
                          r * turn * (np.sin(h0 + phi) - np.sin(h0)))  # fmt: skip
            ay = np.where(straight, dist * np.sin(h0),
                          -r * turn * (np.cos(h0 + phi) - np.cos(h0)))  # fmt: skip
        return np.stack((seg["x"][k] + ax, seg["y"][k] + ay), axis=-1)

    def heading(self, t: np.ndarray | float) -> np.ndarray:
        seg = self._segments
        k, tau, laps = self._locate(t)
        phi = seg["speed"][k] * tau / self.turn_radius * seg["turn"][k]
        # Continuous over laps: each lap adds the loop's total turn (±2π per winding).
        return np.asarray(seg["heading"][k] + phi + laps * seg["lap_turn"], dtype=float)

    def turns(self) -> list[tuple[float, float]]:
        """``(direction, speed)`` of every turn in route order: +1 left, −1 right; m/s."""
        seg = self._segments
        return [(float(d), float(v)) for d, v in zip(seg["turn"], seg["speed"], strict=True)
                if d != 0]  # fmt: skip

    def speed(self, t: np.ndarray | float) -> np.ndarray:
        """Reference speed in m/s at ``t``, shape ``t.shape``."""
        k, _, _ = self._locate(t)
        return np.asarray(self._segments["speed"][k], dtype=float)

    @classmethod
    def from_config(cls, config: Any) -> WaypointsReference:
        return cls(
            points=tuple((float(p[0]), float(p[1])) for p in config.points_m),
            speeds=tuple(float(v) for v in config.speed_mps),
            turn_radius=float(config.turn_radius_m),
            loop=bool(config.loop),
        )


def _route_segments(
    points: Any, speeds: Any, radius: float, loop: bool
) -> dict[str, np.ndarray]:
    """The route as alternating straight and arc segments: start point, heading, turn sign,
    speed and start/end times of each, arrays ``(S,)``. Raises :class:`RouteError`."""
    p = np.asarray(points, dtype=float)
    if p.ndim != 2 or p.shape[1] != 2 or len(p) < 2:
        raise RouteError("reference.points_m", points, "at least 2 points [x, y]")
    if loop and len(p) < 3:
        raise RouteError("reference.points_m", points, "at least 3 points with loop = true")
    legs = len(p) if loop else len(p) - 1
    v = np.asarray(speeds, dtype=float).reshape(-1)
    if v.shape != (legs,) or not np.all(v > 0):
        raise RouteError("reference.speed_mps", speeds, f"{legs} speeds > 0, one per leg")
    if not radius > 0:
        raise RouteError("reference.turn_radius_m", radius, "a radius > 0")
    ends = np.roll(p, -1, axis=0)[:legs]
    vec = ends - p[:legs]
    length = np.hypot(vec[:, 0], vec[:, 1])
    for short in np.flatnonzero(length <= 1e-9):
        raise RouteError("reference.points_m", points,
                         f"distinct consecutive points (leg {short} has length 0)")  # fmt: skip
    heading = np.arctan2(vec[:, 1], vec[:, 0])
    # Corner c joins leg c-1 to leg c; without a loop the first and last points have none.
    corners = range(legs) if loop else range(1, legs)
    delta = np.zeros(legs)  # change of heading at the start of each leg, (−π, π]
    for c in corners:
        d = float(np.pi - np.mod(np.pi - (heading[c] - heading[c - 1]), 2 * np.pi))
        if abs(d) > np.pi - 1e-6:
            raise RouteError("reference.points_m", points,
                             f"no turn back at point {c} (legs {c - 1} and {c} are opposite)")
        delta[c] = d
    # Headings unwrapped along the route (each leg's is the last one's plus the turn), so the
    # reference heading is continuous: a route that winds round has headings beyond ±π.
    heading = heading[0] + np.concatenate(([0.0], np.cumsum(delta[1:])))
    cut = radius * np.tan(np.abs(delta) / 2)  # arc's tangent length at the start of each leg
    cut_end = np.roll(cut, -1) if loop else np.append(cut[1:], 0.0)
    for k in range(legs):
        if cut[k] + cut_end[k] > length[k] + 1e-9:
            raise RouteError(
                "reference.points_m", points,
                f"legs long enough for their turns: leg {k} is {length[k]:.1f} m, its turns "
                f"of radius {radius:.1f} m need {cut[k] + cut_end[k]:.1f} m (fewer or wider-apart "
                "points, slower legs or a larger limits.yaw_rate_radps)")  # fmt: skip
    rows: list[tuple[float, ...]] = []  # x, y, heading, turn, speed, duration
    unit = vec / length[:, None]
    for k in range(legs):
        start = p[k] + unit[k] * cut[k]
        straight = length[k] - cut[k] - cut_end[k]
        rows.append((*start, heading[k], 0.0, v[k], straight / v[k]))
        nxt = (k + 1) % legs
        if (loop or k + 1 < legs) and delta[nxt] != 0.0:
            arc_start = ends[k] - unit[k] * cut_end[k]
            arc = radius * abs(delta[nxt])
            rows.append((*arc_start, heading[k], float(np.sign(delta[nxt])), v[k], arc / v[k]))
    if not loop:  # the straight on after the last point
        rows.append((*p[-1], heading[-1], 0.0, v[-1], np.inf))
    table = np.array(rows)
    t1 = np.cumsum(table[:, 5])
    t0 = np.concatenate(([0.0], t1[:-1]))
    end = float(t1[-1]) if loop else float(t0[-1])
    out = {"x": table[:, 0], "y": table[:, 1], "heading": table[:, 2], "turn": table[:, 3],
           "speed": table[:, 4], "t0": t0, "t1": t1, "end": np.array(end),
           "lap_turn": np.array(delta.sum() if loop else 0.0)}  # fmt: skip
    return out


REFERENCE_TYPES: dict[str, type[Reference]] = {
    CircleReference.kind: CircleReference,
    LineReference.kind: LineReference,
    WaypointsReference.kind: WaypointsReference,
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
