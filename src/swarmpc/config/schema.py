"""The scenario schema: value checks and the frozen config classes (SPEC section 7).

Every config class validates itself on construction, so :func:`dataclasses.replace`
re-validates too. Each field check takes the dotted field it reports, returns the value
normalised (ints to floats where a float is asked for, lists to tuples) and raises
:class:`~swarmpc.errors.ScenarioError` naming the field, the value and what was expected.
Reading and writing files lives in :mod:`swarmpc.config.load`, which re-exports these classes.
"""

from __future__ import annotations

import dataclasses
import difflib
import functools
import math
from collections.abc import Callable, Collection, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, ClassVar

from swarmpc.control.rules import Rule, parse_rule
from swarmpc.errors import ScenarioError

__all__ = [
    "INTEGRATORS",
    "MISSING",
    "REFERENCE_KINDS",
    "CircleReferenceConfig",
    "CommunicationConfig",
    "CostConfig",
    "CrashConfig",
    "FormationConfig",
    "LimitsConfig",
    "LineReferenceConfig",
    "MPCConfig",
    "MetricsConfig",
    "NetworkConfig",
    "NoFlyZoneConfig",
    "PhaseConfig",
    "ReferenceConfig",
    "SafetyConfig",
    "Scenario",
    "SimulationConfig",
    "SolverConfig",
    "TriggerConfig",
    "UAVConfig",
    "check_bool",
    "check_choice",
    "check_float",
    "check_int",
    "check_interval",
    "check_keys",
    "check_name",
    "check_pair",
    "check_str",
    "check_table",
    "check_table_list",
    "check_uav_name",
    "listing",
    "registry",
    "to_tuples",
]


class _Missing:
    """Marker for a required key the file does not give; it fails every check."""

    def __repr__(self) -> str:
        return "nothing"


MISSING: Any = _Missing()
"""Stand-in passed to a config class for a required key the file lacks."""

MAX_NAME_LENGTH = 64
# Beyond these, squared distances and products in the cost and the metrics come near float
# overflow long before anything physical (1e9 m is 2.6 times the distance to the Moon).
MAX_COORDINATE_M = 1.0e9
MAX_DT_S = 3600.0
MIN_DT_S = 1e-6
# Bounds that keep a run finite in time (issue 16): beyond them a run is effectively endless
# or its arrays exceed numpy's limits. MAX_TIME_S bounds phase start times.
MAX_STEPS = 10**7
MAX_HORIZON = 1000
MAX_POPULATION = 10_000
MAX_ITERATIONS = 100_000
MAX_TIME_S = MAX_DT_S * MAX_STEPS
# Cost weights and scales within these keep every solved cost finite: with coordinates within
# 1e9 m the largest term is far below 1e100 (no inf, no division by zero; issue 16).
MAX_WEIGHT = 1.0e6
MIN_SCALE_M, MAX_SCALE_M = 1.0e-3, 1.0e9
MIN_SCALE_RAD, MAX_SCALE_RAD = 1.0e-6, 10.0
# A UAV name appears in CSV cells and in link names "a-b": no "-" (links would be ambiguous:
# "a-b"+"c" and "a"+"b-c"), and no leading = + @ (a spreadsheet would run it as a formula).
UAV_NAME_FORBIDDEN = "-"
UAV_NAME_FORBIDDEN_START = "=+@"
MAX_LIMIT = {"accel_mps2": 1.0e4, "yaw_rate_radps": 1.0e2, "speed_mps": 1.0e5}


def _expect(value: Any, expected: str) -> str:
    return f"{expected} (required)" if value is MISSING else expected


def _is_number(value: Any) -> bool:
    # bool is an int subclass, but `true` is never a number in a scenario.
    return isinstance(value, int | float) and not isinstance(value, bool)


def _is_finite_number(value: Any) -> bool:
    """A number (not a bool) that is finite as a float; an int beyond float range is not."""
    if not _is_number(value):
        return False
    try:
        return math.isfinite(value)
    except OverflowError:  # e.g. 10**400: TOML integers are unbounded in tomllib
        return False


def listing(items: Iterable[str], limit: int = 10) -> str:
    """Comma-separated ``items``, shortened to ``limit`` entries."""
    items = list(items)
    shown = ", ".join(items[:limit])
    return shown + (f", ... ({len(items) - limit} more)" if len(items) > limit else "")


def check_float(
    field: str,
    value: Any,
    *,
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
) -> float:
    """Check a finite number (an int is accepted) within the given bounds; return it as float."""
    bounds = [
        f"{op} {bound:g}"
        for op, bound in ((">", gt), (">=", ge), ("<", lt), ("<=", le))
        if bound is not None
    ]
    expected = _expect(value, "a finite number" + (" " + " and ".join(bounds) if bounds else ""))
    if not _is_finite_number(value):
        raise ScenarioError(field, value, expected)
    number = float(value)
    if (
        (gt is not None and not number > gt)
        or (ge is not None and not number >= ge)
        or (lt is not None and not number < lt)
        or (le is not None and not number <= le)
    ):
        raise ScenarioError(field, value, expected)
    return number


