"""The report of a sweep: distributions per metric and case, medians with bootstrap intervals.

Written with the generic writer of :mod:`swarmpc.report.document` into ``DIR/report.md`` and a
self-contained ``DIR/report.html``; the figures go to ``DIR/figures/``.
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
from matplotlib.figure import Figure

from swarmpc.report.document import ReportSection, Table, format_cell, write_report
from swarmpc.report.stats import MedianInterval, bootstrap_median
from swarmpc.report.sweep import RunTask, SweepSpec
from swarmpc.viz.common import prepare_figure, save_figure

__all__ = ["REPORT_METRICS", "plot_distribution", "write_sweep_report"]

# (column, label with unit, "never" meaning of a missing value or None)
REPORT_METRICS: tuple[tuple[str, str, bool], ...] = (
    ("centre_convergence_s", "centre error settles below ε_p [s]", True),
    ("centre_error_final_rms_m", "centre error, RMS last quarter [m]", False),
    (
        "links_max_abs_distance_error_last_quarter_m",
        "worst link distance error, last quarter [m]",
        False,
    ),
    ("min_separation_m", "minimum separation [m]", False),
    ("zones_min_clearance_m", "minimum no-fly zone clearance [m]", False),
    ("solves_total", "solves, all UAVs", False),
    ("wall_time_s", "wall time per run [s]", False),
)


# Matplotlib 3.10 renamed ``vert=False`` to ``orientation="horizontal"`` (3.13 drops ``vert``).
_HORIZONTAL: dict[str, Any] = (
    {"orientation": "horizontal"}
    if tuple(int(p) for p in matplotlib.__version__.split(".")[:2]) >= (3, 10)
    else {"vert": False}
)


def _rng(case: str, metric: str) -> np.random.Generator:
    # Keyed by names, so adding a case or metric does not move the other intervals.
    return np.random.default_rng([zlib.crc32(case.encode()), zlib.crc32(metric.encode()), 12])


def plot_distribution(
    values: Mapping[str, Sequence[float | None]], label: str, never: bool, fig: Figure | None = None
) -> Figure:
    """Box plot with every run as a dot, one row per case (readable for ~20 cases).

    ``values``: case → one value per seed; ``None`` (a time never reached) is counted in the
    case's label rather than drawn, when ``never``.
    """
    names = list(values)
    fig = prepare_figure(fig, 7.5, 1.2 + 0.38 * len(names))
    ax = fig.subplots()
    data = []
    labels = []
    for name in names:
        raw = values[name]
        x = np.array([v for v in raw if v is not None and math.isfinite(v)], dtype=float)
        missing = len(raw) - x.size
        data.append(x)
        labels.append(f"{name} ({missing} never)" if never and missing else name)
    positions = np.arange(len(names))[::-1]
    drawn = [(d, p) for d, p in zip(data, positions, strict=True) if d.size]
    if drawn:
        ax.boxplot(
            [d for d, _ in drawn],
            positions=[p for _, p in drawn],
            **_HORIZONTAL,
            widths=0.6,
            showfliers=False,
            medianprops={"color": "tab:red"},
        )
    jitter = np.random.default_rng(0)  # cosmetic only: spreads overlapping dots
    for d, p in zip(data, positions, strict=True):
        ax.scatter(
            d, p + jitter.uniform(-0.15, 0.15, d.size), s=10, color="tab:blue", alpha=0.6, zorder=3
        )
    ax.set_yticks(positions, labels)
    ax.set_ylim(-0.7, len(names) - 0.3)
    ax.set_xlabel(label)
    ax.grid(axis="x", alpha=0.3)
    return fig


def _interval_text(m: MedianInterval) -> str:
    if m.n == 0:
        return "—"
    if math.isinf(m.median):
        return "never"
    high = "never" if math.isinf(m.high) else format_cell(m.high)
    return f"{format_cell(m.median)} [{format_cell(m.low)}, {high}]"


def write_sweep_report(
    out: Path,
    spec: SweepSpec,
    tasks: Sequence[RunTask],
    results: Mapping[str, tuple[str, str, Mapping[str, Any]]],
) -> tuple[Path, Path]:
    """Write ``report.md`` / ``report.html`` (and ``figures/``) for the runs in ``results``."""
    cases = [c.name for c in spec.cases]
    by_case: dict[str, list[Mapping[str, Any]]] = {c: [] for c in cases}
    failed_rows = []
    for task in tasks:
        if task.key not in results:
            continue
        status, error, metrics = results[task.key]
        if status == "ok":
            by_case[task.case].append(metrics)
        else:
            failed_rows.append((task.case, task.seed, error))
    present = [
        m for m in REPORT_METRICS if any(m[0] in r for rows in by_case.values() for r in rows)
    ]
    shown = [c for c in cases if by_case[c]]
    sections: list[ReportSection] = []
    figures = []
    header = ["case", "runs ok", *[m[0] for m in present]]
    rows = []
    for case in shown:
        cells: list[object] = [case, len(by_case[case])]
        for column, _, never in present:
            raw = [r.get(column) for r in by_case[case]]
            if never:  # a time never reached ranks last, as +inf
                raw = [math.inf if v is None else v for v in raw]
            cells.append(_interval_text(bootstrap_median(raw, _rng(case, column))))
        rows.append(tuple(cells))
    for column, label, never in present:
        values = {c: [r.get(column) for r in by_case[c]] for c in shown}
        if not any(v is not None for vs in values.values() for v in vs):
            continue
        fig = plot_distribution(values, label, never)
        figures.append(save_figure(fig, out / "figures" / f"{column}.png"))
    grid = ", ".join(f"`{k}`" for k in spec.grid_keys) or "listed cases"
    total = len(tasks)
    done = sum(1 for t in tasks if t.key in results)
    sections.append(
        ReportSection(
            "Medians over seeds",
            f"{len(cases)} cases ({grid}) × {len(spec.seeds)} seeds: {done} of {total} runs "
            f"finished, {len(failed_rows)} failed. Each cell is the median over the case's "
            "finished runs with a 95 % percentile-bootstrap interval (2000 resamples, seeded "
            "by case and metric); 'never' is a time that was not reached, ranked last.",
            tables=(Table("Medians [95 % bootstrap interval]", tuple(header), tuple(rows)),),
        )
    )
    sections.append(
        ReportSection(
            "Distributions per case",
            "One box per case (median, quartiles, whiskers at 1.5 IQR) with every run as a dot.",
            figures=tuple(figures),
        )
    )
    if failed_rows:
        sections.append(
            ReportSection(
                "Failed runs",
                "Rerunning the sweep retries them.",
                tables=(Table("Failed runs", ("case", "seed", "error"), tuple(failed_rows)),),
            )
        )
    scenarios = sorted({Path(c.scenario).stem for c in spec.cases})
    intro = (
        (spec.description.rstrip(". ") + ".")
        if spec.description
        else (f"Sweep of {', '.join(f'`{n}`' for n in scenarios)}.")
    )
    intro += " Every run's folder is under `runs/<case>-s<seed>/`; all rows are in `runs.csv`."
    return write_report(out, f"swarmpc sweep: {spec.name}", sections, intro_md=intro)
