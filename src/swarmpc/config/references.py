"""The ``[reference]`` tables: one frozen config class per kind (``circle``, ``line``,
``waypoints``), registered in :data:`REFERENCE_KINDS` (re-exported by
:mod:`swarmpc.config.tables`). The paths themselves are :mod:`swarmpc.core.reference`'s.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from swarmpc.config.checks import (
    MAX_COORDINATE_M,
    _checked,
    _expect,
    _float,
    _set,
    _Table,
    check_angle_deg,
    check_bool,
    check_float,
    check_position,
)
from swarmpc.errors import ScenarioError

__all__ = [
    "REFERENCE_KINDS",
    "CircleReferenceConfig",
    "LineReferenceConfig",
    "ReferenceConfig",
    "WaypointsReferenceConfig",
]


@dataclass(frozen=True, slots=True, kw_only=True)
class ReferenceConfig(_Table):
    """Base of the ``[reference]`` kinds; a new kind is one subclass put in REFERENCE_KINDS."""

    _where = "reference"
    kind: ClassVar[str] = ""


@dataclass(frozen=True, slots=True, kw_only=True)
class CircleReferenceConfig(ReferenceConfig):
    """``kind = "circle"``: uniform motion on a circle from polar angle ``start_angle_deg``."""

    kind = "circle"
    _checks = _checked(
        center_m=check_position,
        radius_m=_float(gt=0, le=MAX_COORDINATE_M),
        speed_mps=_float(gt=0),
        clockwise=check_bool,
        start_angle_deg=check_angle_deg,
    )
    center_m: tuple[float, float]
    radius_m: float
    speed_mps: float
    clockwise: bool
    start_angle_deg: float = 0.0


@dataclass(frozen=True, slots=True, kw_only=True)
class LineReferenceConfig(ReferenceConfig):
    """``kind = "line"``: uniform straight motion from ``start_m`` along ``heading_deg``."""

    kind = "line"
    _checks = _checked(start_m=check_position, heading_deg=check_angle_deg, speed_mps=_float(gt=0))
    start_m: tuple[float, float]
    heading_deg: float
    speed_mps: float


@dataclass(frozen=True, slots=True, kw_only=True)
class WaypointsReferenceConfig(ReferenceConfig):
    """``kind = "waypoints"``: a route through ``points_m`` at ``speed_mps`` (one value or
    one per leg, stored per leg), ``loop`` to close and repeat it; turns of ``turn_radius_m``
    (``None``: resolved by the scenario to the smallest flyable radius, see
    :func:`swarmpc.core.reference.min_turn_radius`). The construction is
    :class:`swarmpc.core.reference.WaypointsReference`'s."""

    kind = "waypoints"
    _checks = _checked(loop=check_bool)
    points_m: tuple[tuple[float, float], ...]
    speed_mps: tuple[float, ...]
    loop: bool = False
    turn_radius_m: float | None = None

    def _validate(self) -> None:
        from swarmpc.core.reference import RouteError, WaypointsReference

        raw = self.points_m
        if not isinstance(raw, list | tuple) or len(raw) < 2:
            raise ScenarioError("reference.points_m", raw, _expect(raw, "at least 2 points [x, y]"))
        points = tuple(check_position(f"reference.points_m[{k}]", p) for k, p in enumerate(raw))
        for k in range(1, len(points)):
            if points[k] in points[:k]:
                first = points.index(points[k])
                raise ScenarioError(f"reference.points_m[{k}]", list(points[k]),
                                    f"a point not repeated (it is points_m[{first}])")  # fmt: skip
        legs = len(points) if self.loop else len(points) - 1
        speed = self.speed_mps
        values = list(speed) if isinstance(speed, list | tuple) else [speed] * legs
        if len(values) != legs:
            raise ScenarioError("reference.speed_mps", speed,
                                f"one speed or {legs} (one per leg)")  # fmt: skip
        speeds = tuple(check_float("reference.speed_mps", v, gt=0) for v in values)
        _set(self, "points_m", points)
        _set(self, "speed_mps", speeds)
        if self.turn_radius_m is None:
            return
        radius = check_float("reference.turn_radius_m", self.turn_radius_m, gt=0,
                             le=MAX_COORDINATE_M)  # fmt: skip
        _set(self, "turn_radius_m", radius)
        try:
            WaypointsReference(points, speeds, radius, self.loop)
        except RouteError as error:
            raise ScenarioError(error.field, error.value, error.expected) from None


REFERENCE_KINDS: dict[str, type[ReferenceConfig]] = {
    cls.kind: cls
    for cls in (CircleReferenceConfig, LineReferenceConfig, WaypointsReferenceConfig)
}
"""Config class of every ``[reference]`` kind."""
