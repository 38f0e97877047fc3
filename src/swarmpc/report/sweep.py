"""``swarmpc sweep``: the sweep file and the plan of runs (docs/sweeps.md).

A sweep file names a ``scenario`` (a shipped name, or a path relative to the sweep file),
``seeds`` (an int n for 0..n-1, or a list of ints >= 0), and either a ``[grid]`` table whose keys
are ``--set`` paths and values lists (the full product is run) or ``[[case]]`` tables each with
a ``name``, a ``set`` table and optionally its own ``scenario``; optional ``name``,
``description`` and a top-level ``set`` table applied to every case. Each run is
``<case>-s<seed>`` and writes its folder under ``DIR/runs/`` with the ordinary atomic writer,
so a folder that exists is complete; that is what makes a sweep resumable. Grid case names are
safe slugs (a hash of the full text appended where the text is not a plain word or number), and
a sweep has at most :data:`MAX_CASES` cases and :data:`MAX_RUNS` runs. Executing runs is
:mod:`swarmpc.report.sweep_backends`' business, keeping the sweep folder
:mod:`swarmpc.report.sweep_folder`'s and ``runs.csv`` :mod:`swarmpc.report.runs_table`'s.
"""

from __future__ import annotations

import hashlib
import itertools
import logging
import math
import os
import re
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from swarmpc.config.schema import check_keys, check_table, check_table_list
from swarmpc.errors import ScenarioError, SwarmpcError
from swarmpc.io.folders import MARKER
from swarmpc.report.runs_table import (
    TIMING_COLUMNS,
    flatten_summary,
    runs_csv_text,
    toml_value,
)

__all__ = [
    "MARKER",
    "MAX_CASES",
    "MAX_RUNS",
    "TIMING_COLUMNS",
    "RunOutcome",
    "RunTask",
    "SweepCase",
    "SweepSpec",
    "flatten_summary",
    "load_sweep",
    "plan_tasks",
    "runs_csv_text",
]

log = logging.getLogger(__name__)

_TOP_KEYS = ("name", "description", "scenario", "seeds", "grid", "case", "set")
_SAFE_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]{0,79}$")
RUN_FILES = ("scenario.toml", "trajectory.csv", "summary.json")
# A grid label or value kept as it is in a case name; anything else is slugged and the name
# gets a hash of the full text, so two different cases never share a folder.
_PLAIN = re.compile(r"^[A-Za-z0-9_.]{1,40}$")
_NAME_LENGTH = 72

MAX_CASES = 100_000
"""Most cases a sweep may have (grid product or ``[[case]]`` tables)."""
MAX_RUNS = 1_000_000
"""Most runs (cases × seeds) a sweep may have."""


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
    fingerprint: str = ""  # of everything that determines the run (set by the sweep folder)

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
        f"{k}={toml_value(v)}" for k, v in _flatten_paths(check_table(table, where), where).items()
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


def _plain_value(value: Any) -> bool:
    """Whether ``value``'s slug is faithful (numbers, bools, simple words, lists of numbers)."""
    if isinstance(value, bool | int | float):
        return True
    if isinstance(value, str):
        return bool(_PLAIN.match(value)) and not value.startswith(".")
    if isinstance(value, list):
        return all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
    return False


def _check_count(cases: int, where: str, value: Any) -> None:
    if cases > MAX_CASES:
        raise ScenarioError(
            where, value, f"at most {MAX_CASES:,} cases (this sweep has {cases:,}); split it"
        )