def check_int(field: str, value: Any, *, ge: int | None = None, le: int | None = None) -> int:
    """Check an integer (not a bool, not a float) within the given bounds."""
    bounds = [f"{op} {bound}" for op, bound in ((">=", ge), ("<=", le)) if bound is not None]
    expected = _expect(value, "an integer" + (" " + " and ".join(bounds) if bounds else ""))
    if not isinstance(value, int) or isinstance(value, bool):
        raise ScenarioError(field, value, expected)
    if (ge is not None and value < ge) or (le is not None and value > le):
        raise ScenarioError(field, value, expected)
    return value


def check_bool(field: str, value: Any) -> bool:
    """Check a boolean (``true`` / ``false``)."""
    if not isinstance(value, bool):
        raise ScenarioError(field, value, _expect(value, "true or false"))
    return value


def check_str(field: str, value: Any) -> str:
    """Check a string."""
    if not isinstance(value, str):
        raise ScenarioError(field, value, _expect(value, "a string"))
    return value


def check_name(field: str, value: Any, *, max_length: int = MAX_NAME_LENGTH) -> str:
    """Check a name: a non-empty, printable string of at most ``max_length`` characters."""
    expected = _expect(value, f"a non-empty printable string of at most {max_length} characters")
    if (
        not isinstance(value, str)
        or not value.strip()
        or len(value) > max_length
        or not value.isprintable()
    ):
        raise ScenarioError(field, value, expected)
    return value


def check_uav_name(field: str, value: Any) -> str:
    """Check a UAV name: :func:`check_name`, without ``-`` and not starting with ``= + @``."""
    name = check_name(field, value)
    if UAV_NAME_FORBIDDEN in name or name[0] in UAV_NAME_FORBIDDEN_START:
        raise ScenarioError(
            field, value, "a name without '-' (it joins link names) that does not start "
            "with =, + or @ (spreadsheet formulas)"
        )  # fmt: skip
    return name


def check_choice(field: str, value: Any, choices: Collection[str]) -> str:
    """Check a string that is one of ``choices``."""
    if not isinstance(value, str) or value not in choices:
        raise ScenarioError(field, value, _expect(value, "one of " + listing(choices)))
    return value


def check_pair(field: str, value: Any) -> tuple[float, float]:
    """Check a two-number array such as ``[x, y]``; return it as a tuple of floats."""
    expected = _expect(value, "a pair of finite numbers [a, b]")
    if not isinstance(value, list | tuple) or len(value) != 2:
        raise ScenarioError(field, value, expected)
    if not all(_is_finite_number(v) for v in value):
        raise ScenarioError(field, value, expected)
    return float(value[0]), float(value[1])


def check_position(field: str, value: Any) -> tuple[float, float]:
    """Check an ``[x, y]`` pair in m within ±MAX_COORDINATE_M."""
    x, y = check_pair(field, value)
    if max(abs(x), abs(y)) > MAX_COORDINATE_M:
        raise ScenarioError(field, value, f"a pair [x, y] within ±{MAX_COORDINATE_M:g} m")
    return x, y


def check_interval(
    field: str, value: Any, *, min_ge: float | None = None, around_zero: bool = False
) -> tuple[float, float]:
    """Check a ``[min, max]`` pair with ``min < max``.

    Parameters
    ----------
    min_ge
        If given, ``min`` must be at least this.
    around_zero
        If true, ``min < 0 < max`` is required (zero input must be feasible).
    """
    if around_zero:
        expected = "[min, max] with min < 0 < max"
    elif min_ge is not None:
        expected = f"[min, max] with {min_ge:g} <= min < max"
    else:
        expected = "[min, max] with min < max"
    low, high = check_pair(field, value)
    if (
        not low < high
        or (min_ge is not None and low < min_ge)
        or (around_zero and not low < 0.0 < high)
    ):
        raise ScenarioError(field, value, expected)
    return low, high


def check_table(value: Any, where: str) -> Mapping[str, Any]:
    """Check that ``value`` is a table (a mapping with string keys)."""
    if not isinstance(value, Mapping):
        label = f"[{where}]" if where else "a top-level"
        raise ScenarioError(where or "scenario", value, _expect(value, f"a table {label}"))
    return value


def check_table_list(value: Any, where: str) -> list[Mapping[str, Any]]:
    """Check an array of tables such as ``[[uav]]``."""
    if not isinstance(value, list | tuple) or not all(isinstance(v, Mapping) for v in value):
        raise ScenarioError(where, value, _expect(value, f"an array of tables [[{where}]]"))
    return list(value)


