"""``swarmpc sweep``: the sweep file, the plan of runs, and ``runs.csv`` (SPEC section 12).

A sweep file names a ``scenario`` (a shipped name, or a path relative to the sweep file),
``seeds`` (an int n for 0..n-1, or a list of ints >= 0), and either a ``[grid]`` table whose keys
are ``--set`` paths and values lists (the full product is run) or ``[[case]]`` tables each with
a ``name``, a ``set`` table and optionally its own ``scenario``; optional ``name``,
``description`` and a top-level ``set`` table applied to every case. Each run is
``<case>-s<seed>`` and writes its folder under ``DIR/runs/`` with the ordinary atomic writer,
so a folder that exists is complete; that is what makes a sweep resumable. Executing runs and
keeping the sweep folder is :mod:`swarmpc.report.sweep_backends`' business.
"""

from __future__ import annotations

import csv
import io
import itertools
import json
import logging
import math
import os
import re
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import tomli_w

from swarmpc.config.schema import check_keys, check_table, check_table_list
from swarmpc.errors import ScenarioError, SwarmpcError
from swarmpc.io.folders import MARKER

__all__ = [
    "MARKER",
    "RunOutcome",
    "RunTask",
    "SweepCase",
    "SweepSpec",
    "flatten_summary",
    "load_sweep",
    "plan_tasks",
    "read_flat",
    "runs_csv_text",
]

log = logging.getLogger(__name__)

_TOP_KEYS = ("name", "description", "scenario", "seeds", "grid", "case", "set")
_SAFE_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]{0,79}$")
RUN_FILES = ("scenario.toml", "trajectory.csv", "summary.json")


