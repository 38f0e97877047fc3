"""``runs.csv``: one row of flat metrics per run of a sweep, in plan order.

:func:`flatten_summary` turns a run's ``summary.json`` into named scalar columns,
:func:`runs_csv_text` writes the whole table and :func:`runs_csv_row` one row of it (a sweep
appends one row per finished run and rebuilds the table at the end).
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Mapping, Sequence
from typing import Any, Protocol

import tomli_w


class RunTask(Protocol):
    """What a row needs of a run (:class:`swarmpc.report.sweep.RunTask` has it)."""

    @property
    def case(self) -> str: ...

    @property
    def seed(self) -> int: ...

    @property
    def key(self) -> str: ...

__all__ = [
    "TIMING_COLUMNS", "flatten_summary", "metric_columns", "runs_csv_header", "runs_csv_row",
    "runs_csv_text",
    "toml_value",
]  # fmt: skip


def toml_value(value: Any) -> str:
    """``value`` as one-line TOML text for a ``--set`` override (strings quoted)."""
    if isinstance(value, list):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    if isinstance(value, Mapping):  # e.g. a grid over whole formation.offsets_m tables
        return (
            "{"
            + ", ".join(f"{json.dumps(str(k))} = {toml_value(v)}" for k, v in value.items())
            + "}"
        )
    return tomli_w.dumps({"v": value}).partition("=")[2].strip()


# Headline metrics first, under the names docs/sweeps.md gives; every other scalar follows.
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
        return toml_value(value)
    return str(value)


def metric_columns(
    tasks: Sequence[RunTask], results: Mapping[str, tuple[str, str, Mapping[str, Any]]]
) -> list[str]:
    """The metric columns of ``results``: the headline ones in their fixed order, then the
    others in order of first appearance in plan order (linear in the number of runs)."""
    present: set[str] = set()
    others: dict[str, None] = {}
    for task in tasks:
        if task.key in results:
            for col in results[task.key][2]:
                present.add(col)
                others.setdefault(col)
    headline = [c for c, _ in _HEADLINE if c in present]
    return headline + [c for c in others if c not in headline]


def runs_csv_row(
    task: RunTask,
    values: Mapping[str, Any],
    grid_keys: Sequence[str],
    result: tuple[str, str, Mapping[str, Any]],
    columns: Sequence[str],
) -> str:
    """One line of ``runs.csv`` (with its newline): ``task``'s ``result`` under ``columns``."""
    status, error, metrics = result
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow(
        [task.case, task.seed, *(_cell(values.get(k)) for k in grid_keys), status, error]
        + [_cell(metrics.get(c)) for c in columns]
    )
    return buf.getvalue()


def runs_csv_header(grid_keys: Sequence[str], columns: Sequence[str]) -> str:
    """The header line of ``runs.csv`` (with its newline)."""
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow(
        ["case", "seed", *grid_keys, "status", "error", *columns]
    )
    return buf.getvalue()


def runs_csv_text(
    tasks: Sequence[RunTask],
    grid_values: Mapping[str, Mapping[str, Any]],
    grid_keys: Sequence[str],
    results: Mapping[str, tuple[str, str, Mapping[str, Any]]],
) -> str:
    """``runs.csv`` text: one row per task with a result, in plan order.

    ``results``: run key → (status, error, flat metrics); columns see :func:`metric_columns`.
    """
    columns = metric_columns(tasks, results)
    lines = [runs_csv_header(grid_keys, columns)]
    for task in tasks:
        if task.key in results:
            values = grid_values.get(task.case, {})
            lines.append(runs_csv_row(task, values, grid_keys, results[task.key], columns))
    return "".join(lines)