def check_keys(table: Mapping[str, Any], where: str, allowed: Sequence[str]) -> None:
    """Reject a key of ``table`` that is not in ``allowed``; suggest the closest allowed one."""
    for key, value in table.items():
        if key not in allowed:
            hint = difflib.get_close_matches(str(key), allowed, n=1)
            place = f"[{where}]" if where else "the top level"
            expected = f"a key of {place}: {listing(allowed)}"
            if hint:
                expected += f" (did you mean {hint[0]!r}?)"
            raise ScenarioError(f"{where}.{key}" if where else str(key), value, expected)


def to_tuples(value: Any) -> Any:
    """Turn lists (recursively) into tuples; leave everything else alone."""
    if isinstance(value, list | tuple):
        return tuple(to_tuples(v) for v in value)
    return value


# --- config classes ----------------------------------------------------------------------------

Check = Callable[[str, Any], Any]
"""A field check: ``check(dotted_field, value) -> normalised value``."""


def _checked(**checks: Check) -> Mapping[str, Check]:
    """Field name -> check, read-only."""
    return MappingProxyType(checks)


def _float(
    *,
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
) -> Check:
    return functools.partial(check_float, gt=gt, ge=ge, lt=lt, le=le)


def _int(*, ge: int | None = None, le: int | None = None) -> Check:
    return functools.partial(check_int, ge=ge, le=le)


_set = object.__setattr__  # frozen configs normalise their own fields in __post_init__
INTEGRATORS = ("euler", "rk4")
KERNELS = ("auto", "numpy", "numba")


class _Table:
    """Base of the config classes: runs the per-field ``_checks``, then ``_validate``.

    ``_where`` is the table the fields are reported in (``uav`` for every ``[[uav]]`` entry;
    the reader re-labels it ``uav[i]``).
    """

    __slots__ = ()
    _where: ClassVar[str] = ""
    _checks: ClassVar[Mapping[str, Check]] = MappingProxyType({})

    def __post_init__(self) -> None:
        for name, check in self._checks.items():
            where = f"{self._where}.{name}" if self._where else name
            _set(self, name, check(where, getattr(self, name)))
        self._validate()

    def _validate(self) -> None:
        """Checks that involve more than one field (none by default)."""


@dataclass(frozen=True, slots=True, kw_only=True)
class SimulationConfig(_Table):
    """``[simulation]``: sampling period ``dt_s`` (s), number of ``steps``, master ``seed``."""

    _where = "simulation"
    _checks = _checked(dt_s=_float(gt=0, le=MAX_DT_S), steps=_int(ge=1), seed=_int(ge=0))
    dt_s: float = 0.5
    steps: int
    seed: int = 0

    def _validate(self) -> None:
        if self.dt_s < MIN_DT_S:  # phase times / dt_s must stay finite
            raise ScenarioError("simulation.dt_s", self.dt_s, f"at least {MIN_DT_S:g} s")
        if self.steps > MAX_STEPS:
            raise ScenarioError("simulation.steps", self.steps, f"at most {MAX_STEPS:,} steps")


# Zero input must be feasible: with u = 0 a UAV holds its speed and heading.
_input_box = functools.partial(check_interval, around_zero=True)


@dataclass(frozen=True, slots=True, kw_only=True)
class LimitsConfig(_Table):
    """``[limits]``: ``[min, max]`` of acceleration (m/s²), yaw rate (rad/s) and speed (m/s)."""

    _where = "limits"
    _checks = _checked(
        accel_mps2=_input_box,
        yaw_rate_radps=_input_box,
        speed_mps=functools.partial(check_interval, min_ge=0.0),
    )

    def _validate(self) -> None:
        for name, bound in MAX_LIMIT.items():
            low, high = getattr(self, name)
            if max(abs(low), abs(high)) > bound:
                raise ScenarioError(f"limits.{name}", [low, high], f"values within ±{bound:g}")

    accel_mps2: tuple[float, float] = (-5.0, 5.0)
    yaw_rate_radps: tuple[float, float] = (-0.1, 0.1)
    speed_mps: tuple[float, float] = (80.0, 200.0)


@dataclass(frozen=True, slots=True, kw_only=True)
class UAVConfig(_Table):
    """One ``[[uav]]``: ``name`` and initial state (heading from +x, counter-clockwise, deg)."""

    _where = "uav"
    _checks = _checked(
        name=check_uav_name,
        position_m=check_position,
        heading_deg=check_float,
        speed_mps=_float(ge=0),
    )
    name: str
    position_m: tuple[float, float]
    heading_deg: float
    speed_mps: float


