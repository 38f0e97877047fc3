"""A run folder as pandas DataFrames (:func:`load_run`) and as Parquet files
(:func:`export_parquet`).

pandas and pyarrow are optional (``pip install 'swarmpc[pandas]'``, ``'swarmpc[parquet]'``):
without them these functions raise a :class:`~swarmpc.errors.SwarmpcError` saying what to
install, which the CLI turns into exit code 2. The folder is checked first by
:meth:`swarmpc.io.read.RunData.load` (every file present and consistent), so a frame is never
read from a damaged folder.
"""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from swarmpc.errors import SwarmpcError
from swarmpc.io.read import RunData

__all__ = ["FRAME_FILES", "RunFrames", "export_parquet", "load_run"]

FRAME_FILES = ("trajectory", "links", "centre", "reference", "traces")
"""The CSV files of a run folder that become frames (``<name>.csv``), one row per step (and
UAV, link or iteration) with the CSV's columns (docs/outputs: the run folder)."""


_TEXT_COLUMNS = frozenset({"triggers", "uav", "link", "uav_i", "uav_j"})


def _module(name: str, extra: str, what: str) -> Any:
    try:
        return importlib.import_module(name)
    except ImportError:
        raise SwarmpcError(
            f"{what} needs {name}, which is not installed: pip install 'swarmpc[{extra}]'"
        ) from None


@dataclass(frozen=True, eq=False)
class RunFrames:
    """A run folder's tables as DataFrames, and its scenario and summary as dicts.

    ``trajectory`` (one row per step and UAV), ``links`` (per step and link), ``centre`` and
    ``reference`` (per step), ``traces`` (per iteration of the step-0 solves); columns and
    units as in the CSV files (``x_m``, ``speed_mps``, ...); names and ``triggers`` as text
    (``""`` when no condition fired). The trajectory's last step (T, the final state) has no
    inputs and no solve: NaN there, so those columns are floats.
    """

    folder: Path
    trajectory: Any
    links: Any
    centre: Any
    reference: Any
    traces: Any
    summary: Mapping[str, Any]
    scenario: Mapping[str, Any]

    def frames(self) -> dict[str, Any]:
        """Name → DataFrame of every table, in :data:`FRAME_FILES` order."""
        return {name: getattr(self, name) for name in FRAME_FILES}


def load_run(path: str | Path) -> RunFrames:
    """Read the run folder ``path`` into pandas DataFrames.

    Raises
    ------
    SwarmpcError
        pandas missing, or the folder missing or damaged (the message names the file).
    """
    pd = _module("pandas", "pandas", "load_run")
    run = RunData.load(path)
    folder = Path(path)
    tables = {}
    for name in FRAME_FILES:
        path = folder / f"{name}.csv"
        with path.open(encoding="utf-8") as handle:
            header = handle.readline().strip().split(",")
        # Names and trigger labels stay text (a UAV may be called "NA"); in the numbers an
        # empty cell (no solve, the final state's inputs) is NaN.
        text = [c for c in header if c in _TEXT_COLUMNS]
        tables[name] = pd.read_csv(
            path, dtype=dict.fromkeys(text, str), keep_default_na=False,
            na_values={c: [""] for c in header if c not in _TEXT_COLUMNS})  # fmt: skip
    return RunFrames(folder=folder, summary=run.summary, scenario=run.scenario, **tables)


def export_parquet(run: str | Path, out: str | Path | None = None) -> list[Path]:
    """Write every frame of run folder ``run`` as ``<name>.parquet`` into ``out`` (default
    ``RUN/parquet``, created; existing files of these names are replaced). Returns the paths.

    Raises
    ------
    SwarmpcError
        pandas or pyarrow missing, or the run folder missing or damaged.
    """
    _module("pyarrow", "parquet", "export --parquet")
    frames = load_run(run)
    folder = Path(run) / "parquet" if out is None else Path(out)
    if folder.exists() and not folder.is_dir():
        raise SwarmpcError(f"export: {folder} exists and is not a folder")
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for name, frame in frames.frames().items():
        path = folder / f"{name}.parquet"
        frame.to_parquet(path, engine="pyarrow", index=False)
        paths.append(path)
    return paths
