"""Folders swarmpc writes: the marker that lets ``--force`` replace them, and the checks made
before any work on an output path.

Every run, reproduce and sweep folder holds the marker file :data:`MARKER`, which records the
kind of command that wrote it; ``--force`` replaces only a folder that has it with the same kind
(a run never replaces a sweep), and never ``/``, ``.``, ``..``, the working directory or one of
its ancestors, a regular file or a symbolic link. Output folders do not nest: a folder inside
another swarmpc folder is refused (except a run at ``<sweep or reproduce folder>/runs/<name>``,
which that command writes itself), and so is replacing a folder that holds another one.
:func:`check_inside` proves that a path built from user text stays inside a folder once every
symbolic link is resolved.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

from swarmpc import __version__
from swarmpc.errors import SwarmpcError

__all__ = [
    "MARKER", "OUTPUT_KINDS", "check_inside", "check_target", "enclosing_output",
    "is_swarmpc_output", "marker_kind", "write_marker",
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


def check_inside(base: str | os.PathLike[str], path: str | os.PathLike[str], what: str) -> Path:
    """``path`` resolved (every symbolic link followed), proven to lie strictly inside ``base``.

    Raises
    ------
    SwarmpcError
        If ``path`` resolves to ``base`` itself or anywhere outside it (``..`` parts, a link
        pointing out), naming ``what``.
    """
    root = Path(os.path.realpath(base))
    real = Path(os.path.realpath(path))
    if real == root or root not in real.parents:
        raise SwarmpcError(f"{what} {path} resolves to {real}, outside {root}; refused")
    return real


def enclosing_output(target: str | os.PathLike[str]) -> tuple[Path, str] | None:
    """The nearest folder above ``target`` (resolved) holding a swarmpc marker, and its kind."""
    real = Path(os.path.realpath(target))
    for parent in real.parents:
        kind = marker_kind(parent)
        if kind is not None:
            return parent, kind
    return None


def _check_nesting(target: Path, kind: str | None) -> None:
    """Refuse ``target`` inside another swarmpc folder (a run in ``<sweep|reproduce>/runs/`` is
    that command's own)."""
    found = enclosing_output(target)
    if found is None:
        return
    outer, outer_kind = found
    real = Path(os.path.realpath(target))
    own_run = (
        kind in (None, "run")
        and outer_kind in ("sweep", "reproduce")
        and real.parent == outer / "runs"
        and enclosing_output(outer) is None
    )
    if not own_run:
        raise SwarmpcError(
            f"output folder {target} is inside {outer}, a {outer_kind} folder swarmpc wrote; "
            "output folders do not nest (replacing the outer one would delete this one): "
            "choose a folder outside it"
        )


def _nested_outputs(target: Path, kind: str) -> Path | None:
    """A folder below ``target`` holding a marker that is not ``target``'s own structure."""
    for root, dirs, files in os.walk(target):
        here = Path(root)
        if here != target and MARKER in files:
            own = kind in ("sweep", "reproduce") and here.parent == target / "runs"
            if not own:
                return here
        if here.parent == target / "runs" and kind in ("sweep", "reproduce"):
            dirs[:] = [d for d in dirs if d == "figures"]
    return None


def check_target(
    target: str | os.PathLike[str], force: bool = False, kind: str | None = None
) -> None:
    """Check, before any work, that ``target`` can be created (or, with ``force``, replaced).

    Refused: ``/``, ``.``, ``..``, the working directory or any of its ancestors; an existing
    path unless ``force``; with ``force`` anything but a folder swarmpc wrote (a regular
    file, a symbolic link, dangling or not, a folder without the marker), a folder of another
    ``kind`` than the one about to be written, and a folder holding another swarmpc folder; a
    ``target`` inside another swarmpc folder (but a run in a sweep's or reproduction's
    ``runs/``); a parent that is a file or cannot be written.

    Parameters
    ----------
    kind
        What is about to be written (one of :data:`OUTPUT_KINDS`); None skips the kind check.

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
            shape = "a symbolic link" if target.is_symlink() else "not a folder"
            raise SwarmpcError(f"{what} is {shape}; --force replaces only a folder swarmpc wrote")
        old = marker_kind(target)
        if old is None:
            raise SwarmpcError(
                f"{what} was not written by swarmpc (it has no {MARKER} file); --force replaces "
                "only a folder swarmpc wrote, so it was left untouched"
            )
        if kind is not None and old != kind:
            raise SwarmpcError(
                f"{what} holds a {old} folder; --force replaces only a folder of the same kind "
                f"(this command writes a {kind} folder), so it was left untouched"
            )
        nested = _nested_outputs(target, old)
        if nested is not None:
            raise SwarmpcError(
                f"{what} holds another swarmpc folder, {nested}; --force would delete it, so "
                "it was left untouched"
            )
    _check_nesting(target, kind)
    base = _first_existing(Path(os.path.abspath(target)).parent)
    if not base.is_dir():
        raise SwarmpcError(f"cannot create {what}: {base} is not a folder")
    if not os.access(base, os.W_OK | os.X_OK):
        raise SwarmpcError(f"cannot create {what}: {base} is not writable")
