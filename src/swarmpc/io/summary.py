"""The typed content of ``summary.json`` (README, Usage): frozen records, JSON both ways.

:class:`Summary` is what :func:`swarmpc.io.metrics.summarise` returns, what ``summary.json``
holds (``Summary.to_dict`` gives the JSON object, ``Summary.from_dict`` reads it back, and
``from_dict(to_dict(s)) == s``) and what the report and the terminal summary read. The JSON keys
are the field names; records added after the first release have defaults, so an older
``summary.json`` still reads. Units are in the names (m, s, rad, mps); chatter is a fraction of
the input's range per step.
"""

from __future__ import annotations

import dataclasses
import functools
import json
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from swarmpc.control.messages import MessageCounts
from swarmpc.errors import SwarmpcError

__all__ = [
    "Chatter",
    "InputChatter",
    "LastQuarter",
    "LinkMetrics",
    "LinksAll",
    "MessageCounts",
    "Network",
    "PhaseSolves",
    "PhaseSpan",
    "Separation",
    "SlotError",
    "SolveCounts",
    "Summary",
    "Timing",
    "Tracking",
    "ZoneMetrics",
    "last_quarter_start",
    "network_from_dict",
    "read_summary",
]


def last_quarter_start(steps: int) -> int:
    """First step of the last quarter of a ``steps``-step run (at least its last step), over
    which the summary's ``last_quarter`` figures are measured."""
    return steps - max(1, steps // 4)


@dataclass(frozen=True)
class PhaseSolves:
    """Solves of one UAV in one phase: ``total`` of ``steps``, and per condition label."""

    total: int
    steps: int
    per_condition: dict[str, int]


@dataclass(frozen=True)
class SolveCounts:
    """Solves of one UAV: ``total``, the count ``without_triggering`` (one per step), per
    condition label (a solve counts under every condition that fired at it) and per phase."""

    total: int
    without_triggering: int
    per_condition: dict[str, int]
    per_phase: dict[str, PhaseSolves]


@dataclass(frozen=True)
class Tracking:
    """Centre tracking error ‖p_c − r_p‖ against the threshold ε_p (``threshold_m``).

    ``convergence_time_s`` is the first time after which the error stays below ε_p (None:
    never); ``max_after_convergence_m`` the largest error after it.
    """

    threshold_m: float
    final_error_m: float
    final_rms_m: float
    max_second_half_m: float
    first_below_threshold_s: float | None
    max_after_convergence_m: float | None
    convergence_time_s: float | None


@dataclass(frozen=True)
class LinkMetrics:
    """Distance (m) and angle (rad) errors of one link; the last quarter of the run."""

    desired_distance_m: float
    mean_distance_last_quarter_m: float
    max_abs_distance_error_last_quarter_m: float
    mean_abs_angle_error_last_quarter_rad: float
    max_abs_angle_error_last_quarter_rad: float
    distance_tolerance_m: float
    distance_first_within_s: float | None


@dataclass(frozen=True)
class LinksAll:
    """When the worst link first came (and stayed) within the distance tolerance ε_d."""

    distance_first_within_s: float | None
    distance_settled_s: float | None


@dataclass(frozen=True)
class ZoneMetrics:
    """One no-fly zone: geometry, the smallest clearance of any UAV to its edge (m: d − R for
    a circle, the distance to the nearest edge for a polygon, where the zone was at that time;
    negative inside), the UAV-steps inside it (``violations``), and the first entry (time,
    UAV) and the deepest point (m). A polygon's ``center_m`` is its bounding-box centre and
    ``radius_m`` its equivalent radius; ``polygon_m`` and ``velocity_mps`` are given for
    polygons and moving zones (None otherwise)."""

    center_m: tuple[float, float]
    radius_m: float
    safe_radius_m: float
    min_clearance_m: float
    violations: int
    first_violation_s: float | None = None
    first_violation_uav: str | None = None
    max_depth_m: float = 0.0
    polygon_m: tuple[tuple[float, float], ...] | None = None
    velocity_mps: tuple[float, float] | None = None


@dataclass(frozen=True)
class LastQuarter:
    """Means over the last quarter of one UAV's speed, yaw rate, acceleration and heading."""

    mean_speed_mps: float
    mean_yaw_rate_radps: float
    mean_accel_mps2: float
    mean_heading_deg: float


@dataclass(frozen=True)
class Timing:
    """Wall time, UAV-solves, solve time median and p95 (s), cost evaluations."""

    wall_time_s: float
    uav_solves: int
    solve_time_median_s: float | None
    solve_time_p95_s: float | None
    evaluations_total: int
    evaluations_per_solve: float | None


@dataclass(frozen=True)
class PhaseSpan:
    """A phase of the run: ``name`` from ``start_s`` to ``end_s`` (s)."""

    name: str
    start_s: float
    end_s: float


@dataclass(frozen=True)
class Separation:
    """Distances between every pair of UAVs (not only linked ones), over every step.

    ``min_distance_m`` is the smallest, between ``min_pair`` at ``min_time_s``;
    ``steps_below`` counts the steps at which some pair was closer than ``minimum_m``
    (``safety.min_separation_m``), the first of them at ``first_below_s`` (pair
    ``first_below_pair``). Fewer than two UAVs: no distances (None). ``pairs_below`` names
    every pair that came closer than the minimum, with its closest distance (m), closest
    first; ``collision_m`` (``safety.collision_m``) and ``steps_below_collision`` the steps at
    which some pair was closer than that; ``fallbacks`` the UAV-steps flown on a plan that
    breaks a constraint because no feasible plan was found, per UAV in
    ``fallbacks_per_uav``.
    """

    minimum_m: float
    min_distance_m: float | None
    min_pair: tuple[str, str] | None
    min_time_s: float | None
    steps_below: int
    first_below_s: float | None
    first_below_pair: tuple[str, str] | None
    pairs_below: tuple[tuple[str, str, float], ...] = ()
    collision_m: float = 30.0
    steps_below_collision: int = 0
    fallbacks: int = 0
    fallbacks_per_uav: dict[str, int] = field(default_factory=dict)


@dataclass(frozen=True)
class SlotError:
    """One UAV's distance (m) from its slot p_c + R(θ_ref) o_i, over the last quarter."""

    max_last_quarter_m: float
    rms_last_quarter_m: float


@dataclass(frozen=True)
class InputChatter:
    """Mean |Δu| per step as a fraction of the input's range (max − min), over all UAVs.

    ``after_convergence`` counts from the centre's convergence time (None if it never
    converged); ``worst_uav_after_convergence`` is the largest per-UAV value there.
    """

    overall: float
    after_convergence: float | None
    worst_uav_after_convergence: float | None


@dataclass(frozen=True)
class Chatter:
    """Chatter of the acceleration and the yaw rate."""

    accel: InputChatter
    yaw_rate: InputChatter


@dataclass(frozen=True)
class Network:
    """Message accounting of a run (docs/networking.md), per UAV and in total.

    ``world`` holds the world process's own counters (networked runs only), ``dropped_by_reason``
    the payloads the world refused by reason, ``rejected_by_reason`` those the world and every
    agent refused, by reason (forged, replayed, foreign, malformed, out of range, rate-limited
    hellos; networked runs only), ``events`` agent crashes, restarts and unexpected exits.
    """

    transport: str
    per_uav: dict[str, MessageCounts]
    total: MessageCounts
    world: dict[str, int] = field(default_factory=dict)
    dropped_by_reason: dict[str, int] = field(default_factory=dict)
    events: tuple[str, ...] = ()
    rejected_by_reason: dict[str, int] = field(default_factory=dict)


def network_from_dict(data: Any, where: str = "network") -> Network:
    """The :class:`Network` record of the accounting a transport returns (plain dict)."""
    result: Network = _build(Network, data, where)
    return result


@dataclass(frozen=True)
class Summary:
    """Everything ``summary.json`` holds; per-UAV and per-link records keyed by name."""

    name: str
    seed: int
    version: str
    algorithm: str
    steps: int
    dt_s: float
    uavs: tuple[str, ...]
    triggered: bool
    rule: str
    solves: dict[str, SolveCounts]
    tracking: Tracking
    links: dict[str, LinkMetrics]
    links_all: LinksAll
    no_fly_zones: tuple[ZoneMetrics, ...]
    last_quarter: dict[str, LastQuarter]
    timing: Timing
    phases: tuple[PhaseSpan, ...]
    kernel: str = "numpy"
    kernel_threads: int = 1
    separation: Separation | None = None
    slots: dict[str, SlotError] = field(default_factory=dict)
    chatter: Chatter | None = None
    network: Network | None = None
    slot_tolerance_m: float | None = None

    def to_dict(self) -> dict[str, Any]:
        """The JSON object of ``summary.json`` (tuples as lists)."""
        result: dict[str, Any] = _plain(self)
        return result

    def to_json(self) -> str:
        """``summary.json`` text: indented, no NaN or inf."""
        return json.dumps(self.to_dict(), indent=2, allow_nan=False) + "\n"

    @classmethod
    def from_dict(cls, data: Any, where: str = "summary.json") -> Summary:
        """Read a parsed ``summary.json`` back; :class:`SwarmpcError` naming the bad key."""
        result: Summary = _build(cls, data, where)
        return result


def read_summary(folder: Path | str) -> Summary:
    """The :class:`Summary` of run folder ``folder`` (its ``summary.json``)."""
    path = Path(folder) / "summary.json"
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise SwarmpcError(f"{path}: missing; is {folder} a run folder?") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise SwarmpcError(f"{path}: not readable JSON ({error})") from None
    return Summary.from_dict(data, str(path))


def _plain(value: Any) -> Any:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return value


@functools.cache
def _hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _bad(where: str, value: Any, expected: str) -> SwarmpcError:
    shown = repr(value)
    shown = shown if len(shown) <= 60 else shown[:57] + "..."
    return SwarmpcError(f"{where}: got {shown}, expected {expected}")


def _build(tp: Any, value: Any, where: str) -> Any:
    """``value`` (parsed JSON) as type ``tp``: dataclasses, dict, tuple, Optional, scalars."""
    origin = typing.get_origin(tp)
    if dataclasses.is_dataclass(tp) and isinstance(tp, type):
        if not isinstance(value, dict):
            raise _bad(where, value, f"an object ({tp.__name__})")
        kwargs = {}
        for f in dataclasses.fields(tp):
            if f.name in value:
                kwargs[f.name] = _build(_hints(tp)[f.name], value[f.name], f"{where}.{f.name}")
            elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise _bad(f"{where}.{f.name}", None, "a value (the key is missing)")
        return tp(**kwargs)
    if origin in (typing.Union, types.UnionType):
        options = typing.get_args(tp)
        if value is None and type(None) in options:
            return None
        (inner,) = (o for o in options if o is not type(None))
        return _build(inner, value, where)
    if origin is dict:
        _, item = typing.get_args(tp)
        if not isinstance(value, dict):
            raise _bad(where, value, "an object")
        return {str(k): _build(item, v, f"{where}.{k}") for k, v in value.items()}
    if origin is tuple:
        args = typing.get_args(tp)
        if not isinstance(value, list):
            raise _bad(where, value, "an array")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(_build(args[0], v, f"{where}[{k}]") for k, v in enumerate(value))
        if len(value) != len(args):
            raise _bad(where, value, f"an array of {len(args)}")
        return tuple(
            _build(a, v, f"{where}[{k}]") for k, (a, v) in enumerate(zip(args, value, strict=True))
        )
    if tp is float:
        if isinstance(value, int | float) and not isinstance(value, bool):
            return float(value)
        raise _bad(where, value, "a number")
    if tp in (int, str, bool):
        if isinstance(value, tp) and not (tp is int and isinstance(value, bool)):
            return value
        raise _bad(where, value, f"a {tp.__name__}")
    raise TypeError(f"no JSON reader for {tp!r} at {where}")  # a new field type: add it above
