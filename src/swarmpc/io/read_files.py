"""The files of a run folder, parsed and checked one by one (CSV, JSON, TOML).

Each reader returns plain arrays and raises :class:`~swarmpc.errors.SwarmpcError` naming the
file, the row and what was expected; :class:`swarmpc.io.read.RunData` assembles them.
Shapes are time-major (T steps, A UAVs, L links, I iterations).
"""

from __future__ import annotations

import csv
import io
import json
import logging
import math
import tomllib
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from swarmpc.config.zones import NoFlyZoneConfig
from swarmpc.core.schema import PLANT_COLUMNS
from swarmpc.core.zones import circle_signed_distance, polygon_area, polygon_signed_distance
from swarmpc.errors import ScenarioError, SwarmpcError
from swarmpc.io.bounded import MAX_CSV_BYTES, read_bounded_text
from swarmpc.io.columns import LINK_COLUMNS, TRACE_COLUMNS, TRAJECTORY_REQUIRED

__all__ = ["Phase", "Zone"]

_log = logging.getLogger("swarmpc.io.read")  # the logger of the reader as a whole

FloatArray = NDArray[np.float64]


class Zone(NamedTuple):
    """A no-fly zone of a run: a circle or a polygon, static or moving.

    Attributes
    ----------
    centre
        Centre ``(2,)`` at t = 0, m (a polygon's bounding-box centre).
    radius
        Radius R, m (a polygon's size, its equivalent radius sqrt(area / π)).
    safe_radius
        Safe radius d_safe = safe_factor · R, m (R plus the safe ring's width).
    polygon
        Vertices ``(V, 2)`` at t = 0, m, or None for a circle.
    velocity
        Velocity ``(2,)``, m/s (zeros: static).
    """

    centre: FloatArray
    radius: float
    safe_radius: float
    polygon: FloatArray | None = None
    velocity: FloatArray = np.zeros(2)

    @property
    def moving(self) -> bool:
        """Whether the zone moves."""
        return bool(np.any(self.velocity != 0.0))

    def shift(self, time_s: float) -> FloatArray:
        """How far the zone has moved at ``time_s`` (m), ``(2,)``."""
        return np.asarray(self.velocity * time_s)

    def outline(self, time_s: float = 0.0, grow_m: float = 0.0) -> FloatArray:
        """The zone's edge at ``time_s`` as a closed outline ``(K, 2)`` m (a circle sampled at
        90 points), ``grow_m`` beyond it (a circle's radius plus ``grow_m``; a polygon offset
        outwards along its vertices' bisectors, for the safe ring's outline)."""
        if self.polygon is None:
            angle = np.linspace(0.0, 2.0 * np.pi, 91)
            ring = (self.radius + grow_m) * np.stack((np.cos(angle), np.sin(angle)), axis=-1)
            return np.asarray(self.centre + ring + self.shift(time_s))
        points = self.polygon
        if grow_m:
            points = _offset_polygon(points, grow_m)
        return np.asarray(np.vstack((points, points[:1])) + self.shift(time_s))

    def signed_distance(self, points: FloatArray, times: Any = 0.0) -> FloatArray:
        """Signed distance (m, positive inside) of points ``(..., 2)`` at ``times`` (s,
        broadcasting against ``(...)``) to the zone's edge, ``(...)``."""
        p = np.asarray(points, dtype=float)
        if self.moving:
            p = p - np.asarray(times, dtype=float)[..., None] * self.velocity
        if self.polygon is None:
            return np.asarray(circle_signed_distance(p, self.centre, self.radius))
        return np.asarray(polygon_signed_distance(p, self.polygon)[0])


