"""Read a finished run folder back into arrays, for plots, animations and reports.

A run folder is written by ``swarmpc run`` (SPEC section 8). This module only reads it: it never
re-runs anything, so any figure can be regenerated from the folder alone.

Shapes are time-major: T simulation steps, A UAVs (in the scenario's ``[[uav]]`` order), L
communication links (in the order they first appear in ``links.csv``), I optimizer iterations.
"""

from __future__ import annotations

import csv
import json
import logging
import math
import tomllib
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from swarmpc.errors import SwarmpcError
from swarmpc.io.read_checks import check_same_times, check_scenario, check_summary

__all__ = ["Phase", "RunData", "Zone"]

_log = logging.getLogger(__name__)

FloatArray = NDArray[np.float64]

_TRAJECTORY_COLUMNS = (
    "step", "time_s", "uav", "x_m", "y_m", "heading_rad", "speed_mps", "accel_mps2",
    "yaw_rate_radps", "solved", "triggers", "cost", "solve_time_s", "evaluations",
)  # fmt: skip
_REFERENCE_COLUMNS = ("step", "time_s", "x_m", "y_m", "heading_rad")
_CENTRE_COLUMNS = ("step", "time_s", "x_m", "y_m", "error_m")
_LINK_COLUMNS = (
    "step", "time_s", "link", "uav_i", "uav_j", "distance_m", "desired_distance_m",
    "angle_error_rad",
)  # fmt: skip
_TRACE_COLUMNS = ("step", "uav", "iteration", "best_cost")


class Zone(NamedTuple):
    """A circular no-fly zone.

    Attributes
    ----------
    centre
        Centre ``(2,)``, m.
    radius
        Radius R, m.
    safe_radius
        Safe radius d_safe = safe_factor · R, m.
    """

    centre: FloatArray
    radius: float
    safe_radius: float


class Phase(NamedTuple):
    """A labelled time interval ``[start_s, end_s)`` of the run."""

    name: str
    start_s: float
    end_s: float