def _grid_cases(grid: Mapping[str, Any]) -> tuple[tuple[str, ...], tuple[SweepCase, ...]]:
    """Every combination of the grid's values, each named ``label-value_label-value``.

    A label or value that is not a plain word or number is slugged, and a name too long or
    slugged gets a hash of the case's full text: two cases never share a folder, and a name
    never holds ``/``, a newline or a leading ``.``. Linear in the number of cases: each
    value's text and slug are made once.
    """
    paths = _flatten_paths(check_table(grid, "grid"), "grid")
    if not paths:
        raise ScenarioError("grid", grid, "at least one --set path with a list of values")
    for path, values in paths.items():
        if not isinstance(values, list) or not values:
            raise ScenarioError(f"grid.{path}", values, "a non-empty list of values")
    keys = tuple(paths)
    # Counted before anything is built: 20 keys of 4 values are 10^12 cases.
    _check_count(math.prod(len(paths[k]) for k in keys), "grid", f"{len(keys)} keys")
    # Names from the last part of each path; the full path where two keys share a last part.
    leaves = [k.rsplit(".", 1)[-1] for k in keys]
    counts: dict[str, int] = {}
    for leaf in leaves:
        counts[leaf] = counts.get(leaf, 0) + 1
    labels = [
        k.replace(".", "-") if counts[leaf] > 1 else leaf
        for k, leaf in zip(keys, leaves, strict=True)
    ]
    # Per key and value: (name part, faithful?, full text, override).
    parts = []
    for key, label in zip(keys, labels, strict=True):
        slug = re.sub(r"[^A-Za-z0-9_.]+", "-", label).strip("-.") or "x"
        plain = bool(re.fullmatch(r"[A-Za-z0-9_-]{1,40}", label))
        row = []
        for value in paths[key]:
            text = toml_value(value)
            row.append((f"{slug}-{_value_slug(value)}", plain and _plain_value(value),
                        f"{label}={text}", f"{key}={text}"))  # fmt: skip
        parts.append(row)
    cases: list[SweepCase] = []
    used: set[str] = set()
    next_suffix: dict[str, int] = {}
    for indices in itertools.product(*(range(len(paths[k])) for k in keys)):
        chosen = [parts[k][i] for k, i in enumerate(indices)]
        base = "_".join(c[0] for c in chosen)
        if not (all(c[1] for c in chosen) and len(base) <= _NAME_LENGTH and _SAFE_NAME.match(base)):
            full = "\n".join(c[2] for c in chosen).encode("utf-8", "surrogatepass")
            digest = hashlib.sha256(full).hexdigest()[:8]
            base = f"{base[: _NAME_LENGTH - 9].strip('-._') or 'case'}-{digest}"
        name, n = base, next_suffix.get(base, 2)
        while name in used:  # linear: each base remembers its next suffix
            name, n = f"{base}-{n}", n + 1
        next_suffix[base] = n
        used.add(name)
        values = tuple((key, paths[key][i]) for key, i in zip(keys, indices, strict=True))
        cases.append(SweepCase(name, tuple(c[3] for c in chosen), values))
    return keys, tuple(cases)


def _listed_cases(raw: Any, base: Path) -> tuple[SweepCase, ...]:
    cases: list[SweepCase] = []
    seen: set[str] = set()
    entries = check_table_list(raw, "case")
    _check_count(len(entries), "case", f"{len(entries)} tables")
    for index, entry in enumerate(entries):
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
    _check_count(len(cases), "case", f"{len(cases)} tables")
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
    seeds = _seeds(data["seeds"])
    if len(cases) * len(seeds) > MAX_RUNS:
        raise ScenarioError(
            "seeds", data["seeds"], f"at most {MAX_RUNS:,} runs (cases × seeds) in a sweep; "
            f"this one has {len(cases):,} × {len(seeds):,}",
        )  # fmt: skip
    return SweepSpec(
        name=_check_name(data.get("name", "sweep"), "name"),
        description=data.get("description", ""),
        scenario=resolved,
        seeds=seeds,
        grid_keys=keys,
        cases=cases,
    )


def load_sweep(path: str | os.PathLike[str]) -> SweepSpec:
    """Read and validate a sweep TOML file (a shipped sweep name is accepted too)."""
    path = Path(path)
    if not os.path.exists(path):
        shipped = shipped_sweeps()
        if path.name.removesuffix(".toml") in shipped and len(path.parts) == 1:
            path = shipped[path.name.removesuffix(".toml")]
        else:
            raise ScenarioError(
                "sweep",
                str(path),
                f"an existing sweep TOML file or a shipped sweep ({', '.join(shipped)})",
            )
    from swarmpc.io.bounded import read_bounded_text

    text = read_bounded_text(path, 16 * 2**20)  # a regular file (not a FIFO), at most 16 MiB
    try:
        data = tomllib.loads(text)
    except RecursionError:
        raise ScenarioError(str(path), "(nested too deeply)", "a TOML sweep file") from None
    except ValueError as error:  # TOMLDecodeError, or an integer of thousands of digits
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