@dataclass(frozen=True, slots=True, kw_only=True)
class CommunicationConfig(_Table):
    """``[communication]``: undirected ``links`` [name, name]; ``relay_delay_steps`` per hop."""

    _where = "communication"
    _checks = _checked(relay_delay_steps=_int(ge=0))
    links: tuple[tuple[str, str], ...]
    relay_delay_steps: int = 0

    def _validate(self) -> None:
        if not isinstance(self.links, list | tuple):
            expected = "a list of [name, name] pairs"
            raise ScenarioError("communication.links", self.links, _expect(self.links, expected))
        links: list[tuple[str, str]] = []
        seen: dict[frozenset[str], int] = {}
        for k, link in enumerate(self.links):
            where = f"communication.links[{k}]"
            if not isinstance(link, list | tuple) or len(link) != 2:
                raise ScenarioError(where, link, "a pair of UAV names [name, name]")
            a, b = (check_name(where, name) for name in link)
            if a == b:
                raise ScenarioError(where, link, "two different UAV names (no self-links)")
            if frozenset(link) in seen:
                expected = f"each link once, but links[{seen[frozenset(link)]}] joins them too"
                raise ScenarioError(where, link, expected)
            seen[frozenset(link)] = k
            links.append((a, b))
        _set(self, "links", tuple(links))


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
        start_angle_deg=check_float,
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
    _checks = _checked(start_m=check_position, heading_deg=check_float, speed_mps=_float(gt=0))
    start_m: tuple[float, float]
    heading_deg: float
    speed_mps: float


REFERENCE_KINDS: dict[str, type[ReferenceConfig]] = {
    cls.kind: cls for cls in (CircleReferenceConfig, LineReferenceConfig)
}
"""Config class of every ``[reference]`` kind."""


@dataclass(frozen=True, slots=True, kw_only=True)
class FormationConfig(_Table):
    """``[formation]``: slot offsets ``(along, left)`` in m per UAV name, and tolerance bands.

    Offsets are ``(name, (along, left))`` pairs in file order (a mapping is accepted too);
    :class:`Scenario` re-centres them so that they average to zero.
    """

    _where = "formation"
    _checks = _checked(distance_band_m=_float(ge=0), angle_band_deg=_float(ge=0, lt=180))
    offsets_m: tuple[tuple[str, tuple[float, float]], ...]
    distance_band_m: float = 0.0
    angle_band_deg: float = 0.0

    def _validate(self) -> None:
        raw = self.offsets_m
        raw = tuple(raw.items()) if isinstance(raw, Mapping) else raw
        if not isinstance(raw, list | tuple) or not all(
            isinstance(item, list | tuple) and len(item) == 2 for item in raw
        ):
            expected = _expect(raw, "a table of UAV name = [along, left]")
            raise ScenarioError("formation.offsets_m", raw, expected)
        offsets: dict[str, tuple[float, float]] = {}
        for name, offset in raw:
            if check_name("formation.offsets_m", name) in offsets:
                raise ScenarioError("formation.offsets_m", name, "each UAV name once")
            offsets[name] = check_position(f"formation.offsets_m.{name}", offset)
        _set(self, "offsets_m", tuple(offsets.items()))

    @property
    def names(self) -> tuple[str, ...]:
        """UAV names that have an offset, in stored order."""
        return tuple(name for name, _ in self.offsets_m)

    def offset(self, name: str) -> tuple[float, float]:
        """Offset ``(along, left)`` in m of UAV ``name``; ``KeyError`` if it has none."""
        for other, offset in self.offsets_m:
            if other == name:
                return offset
        raise KeyError(f"formation has no offset for UAV {name!r}")

    def mean_offset(self) -> tuple[float, float]:
        """Mean ``(along, left)`` of the offsets in m (zero once re-centred)."""
        n = max(len(self.offsets_m), 1)
        return (
            math.fsum(o[0] for _, o in self.offsets_m) / n,
            math.fsum(o[1] for _, o in self.offsets_m) / n,
        )


@dataclass(frozen=True, slots=True, kw_only=True)
class CostConfig(_Table):
    """``[cost]``: weights w_1..w_4, w_u, w_r, γ, the slot and separation weights (≥ 0), the
    growth of the zone penalty with depth (``no_fly_depth``, 0: the paper's flat penalty) and
    scales s_d (m), s_β (rad), s_p (m), s_o (``slot_scale_m``)."""

    _where = "cost"
    _checks = _checked(
        **dict.fromkeys(
            (
                "distance", "angle", "tracking", "no_fly", "effort", "rate", "terminal", "slot",
                "separation", "no_fly_depth",
            ),
            _float(ge=0, le=MAX_WEIGHT),
        ),
        **dict.fromkeys(
            ("distance_scale_m", "tracking_scale_m", "slot_scale_m"),
            _float(ge=MIN_SCALE_M, le=MAX_SCALE_M),
        ),
        angle_scale_rad=_float(ge=MIN_SCALE_RAD, le=MAX_SCALE_RAD),
    )  # fmt: skip
    # Defaults chosen by measurement (docs/method.md, "Defaults for any swarm"); the paper's
    # values (angle 1, rate 0, slot 0, no_fly_depth 0) are stated in its scenario files.
    distance: float = 1.0
    angle: float = 0.1
    tracking: float = 1.0
    no_fly: float = 1.0
    effort: float = 0.0
    rate: float = 10.0
    terminal: float = 5.0
    slot: float = 1.0
    separation: float = 1000.0
    no_fly_depth: float = 1.0
    distance_scale_m: float = 100.0
    angle_scale_rad: float = 0.1
    tracking_scale_m: float = 100.0
    slot_scale_m: float = 100.0


