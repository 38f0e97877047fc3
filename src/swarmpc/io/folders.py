"""Folders swarmpc writes: the marker that lets ``--force`` replace them, and the checks made
before any work on an output path.

Every run, reproduce and sweep folder holds the marker file :data:`MARKER`; ``--force`` replaces
only a folder that has it, and never ``/``, ``.``, ``..``, the working directory or one of its
ancestors, a regular file or a symbolic link.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from swarmpc import __version__
from swarmpc.errors import SwarmpcError

__all__ = [
    "MARKER", "OUTPUT_KINDS", "check_target", "is_swarmpc_output", "marker_kind", "write_marker",
]

MARKER = ".swarmpc-output"
"""Name of the marker file in every folder swarmpc writes (JSON ``{"kind", "version"}``)."""

OUTPUT_KINDS = ("run", "reproduce", "sweep")


def write_marker(folder: str | os.PathLike[str], kind: str) -> Path:
    """Mark ``folder`` as written by swarmpc, so that ``--force`` may replace it later.

    Parameters
    ----------
    folder
        An existing folder.
    kind
        One of :data:`OUTPUT_KINDS`.

    Returns
    -------
    Path
        The marker file.
    """
    if kind not in OUTPUT_KINDS:
        raise ValueError(f"kind must be one of {OUTPUT_KINDS}, got {kind!r}")
    path = Path(folder) / MARKER
    text = json.dumps({"kind": kind, "version": __version__}) + "\n"
    tmp = path.with_name(f"{MARKER}.tmp-{os.getpid()}")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)  # atomic: a marker is never half written
    return path


def marker_kind(folder: str | os.PathLike[str]) -> str | None:
    """The kind in ``folder``'s marker (one of :data:`OUTPUT_KINDS`), or None.

    None for anything that is not a real folder (not a link) holding a valid marker.
    """
    folder = Path(folder)
    marker = folder / MARKER
    try:
        if folder.is_symlink() or not folder.is_dir() or marker.is_symlink():
            return None
        if not marker.is_file() or marker.stat().st_size > 4096:
            return None
        data = json.loads(marker.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    kind = data.get("kind") if isinstance(data, dict) else None
    return kind if kind in OUTPUT_KINDS else None


def is_swarmpc_output(folder: str | os.PathLike[str]) -> bool:
    """Whether ``folder`` is a real folder (not a link) holding a valid swarmpc marker."""
    return marker_kind(folder) is not None


def _first_existing(path: Path) -> Path:
    while not os.path.lexists(path) and path != path.parent:
        path = path.parent
    return path


def check_target(target: str | os.PathLike[str], force: bool = False) -> None:
    """Check, before any work, that ``target`` can be created (or, with ``force``, replaced).

    Refused: ``/``, ``.``, ``..``, the working directory or any of its ancestors; an existing
    path unless ``force``; with ``force`` anything but a folder swarmpc wrote (a regular
    file, a symbolic link, dangling or not, a folder without the marker); a parent that is a
    file or cannot be written.

    Raises
    ------
    SwarmpcError
        Naming the folder and the reason.
    """
    target = Path(target)
    what = f"output folder {target}"
    if target.name in ("", ".", ".."):
        raise SwarmpcError(f"{what}: expected the path of a folder to create, not {target}")
    real = Path(os.path.realpath(target))
    try:
        cwd = Path.cwd().resolve()
    except OSError:  # the working directory was removed: it cannot be replaced either
        cwd = Path("/nonexistent-working-directory")
    if real == cwd or real in cwd.parents:
        raise SwarmpcError(f"{what} is the working directory or one of its parents; refused")
    if os.path.lexists(target):
        if not force:
            raise SwarmpcError(
                f"{what} exists; pass force=True to replace it (--force on the command line)"
            )
        if target.is_symlink() or not target.is_dir():
            kind = "a symbolic link" if target.is_symlink() else "not a folder"
            raise SwarmpcError(f"{what} is {kind}; --force replaces only a folder swarmpc wrote")
        if not is_swarmpc_output(target):
            raise SwarmpcError(
                f"{what} was not written by swarmpc (it has no {MARKER} file); --force replaces "
                "only a folder swarmpc wrote, so it was left untouched"
            )
    base = _first_existing(Path(os.path.abspath(target)).parent)
    if not base.is_dir():
        raise SwarmpcError(f"cannot create {what}: {base} is not a folder")
    if not os.access(base, os.W_OK | os.X_OK):
        raise SwarmpcError(f"cannot create {what}: {base} is not writable")