def _offset_polygon(points: FloatArray, grow: float) -> FloatArray:
    """The vertices of ``points (V, 2)`` moved ``grow`` m outwards along the bisectors of their
    edges' normals (a drawing aid: exact for straight edges, mitred at corners)."""
    ccw = polygon_area(points) > 0.0
    prev = points - np.roll(points, 1, axis=0)
    nxt = np.roll(points, -1, axis=0) - points

    def normal(edge: FloatArray) -> FloatArray:
        n = np.stack((edge[:, 1], -edge[:, 0]), axis=-1) * (1.0 if ccw else -1.0)
        return np.asarray(n / np.hypot(n[:, 0], n[:, 1])[:, None])

    n1, n2 = normal(prev), normal(nxt)
    bisector = n1 + n2
    scale = np.maximum((bisector * n1).sum(axis=-1), 0.2)  # cos of the half angle, capped mitre
    return np.asarray(points + grow * bisector / scale[:, None])


class Phase(NamedTuple):
    """A labelled time interval ``[start_s, end_s)`` of the run."""

    name: str
    start_s: float
    end_s: float


def _frozen(array: Any) -> Any:
    array = np.ascontiguousarray(array)
    array.setflags(write=False)
    return array


def _fail(path: Path, what: str) -> SwarmpcError:
    return SwarmpcError(f"{path.name}: {what} (in {path.parent})")


def _read_toml(path: Path) -> dict[str, Any]:
    text = read_bounded_text(path)
    try:
        return tomllib.loads(text)
    except RecursionError:
        raise _fail(path, "not valid TOML: arrays or tables nested too deeply") from None
    except ValueError as exc:  # TOMLDecodeError, or an integer of thousands of digits
        raise _fail(path, f"not valid TOML: {exc}") from None


def _read_json(path: Path) -> dict[str, Any]:
    text = read_bounded_text(path)
    try:
        data = json.loads(text)
    except RecursionError:
        raise _fail(path, "not valid JSON: arrays or objects nested too deeply") from None
    except ValueError as exc:  # JSONDecodeError, or an integer of thousands of digits
        raise _fail(path, f"not valid JSON: {exc}") from None
    if not isinstance(data, dict):
        raise _fail(path, f"expected a JSON object, got {type(data).__name__}")
    return data


def _scenario_uavs(scenario: Mapping[str, Any], path: Path) -> tuple[str, ...]:
    entries = scenario.get("uav")
    if not isinstance(entries, list) or not entries:
        raise _fail(path, "no [[uav]] entries")
    names = []
    for index, entry in enumerate(entries):
        if not isinstance(entry, dict) or not isinstance(entry.get("name"), str):
            raise _fail(path, f"uav[{index}] has no string 'name'")
        names.append(entry["name"])
    if len(set(names)) != len(names):
        raise _fail(path, f"UAV names are not unique: {names}")
    return tuple(names)


def _scenario_zones(scenario: Mapping[str, Any], path: Path) -> tuple[Zone, ...]:
    zones = []
    entries = scenario.get("no_fly_zone", [])
    for index, entry in enumerate(entries if isinstance(entries, list) else [entries]):
        try:
            z = NoFlyZoneConfig(**entry)
        except ScenarioError as exc:
            raise _fail(path, f"no_fly_zone[{index}] is malformed: {exc}") from None
        except TypeError:
            raise _fail(path, f"no_fly_zone[{index}] is malformed: {entry!r}") from None
        polygon = None if z.polygon_m is None else _frozen(np.array(z.polygon_m, dtype=float))
        zones.append(Zone(_frozen(np.array(z.anchor_m, dtype=float)), z.size_m,
                          z.safe_radius_m, polygon,
                          _frozen(np.array(z.velocity_mps, dtype=float))))  # fmt: skip
    return tuple(zones)