@dataclass(frozen=True, slots=True, kw_only=True)
class SafetyConfig(_Table):
    """``[safety]``: ``min_separation_m`` (m, ≥ 0; 0 turns the separation term off)."""

    _where = "safety"
    _checks = _checked(min_separation_m=_float(ge=0, le=MAX_COORDINATE_M))
    min_separation_m: float = 100.0


@dataclass(frozen=True, slots=True, kw_only=True)
class NoFlyZoneConfig(_Table):
    """One ``[[no_fly_zone]]``: circle ``center_m``, ``radius_m``; d_safe = factor · radius."""

    _where = "no_fly_zone"
    _checks = _checked(
        center_m=check_position,
        radius_m=_float(gt=0, le=MAX_COORDINATE_M),
        safe_factor=_float(gt=1, le=1e3),
    )
    center_m: tuple[float, float]
    radius_m: float
    safe_factor: float = 1.5

    @property
    def safe_radius_m(self) -> float:
        """Safe radius d_safe in m."""
        return self.safe_factor * self.radius_m


@dataclass(frozen=True, slots=True, kw_only=True)
class MPCConfig(_Table):
    """``[mpc]``: prediction ``horizon`` H in steps, the model ``integrator``, the cost
    ``kernel`` (``"auto"``: the compiled kernel when numba is installed and the integrator is
    Euler, else numpy; ``"numpy"``; ``"numba"``; both compute the same cost to 1e-12, the
    resolved choice is recorded in ``summary.json``) and ``block_steps`` (move blocking: each
    decision held that many steps, 2 ceil(H / block_steps) decisions; 1 is the paper)."""

    _where = "mpc"
    _checks = _checked(
        horizon=_int(ge=1, le=MAX_HORIZON),
        integrator=functools.partial(check_choice, choices=INTEGRATORS),
        kernel=functools.partial(check_choice, choices=KERNELS),
        block_steps=_int(ge=1, le=MAX_HORIZON),
    )
    # 40 steps of 0.5 s in blocks of 4: 20 s of look-ahead (a zone straight ahead is seen in
    # time to go round it) with the paper's 20 decision variables (docs/method.md).
    horizon: int = 40
    integrator: str = "euler"
    kernel: str = "auto"
    block_steps: int = 4


def registry() -> Any:
    """The optimizer registry, imported on first use (it pulls in every optimizer)."""
    from swarmpc.optimizers import registry as module

    return module


@dataclass(frozen=True, slots=True, kw_only=True)
class SolverConfig(_Table):
    """``[solver]`` and its per-algorithm sub-tables ``[solver.<algorithm>]``.

    Attributes
    ----------
    algorithm, population, iterations, warm_start
        Registered optimizer name, population size P (≥ 4), iterations (≥ 1), warm start.
    params
        The Params dataclass of ``algorithm``. ``None``, or another algorithm's Params (as
        ``dataclasses.replace(solver, algorithm=...)`` leaves it), resolves to the ``tables``
        entry of ``algorithm`` or to its defaults.
    tables
        ``(algorithm, Params)`` of every sub-table, sorted by name and always holding
        ``algorithm``; kept so that one file can switch algorithm and round-trip.
    """

    _where = "solver"
    _checks = _checked(
        population=_int(ge=4, le=MAX_POPULATION),
        iterations=_int(ge=1, le=MAX_ITERATIONS),
        warm_start=check_bool,
    )
    algorithm: str = "cgwo"
    population: int = 30
    iterations: int = 30
    warm_start: bool = True
    params: object = None
    tables: tuple[tuple[str, object], ...] = ()

    def _validate(self) -> None:
        reg = registry()
        names = tuple(reg.available())
        algorithm = check_choice("solver.algorithm", self.algorithm, names)
        tables: dict[str, object] = {}
        for entry in self.tables:
            if not isinstance(entry, tuple) or len(entry) != 2:
                raise ScenarioError("solver.tables", entry, "(algorithm, Params) pairs")
            name = check_choice("solver.tables", entry[0], names)
            if type(entry[1]) is not reg.params_type(name):
                raise ScenarioError(f"solver.{name}", entry[1], f"a {name} Params instance")
            tables[name] = entry[1]
        if self.params is not None:
            owner = [n for n in names if type(self.params) is reg.params_type(n)]
            if not owner:
                raise ScenarioError("solver.params", self.params, "a registered Params instance")
            tables[algorithm if algorithm in owner else owner[0]] = self.params
        if algorithm not in tables:
            tables[algorithm] = reg.params_type(algorithm)()
        _set(self, "params", tables[algorithm])
        _set(self, "tables", tuple(sorted(tables.items())))


