"""Command-line overrides: ``--set KEY=VALUE`` applied to raw scenario data before validation."""

from __future__ import annotations

import copy
import tomllib
from collections.abc import Iterable, Mapping
from typing import Any

from swarmpc.config.schema import (
    listing,
)
from swarmpc.errors import ScenarioError

__all__ = ["apply_overrides"]

_SET_HELP = "KEY=VALUE with a dotted KEY, e.g. simulation.seed=3 or uav.uav1.speed_mps=130"


def _parse_key(key: str, text: str) -> list[str]:
    """Split a dotted TOML key (quoted parts allowed) into its parts."""
    try:
        parsed = tomllib.loads(f"{key} = 0")
    except tomllib.TOMLDecodeError:
        raise ScenarioError("--set", text, _SET_HELP) from None
    parts: list[str] = []
    node: Any = parsed
    while isinstance(node, dict):
        (part, node), *_ = node.items()
        parts.append(part)
    return parts


def _parse_value(text: str) -> Any:
    """A TOML value if ``text`` is one (``3``, ``[80, 210]``, ``true``), else the plain string."""
    try:
        parsed = tomllib.loads(f"v = {text}")
    except (ValueError, RecursionError):  # TOMLDecodeError, or an int of thousands of digits
        return text.strip()
    if set(parsed) != {"v"}:
        return text.strip()
    return parsed["v"]


def _select(entries: list[Any], part: str, path: str, text: str) -> int:
    """Index of the entry of an array of tables named ``part`` (or at index ``part``)."""
    for index, entry in enumerate(entries):
        if isinstance(entry, Mapping) and entry.get("name") == part:
            return index
    if part.isdigit() and len(part) < 10 and int(part) < len(entries):
        return int(part)
    names = [str(e.get("name")) for e in entries if isinstance(e, Mapping) and "name" in e]
    which = f"a name ({listing(names)}) or an index" if names else "an index"
    raise ScenarioError("--set", text, f"{path}.<entry> with <entry> {which} < {len(entries)}")


def apply_overrides(data: Mapping[str, Any], overrides: Iterable[str]) -> dict[str, Any]:
    """Apply ``--set KEY=VALUE`` overrides to raw scenario data.

    Parameters
    ----------
    data
        Scenario data as read from TOML; it is not modified.
    overrides
        Strings ``KEY=VALUE``. ``KEY`` is a dotted path; missing tables are created; in an
        array of tables the next part picks an entry by its ``name`` (or its 0-based index),
        e.g. ``uav.uav2.speed_mps=130`` or ``no_fly_zone.0.radius_m=1200``. ``VALUE`` is read
        as a TOML value (``3``, ``0.5``, ``true``, ``[80, 210]``, ``"text"``) and otherwise
        taken as a plain string (``solver.algorithm=pso``).

    Returns
    -------
    dict
        A new, updated copy of ``data``.

    Raises
    ------
    ScenarioError
        On field ``"--set"`` when an override is malformed or addresses inside a value.
    """
    result: dict[str, Any] = copy.deepcopy(dict(data))
    for text in overrides:
        if not isinstance(text, str) or "=" not in text:
            raise ScenarioError("--set", text, _SET_HELP)
        key, _, value_text = text.partition("=")
        parts = _parse_key(key.strip(), text)
        value = _parse_value(value_text)
        node: Any = result
        path = ""
        for i, part in enumerate(parts):
            last = i == len(parts) - 1
            if isinstance(node, list):
                index = _select(node, part, path, text)
                if last:
                    node[index] = value
                else:
                    node = node[index]
            elif isinstance(node, dict):
                if last:
                    node[part] = value
                else:
                    node = node.setdefault(part, {})
            else:
                raise ScenarioError("--set", text, f"a KEY inside a table, but {path} is a value")
            path = f"{path}.{part}" if path else part
    return result
