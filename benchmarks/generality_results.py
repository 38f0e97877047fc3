"""The generality benchmark's records: cases, metrics, the pass/fail evaluation, the CSV of
finished cases and the markdown table written from it (issue 11; driver: bench_generality.py).

The CSV has one row per finished run (a case and a seed), appended as each run finishes, so an
interrupted benchmark loses nothing and ``--resume`` starts only what is missing. Empty cells
mean "none" (never converged, no zone, one UAV). The table reads the CSV: one row per case
(N, shape, topology, reference), median [min–max] over its seeds, and the pass count.
"""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Sequence
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np

__all__ = [
    "CSV_FIELDS",
    "Case",
    "Metrics",
    "ResultsFileError",
    "Thresholds",
    "Verdict",
    "append_result",
    "evaluate",
    "markdown",
    "read_results",
    "splice_section",
]


@dataclass(frozen=True)
class Thresholds:
    """The must-show thresholds of issue 11."""

    converge_within_m: float = 20.0
    converge_by_s: float = 150.0
    slot_m: float = 20.0
    slot_m_at_100: float = 30.0
    link_m: float = 20.0
    min_separation_m: float = 80.0
    chatter: float = 0.05

    def slot_limit(self, n: int) -> float:
        """The slot error limit for N UAVs (30 m at N = 100, 20 m below)."""
        return self.slot_m_at_100 if n >= 100 else self.slot_m


@dataclass(frozen=True)
class Case:
    """One benchmark case."""

    n: int
    shape: str
    topology: str
    reference: str  # one of REFERENCES
    seed: int
    spacing_m: float = 300.0

    @property
    def label(self) -> str:
        return f"N={self.n} {self.shape}/{self.topology} {self.reference} seed {self.seed}"


@dataclass(frozen=True)
class Metrics:
    """What one run measured (from its files); None where it does not apply or never happened."""

    n: int
    duration_s: float
    convergence_s: float | None
    slot_error_m: float
    link_error_m: float
    min_separation_m: float | None
    zone_clearance_m: float | None
    zone_violations: int
    chatter: float
    wall_s: float = 0.0


@dataclass(frozen=True)
class Verdict:
    """Each check's outcome and the names of the failed ones."""

    checks: dict[str, bool]

    @property
    def passed(self) -> bool:
        return all(self.checks.values())

    @property
    def failed(self) -> tuple[str, ...]:
        return tuple(name for name, ok in self.checks.items() if not ok)


def evaluate(m: Metrics, t: Thresholds = Thresholds()) -> Verdict:
    """Hold one run's metrics against the thresholds (a shorter run must converge by its end)."""
    by = min(t.converge_by_s, m.duration_s)
    return Verdict(
        {
            "converged": m.convergence_s is not None and m.convergence_s <= by,
            "slots": m.slot_error_m <= t.slot_limit(m.n),
            "links": m.link_error_m <= t.link_m,
            "separation": m.min_separation_m is None or m.min_separation_m >= t.min_separation_m,
            "chatter": m.chatter <= t.chatter,
            "zones": m.zone_violations == 0,
        }
    )


# --- the CSV of finished runs ----------------------------------------------------------------

_CASE_FIELDS = ("n", "shape", "topology", "reference", "seed", "spacing_m")
_METRIC_FIELDS = tuple(f.name for f in fields(Metrics) if f.name != "n")
CSV_FIELDS = (*_CASE_FIELDS, "steps", *_METRIC_FIELDS, "passed", "failed")
"""Columns of the results CSV, in order."""


class ResultsFileError(ValueError):
    """A results CSV that cannot be resumed from (other columns, a malformed row)."""


def _text(value: object) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)  # round-trips exactly
    return str(value)


def result_row(case: Case, steps: int, m: Metrics) -> dict[str, str]:
    """The CSV row of one finished run."""
    verdict = evaluate(m)
    values: dict[str, object] = {name: getattr(case, name) for name in _CASE_FIELDS}
    values["steps"] = steps
    values.update({name: getattr(m, name) for name in _METRIC_FIELDS})
    values["passed"] = int(verdict.passed)
    values["failed"] = " ".join(verdict.failed)
    return {name: _text(values[name]) for name in CSV_FIELDS}


def _number(text: str, kind: type = float) -> float | int | None:
    return None if text == "" else kind(text)


def parse_row(row: dict[str, str]) -> tuple[Case, int, Metrics]:
    """``(case, steps, metrics)`` of a CSV row (the inverse of :func:`result_row`)."""
    case = Case(int(row["n"]), row["shape"], row["topology"], row["reference"],
                int(row["seed"]), float(row["spacing_m"]))  # fmt: skip
    ints = {"zone_violations"}
    required = {"duration_s", "slot_error_m", "link_error_m", "chatter", "wall_s"}
    values = {}
    for name in _METRIC_FIELDS:
        value = _number(row[name], int if name in ints else float)
        if value is None and (name in required or name in ints):
            raise ValueError(f"column {name} is empty")
        values[name] = value
    return case, int(row["steps"]), Metrics(n=case.n, **values)  # type: ignore[arg-type]