@dataclass(frozen=True, slots=True, kw_only=True)
class TriggerConfig(_Table):
    """``[trigger]``: event-triggered re-planning (SPEC section 6).

    ``enabled = False`` solves every step; an enabled trigger needs a ``rule``. Thresholds:
    ``tracking_m`` ε_p, ``neighbour_state_m`` ε_z, ``distance_m`` ε_d, ``angle_rad`` ε_β,
    ``cost_change`` ε_J (relative), ``max_interval_steps`` K_max (a file defaults it to
    ``mpc.horizon``), ``predict_steps`` k.
    """

    _where = "trigger"
    _checks = _checked(
        enabled=check_bool,
        rule=check_str,
        **dict.fromkeys(
            ("tracking_m", "neighbour_state_m", "distance_m", "angle_rad", "cost_change"),
            _float(ge=0),
        ),
        max_interval_steps=_int(ge=1),
        predict_steps=_int(ge=0),
    )
    enabled: bool = False
    rule: str = ""
    tracking_m: float = 6.0
    neighbour_state_m: float = 5.0
    distance_m: float = 10.0
    angle_rad: float = 0.02
    cost_change: float = 0.05
    max_interval_steps: int
    predict_steps: int = 0

    def _validate(self) -> None:
        # A disabled trigger may keep a rule, but it must parse all the same.
        if self.enabled or self.rule.strip():
            parse_rule(self.rule, field="trigger.rule")

    @property
    def parsed_rule(self) -> Rule | None:
        """The parsed :attr:`rule`, or ``None`` when it is empty."""
        return parse_rule(self.rule, field="trigger.rule") if self.rule.strip() else None


@dataclass(frozen=True, slots=True, kw_only=True)
class MetricsConfig(_Table):
    """``[metrics]``: how the summary judges a run (never changes the control).

    ``convergence_m``: the centre error (m) below which the formation counts as converged;
    the convergence time is the time after which the error stays at or below it. Independent
    of the trigger thresholds; the default 6 m is the paper's ε_p.
    """

    _where = "metrics"
    _checks = _checked(convergence_m=_float(gt=0))
    convergence_m: float = 6.0


@dataclass(frozen=True, slots=True, kw_only=True)
class PhaseConfig(_Table):
    """One ``[[phase]]``: a ``name`` and the time ``start_s`` (s) it starts at."""

    _where = "phase"
    _checks = _checked(name=check_name, start_s=_float(ge=0, le=MAX_TIME_S))
    name: str
    start_s: float


@dataclass(frozen=True, slots=True, kw_only=True)
class CrashConfig(_Table):
    """One ``[[network.crash]]``: the agent of ``uav`` dies at ``at_s`` (s) and, when
    ``restart_s`` (s) is given, is started again then (it rejoins from its next measured state).
    """

    _where = "network.crash"
    _checks = _checked(uav=check_name, at_s=_float(ge=0))
    uav: str
    at_s: float
    restart_s: float | None = None

    def _validate(self) -> None:
        if self.restart_s is not None:
            restart = check_float("network.crash.restart_s", self.restart_s, ge=0)
            if not restart > self.at_s:
                raise ScenarioError(
                    "network.crash.restart_s", restart, f"a time after at_s ({self.at_s:g} s)"
                )
            _set(self, "restart_s", restart)


@dataclass(frozen=True, slots=True, kw_only=True)
class NetworkConfig(_Table):
    """``[network]``: the message faults and the step deadline (SPEC section 11).

    ``loss`` is the probability (0-1) that one message is lost; ``delay_ms`` and ``jitter_ms``
    (ms) delay each message by ``delay + U(-jitter, jitter)`` (at least 0); ``deadline_ms`` (ms)
    is how long the world waits for a control; estimates older than ``stale_steps`` steps leave
    the cost (``None``: ``mpc.horizon``). ``crash`` lists agent crashes.
    """

    _where = "network"
    _checks = _checked(
        loss=_float(ge=0, le=1),
        delay_ms=_float(ge=0, le=60_000),
        jitter_ms=_float(ge=0, le=60_000),
        deadline_ms=_float(gt=0, le=3_600_000),
    )
    loss: float = 0.0
    delay_ms: float = 0.0
    jitter_ms: float = 0.0
    deadline_ms: float = 1000.0
    stale_steps: int | None = None
    crash: tuple[CrashConfig, ...] = ()

    def _validate(self) -> None:
        if self.stale_steps is not None:
            _set(self, "stale_steps", check_int("network.stale_steps", self.stale_steps, ge=0))
        if not isinstance(self.crash, list | tuple) or not all(
            isinstance(c, CrashConfig) for c in self.crash
        ):
            raise ScenarioError("network.crash", self.crash, "an array of tables [[network.crash]]")
        _set(self, "crash", tuple(self.crash))

    @property
    def faulty(self) -> bool:
        """Whether any fault (loss, delay, jitter or crash) is set."""
        return bool(self.loss or self.delay_ms or self.jitter_ms or self.crash)