@dataclass(frozen=True, eq=False, repr=False)
class RunData:
    """Everything a run folder holds, as read-only arrays.

    Build it with :meth:`RunData.load`. All arrays are read-only.

    Attributes
    ----------
    folder
        The run folder.
    name
        Versioned scenario name.
    uavs
        UAV names, ``(A,)``, scenario order.
    dt_s
        Sampling period, s.
    time_s
        Time of each step, ``(T,)``, s.
    positions
        UAV positions at the start of each step, ``(T, A, 2)``, m.
    final_positions, final_heading, final_speed
        State after the last input (``trajectory.csv``'s step-T rows): ``(A, 2)`` m,
        ``(A,)`` rad, ``(A,)`` m/s. A folder written before that row existed gives the
        step T-1 state here.
    heading, speed
        Yaw angle ``(T, A)`` rad (as written, not unwrapped) and speed ``(T, A)`` m/s.
    accel, yaw_rate
        Inputs applied during each step, ``(T, A)``, m/s² and rad/s.
    solved
        Whether the UAV solved its local problem at that step, ``(T, A)`` bool.
    triggers
        Labels of the conditions that fired, nested tuples indexed ``[t][a]``.
    cost
        Optimal cost of the step's solve, ``(T, A)``; NaN where not solved.
    solve_time_s, evaluations
        Wall time of the solve ``(T, A)`` s (NaN if not solved) and objective evaluations
        ``(T, A)`` int.
    reference, reference_heading
        Reference position ``(T, 2)`` m and heading ``(T,)`` rad.
    centre, centre_error
        Formation centre ``(T, 2)`` m and its distance to the reference ``(T,)`` m.
    links
        Link names ``(L,)``, e.g. ``"uav1-uav2"``.
    link_pairs
        ``(uav_i, uav_j)`` of each link ``(L,)``.
    distance
        Distance between the two UAVs of each link, ``(T, L)``, m.
    desired_distance
        Desired distance of each link at step 0, ``(L,)``, m.
    desired_distance_series
        Desired distance per step ``(T, L)``, m (constant unless the formation changes).
    angle_error
        Bearing error of each link relative to the reference heading, ``(T, L)``, rad.
    traces
        UAV name → best-so-far cost per optimizer iteration ``(I+1,)`` of the solve at step 0.
    zones
        No-fly zones.
    phases
        Labelled phases, possibly empty.
    summary
        ``summary.json`` as parsed.
    scenario
        ``scenario.toml`` as parsed.
    """

    folder: Path
    name: str
    uavs: tuple[str, ...]
    dt_s: float
    time_s: FloatArray
    positions: FloatArray
    final_positions: FloatArray
    final_heading: FloatArray
    final_speed: FloatArray
    heading: FloatArray
    speed: FloatArray
    accel: FloatArray
    yaw_rate: FloatArray
    solved: NDArray[np.bool_]
    triggers: tuple[tuple[tuple[str, ...], ...], ...]
    cost: FloatArray
    solve_time_s: FloatArray
    evaluations: NDArray[np.int64]
    reference: FloatArray
    reference_heading: FloatArray
    centre: FloatArray
    centre_error: FloatArray
    links: tuple[str, ...]
    link_pairs: tuple[tuple[str, str], ...]
    distance: FloatArray
    desired_distance: FloatArray
    desired_distance_series: FloatArray
    angle_error: FloatArray
    traces: Mapping[str, FloatArray]
    zones: tuple[Zone, ...]
    phases: tuple[Phase, ...]
    summary: Mapping[str, Any]
    scenario: Mapping[str, Any]

    def __repr__(self) -> str:
        return (
            f"RunData(name={self.name!r}, folder={str(self.folder)!r}, steps={self.steps}, "
            f"uavs={self.uavs!r}, algorithm={self.algorithm!r})"
        )

    @property
    def steps(self) -> int:
        """Number of simulation steps T."""
        return int(self.time_s.shape[0])

    @property
    def track(self) -> FloatArray:
        """Positions of every step and the final state, ``(T+1, A, 2)``, m (for ground tracks)."""
        return np.concatenate([self.positions, self.final_positions[None]])

    @property
    def algorithm(self) -> str:
        """Optimizer name, e.g. ``"cgwo"``."""
        solver = self.scenario.get("solver", {})
        return str(self.summary.get("algorithm", solver.get("algorithm", "?")))

    @property
    def trigger_enabled(self) -> bool:
        """Whether event-triggered re-planning was on."""
        return bool(self.scenario.get("trigger", {}).get("enabled", False))

    @property
    def trigger_rule(self) -> str:
        """The trigger rule, or ``""`` when triggering is off."""
        if not self.trigger_enabled:
            return ""
        return str(self.scenario.get("trigger", {}).get("rule", ""))

    @property
    def tracking_threshold_m(self) -> float:
        """Convergence tolerance of the centre error, m (``[metrics] convergence_m``).

        As used by the summary (``tracking.threshold_m``); folders written before
        ``[metrics]`` existed used the trigger's ε_p.
        """
        tracking = self.summary.get("tracking", {})
        default = self.scenario.get("metrics", {}).get("convergence_m", 6.0)
        return float(tracking.get("threshold_m", default))

    @property
    def distance_threshold_m(self) -> float:
        """Link distance threshold ε_d, m."""
        return float(self.scenario.get("trigger", {}).get("distance_m", 10.0))

    @property
    def angle_threshold_rad(self) -> float:
        """Link angle threshold ε_β, rad."""
        return float(self.scenario.get("trigger", {}).get("angle_rad", 0.02))

    @property
    def convergence_time_s(self) -> float | None:
        """Time after which the centre error stays below ε_p, s; ``None`` if never."""
        value = self.summary.get("tracking", {}).get("convergence_time_s")
        return None if value is None else float(value)

    def solve_counts(self) -> dict[str, int]:
        """Solves per UAV over the whole run."""
        return {uav: int(self.solved[:, a].sum()) for a, uav in enumerate(self.uavs)}

    @classmethod
    def load(cls, folder: str | Path) -> RunData:
        """Read a run folder.

        Parameters
        ----------
        folder
            Folder written by ``swarmpc run``.

        Returns
        -------
        RunData

        Raises
        ------
        SwarmpcError
            If a file is missing or malformed; the message names the file.
        """
        folder = Path(folder)
        if not folder.is_dir():
            raise SwarmpcError(f"run folder {folder} does not exist or is not a folder")
        scenario = _read_toml(folder / "scenario.toml")
        summary = _read_json(folder / "summary.json")
        uavs = _scenario_uavs(scenario, folder / "scenario.toml")
        traj = _read_trajectory(folder / "trajectory.csv", uavs)
        steps = traj["time_s"].shape[0]
        ref = _read_per_step(folder / "reference.csv", _REFERENCE_COLUMNS, steps)
        centre = _read_per_step(folder / "centre.csv", _CENTRE_COLUMNS, steps)
        links = _read_links(folder / "links.csv", steps, set(uavs))
        for path, table in (("reference.csv", ref), ("centre.csv", centre), ("links.csv", links)):
            check_same_times(folder / path, table["time_s"], table["lines"], traj["time_s"])
        check_scenario(folder / "scenario.toml", scenario, steps, traj["dt_s"], links["pairs"])
        check_summary(folder / "summary.json", summary, uavs, steps, traj["dt_s"])
        traces = _read_traces(folder / "traces.csv", set(uavs))
        zones = _scenario_zones(scenario, folder / "scenario.toml")
        phases = _phases(scenario, summary, float(traj["time_s"][-1]), float(traj["dt_s"]))
        return cls(
            folder=folder,
            name=str(summary.get("name", scenario.get("name", folder.name))),
            uavs=uavs,
            dt_s=float(traj["dt_s"]),
            time_s=_frozen(traj["time_s"]),
            positions=_frozen(traj["positions"]),
            final_positions=_frozen(traj["final"][:, 0:2]),
            final_heading=_frozen(traj["final"][:, 2]),
            final_speed=_frozen(traj["final"][:, 3]),
            heading=_frozen(traj["heading"]),
            speed=_frozen(traj["speed"]),
            accel=_frozen(traj["accel"]),
            yaw_rate=_frozen(traj["yaw_rate"]),
            solved=_frozen(traj["solved"]),
            triggers=traj["triggers"],
            cost=_frozen(traj["cost"]),
            solve_time_s=_frozen(traj["solve_time_s"]),
            evaluations=_frozen(traj["evaluations"]),
            reference=_frozen(np.stack([ref["x_m"], ref["y_m"]], axis=-1)),
            reference_heading=_frozen(ref["heading_rad"]),
            centre=_frozen(np.stack([centre["x_m"], centre["y_m"]], axis=-1)),
            centre_error=_frozen(centre["error_m"]),
            links=links["names"],
            link_pairs=links["pairs"],
            distance=_frozen(links["distance"]),
            desired_distance=_frozen(links["desired"][0].copy()),
            desired_distance_series=_frozen(links["desired"]),
            angle_error=_frozen(links["angle"]),
            traces={uav: _frozen(trace) for uav, trace in traces.items()},
            zones=zones,
            phases=phases,
            summary=summary,
            scenario=scenario,
        )