def _phases(
    scenario: Mapping[str, Any], summary: Mapping[str, Any], last_time_s: float, dt_s: float
) -> tuple[Phase, ...]:
    # Phases exist only if the scenario defines them (summary.json then lists one "all" phase).
    # summary.json carries end times (and any lead-in before the first phase); fall back to the
    # scenario's start times if it has none.
    if not scenario.get("phase"):
        return ()
    end_of_run = last_time_s + dt_s
    listed = summary.get("phases")
    if isinstance(listed, list) and listed:
        try:
            return tuple(
                Phase(
                    str(p["name"]),
                    float(p["start_s"]),
                    float(p["end_s"]) if p.get("end_s") is not None else end_of_run,
                )
                for p in listed
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise SwarmpcError(f"summary.json: 'phases' is malformed: {exc!r}") from None
    entries = sorted(scenario["phase"], key=lambda p: float(p.get("start_s", 0.0)))
    starts = [float(p.get("start_s", 0.0)) for p in entries]
    ends = [*starts[1:], end_of_run]
    return tuple(
        Phase(str(p.get("name", f"phase {k + 1}")), s, e)
        for k, (p, s, e) in enumerate(zip(entries, starts, ends, strict=True))
    )


def _rows(path: Path, columns: tuple[str, ...]) -> Iterator[tuple[int, dict[str, str]]]:
    """Yield ``(line_number, row)`` of a CSV file after checking its header."""
    handle = io.StringIO(read_bounded_text(path, MAX_CSV_BYTES), newline="")
    reader = csv.DictReader(handle)
    try:
        header = reader.fieldnames or []
        missing = [c for c in columns if c not in header]
        if missing:
            raise _fail(path, f"header lacks column(s) {', '.join(missing)}")
        for row in reader:
            if None in row or any(row.get(c) is None for c in columns):
                raise _fail(path, f"line {reader.line_num}: wrong number of fields")
            yield reader.line_num, row
    except csv.Error as exc:  # a NUL byte, a field beyond the csv module's size limit
        raise _fail(path, f"line {reader.line_num}: not valid CSV ({exc})") from None


def _parse(
    path: Path,
    line: int,
    column: str,
    text: str,
    kind: Callable[[str], Any],
    finite: bool = True,
) -> Any:
    try:
        value = kind(text)
    except ValueError:
        what = f"line {line}: column '{column}' has {text!r}, expected a number"
        raise _fail(path, what) from None
    # An empty optional cell reads as NaN; a written NaN or inf is refused (plots need numbers).
    if finite and isinstance(value, float) and not math.isfinite(value) and text.strip():
        raise _fail(path, f"line {line}: column '{column}' has {text!r}, expected a finite number")
    return value


def _optional_float(text: str) -> float:
    return math.nan if text.strip() == "" else float(text)


def _read_trajectory(path: Path, uavs: tuple[str, ...]) -> dict[str, Any]:
    index = {uav: a for a, uav in enumerate(uavs)}
    records: dict[tuple[int, int], tuple[Any, ...]] = {}
    times: dict[int, float] = {}
    lines: dict[int, int] = {}
    # Final-state rows (step T, after the last input) have empty input and solve columns.
    final: dict[int, tuple[int, list[float]]] = {}
    # The plant's optional columns, step rows only: name -> {(step, uav): value}.
    plant: dict[str, dict[tuple[int, int], float]] = {}
    for line, row in _rows(path, TRAJECTORY_REQUIRED):
        step = _parse(path, line, "step", row["step"], int)
        if not plant and line == 2:
            plant = {c: {} for c in PLANT_COLUMNS if c in row}
        uav = row["uav"]
        if uav not in index:
            raise _fail(path, f"line {line}: UAV {uav!r} is not in scenario.toml ({uavs})")
        if row["solved"].strip() == "" and row["accel_mps2"].strip() == "":
            if index[uav] in final:
                raise _fail(path, f"line {line}: a second final-state row of {uav}")
            state = [_parse(path, line, c, row[c], float) for c in TRAJECTORY_REQUIRED[3:7]]
            final[index[uav]] = (step, state)
            continue
        if (step, index[uav]) in records:
            raise _fail(path, f"line {line}: step {step} of {uav} appears twice")
        for c, cells in plant.items():
            cells[(step, index[uav])] = _parse(path, line, c, row[c], _optional_float)
        values = [_parse(path, line, c, row[c], float) for c in TRAJECTORY_REQUIRED[3:9]]
        solved_text = row["solved"].strip()
        if solved_text not in ("0", "1"):
            raise _fail(path, f"line {line}: column 'solved' has {solved_text!r}, expected 0 or 1")
        labels = tuple(label for label in row["triggers"].strip().split(";") if label)
        # A solve whose every candidate failed may report an infinite cost; keep it as written.
        cost = _parse(path, line, "cost", row["cost"], _optional_float, finite=False)
        solve_time = _parse(path, line, "solve_time_s", row["solve_time_s"], _optional_float)
        evaluations = _parse(path, line, "evaluations", row["evaluations"] or "0", int)
        is_solved = solved_text == "1"
        records[(step, index[uav])] = (*values, is_solved, labels, cost, solve_time, evaluations)
        time = _parse(path, line, "time_s", row["time_s"], float)
        if times.setdefault(step, time) != time:
            what = f"has {time!r}, but line {lines[step]} gives step {step} {times[step]!r}"
            raise _fail(path, f"line {line}: column 'time_s' {what}")
        lines.setdefault(step, line)
    if not records:
        raise _fail(path, "has no data rows")
    steps = max(times) + 1
    if len(records) != steps * len(uavs) or min(times) != 0:
        raise _fail(
            path,
            f"expected one row per step 0..{steps - 1} and UAV ({steps * len(uavs)} rows), "
            f"found {len(records)}",
        )
    if final and (len(final) != len(uavs) or {step for step, _ in final.values()} != {steps}):
        raise _fail(path, f"expected one final-state row per UAV at step {steps}")
    numbers = np.empty((steps, len(uavs), 6))
    solved = np.zeros((steps, len(uavs)), dtype=bool)
    cost = np.full((steps, len(uavs)), np.nan)
    solve_time = np.full((steps, len(uavs)), np.nan)
    evaluations = np.zeros((steps, len(uavs)), dtype=np.int64)
    triggers = [[() for _ in uavs] for _ in range(steps)]
    for (step, a), record in records.items():
        numbers[step, a] = record[:6]
        solved[step, a] = record[6]
        triggers[step][a] = record[7]
        cost[step, a] = record[8] if record[6] else np.nan
        solve_time[step, a] = record[9] if record[6] else np.nan
        evaluations[step, a] = record[10]
    time_s = np.array([times[t] for t in range(steps)])
    for t in range(1, steps):
        if not time_s[t] > time_s[t - 1]:
            now, before = float(time_s[t]), float(time_s[t - 1])
            what = f"step {t} has {now!r}, not more than step {t - 1}'s {before!r}"
            raise _fail(path, f"line {lines[t]}: column 'time_s': {what} (time must increase)")
    dt_s = float(np.median(np.diff(time_s))) if steps > 1 else 1.0
    if final:
        last_state = np.array([final[a][1] for a in range(len(uavs))])
    else:  # written before the final row existed: the last recorded state stands in
        last_state = numbers[-1, :, 0:4].copy()
    columns = {}
    for c, cells in plant.items():
        grid = np.full((steps, len(uavs)), np.nan)
        for (step, a), value in cells.items():
            grid[step, a] = value
        columns[c] = grid
    return {
        "plant": columns,
        "time_s": time_s,
        "dt_s": dt_s,
        "final": last_state,
        "positions": numbers[..., 0:2],
        "heading": numbers[..., 2],
        "speed": numbers[..., 3],
        "accel": numbers[..., 4],
        "yaw_rate": numbers[..., 5],
        "solved": solved,
        "triggers": tuple(tuple(row) for row in triggers),
        "cost": cost,
        "solve_time_s": solve_time,
        "evaluations": evaluations,
    }


def _read_per_step(path: Path, columns: tuple[str, ...], steps: int) -> dict[str, Any]:
    values: dict[int, list[float]] = {}
    lines_of: dict[int, int] = {}
    for line, row in _rows(path, columns):
        step = _parse(path, line, "step", row["step"], int)
        if not 0 <= step < steps:
            raise _fail(path, f"line {line}: step {step} outside 0..{steps - 1} of trajectory.csv")
        if step in values:
            raise _fail(path, f"line {line}: step {step} appears twice")
        values[step] = [_parse(path, line, c, row[c], float) for c in columns[1:]]
        lines_of.setdefault(step, line)
    if len(values) != steps:
        raise _fail(path, f"expected {steps} rows (as trajectory.csv), found {len(values)}")
    table = np.array([values[t] for t in range(steps)])
    result: dict[str, Any] = {column: table[:, k] for k, column in enumerate(columns[1:])}
    result["lines"] = lines_of
    return result


def _read_links(path: Path, steps: int, uavs: set[str]) -> dict[str, Any]:
    # A link is identified by its two UAVs, not by its name: names written by older versions
    # could collide ("a-b" + "c" and "a" + "b-c" are both "a-b-c").
    names: list[str] = []
    pairs: list[tuple[str, str]] = []
    values: dict[tuple[int, tuple[str, str]], tuple[float, float, float]] = {}
    times: dict[int, float] = {}
    lines: dict[int, int] = {}
    for line, row in _rows(path, LINK_COLUMNS):
        step = _parse(path, line, "step", row["step"], int)
        pair = (row["uav_i"], row["uav_j"])
        if pair not in pairs:
            if pair[0] not in uavs or pair[1] not in uavs:
                raise _fail(path, f"line {line}: link {pair} names a UAV not in scenario.toml")
            names.append(row["link"])
            pairs.append(pair)
        if not 0 <= step < steps:
            raise _fail(path, f"line {line}: step {step} outside 0..{steps - 1} of trajectory.csv")
        if (step, pair) in values:
            raise _fail(path, f"line {line}: step {step} of link {'-'.join(pair)} appears twice")
        values[(step, pair)] = (
            _parse(path, line, "distance_m", row["distance_m"], float),
            _parse(path, line, "desired_distance_m", row["desired_distance_m"], float),
            _parse(path, line, "angle_error_rad", row["angle_error_rad"], float),
        )
        times.setdefault(step, _parse(path, line, "time_s", row["time_s"], float))
        lines.setdefault(step, line)
    if not names:
        raise _fail(path, "has no data rows")
    if len(values) != steps * len(names):
        raise _fail(path, f"expected {steps} steps × {len(names)} links rows, found {len(values)}")
    table = np.array([[values[(t, pair)] for pair in pairs] for t in range(steps)])
    return {
        "names": tuple(names),
        "pairs": tuple(pairs),
        "distance": table[..., 0],
        "desired": table[..., 1],
        "angle": table[..., 2],
        "time_s": np.array([times[t] for t in range(steps)]),
        "lines": lines,
    }


def _read_traces(path: Path, uavs: set[str]) -> dict[str, FloatArray]:
    # The file holds the solves at step 0; should it ever hold more, keep each UAV's first solve.
    collected: dict[str, dict[int, dict[int, float]]] = {}
    for line, row in _rows(path, TRACE_COLUMNS):
        uav = row["uav"]
        if uav not in uavs:
            raise _fail(path, f"line {line}: UAV {uav!r} is not in scenario.toml")
        step = _parse(path, line, "step", row["step"], int)
        iteration = _parse(path, line, "iteration", row["iteration"], int)
        best = _parse(path, line, "best_cost", row["best_cost"], float)
        collected.setdefault(uav, {}).setdefault(step, {})[iteration] = best
    traces = {}
    for uav, by_step in collected.items():
        by_iteration = by_step[min(by_step)]
        if sorted(by_iteration) != list(range(len(by_iteration))):
            raise _fail(path, f"iterations of {uav} are not 0..{len(by_iteration) - 1}")
        traces[uav] = np.array([by_iteration[k] for k in range(len(by_iteration))])
    if not traces:
        _log.debug("%s has no traces", path)
    return traces
