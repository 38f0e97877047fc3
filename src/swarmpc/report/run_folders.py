"""Where the runs of a reproduction live: ``runs/<label>`` or ``runs/<label>-s<seed>``.

Shared by :mod:`swarmpc.report.reproduce` (which writes the folders) and
:mod:`swarmpc.report.sections` (which reads them back for the report).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from swarmpc.io.summary import Summary, read_summary

__all__ = ["load_summaries", "seed_label"]


def seed_label(label: str, seed: int | None) -> str:
    """Folder name of a run: the label, or ``<label>-s<seed>`` over several seeds."""
    return label if seed is None else f"{label}-s{seed}"


def load_summaries(
    folder: Path, labels: Sequence[str], seed: int | None = None
) -> dict[str, Summary]:
    """Read ``runs/<label>/summary.json`` (``runs/<label>-s<seed>/`` with a seed) per label."""
    return {label: read_summary(folder / "runs" / seed_label(label, seed)) for label in labels}
