"""Checks that the files of a run folder are well-formed and agree with each other.

A run folder can be edited by hand or assembled from two runs (a ``scenario.toml`` copied from
another scenario). :func:`check_scenario` and :func:`check_summary` verify what the readers of
:class:`swarmpc.io.read.RunData` use, before any figure is drawn, so that ``swarmpc plot`` and
``swarmpc animate`` exit with an input error naming the file, the key and, where it can be
found in the text, its line and column, instead of a traceback or a silently wrong figure.
CSV files are checked by :mod:`swarmpc.io.read` itself (line and column of each cell).
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from swarmpc.errors import SwarmpcError
from swarmpc.io.bounded import read_bounded

__all__ = ["check_same_times", "check_scenario", "check_summary", "locate_json", "locate_toml"]

Key = str | int


def _show(path: Sequence[Key]) -> str:
    text = ""
    for part in path:
        text += f"[{part}]" if isinstance(part, int) else (f".{part}" if text else part)
    return text


def _line_column(text: str, index: int) -> str:
    line = text.count("\n", 0, index) + 1
    column = index - (text.rfind("\n", 0, index) + 1) + 1
    return f"line {line}, column {column}"


def locate_json(text: str, path: Sequence[Key]) -> str:
    """``"line L, column C"`` of the key ``path`` in JSON ``text`` (as json.dumps writes it),
    or ``""`` if it cannot be found. An index ``k`` picks the ``k``-th (0-based) occurrence
    of the key that follows it."""
    position, skip, start = 0, 0, -1
    for part in path:
        if isinstance(part, int):
            skip = part
            continue
        pattern = re.compile(re.escape(json.dumps(part)) + r"\s*:")
        for _ in range(skip + 1):
            found = pattern.search(text, position)
            if found is None:
                return ""
            start, position = found.start(), found.end()
        skip = 0
    return _line_column(text, start) if start >= 0 else ""


def locate_toml(text: str, path: Sequence[Key]) -> str:
    """``"line L, column C"`` of the key ``path`` in TOML ``text``, or ``""`` if not found.

    The leading parts name tables (``[name]`` or, with an index ``k``, the ``k``-th
    ``[[name]]``); the last names the key of a ``key = value`` line.
    """
    found_at = _locate_toml_tables(text, list(path))
    if found_at:
        return found_at
    # Arrays of small tables may be written inline (`phase = [{name = ..., start_s = ...}]`):
    # then take the k-th `key =` after the array's name.
    names = [p for p in path if isinstance(p, str)]
    index = next((p for p in path if isinstance(p, int)), 0)
    start = re.compile(rf"^\s*{re.escape(names[0])}\s*=", re.MULTILINE).search(text)
    if start is None or len(names) < 2:
        return ""
    matches = list(re.compile(rf"\b{re.escape(names[-1])}\s*=").finditer(text, start.start()))
    return _line_column(text, matches[index].start()) if index < len(matches) else ""


def _locate_toml_tables(text: str, parts: list[Key]) -> str:
    position = 0
    for i, part in enumerate(parts[:-1]):
        if isinstance(part, int):
            continue
        following = parts[i + 1]
        index = following if isinstance(following, int) else None
        header = rf"^\[\[\s*{re.escape(part)}\s*\]\]" if index is not None else (
            rf"^\[\s*{re.escape(part)}\s*\]"
        )  # fmt: skip
        for _ in range(1 if index is None else index + 1):
            found = re.compile(header, re.MULTILINE).search(text, position)
            if found is None:
                return ""
            position = found.end()
    last = parts[-1]
    if not isinstance(last, str):
        return ""
    found = re.compile(rf"^\s*{re.escape(last)}\s*=", re.MULTILINE).search(text, position)
    if found is None:
        return ""
    return _line_column(text, found.start() + len(found.group(0)) - len(found.group(0).lstrip()))


class _Checker:
    """Reports a bad value of one file as ``<file>: <key> (line L, column C): <what>``."""

    def __init__(self, path: Path, text: str, toml: bool) -> None:
        self.path, self.text, self.toml = path, text, toml

    def fail(self, key: Sequence[Key], what: str) -> SwarmpcError:
        where = (locate_toml if self.toml else locate_json)(self.text, key)
        where = f" ({where})" if where else ""
        name, folder = self.path.name, self.path.parent
        return SwarmpcError(f"{name}: {_show(key)}{where}: {what} (in {folder})")

    def get(self, data: Any, key: Sequence[Key]) -> Any:
        for part in key:
            if data is None:  # a missing table: its keys are missing too
                return None
            if isinstance(part, int):
                data = data[part]
            elif isinstance(data, Mapping):
                data = data.get(part)
            else:
                raise self.fail(key[: key.index(part)], f"expected a table, got {data!r}")
        return data

    def number(self, data: Any, key: Sequence[Key], *, optional: bool = True,
               null: bool = False) -> float | None:  # fmt: skip
        value = self.get(data, key)
        if value is None and (optional or null):
            return None
        ok = isinstance(value, int | float) and not isinstance(value, bool)
        try:
            ok = ok and math.isfinite(value)
        except OverflowError:
            ok = False
        if not ok:
            raise self.fail(key, f"expected a finite number, got {value!r}")
        return float(value)

    def string(self, data: Any, key: Sequence[Key]) -> None:
        value = self.get(data, key)
        if value is not None and not isinstance(value, str):
            raise self.fail(key, f"expected a string, got {value!r}")

    def table_list(self, data: Any, key: Sequence[Key]) -> list[Any]:
        value = self.get(data, key)
        if value is None:
            return []
        if not isinstance(value, list) or not all(isinstance(v, Mapping) for v in value):
            raise self.fail(key, f"expected a list of tables, got {value!r}")
        return value

    def increasing(self, key: Sequence[Key], value: float, previous: float | None) -> None:
        if previous is not None and not value >= previous:
            raise self.fail(key, f"{value!r} is before the previous phase's {previous!r}")


def _close(a: float, b: float) -> bool:
    return abs(a - b) <= 1e-9 * max(abs(a), abs(b), 1e-300)


def check_scenario(
    path: Path, scenario: Mapping[str, Any], steps: int, dt_s: float,
    pairs: Sequence[tuple[str, str]],
) -> None:  # fmt: skip
    """Check ``scenario.toml`` against the CSV files: ``steps``, ``dt_s`` and the link ``pairs``.

    Raises
    ------
    SwarmpcError
        Naming the file, the key and its line and column.
    """
    c = _Checker(path, read_bounded(path).decode("utf-8", errors="replace"), toml=True)
    c.string(scenario, ["name"])
    if not isinstance(scenario.get("simulation", {}), Mapping):
        raise c.fail(["simulation"], "expected a table [simulation]")
    dt = c.number(scenario, ["simulation", "dt_s"])
    if dt is not None and steps > 1 and not _close(dt, dt_s):
        raise c.fail(["simulation", "dt_s"], f"{dt!r} disagrees with the time step {dt_s!r} "
                     "of trajectory.csv (is this the scenario of another run?)")  # fmt: skip
    written = c.get(scenario, ["simulation", "steps"])
    if written is not None and written != steps:
        raise c.fail(["simulation", "steps"], f"{written!r} disagrees with the {steps} steps "
                     "of trajectory.csv (is this the scenario of another run?)")  # fmt: skip
    links = c.get(scenario, ["communication", "links"])
    if links is not None:
        ok = isinstance(links, list) and all(
            isinstance(link, list) and len(link) == 2 and all(isinstance(n, str) for n in link)
            for link in links
        )
        if not ok:
            raise c.fail(["communication", "links"], f"expected [name, name] pairs, got {links!r}")
        if {frozenset(link) for link in links} != {frozenset(p) for p in pairs}:
            raise c.fail(["communication", "links"], f"{links!r} disagree with the links of "
                         f"links.csv {[list(p) for p in pairs]!r}")  # fmt: skip
    for key in ("tracking_m", "distance_m", "angle_rad"):
        c.number(scenario, ["trigger", key])
    c.string(scenario, ["trigger", "rule"])
    for key in ("accel_mps2", "yaw_rate_radps", "speed_mps"):
        value = c.get(scenario, ["limits", key])
        if value is not None and (not isinstance(value, list) or len(value) != 2):
            raise c.fail(["limits", key], f"expected [min, max], got {value!r}")
        for item in value or ():
            _number_in(c, item, ["limits", key])
    previous = None
    for k, _phase in enumerate(c.table_list(scenario, ["phase"])):
        c.string(scenario, ["phase", k, "name"])
        start = c.number(scenario, ["phase", k, "start_s"], optional=False)
        assert start is not None
        if start < 0:
            raise c.fail(["phase", k, "start_s"], f"expected a time >= 0, got {start!r}")
        c.increasing(["phase", k, "start_s"], start, previous)
        previous = start


def _number_in(c: _Checker, value: Any, key: Sequence[Key]) -> None:
    ok = isinstance(value, int | float) and not isinstance(value, bool)
    if not ok or not math.isfinite(value):
        raise c.fail(key, f"expected finite numbers, got {value!r}")


def check_summary(
    path: Path, summary: Mapping[str, Any], uavs: Sequence[str], steps: int, dt_s: float
) -> None:
    """Check the fields of ``summary.json`` that the readers use, and that they agree with the
    CSV files (UAVs, steps, time step)."""
    c = _Checker(path, read_bounded(path).decode("utf-8", errors="replace"), toml=False)
    for key in ("name", "algorithm", "rule"):
        c.string(summary, [key])
    listed = summary.get("uavs")
    if listed is not None and (not isinstance(listed, list) or listed != list(uavs)):
        raise c.fail(["uavs"], f"{listed!r} disagree with scenario.toml's {list(uavs)!r}")
    written = summary.get("steps")
    if written is not None and written != steps:
        raise c.fail(["steps"], f"{written!r} disagrees with the {steps} steps of trajectory.csv")
    dt = c.number(summary, ["dt_s"])
    if dt is not None and steps > 1 and not _close(dt, dt_s):
        raise c.fail(["dt_s"], f"{dt!r} disagrees with the time step {dt_s!r} of trajectory.csv")
    tracking = summary.get("tracking", {})
    if not isinstance(tracking, Mapping):
        raise c.fail(["tracking"], f"expected an object, got {tracking!r}")
    c.number(summary, ["tracking", "threshold_m"])
    c.number(summary, ["tracking", "convergence_time_s"], null=True)
    previous = None
    for k, _phase in enumerate(c.table_list(summary, ["phases"])):
        c.string(summary, ["phases", k, "name"])
        start = c.number(summary, ["phases", k, "start_s"], optional=False)
        end = c.number(summary, ["phases", k, "end_s"], null=True)
        assert start is not None
        c.increasing(["phases", k, "start_s"], start, previous)
        if end is not None and end < start:
            raise c.fail(["phases", k, "end_s"], f"{end!r} is before its start_s {start!r}")
        previous = start


def check_same_times(path: Path, times: Any, lines: dict[int, int], trajectory: Any) -> None:
    """Refuse a per-step file whose ``time_s`` column disagrees with ``trajectory.csv``."""
    for t in np.flatnonzero(~np.isclose(times, trajectory, rtol=1e-9, atol=1e-9))[:1]:
        where = f"line {lines[int(t)]}: " if int(t) in lines else ""
        here, there = float(times[t]), float(trajectory[t])
        what = f"column 'time_s' has {here!r} for step {t}, trajectory.csv {there!r}"
        what += " (are these files from the same run?)"
        raise SwarmpcError(f"{path.name}: {where}{what} (in {path.parent})")