def _frozen(array: Any) -> Any:
    array = np.ascontiguousarray(array)
    array.setflags(write=False)
    return array


def _fail(path: Path, what: str) -> SwarmpcError:
    return SwarmpcError(f"{path.name}: {what} (in {path.parent})")


def _read_toml(path: Path) -> dict[str, Any]:
    try:
        with path.open("rb") as handle:
            return tomllib.load(handle)
    except FileNotFoundError:
        raise _fail(path, "file is missing") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise _fail(path, f"not valid TOML: {exc}") from None


def _read_json(path: Path) -> dict[str, Any]:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise _fail(path, "file is missing") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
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
    for index, entry in enumerate(scenario.get("no_fly_zone", [])):
        try:
            centre = np.asarray(entry["center_m"], dtype=float)
            radius = float(entry["radius_m"])
            factor = float(entry.get("safe_factor", 1.5))
        except (KeyError, TypeError, ValueError) as exc:
            raise _fail(path, f"no_fly_zone[{index}] is malformed: {exc!r}") from None
        if centre.shape != (2,) or not radius > 0:
            raise _fail(path, f"no_fly_zone[{index}] needs center_m [x, y] and radius_m > 0")
        zones.append(Zone(_frozen(centre), radius, factor * radius))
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
    try:
        handle = path.open(newline="", encoding="utf-8")
    except FileNotFoundError:
        raise _fail(path, "file is missing") from None
    with handle:
        reader = csv.DictReader(handle)
        header = reader.fieldnames or []
        missing = [c for c in columns if c not in header]
        if missing:
            raise _fail(path, f"header lacks column(s) {', '.join(missing)}")
        for row in reader:
            if None in row or any(row.get(c) is None for c in columns):
                raise _fail(path, f"line {reader.line_num}: wrong number of fields")
            yield reader.line_num, row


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
    for line, row in _rows(path, _TRAJECTORY_COLUMNS):
        step = _parse(path, line, "step", row["step"], int)
        uav = row["uav"]
        if uav not in index:
            raise _fail(path, f"line {line}: UAV {uav!r} is not in scenario.toml ({uavs})")
        if row["solved"].strip() == "" and row["accel_mps2"].strip() == "":
            if index[uav] in final:
                raise _fail(path, f"line {line}: a second final-state row of {uav}")
            state = [_parse(path, line, c, row[c], float) for c in _TRAJECTORY_COLUMNS[3:7]]
            final[index[uav]] = (step, state)
            continue
        if (step, index[uav]) in records:
            raise _fail(path, f"line {line}: step {step} of {uav} appears twice")
        values = [_parse(path, line, c, row[c], float) for c in _TRAJECTORY_COLUMNS[3:9]]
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
    return {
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
    for line, row in _rows(path, _LINK_COLUMNS):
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
    for line, row in _rows(path, _TRACE_COLUMNS):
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
