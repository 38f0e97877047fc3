"""Write a scenario back as TOML: the fully resolved file, every default filled in.

``parse_scenario(tomllib.loads(dump_scenario(s))) == s`` (:mod:`swarmpc.config.load` reads).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from enum import Enum
from typing import Any

import tomli_w

from swarmpc.config.schema import (
    DisturbanceConfig,
    NetworkConfig,
    PlantConfig,
    Scenario,
    SensingConfig,
)

__all__ = ["dump_scenario", "scenario_to_dict"]

# The keys of [solver] itself (its other keys are the per-algorithm tables); the reader checks
# them too.
_SOLVER_KEYS = ("algorithm", "population", "iterations", "warm_start")


def _plain(value: Any) -> Any:
    """A TOML-ready copy of ``value``: dataclasses to tables, tuples to arrays."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value) if f.init}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, Enum):
        return _plain(value.value)
    if isinstance(value, bool | int | float | str) or value is None:
        return value
    raise TypeError(f"cannot write {value!r} ({type(value).__name__}) to TOML")


def _without_none(table: dict[str, Any]) -> dict[str, Any]:
    return {key: value for key, value in table.items() if value is not None}


def scenario_to_dict(scenario: Scenario) -> dict[str, Any]:
    """The fully resolved scenario as TOML-ready data that :func:`parse_scenario` reads back."""
    s = scenario
    data: dict[str, Any] = {"name": s.name, "description": s.description, "notes": list(s.notes)}
    data["simulation"] = _plain(s.simulation)
    data["limits"] = _plain(s.limits)
    data["uav"] = [_without_none(u) for u in _plain(s.uavs)]  # limits: None is the scenario's
    data["communication"] = _plain(s.communication)
    data["reference"] = {"kind": s.reference.kind, **_plain(s.reference)}
    data["formation"] = _plain(s.formation)
    data["formation"]["offsets_m"] = {name: list(o) for name, o in s.formation.offsets_m}
    data["cost"] = _plain(s.cost)
    data["safety"] = _plain(s.safety)
    if s.no_fly_zones:
        # A circle's fields or a polygon's; the velocity only when moving (older run folders
        # stay the same).
        data["no_fly_zone"] = [
            {k: v for k, v in _plain(z).items()
             if v is not None and (k != "velocity_mps" or z.moving)}
            for z in s.no_fly_zones
        ]  # fmt: skip
    data["mpc"] = _plain(s.mpc)
    solver = {key: getattr(s.solver, key) for key in _SOLVER_KEYS}
    data["solver"] = solver | {name: _plain(params) for name, params in s.solver.tables}
    data["trigger"] = _plain(s.trigger)
    if s.phases:
        data["phase"] = [_without_none(p) for p in _plain(s.phases)]
        for entry, phase in zip(data["phase"], s.phases, strict=True):
            if phase.formation is not None:  # the bands are [formation]'s, not written twice
                entry["formation"] = {
                    "offsets_m": {n: list(o) for n, o in phase.formation.offsets_m}
                }
    if s.network != NetworkConfig():  # written only when set: older run folders stay the same
        network = _plain(s.network)
        network["crash"] = [{k: v for k, v in c.items() if v is not None} for c in network["crash"]]
        data["network"] = {k: v for k, v in network.items() if v is not None and v != []}
    # Written only when set, like [network]: a run folder of the paper's plant stays the same.
    for key, default in (("plant", PlantConfig()), ("disturbance", DisturbanceConfig()),
                         ("sensing", SensingConfig())):  # fmt: skip
        if getattr(s, key) != default:
            data[key] = _plain(getattr(s, key))
    data["metrics"] = _plain(s.metrics)
    return data


_ARRAYS_OF_TABLES = ("uav", "no_fly_zone", "phase")


def _inline_arrays(text: str, width: int = 100) -> str:
    """Put the arrays tomli_w writes one item per line on one line when they fit ``width``."""
    out: list[str] = []
    block: list[str] | None = None
    for line in text.splitlines():
        if block is None:
            if line.endswith(" = [") and not line.startswith((" ", "#")):
                block = [line]
            else:
                out.append(line)
            continue
        block.append(line)
        if line == "]":  # tomli_w closes a top-level array with an unindented bracket
            joined = ""
            for token in (part.strip() for part in block):
                if token.startswith("]"):
                    joined = joined.removesuffix(",") + token
                elif joined.endswith("[") or not joined:
                    joined += token
                else:
                    joined += " " + token
            out.extend([joined] if len(joined) <= width else _per_item(joined, block, width))
            block = None
    return "\n".join(out) + "\n"


def _per_item(joined: str, block: list[str], width: int) -> list[str]:
    """An array of numbers or of arrays of numbers too long for one line (a polygon's
    vertices): one item per line when each fits ``width``; else tomli_w's ``block``."""
    head, _, body = joined.partition(" = [")
    if not body.endswith("]") or any(q in body for q in "\"'"):
        return block
    items, depth, start = [], 0, 0
    for k, char in enumerate(body[:-1]):
        depth += (char == "[") - (char == "]")
        if char == "," and depth == 0:
            items.append(body[start:k].strip())
            start = k + 1
    items.append(body[start:-1].strip())
    lines = [f"    {item}," for item in items if item]
    if any(len(line) > width for line in lines):
        return block
    return [f"{head} = [", *lines, "]"]


def _nested(key: str, text: str) -> str:
    """An entry of ``[[key]]`` written on its own: its sub-table headers (``[limits]`` of a UAV)
    made ``[key.limits]``, which TOML reads as the last entry's sub-table."""
    return "\n".join(
        f"[{key}.{line[1:]}" if line.startswith("[") and not line.startswith("[[") else line
        for line in text.splitlines()
    ) + "\n"


def dump_scenario(scenario: Scenario) -> str:
    """The fully resolved scenario as TOML text (every default and the seed written out)."""
    header = f"# Resolved swarmpc scenario {scenario.name!r}: every default is written out.\n"
    data = scenario_to_dict(scenario)
    top = {key: value for key, value in data.items() if not isinstance(value, dict | list)}
    top["notes"] = data["notes"]
    chunks = [tomli_w.dumps(top)]
    for key, value in data.items():
        if isinstance(value, dict):
            chunks.append(tomli_w.dumps({key: value}))
        elif key in _ARRAYS_OF_TABLES:
            # Written by hand: tomli_w would put small entries inline, unlike the other tables.
            chunks.extend(f"[[{key}]]\n" + _nested(key, tomli_w.dumps(entry)) for entry in value)
    return header + _inline_arrays("\n".join(chunks))
