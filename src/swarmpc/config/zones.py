"""``[[no_fly_zone]]``: a circle or a simple polygon, static or moving (docs/scenario.md)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from swarmpc.config.checks import (
    MAX_COORDINATE_M,
    MAX_LIMIT,
    MISSING,
    _checked,
    _float,
    _set,
    _Table,
    check_float,
    check_pair,
    check_position,
)
from swarmpc.errors import ScenarioError

__all__ = ["NoFlyZoneConfig", "check_velocity"]


@dataclass(frozen=True, slots=True, kw_only=True)
class NoFlyZoneConfig(_Table):
    """One ``[[no_fly_zone]]``: a circle (``center_m``, ``radius_m``) or a simple polygon
    (``polygon_m``, vertices in order), moving at ``velocity_mps`` from t = 0 (m/s; zero:
    static); the safe ring is ``(safe_factor − 1)`` times the zone's size (its radius, or a
    polygon's equivalent radius sqrt(area / π)) wide. Geometry in :mod:`swarmpc.core.zones`."""

    _where = "no_fly_zone"
    _checks = _checked(safe_factor=_float(gt=1, le=1e3))
    center_m: tuple[float, float] | None = None
    radius_m: float | None = None
    polygon_m: tuple[tuple[float, float], ...] | None = None
    velocity_mps: tuple[float, float] = (0.0, 0.0)
    safe_factor: float = 1.5

    def _validate(self) -> None:
        from swarmpc.core.zones import polygon_problem

        where = self._where
        _set(self, "velocity_mps", check_velocity(f"{where}.velocity_mps", self.velocity_mps))
        if self.polygon_m is None:
            _set(self, "center_m", check_position(f"{where}.center_m", _given(self.center_m)))
            _set(self, "radius_m", check_float(f"{where}.radius_m", _given(self.radius_m), gt=0,
                                               le=MAX_COORDINATE_M))  # fmt: skip
            return
        for name in ("center_m", "radius_m"):
            if getattr(self, name) is not None:
                raise ScenarioError(f"{where}.{name}", getattr(self, name),
                                    "nothing: a zone is a circle (center_m, radius_m) or a "
                                    "polygon (polygon_m), not both")  # fmt: skip
        raw = self.polygon_m
        if not isinstance(raw, list | tuple) or len(raw) < 3:
            raise ScenarioError(f"{where}.polygon_m", raw, "at least 3 vertices [x, y]")
        points = tuple(check_position(f"{where}.polygon_m[{k}]", p) for k, p in enumerate(raw))
        problem = polygon_problem(points)
        if problem is not None:
            index, expected = problem
            if index is None:
                raise ScenarioError(f"{where}.polygon_m", [list(p) for p in points], expected)
            raise ScenarioError(f"{where}.polygon_m[{index}]", list(points[index]), expected)
        _set(self, "polygon_m", points)

    @property
    def is_polygon(self) -> bool:
        """Whether the zone is a polygon (else a circle)."""
        return self.polygon_m is not None

    @property
    def size_m(self) -> float:
        """The zone's size R (m): its radius, or a polygon's equivalent radius sqrt(A / π)."""
        from swarmpc.core.zones import equivalent_radius

        if self.polygon_m is not None:
            return equivalent_radius(np.asarray(self.polygon_m))
        return float(self.radius_m)  # type: ignore[arg-type]

    @property
    def safe_radius_m(self) -> float:
        """Safe radius d_safe = safe_factor · R in m (a polygon: R + the ring's width)."""
        return self.safe_factor * self.size_m

    @property
    def ring_m(self) -> float:
        """Width of the safe ring beyond the zone's edge (m): ``(safe_factor − 1) R``."""
        return self.safe_radius_m - self.size_m

    @property
    def anchor_m(self) -> tuple[float, float]:
        """A point that names the zone at t = 0 (m): a circle's centre, a polygon's
        bounding-box centre."""
        if self.polygon_m is None:
            return self.center_m  # type: ignore[return-value]
        from swarmpc.core.zones import bounding_circle

        centre, _ = bounding_circle(np.asarray(self.polygon_m))
        return float(centre[0]), float(centre[1])

    @property
    def outer_radius_m(self) -> float:
        """Radius (m) around :attr:`anchor_m` that holds the zone (a circle's radius)."""
        if self.polygon_m is None:
            return float(self.radius_m)  # type: ignore[arg-type]
        from swarmpc.core.zones import bounding_circle

        return bounding_circle(np.asarray(self.polygon_m))[1]

    @property
    def moving(self) -> bool:
        """Whether the zone has a non-zero velocity."""
        return self.velocity_mps != (0.0, 0.0)

    def signed_distance_m(self, points: Any, time_s: Any = 0.0) -> np.ndarray:
        """Signed distance to the zone's edge at ``time_s`` (positive inside, m), shape
        ``(...)`` of points ``(..., 2)``; ``time_s`` broadcasts against ``(...)``."""
        from swarmpc.core.zones import circle_signed_distance, polygon_signed_distance

        p = np.asarray(points, dtype=float)
        t = np.asarray(time_s, dtype=float)[..., None]
        if self.moving:
            p = p - t * np.asarray(self.velocity_mps)
        if self.polygon_m is None:
            return circle_signed_distance(p, np.asarray(self.center_m), float(self.radius_m))  # type: ignore[arg-type]
        return polygon_signed_distance(p, np.asarray(self.polygon_m))[0]

    def describe(self) -> str:
        """A short description for messages: ``centre [x, y] m, radius R m`` or
        ``polygon of V vertices around [x, y] m``, and the velocity if moving."""
        x, y = self.anchor_m
        if self.polygon_m is None:
            text = f"centre [{x:g}, {y:g}] m, radius {self.radius_m:g} m"
        else:
            text = f"polygon of {len(self.polygon_m)} vertices around [{x:g}, {y:g}] m"
        if self.moving:
            vx, vy = self.velocity_mps
            text += f", moving at [{vx:g}, {vy:g}] m/s"
        return text


def _given(value: Any) -> Any:
    """``MISSING`` for a field left out (None), so its check reports it as required."""
    return MISSING if value is None else value


def check_velocity(field: str, value: Any) -> tuple[float, float]:
    """A ``[vx, vy]`` pair in m/s within ±MAX_LIMIT speed."""
    vx, vy = check_pair(field, value)
    bound = MAX_LIMIT["speed_mps"]
    if max(abs(vx), abs(vy)) > bound:
        raise ScenarioError(field, value, f"a pair [vx, vy] within ±{bound:g} m/s")
    return vx, vy
