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
from swarmpc.viz.common import fit_title, log_floor, prepare_figure, run_style, save_figure
from swarmpc.viz.many import legend_outside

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
    ("evaluations_total", "cost evaluations per run", False),
    ("wall_time_s", "wall time per run [s]", False),
)
#: Fewer seeds per case than this: the intervals and box plots get a caution.
FEW_SEEDS = 5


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


def _centre_error(folder: Path) -> tuple[np.ndarray, np.ndarray] | None:
    """Time and centre error ``(T,)`` from a run folder's ``centre.csv``; None if unreadable."""
    path = folder / "centre.csv"
    try:
        with path.open(encoding="utf-8") as handle:
            header = handle.readline().strip().split(",")
            table = np.loadtxt(handle, delimiter=",", ndmin=2)
        return table[:, header.index("time_s")], table[:, header.index("error_m")]
    except (OSError, ValueError):
        return None


def plot_centre_overlay(
    runs_dir: Path,
    spec: SweepSpec,
    tasks: Sequence[RunTask],
    results: Mapping[str, tuple[str, str, Mapping[str, Any]]],
    fig: Figure | None = None,
) -> Figure | None:
    """The cases over time: median centre error per case over its finished runs, with the band
    from the lowest to the highest (log scale). None when no run folder can be read.
    """
    series: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
    for task in tasks:
        if results.get(task.key, ("",))[0] != "ok":
            continue
        read = _centre_error(runs_dir / task.key)
        if read is not None and read[0].size:
            series.setdefault(task.case, []).append(read)
    if not series:
        return None
    fig = prepare_figure(fig, 9.0, 4.8)
    ax = fig.subplots()
    for k, case in enumerate(c.name for c in spec.cases if c.name in series):
        runs = series[case]
        steps = min(t.size for t, _ in runs)
        errors = np.stack([e[:steps] for _, e in runs])
        errors = np.maximum(errors, log_floor(errors))
        colour, style = run_style(k)
        time = runs[0][0][:steps]
        ax.plot(time, np.median(errors, axis=0), color=colour, linestyle=style, linewidth=1.3,
                label=f"{case} ({len(runs)} runs)")  # fmt: skip
        ax.fill_between(time, errors.min(axis=0), errors.max(axis=0), color=colour, alpha=0.12,
                        linewidth=0)  # fmt: skip
    ax.set_yscale("log")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("centre tracking error (m)")
    ax.grid(True, alpha=0.3)
    legend_outside(ax)
    fit_title(ax, "Centre error of each case over time: median and range over its runs")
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
    header = ["case", "runs ok", *(label for _, label, _ in present)]
    names = "; ".join(f"{label}: `{column}`" for column, label, _ in present)
    rows = []
    for case in shown:
        cells: list[object] = [case, len(by_case[case])]
        for column, _, never in present:
            raw = [r.get(column) for r in by_case[case]]
            if never:  # a time never reached ranks last, as +inf
                raw = [math.inf if v is None else v for v in raw]
            cells.append(_interval_text(bootstrap_median(raw, _rng(case, column))))
        rows.append(tuple(cells))
    constant = []
    captions: list[str] = []
    for column, label, never in present:
        values = {c: [r.get(column) for r in by_case[c]] for c in shown}
        flat = [v for vs in values.values() for v in vs]
        if not any(v is not None for v in flat):
            continue
        if len(set(flat)) == 1:  # the same in every run: a panel would show one dot
            constant.append(f"{label}: {format_cell(flat[0])} in every run")
            continue
        fig = plot_distribution(values, label, never)
        figures.append(save_figure(fig, out / "figures" / f"{column}.png"))
        captions.append(f"{label[:1].upper()}{label[1:]}, per case (`{column}` in runs.csv).")
    fewest = min((len(by_case[c]) for c in shown), default=0)
    caution = (
        f"\n\n**Caution: {fewest} run{'s' if fewest != 1 else ''} per case.** A median of so "
        f"few runs, its bootstrap interval (which cannot be wider than the runs' own range) and "
        f"a box plot say little; run at least {FEW_SEEDS} seeds per case (10 or more to compare "
        "two cases) before drawing a conclusion."
        if 0 < fewest < FEW_SEEDS
        else ""
    )
    grid = ", ".join(f"`{k}`" for k in spec.grid_keys) or "listed cases"
    total = len(tasks)
    done = sum(1 for t in tasks if t.key in results)
    sections.append(
        ReportSection(
            "Medians over seeds",
            f"{len(cases)} cases ({grid}) × {len(spec.seeds)} seeds: {done} of {total} runs "
            f"finished, {len(failed_rows)} failed. Each cell is the median over the case's "
            "finished runs with a 95 % percentile-bootstrap interval (2000 resamples, seeded "
            "by case and metric); 'never' is a time that was not reached, ranked last." + caution,
            tables=(Table("Medians [95 % bootstrap interval]", tuple(header), tuple(rows),
                          note=f"Columns of `runs.csv`: {names}."),),
        )
    )
    overlay = plot_centre_overlay(out / "runs", spec, tasks, results)
    if overlay is not None:
        figures.insert(0, save_figure(overlay, out / "figures" / "centre_error_over_time.png"))
        captions.insert(0, "Centre error of each case over time (log scale): the median over its "
                        "runs, the band from the lowest to the highest run.")  # fmt: skip
    text = "One box per case (median, quartiles, whiskers at 1.5 IQR) with every run as a dot."
    if overlay is not None:
        text = ("First, the centre error of every case over time (median over its runs, band "
                "from the lowest to the highest run); then " + text[0].lower() + text[1:])
    if constant:
        text += " Not drawn, being the same in every run: " + "; ".join(constant) + "."
    sections.append(ReportSection("Distributions per case", text + caution,
                                  figures=tuple(figures), captions=tuple(captions)))  # fmt: skip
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
