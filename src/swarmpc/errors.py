"""Exceptions raised by swarmpc.

Every error a user can cause by their input is a :class:`SwarmpcError`; the CLI turns it into
a short message and exit code 2.
"""

from __future__ import annotations

from typing import Any

__all__ = ["ArgumentTypeError", "ScenarioError", "StateError", "SwarmpcError", "check_argument"]


class SwarmpcError(Exception):
    """Base class of all errors caused by user input."""


def _show(value: Any) -> str:
    text = repr(value)
    if len(text) > 80:
        text = text[:77] + "..."
    return text


def _show_field(field: str) -> str:
    """``field`` on one short line: control characters escaped, long names cut."""
    if not field.isprintable():
        field = "".join(c if c.isprintable() else repr(c)[1:-1] for c in field)
    return field if len(field) <= 120 else field[:117] + "..."


class ScenarioError(SwarmpcError, ValueError):
    """A scenario field holds a value that is not allowed.

    Parameters
    ----------
    field
        Dotted path of the field, e.g. ``"simulation.dt_s"`` or ``"uav[2].speed_mps"``.
    value
        The offending value (shown with ``repr``, shortened).
    expected
        What would have been accepted, e.g. ``"a float > 0"``.
    """

    def __init__(self, field: str, value: Any, expected: str) -> None:
        self.field = field
        self.value = value
        self.expected = expected
        super().__init__(f"{_show_field(field)}: got {_show(value)}, expected {expected}")


class StateError(SwarmpcError, ValueError):
    """A state or input given to the library is not finite or has the wrong shape."""


class ArgumentTypeError(SwarmpcError, TypeError):
    """An argument of a public function has the wrong type; names the argument and the type.

    A :class:`TypeError` as well, so code that catches that still does.
    """

    def __init__(self, function: str, argument: str, value: Any, expected: str) -> None:
        self.argument = argument
        super().__init__(
            f"{function}(): argument {argument!r} must be {expected}, "
            f"got {type(value).__name__} {_show(value)}"
        )


def check_argument(
    function: str, argument: str, value: Any, types: type | tuple[type, ...], expected: str
) -> Any:
    """``value`` if it is an instance of ``types``, else :class:`ArgumentTypeError`."""
    if not isinstance(value, types) or (isinstance(value, bool) and bool not in _tuple(types)):
        raise ArgumentTypeError(function, argument, value, expected)
    return value


def _tuple(types: type | tuple[type, ...]) -> tuple[type, ...]:
    return types if isinstance(types, tuple) else (types,)