@dataclass(frozen=True)
class SweepCase:
    """One case: a name (used in folder names) and its ``--set`` overrides.

    ``values`` holds the grid value of each grid key (empty for ``[[case]]`` sweeps).
    """

    name: str
    overrides: tuple[str, ...]
    values: tuple[tuple[str, Any], ...] = ()
    scenario: str = ""


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep file."""

    name: str
    description: str
    scenario: str  # the top-level one ("" when every case names its own)
    seeds: tuple[int, ...]
    grid_keys: tuple[str, ...]
    cases: tuple[SweepCase, ...]


@dataclass(frozen=True)
class RunTask:
    """One run: scenario file, all overrides (seed last), and its folder name."""

    case: str
    seed: int
    scenario: str
    overrides: tuple[str, ...]

    @property
    def key(self) -> str:
        return f"{self.case}-s{self.seed}"


@dataclass(frozen=True)
class RunOutcome:
    """What a backend reports for a finished task; ``files`` only when returned, not written."""

    key: str
    ok: bool
    error: str = ""
    files: Mapping[str, str] | None = None


# --- the sweep file ----------------------------------------------------------------------------


def _toml_value(value: Any) -> str:
    """``value`` as one-line TOML text for a ``--set`` override (strings quoted)."""
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, Mapping):  # e.g. a grid over whole formation.offsets_m tables
        return (
            "{"
            + ", ".join(f"{json.dumps(str(k))} = {_toml_value(v)}" for k, v in value.items())
            + "}"
        )
    return tomli_w.dumps({"v": value}).partition("=")[2].strip()


def _flatten_paths(table: Mapping[str, Any], where: str, prefix: str = "") -> dict[str, Any]:
    """``{"solver": {"algorithm": x}}`` and ``{"solver.algorithm": x}`` both → dotted paths."""
    out: dict[str, Any] = {}
    for key, value in table.items():
        path = f"{prefix}.{key}" if prefix else str(key)
        if isinstance(value, Mapping):
            if not value:
                raise ScenarioError(f"{where}.{path}", value, "a value or a non-empty table")
            out.update(_flatten_paths(value, where, path))
        else:
            out[path] = value
    return out


def _overrides(table: Any, where: str) -> tuple[str, ...]:
    return tuple(
        f"{k}={_toml_value(v)}" for k, v in _flatten_paths(check_table(table, where), where).items()
    )


def _check_name(name: Any, where: str) -> str:
    if not isinstance(name, str) or not _SAFE_NAME.match(name):
        raise ScenarioError(
            where,
            name,
            "a name of letters, digits, '.', '_' and '-' (at most 80, not starting with '.')",
        )
    return name


def _seeds(value: Any) -> tuple[int, ...]:
    if isinstance(value, int) and not isinstance(value, bool):
        if not 1 <= value <= 100_000:
            raise ScenarioError("seeds", value, "an int n in 1..100000 (seeds 0..n-1) or a list")
        return tuple(range(value))
    if (
        isinstance(value, list)
        and value
        and all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in value)
    ):
        if len(set(value)) != len(value):
            raise ScenarioError("seeds", value, "a list of distinct ints >= 0")
        return tuple(value)
    raise ScenarioError(
        "seeds", value, "an int n >= 1 (seeds 0..n-1) or a non-empty list of ints >= 0"
    )


def _value_slug(value: Any) -> str:
    if isinstance(value, bool):
        text = "true" if value else "false"
    elif isinstance(value, list):
        text = "-".join(_value_slug(v) for v in value)
    else:
        text = str(value)
    return re.sub(r"[^A-Za-z0-9.]+", "-", text).strip("-.") or "x"


def _grid_cases(grid: Mapping[str, Any]) -> tuple[tuple[str, ...], tuple[SweepCase, ...]]:
    paths = _flatten_paths(check_table(grid, "grid"), "grid")
    if not paths:
        raise ScenarioError("grid", grid, "at least one --set path with a list of values")
    for path, values in paths.items():
        if not isinstance(values, list) or not values:
            raise ScenarioError(f"grid.{path}", values, "a non-empty list of values")
    keys = tuple(paths)
    # Names from the last part of each path; the full path where two keys share a last part.
    leaves = [k.rsplit(".", 1)[-1] for k in keys]
    labels = [
        k.replace(".", "-") if leaves.count(leaf) > 1 else leaf
        for k, leaf in zip(keys, leaves, strict=True)
    ]
    cases: list[SweepCase] = []
    used: set[str] = set()
    for combo in itertools.product(*(paths[k] for k in keys)):
        base = "_".join(f"{lab}-{_value_slug(v)}" for lab, v in zip(labels, combo, strict=True))
        base = base[:72]
        name, k = base, 2
        while name in used:
            name, k = f"{base}-{k}", k + 1
        used.add(name)
        overrides = tuple(f"{key}={_toml_value(v)}" for key, v in zip(keys, combo, strict=True))
        cases.append(SweepCase(name, overrides, tuple(zip(keys, combo, strict=True))))
    return keys, tuple(cases)


def _listed_cases(raw: Any, base: Path) -> tuple[SweepCase, ...]:
    cases: list[SweepCase] = []
    seen: set[str] = set()
    for index, entry in enumerate(check_table_list(raw, "case")):
        where = f"case[{index}]"
        check_keys(entry, where, ("name", "set", "scenario"))
        if "name" not in entry:
            raise ScenarioError(f"{where}.name", None, "a case name")
        name = _check_name(entry["name"], f"{where}.name")
        if name in seen:
            raise ScenarioError(f"{where}.name", name, "a name no other case has")
        seen.add(name)
        own = _scenario(entry["scenario"], base, f"{where}.scenario") if "scenario" in entry else ""
        cases.append(SweepCase(name, _overrides(entry.get("set", {}), f"{where}.set"), (), own))
    if not cases:
        raise ScenarioError("case", raw, "at least one [[case]]")
    return tuple(cases)


def _scenario(value: Any, base: Path, where: str) -> str:
    """A shipped scenario name or a path relative to ``base``, as an absolute path."""
    if not isinstance(value, str) or not value:
        raise ScenarioError(where, value, "a shipped scenario name or a path")
    from swarmpc.config.catalog import resolve_scenario_path, shipped_scenarios

    candidate = base / value
    if candidate.is_file():
        return str(candidate.resolve())
    if value.removesuffix(".toml") in shipped_scenarios() and "/" not in value:
        return str(resolve_scenario_path(value))
    raise ScenarioError(
        where, value, f"a shipped scenario or a file relative to {base} (see `swarmpc scenarios`)"
    )


def parse_sweep(data: Mapping[str, Any], base: Path) -> SweepSpec:
    """Validate sweep-file data; ``base`` is the folder a relative ``scenario`` path starts at."""
    check_keys(data, "", _TOP_KEYS)
    if "seeds" not in data:
        raise ScenarioError("seeds", None, "a 'seeds' entry in the sweep file")
    if "grid" in data and "case" in data:
        raise ScenarioError(
            "grid", "[grid] and [[case]]", "either a [grid] or [[case]] tables, not both"
        )
    resolved = _scenario(data["scenario"], base, "scenario") if "scenario" in data else ""
    for field in ("name", "description"):
        if field in data and not isinstance(data[field], str):
            raise ScenarioError(field, data[field], "a string")
    common = _overrides(data.get("set", {}), "set")
    if "grid" in data:
        keys, cases = _grid_cases(data["grid"])
    elif "case" in data:
        keys, cases = (), _listed_cases(data["case"], base)
    else:
        keys, cases = (), (SweepCase("base", ()),)
    for index, case in enumerate(cases):
        if not (case.scenario or resolved):
            where = f"case[{index}].scenario" if "case" in data else "scenario"
            raise ScenarioError(where, None, "a scenario (at the top, or in every [[case]])")
    cases = tuple(
        SweepCase(c.name, (*common, *c.overrides), c.values, c.scenario or resolved) for c in cases
    )
    return SweepSpec(
        name=_check_name(data.get("name", "sweep"), "name"),
        description=data.get("description", ""),
        scenario=resolved,
        seeds=_seeds(data["seeds"]),
        grid_keys=keys,
        cases=cases,
    )


def load_sweep(path: str | os.PathLike[str]) -> SweepSpec:
    """Read and validate a sweep TOML file (a shipped sweep name is accepted too)."""
    path = Path(path)
    if not path.is_file():
        shipped = shipped_sweeps()
        if path.name.removesuffix(".toml") in shipped and len(path.parts) == 1:
            path = shipped[path.name.removesuffix(".toml")]
        else:
            raise ScenarioError(
                "sweep",
                str(path),
                f"an existing sweep TOML file or a shipped sweep ({', '.join(shipped)})",
            )
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8-sig"))
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as error:
        raise ScenarioError(
            str(path), "(unreadable)", f"a UTF-8 TOML sweep file ({error})"
        ) from None
    try:
        return parse_sweep(data, path.parent)
    except SwarmpcError as error:
        error.add_note(f"in sweep file {path}")
        raise


def shipped_sweeps() -> dict[str, Path]:
    """Shipped sweep name (file stem) → path."""
    from importlib import resources

    folder = Path(str(resources.files("swarmpc.config") / "sweeps"))
    return {p.stem: p for p in sorted(folder.glob("*.toml"))}


def plan_tasks(spec: SweepSpec, extra: Sequence[str] = ()) -> list[RunTask]:
    """Every run of the sweep in report order (case order, then seed); ``extra`` overrides
    (e.g. the CLI's ``--set``) apply to every run after the case's own."""
    return [
        RunTask(
            case.name, seed, case.scenario, (*case.overrides, *extra, f"simulation.seed={seed}")
        )
        for case in spec.cases
        for seed in spec.seeds
    ]


# --- runs.csv ----------------------------------------------------------------------------------

# Headline metrics first, under SPEC section 12's names; every other scalar follows generically.
_HEADLINE: tuple[tuple[str, tuple[tuple[str, ...], ...]], ...] = (
    ("centre_convergence_s", (("tracking", "convergence_time_s"),)),
    ("centre_first_below_s", (("tracking", "first_below_threshold_s"),)),
    ("centre_error_final_rms_m", (("tracking", "final_rms_m"),)),
    ("centre_error_max_second_half_m", (("tracking", "max_second_half_m"),)),
    (
        "min_separation_m",
        (
            ("min_separation_m",),
            ("separation", "min_distance_m"),
            ("separation", "min_separation_m"),
        ),
    ),
    ("links_distance_settled_s", (("links_all", "distance_settled_s"),)),
    ("solves_total", (("timing", "uav_solves"),)),
    ("evaluations_total", (("timing", "evaluations_total"),)),
    ("wall_time_s", (("timing", "wall_time_s"),)),
)
_SKIP_TOP = frozenset({"seed", "version", "name", "rule", "algorithm", "uavs", "phases", "kernel"})
# Measured on the machine, not functions of the scenario and seed.
TIMING_COLUMNS = frozenset({"wall_time_s", "timing_solve_time_median_s", "timing_solve_time_p95_s"})


def _get(summary: Mapping[str, Any], path: tuple[str, ...]) -> Any:
    node: Any = summary
    for part in path:
        if not isinstance(node, Mapping) or part not in node:
            return _MISSING
        node = node[part]
    return node


_MISSING = object()


def _scalar(value: Any) -> bool:
    return value is None or isinstance(value, int | float | bool)


def flatten_summary(summary: Mapping[str, Any]) -> dict[str, Any]:
    """The scalar metrics of a ``summary.json`` as one flat row (name → value).

    Headline metrics get fixed names; every other scalar leaf appears as its path joined by
    ``_`` (``links_all_distance_first_within_s``), so a metric added to the summary appears
    here without a change. Tables keyed by UAV or link are aggregated (totals, worst cases)
    rather than spread over one column per UAV, so the columns do not depend on the formation.
    """
    row: dict[str, Any] = {}
    used: set[tuple[str, ...]] = set()
    for column, paths in _HEADLINE:
        for path in paths:
            value = _get(summary, path)
            if value is not _MISSING and _scalar(value):
                row[column] = value
                used.add(path)
                break
    entities = set(summary.get("uavs", ())) | set(summary.get("links", {}) or ())
    solves = summary.get("solves", {})
    if isinstance(solves, Mapping) and solves:
        per = [v for v in solves.values() if isinstance(v, Mapping)]
        row["solves_max_per_uav"] = max(int(v.get("total", 0)) for v in per)
        labels = sorted({lab for v in per for lab in v.get("per_condition", {})})
        for lab in labels:
            row[f"solves_{lab}"] = sum(int(v.get("per_condition", {}).get(lab, 0)) for v in per)
    links = summary.get("links", {})
    if isinstance(links, Mapping) and links:
        vals = [v for v in links.values() if isinstance(v, Mapping)]
        for key in (
            "max_abs_distance_error_last_quarter_m",
            "max_abs_angle_error_last_quarter_rad",
        ):
            got = [v[key] for v in vals if isinstance(v.get(key), int | float)]
            if got:
                row[f"links_{key}"] = max(got)
    zones = summary.get("no_fly_zones", [])
    if isinstance(zones, list) and zones:
        row["zones_min_clearance_m"] = min(z["min_clearance_m"] for z in zones)
        row["zones_violations"] = sum(int(z["violations"]) for z in zones)

    def walk(node: Mapping[str, Any], path: tuple[str, ...]) -> None:
        if path and set(node) & entities:
            return  # per-UAV / per-link tables: aggregated above
        for key, value in node.items():
            here = (*path, str(key))
            if not path and key in _SKIP_TOP:
                continue
            if isinstance(value, Mapping):
                if key not in ("solves", "links", "last_quarter"):
                    walk(value, here)
            elif _scalar(value) and here not in used:
                row.setdefault("_".join(here), value)

    walk(summary, ())
    return row


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else str(value)
    if isinstance(value, list):
        return _toml_value(value)
    return str(value)


def runs_csv_text(
    tasks: Sequence[RunTask],
    grid_values: Mapping[str, Mapping[str, Any]],
    grid_keys: Sequence[str],
    results: Mapping[str, tuple[str, str, Mapping[str, Any]]],
) -> str:
    """``runs.csv`` text: one row per task with a result, in plan order.

    ``results``: run key → (status, error, flat metrics). Metric columns: the headline ones in
    their fixed order, then the others in order of first appearance in plan order.
    """
    metric_cols: list[str] = [c for c, _ in _HEADLINE if any(c in r[2] for r in results.values())]
    for task in tasks:
        if task.key in results:
            for col in results[task.key][2]:
                if col not in metric_cols:
                    metric_cols.append(col)
    header = ["case", "seed", *grid_keys, "status", "error", *metric_cols]
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(header)
    for task in tasks:
        if task.key not in results:
            continue
        status, error, metrics = results[task.key]
        values = grid_values.get(task.case, {})
        writer.writerow(
            [task.case, task.seed, *(_cell(values.get(k)) for k in grid_keys), status, error]
            + [_cell(metrics.get(c)) for c in metric_cols]
        )
    return buf.getvalue()


def read_flat(folder: Path) -> dict[str, Any]:
    """Flat metrics of a finished run folder."""
    return flatten_summary(json.loads((folder / "summary.json").read_text(encoding="utf-8")))
