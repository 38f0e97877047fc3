"""Field checks of the scenario schema and the base of its config classes (docs/scenario.md).

Each field check takes the dotted field it reports, returns the value normalised (ints to floats
where a float is asked for, lists to tuples) and raises :class:`~swarmpc.errors.ScenarioError`
naming the field, the value and what was expected. The bounds below keep every run finite.
"""

from __future__ import annotations

import difflib
import functools
import math
from collections.abc import Callable, Collection, Iterable, Mapping, Sequence
from types import MappingProxyType
from typing import Any, ClassVar

from swarmpc.errors import ScenarioError

__all__ = [
    "MAX_ANGLE_DEG",
    "MAX_COORDINATE_M",
    "MAX_DT_S",
    "MAX_HORIZON",
    "MAX_ITERATIONS",
    "MAX_LIMIT",
    "MAX_NAME_LENGTH",
    "MAX_POPULATION",
    "MAX_SCALE_M",
    "MAX_SCALE_RAD",
    "MAX_STEPS",
    "MAX_TIME_S",
    "MAX_WEIGHT",
    "MIN_DT_S",
    "MIN_SCALE_M",
    "MIN_SCALE_RAD",
    "MISSING",
    "UAV_NAME_FORBIDDEN",
    "UAV_NAME_FORBIDDEN_START",
    "Check",
    "check_angle_deg",
    "check_bool",
    "check_choice",
    "check_float",
    "check_int",
    "check_interval",
    "check_keys",
    "check_name",
    "check_pair",
    "check_position",
    "check_str",
    "check_table",
    "check_table_list",
    "check_uav_name",
    "listing",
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
# Bounds that keep a run finite in time: beyond them a run is effectively endless
# or its arrays exceed numpy's limits. MAX_TIME_S bounds phase start times.
MAX_STEPS = 10**7
MAX_HORIZON = 1000
MAX_POPULATION = 10_000
MAX_ITERATIONS = 100_000
MAX_REPAIR_SOLVES = 10
MAX_DESCENT_ITERATIONS = 1000
MAX_TIME_S = MAX_DT_S * MAX_STEPS
# Cost weights and scales within these keep every solved cost finite: with coordinates within
# 1e9 m the largest term is far below 1e100 (no inf, no division by zero).
MAX_WEIGHT = 1.0e6
MIN_SCALE_M, MAX_SCALE_M = 1.0e-3, 1.0e9
MIN_SCALE_RAD, MAX_SCALE_RAD = 1.0e-6, 10.0
# A UAV name appears in CSV cells and in link names "a-b": no "-" (links would be ambiguous:
# "a-b"+"c" and "a"+"b-c"), and no leading = + @ (a spreadsheet would run it as a formula).
UAV_NAME_FORBIDDEN = "-"
UAV_NAME_FORBIDDEN_START = "=+@"
MAX_LIMIT = {"accel_mps2": 1.0e4, "yaw_rate_radps": 1.0e2, "speed_mps": 1.0e5}
# An angle in degrees (start heading, a circle's start angle) is within ±10 turns: beyond,
# 1e300 gives inf and 1e17 rounds every small turn away (the heading never changes).
MAX_ANGLE_DEG = 3600.0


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


def check_angle_deg(field: str, value: Any) -> float:
    """Check an angle in degrees within ±:data:`MAX_ANGLE_DEG`; return it as float."""
    return check_float(field, value, ge=-MAX_ANGLE_DEG, le=MAX_ANGLE_DEG)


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