# Offsets whose mean is below this count as centred (so re-reading a dump changes nothing).
_CENTRE_TOLERANCE_M = 1e-6


@dataclass(frozen=True, slots=True, kw_only=True)
class Scenario(_Table):
    """A whole run, validated within and across its tables.

    ``notes`` are remarks on how the scenario was resolved (e.g. re-centred offsets); they
    are written to the resolved file and read back.
    """

    _checks = _checked(name=functools.partial(check_name, max_length=128), description=check_str)
    name: str
    description: str = ""
    simulation: SimulationConfig
    limits: LimitsConfig = field(default_factory=LimitsConfig)
    uavs: tuple[UAVConfig, ...]
    communication: CommunicationConfig
    reference: ReferenceConfig
    formation: FormationConfig
    cost: CostConfig = field(default_factory=CostConfig)
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    no_fly_zones: tuple[NoFlyZoneConfig, ...] = ()
    mpc: MPCConfig = field(default_factory=MPCConfig)
    solver: SolverConfig = field(default_factory=SolverConfig)
    trigger: TriggerConfig
    phases: tuple[PhaseConfig, ...] = ()
    network: NetworkConfig = field(default_factory=NetworkConfig)
    notes: tuple[str, ...] = ()
    metrics: MetricsConfig = field(default_factory=MetricsConfig)

    def _validate(self) -> None:
        for name in ("uavs", "no_fly_zones", "phases", "notes"):
            value = getattr(self, name)
            if not isinstance(value, list | tuple):
                raise ScenarioError(name, value, "a tuple")
            _set(self, name, tuple(value))
        for name, cls in _PARTS.items():
            value = getattr(self, name)
            items = enumerate(value) if isinstance(cls, tuple) else [(None, value)]
            kind = cls[0] if isinstance(cls, tuple) else cls
            for k, item in items:
                if not isinstance(item, kind):
                    where = name if k is None else f"{name}[{k}]"
                    raise ScenarioError(
                        where, item, "a string" if kind is str else f"a {kind.__name__}"
                    )
        _check_across(self)
        dx, dy = self.formation.mean_offset()
        if max(abs(dx), abs(dy)) > _CENTRE_TOLERANCE_M:
            centred = tuple((n, (o[0] - dx, o[1] - dy)) for n, o in self.formation.offsets_m)
            _set(self, "formation", dataclasses.replace(self.formation, offsets_m=centred))
            note = (
                f"formation.offsets_m: offsets re-centred by subtracting their mean "
                f"({dx:g}, {dy:g}) m so they average to zero"
            )
            _set(self, "notes", (*self.notes, note))

    @property
    def uav_names(self) -> tuple[str, ...]:
        """UAV names in ``[[uav]]`` order."""
        return tuple(u.name for u in self.uavs)

    @property
    def duration_s(self) -> float:
        """Simulated time ``steps · dt_s`` in s."""
        return self.simulation.steps * self.simulation.dt_s


# Class of each part of a Scenario; a 1-tuple marks a tuple of that class.
_PARTS: dict[str, type | tuple[type]] = {
    "simulation": SimulationConfig,
    "limits": LimitsConfig,
    "uavs": (UAVConfig,),
    "communication": CommunicationConfig,
    "reference": ReferenceConfig,
    "formation": FormationConfig,
    "cost": CostConfig,
    "safety": SafetyConfig,
    "no_fly_zones": (NoFlyZoneConfig,),
    "mpc": MPCConfig,
    "solver": SolverConfig,
    "trigger": TriggerConfig,
    "phases": (PhaseConfig,),
    "network": NetworkConfig,
    "notes": (str,),
    "metrics": MetricsConfig,
}


# --- checks across tables ----------------------------------------------------------------------