def read_results(path: Path) -> list[tuple[Case, int, Metrics]]:
    """The finished runs in the CSV ``path`` (none if it does not exist).

    A last line cut short (the benchmark killed while writing it) is dropped and the file
    rewritten without it, so that appending continues on a clean line; any other bad row is an
    error (:class:`ResultsFileError`, naming the line).
    """
    if not path.exists():
        return []
    text = path.read_text(encoding="utf-8")
    if text and not text.endswith("\n"):
        text = text[: text.rfind("\n") + 1]
        _write_atomic(path, text)
    reader = csv.DictReader(io.StringIO(text))
    if text and tuple(reader.fieldnames or ()) != CSV_FIELDS:
        raise ResultsFileError(
            f"{path}: columns {reader.fieldnames}, expected {list(CSV_FIELDS)} "
            "(a CSV of another version: use another --csv)"
        )
    out = []
    for line, row in enumerate(reader, start=2):
        try:
            out.append(parse_row(row))
        except (KeyError, TypeError, ValueError) as error:
            raise ResultsFileError(f"{path}, line {line}: {error}") from None
    return out


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(path)


def append_result(path: Path, case: Case, steps: int, m: Metrics) -> None:
    """Append one finished run to the CSV ``path`` (with the header if it is new), flushed
    to disk before returning."""
    new = not path.exists() or path.stat().st_size == 0
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=CSV_FIELDS, lineterminator="\n")
    if new:
        writer.writeheader()
    writer.writerow(result_row(case, steps, m))
    with path.open("a", encoding="utf-8", newline="") as handle:
        handle.write(buffer.getvalue())
        handle.flush()
        os.fsync(handle.fileno())


# --- the table ---------------------------------------------------------------------------------


def _cell(values: Sequence[float | None], fmt: str, none: str = "never") -> str:
    """Median [min–max] of ``values``; None counts as ``none`` (e.g. never converged)."""
    known = [v for v in values if v is not None]
    if not known:
        return none
    never = f", {len(values) - len(known)} {none}" if len(known) < len(values) else ""
    lo, med, hi = min(known), float(np.median(known)), max(known)
    body = format(med, fmt) if lo == hi else f"{med:{fmt}} [{lo:{fmt}}–{hi:{fmt}}]"
    return body + never


def markdown(
    results: Sequence[tuple[Case, Metrics]], steps: int, t: Thresholds = Thresholds()
) -> str:
    """The section for benchmarks/RESULTS.md: one row per case over its seeds,
    sorted by N, shape, topology and reference, and the pass counts per N and in all."""
    if not results:
        return SECTION + ": any swarm with the defaults\n\nNo run has finished yet.\n"
    groups: dict[tuple[int, str, str, str], list[Metrics]] = {}
    for case, m in results:
        groups.setdefault((case.n, case.shape, case.topology, case.reference), []).append(m)
    lines = [
        SECTION + ": any swarm with the defaults",
        "",
        f"`benchmarks/bench_generality.py`: files with no `[cost]` and no `[solver]` table, "
        f"{steps} steps of 0.5 s, slots {results[0][0].spacing_m:g} m apart, UAVs started near "
        "their slots. Median [min–max] over the seeds. Pass: converged within "
        f"{t.converge_within_m:g} m by {t.converge_by_s:g} s (by the end of a shorter run), "
        f"slot and link errors in the last quarter ≤ {t.slot_m:g} m ({t.slot_m_at_100:g} m "
        f"slots at N = 100), minimum separation ≥ {t.min_separation_m:g} m, chatter ≤ "
        f"{t.chatter:g}, no zone entered.",
        "",
        "| N | shape | topology | reference | converged s | slot err m | link err m | "
        "min sep m | zone clearance m | chatter | pass | failed checks |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    passed_total = 0
    for (n, shape, topology, reference), ms in sorted(groups.items()):
        verdicts = [evaluate(m, t) for m in ms]
        passed = sum(v.passed for v in verdicts)
        passed_total += passed
        failed = sorted({name for v in verdicts for name in v.failed})
        lines.append(
            f"| {n} | {shape} | {topology} | {reference} | "
            f"{_cell([m.convergence_s for m in ms], '.1f')} | "
            f"{_cell([m.slot_error_m for m in ms], '.1f')} | "
            f"{_cell([m.link_error_m for m in ms], '.1f')} | "
            f"{_cell([m.min_separation_m for m in ms], '.0f')} | "
            f"{_cell([m.zone_clearance_m for m in ms], '.0f', none='—')} | "
            f"{_cell([m.chatter for m in ms], '.3f')} | {passed}/{len(ms)} | "
            f"{', '.join(failed) or '—'} |"
        )
    by_n: dict[int, list[bool]] = {}
    for _, m in results:
        by_n.setdefault(m.n, []).append(evaluate(m, t).passed)
    per_n = ", ".join(f"N = {n}: {sum(v)}/{len(v)}" for n, v in sorted(by_n.items()))
    lines += ["", f"**{passed_total} of {len(results)} runs pass** ({per_n}).", ""]
    return "\n".join(lines)


SECTION = "## 7. Generality"


def splice_section(document: str, section: str) -> str:
    """``document`` with its generality section replaced by ``section`` (appended if absent)."""
    start = document.find(SECTION)
    if start < 0:
        return document.rstrip("\n") + "\n\n" + section
    end = document.find("\n## ", start + len(SECTION))
    rest = "" if end < 0 else document[end + 1 :]
    return document[:start] + section.rstrip("\n") + "\n\n" + rest
