"""``swarmpc compare RUN RUN ... --out DIR``: overlaid figures and a metrics table of runs of
the same swarm.

Writes into ``DIR`` (created; into a non-empty folder only with ``force``, which writes over
these files and touches nothing else): the figures of
:mod:`swarmpc.viz.run_comparison` and ``metrics.md`` / ``metrics.csv``, one row per run with
the metrics of its ``summary.json`` (and the closest pair's names). Runs are labelled by their
folder's name (made unique with the parent folder's where two share one).
"""

from __future__ import annotations

import csv
import io
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from swarmpc.errors import SwarmpcError
from swarmpc.io.read import RunData
from swarmpc.viz.run_comparison import (
    RunSeries,
    check_same_swarm,
    run_series,
    save_comparison_figures,
)

__all__ = ["METRIC_COLUMNS", "ComparisonOutput", "compare_runs", "metrics_rows"]

METRIC_COLUMNS: tuple[tuple[str, str], ...] = (
    ("run", "run (folder)"),
    ("algorithm", "optimizer"),
    ("seed", "seed"),
    ("steps", "steps"),
    ("centre_convergence_s", "centre converged (s)"),
    ("centre_error_final_rms_m", "centre error, final RMS (m)"),
    ("min_separation_m", "closest pair (m)"),
    ("closest_pair", "closest pair"),
    ("steps_below_min_separation", "steps below min. separation"),
    ("zone_min_clearance_m", "zone clearance (m)"),
    ("zone_violations", "UAV-steps in a zone"),
    ("slot_error_last_quarter_max_m", "slot error, last quarter max (m)"),
    ("solves_total", "solves"),
    ("solve_time_median_ms", "median solve (ms)"),
    ("wall_time_s", "wall time (s)"),
)
"""Key and heading of each column of the metrics table."""


@dataclass(frozen=True)
class ComparisonOutput:
    """What :func:`compare_runs` wrote: the figures, ``metrics.md`` and ``metrics.csv``."""

    figures: tuple[Path, ...]
    markdown: Path
    csv: Path
    rows: tuple[dict[str, Any], ...]


def _labels(folders: Sequence[Path]) -> list[str]:
    names = [f.resolve().name for f in folders]
    out = []
    for folder, name in zip(folders, names, strict=True):
        out.append(f"{folder.resolve().parent.name}/{name}" if names.count(name) > 1 else name)
    if len(set(out)) < len(out):
        raise SwarmpcError("compare: the same run folder is given twice")
    return out


def metrics_rows(
    runs: dict[str, RunData], series: Mapping[str, RunSeries] | None = None
) -> list[dict[str, Any]]:
    """One row per run (label → run) with the :data:`METRIC_COLUMNS` keys: from its
    ``summary.json``; the closest pair from ``series`` where a summary has no separation."""
    rows = []
    for label, run in runs.items():
        s = run.summary
        sep = s.get("separation") or {}
        zones = s.get("no_fly_zones") or []
        slots = s.get("slots") or {}
        timing = s.get("timing") or {}
        tracking = s.get("tracking") or {}
        median = timing.get("solve_time_median_s")
        closest_m: float | None = None
        closest_pair: tuple[str, ...] = ()
        if series is not None and label in series:
            closest_m = float(series[label].closest_m.min())
            closest_pair = series[label].closest_pair
        rows.append({
            "run": label,
            "algorithm": run.algorithm,
            "seed": s.get("seed"),
            "steps": run.steps,
            "centre_convergence_s": tracking.get("convergence_time_s"),
            "centre_error_final_rms_m": tracking.get("final_rms_m"),
            "min_separation_m": sep.get("min_distance_m", closest_m),
            "closest_pair": "-".join(sep.get("min_pair") or closest_pair),
            "steps_below_min_separation": sep.get("steps_below"),
            "zone_min_clearance_m": min((z["min_clearance_m"] for z in zones), default=None),
            "zone_violations": sum(int(z["violations"]) for z in zones) if zones else None,
            "slot_error_last_quarter_max_m": max(
                (v["max_last_quarter_m"] for v in slots.values()), default=None),
            "solves_total": int(run.solved.sum()),
            "solve_time_median_ms": None if median is None else 1e3 * float(median),
            "wall_time_s": timing.get("wall_time_s"),
        })  # fmt: skip
    return rows


def _cell(value: Any) -> str:
    if value is None:
        return "—"
    if isinstance(value, float):
        return f"{value:.1f}" if abs(value) >= 10 else f"{value:.3g}"
    return str(value)


def _markdown(rows: list[dict[str, Any]], figures: Sequence[Path]) -> str:
    head = [title for _, title in METRIC_COLUMNS]
    lines = ["# Run comparison", "", "| " + " | ".join(head) + " |",
             "| " + " | ".join("---" for _ in head) + " |"]  # fmt: skip
    for row in rows:
        lines.append("| " + " | ".join(_cell(row[key]) for key, _ in METRIC_COLUMNS) + " |")
    lines += ["", "Figures: " + ", ".join(f"[{p.stem}]({p.name})" for p in figures), ""]
    return "\n".join(lines)


def _csv(rows: list[dict[str, Any]]) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow([key for key, _ in METRIC_COLUMNS])
    for row in rows:
        writer.writerow(["" if row[key] is None else row[key] for key, _ in METRIC_COLUMNS])
    return buffer.getvalue()


def compare_runs(
    folders: Sequence[str | Path], out: str | Path, force: bool = False
) -> ComparisonOutput:
    """Compare the run folders ``folders`` (at least two, the same UAVs) into ``out``.

    Raises
    ------
    SwarmpcError
        Fewer than two runs, a damaged folder, runs of different swarms, or ``out`` not
        empty without ``force``.
    """
    paths = [Path(f) for f in folders]
    if len(paths) < 2:
        raise SwarmpcError(f"compare: at least two run folders, got {len(paths)}")
    out = Path(out)
    runs = {label: RunData.load(p) for label, p in zip(_labels(paths), paths, strict=True)}
    check_same_swarm(runs)
    if out.exists() and not out.is_dir():
        raise SwarmpcError(f"compare: {out} exists and is not a folder")
    if out.exists() and any(out.iterdir()) and not force:
        raise SwarmpcError(f"compare: {out} is not empty (--force writes over its comparison "
                           "files; nothing else in it is touched)")  # fmt: skip
    out.mkdir(parents=True, exist_ok=True)
    series = {label: run_series(run) for label, run in runs.items()}
    figures = save_comparison_figures(runs, out, series)
    rows = metrics_rows(runs, series)
    markdown, table = out / "metrics.md", out / "metrics.csv"
    markdown.write_text(_markdown(rows, figures), encoding="utf-8")
    table.write_text(_csv(rows), encoding="utf-8")
    return ComparisonOutput(tuple(figures), markdown, table, tuple(rows))