def _components(names: Sequence[str], links: Iterable[tuple[str, str]]) -> list[list[str]]:
    """Connected components of the link graph, each in ``names`` order."""
    neighbours: dict[str, set[str]] = {name: set() for name in names}
    for a, b in links:
        neighbours[a].add(b)
        neighbours[b].add(a)
    seen: set[str] = set()
    groups: list[list[str]] = []
    for start in names:
        if start in seen:
            continue
        group, stack = set(), [start]
        while stack:
            node = stack.pop()
            if node not in group:
                group.add(node)
                stack.extend(neighbours[node] - group)
        seen |= group
        groups.append([name for name in names if name in group])
    return groups


def _check_across(s: Scenario) -> None:
    """Check what no single table can: names that must match, limits, zones, horizon, phases."""
    names = [u.name for u in s.uavs]
    if len(names) < 2:
        # One UAV has no formation to keep; the formation terms and link files assume one.
        raise ScenarioError("uav", names, "at least two [[uav]] entries (a formation)")
    first: dict[str, int] = {}
    low, high = s.limits.speed_mps
    for i, uav in enumerate(s.uavs):
        if uav.name in first:
            raise ScenarioError(
                f"uav[{i}].name", uav.name, f"a unique name, but uav[{first[uav.name]}] has it"
            )
        first[uav.name] = i
        if not low <= uav.speed_mps <= high:
            raise ScenarioError(
                f"uav[{i}].speed_mps",
                uav.speed_mps,
                f"a value inside limits.speed_mps [{low!r}, {high!r}]",
            )
        for k, zone in enumerate(s.no_fly_zones):
            if math.dist(uav.position_m, zone.center_m) <= zone.radius_m:
                raise ScenarioError(
                    f"uav[{i}].position_m",
                    uav.position_m,
                    f"a start outside no_fly_zone[{k}] (centre {zone.center_m}, "
                    f"radius {zone.radius_m:g} m)",
                )
    known = listing(names)
    for k, link in enumerate(s.communication.links):
        for name in link:
            if name not in first:
                raise ScenarioError(
                    f"communication.links[{k}]", list(link), f"names of [[uav]] entries ({known})"
                )
    groups = _components(names, s.communication.links)
    if len(groups) > 1:
        shown = " | ".join("{" + ", ".join(group) + "}" for group in groups)
        raise ScenarioError(
            "communication.links",
            [list(link) for link in s.communication.links],
            f"links connecting all UAVs, but they split into {len(groups)} groups: {shown}",
        )
    offsets = s.formation.names
    for name in offsets:
        if name not in first:
            raise ScenarioError(
                f"formation.offsets_m.{name}", name, f"the name of a [[uav]] entry ({known})"
            )
    missing = [name for name in names if name not in offsets]
    if missing:
        raise ScenarioError(
            "formation.offsets_m",
            list(offsets),
            f"an offset for every UAV; missing {listing(missing)}",
        )
    speed = getattr(s.reference, "speed_mps", None)
    if speed is not None and not low <= speed <= high:
        raise ScenarioError(
            "reference.speed_mps", speed, f"a value inside limits.speed_mps [{low!r}, {high!r}]"
        )
    horizon = s.mpc.horizon
    for key in ("max_interval_steps", "predict_steps"):
        value = getattr(s.trigger, key)
        if value > horizon:
            raise ScenarioError(
                f"trigger.{key}", value, f"at most mpc.horizon ({horizon}): plans last H steps"
            )
    phase_index: dict[str, int] = {}
    for k, phase in enumerate(s.phases):
        if phase.name in phase_index:
            raise ScenarioError(
                f"phase[{k}].name",
                phase.name,
                f"a unique name, but phase[{phase_index[phase.name]}] has it",
            )
        phase_index[phase.name] = k
        if k > 0 and not phase.start_s > s.phases[k - 1].start_s:
            raise ScenarioError(
                f"phase[{k}].start_s",
                phase.start_s,
                f"a time after phase[{k - 1}].start_s ({s.phases[k - 1].start_s:g} s)",
            )
    _check_network(s, names)


def _check_network(s: Scenario, names: Sequence[str]) -> None:
    """Crashes name a UAV, happen within the run, at most one agent is down at a time each."""
    duration = s.simulation.steps * s.simulation.dt_s
    down: dict[str, float] = {}
    for k, crash in enumerate(s.network.crash):
        if crash.uav not in names:
            raise ScenarioError(
                f"network.crash[{k}].uav",
                crash.uav,
                f"the name of a [[uav]] entry ({listing(names)})",
            )
        if crash.at_s >= duration:
            raise ScenarioError(
                f"network.crash[{k}].at_s", crash.at_s, f"a time before the end ({duration:g} s)"
            )
        if crash.uav in down and crash.at_s < down[crash.uav]:
            raise ScenarioError(
                f"network.crash[{k}].at_s",
                crash.at_s,
                f"a time after {crash.uav}'s previous crash ends ({down[crash.uav]:g} s)",
            )
        down[crash.uav] = math.inf if crash.restart_s is None else crash.restart_s
