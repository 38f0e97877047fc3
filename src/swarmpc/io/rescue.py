"""Save a finished run whose results folder could not be written.

A simulation can take hours; a full disk, a parent folder removed meanwhile or a bug in the
figure code must not throw it away. :func:`save_rescue` writes what there is to a new folder and
returns where, so that the error message can say so.
"""

from __future__ import annotations

import logging
import secrets
import shutil
import tempfile
from pathlib import Path

import numpy as np

from swarmpc.config.load import dump_scenario
from swarmpc.io.folders import write_marker
from swarmpc.sim.loop import SimulationLog

__all__ = ["save_rescue"]

log = logging.getLogger(__name__)


def save_rescue(
    log_: SimulationLog, files: dict[str, str] | None, out: Path
) -> tuple[Path | None, str]:
    """Save a finished run whose folder could not be written; ``(folder or None, reason)``.

    The text files go to ``<out>.rescued-<random>`` beside ``out`` (a run folder that
    ``swarmpc plot`` reads), else to the system's temporary folder; if the text files could
    not even be made, the raw arrays go to ``arrays.npz`` with the resolved scenario.
    """
    reason = "no folder could be created"
    for parent in (out.parent, Path(tempfile.gettempdir())):
        folder = parent / f"{out.name}.rescued-{secrets.token_hex(4)}"
        try:
            folder.mkdir(parents=True)
        except OSError as error:
            reason = error.strerror or str(error)
            continue
        try:
            if files is not None:
                for name, text in files.items():
                    (folder / name).write_text(text, encoding="utf-8")
                write_marker(folder, "run")
            else:
                (folder / "scenario.toml").write_text(dump_scenario(log_.scenario), "utf-8")
                np.savez(
                    folder / "arrays.npz",
                    names=np.array(log_.names),
                    states=log_.states,
                    controls=log_.controls,
                    solved=log_.solved,
                    trigger_bits=log_.trigger_bits,
                    cost=log_.cost,
                    solve_time_s=log_.solve_time_s,
                    evaluations=log_.evaluations,
                    reference=log_.reference,
                    reference_heading=log_.reference_heading,
                )
            log.info("saved the finished run to %s", folder)
            return folder, ""
        except Exception as error:  # a rescue must not hide the original error
            reason = getattr(error, "strerror", None) or str(error)
            shutil.rmtree(folder, ignore_errors=True)
    return None, reason
