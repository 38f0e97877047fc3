"""The sweep folder: created whole or not at all, locked while a sweep writes it, fingerprinted
so that a resume never mixes runs of two set-ups, and each finished run verified before it counts.

Layout of ``DIR``: the marker ``.swarmpc-output`` (kind ``sweep``), the lock file
``.swarmpc-lock``, ``plan.json`` (every run's scenario, overrides and fingerprint, and the
sweep's fingerprint), ``runs/<case>-s<seed>/`` (ordinary run folders, each with a stamp
``.swarmpc-sweep-run`` naming its run and fingerprint), ``runs.csv`` and the report.

- **Lock**: :class:`SweepLock` holds ``fcntl.flock`` on the lock file for the sweep's lifetime;
  a second sweep into the same folder is refused at once. The kernel drops the lock when the
  process ends, however it ends.
- **Fingerprint** of a run: SHA-256 of the swarmpc version, the scenario file's path and bytes
  and the run's overrides (seed included), i.e. everything its resolved scenario is made of.
  The sweep's fingerprint is that of its list of runs. A resume whose fingerprint differs from
  the one in ``plan.json``, or that finds a finished run with another fingerprint, is refused
  unless ``force``; then the runs whose fingerprint still matches are kept, the others redone,
  and run folders no longer in the plan removed.
- **Verification** (:func:`verify_run`): a run counts as finished only if its folder is a real
  run folder inside ``runs/``, its stamp names it, and its ``summary.json`` parses as an object
  of the expected shape with the run's seed. Anything else is run again.
"""

from __future__ import annotations

import dataclasses
import errno
import hashlib
import json
import os
import secrets
import shutil
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from swarmpc import __version__
from swarmpc.errors import SwarmpcError
from swarmpc.io.bounded import MAX_CSV_BYTES, read_bounded, read_bounded_text
from swarmpc.io.folders import enclosing_output, marker_kind, write_marker
from swarmpc.io.noreplace import rename_noreplace
from swarmpc.report.runs_table import (
    flatten_summary,
    metric_columns,
    runs_csv_row,
    runs_csv_text,
)
from swarmpc.report.sweep import RUN_FILES, RunTask

__all__ = [
    "LOCK", "PLAN", "STAMP", "RunsTable", "SweepLock", "fingerprint_tasks", "open_sweep_folder",
    "remove_temporaries", "stamp_text", "verify_run",
]  # fmt: skip

LOCK = ".swarmpc-lock"
PLAN = "plan.json"
STAMP = ".swarmpc-sweep-run"
_SCENARIO_BYTES = 1_000_000  # as load_scenario allows


class SweepLock:
    """An exclusive ``flock`` on ``folder/.swarmpc-lock``, held until :meth:`release`."""

    def __init__(self, folder: Path) -> None:
        path = folder / LOCK
        flags = os.O_RDWR | os.O_CREAT | getattr(os, "O_NOFOLLOW", 0) | os.O_CLOEXEC
        try:
            self._fd: int | None = os.open(path, flags, 0o644)
        except OSError as error:
            raise SwarmpcError(f"cannot open the sweep lock {path}: {error.strerror}") from None
        try:
            import fcntl  # POSIX; where there is none, the folder is not locked
        except ImportError:
            return
        try:
            fcntl.flock(self._fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as error:
            holder = os.read(self._fd, 32).decode("ascii", "replace").strip() or "?"
            os.close(self._fd)
            self._fd = None
            if error.errno in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                raise SwarmpcError(
                    f"--out {folder}: another sweep (process {holder}) is writing to this "
                    "folder; wait for it to finish, or use another --out"
                ) from None
            raise SwarmpcError(f"cannot lock {path}: {error.strerror}") from None
        os.ftruncate(self._fd, 0)
        os.write(self._fd, f"{os.getpid()}\n".encode())

    def release(self) -> None:
        if self._fd is not None:
            os.close(self._fd)  # closing the last descriptor drops the flock
            self._fd = None


def fingerprint_tasks(tasks: Sequence[RunTask]) -> tuple[list[RunTask], str]:
    """``tasks`` with their fingerprints set, and the sweep's fingerprint (module docstring).

    Each scenario file is read once (a regular file of at most 1 MB), so this is linear in
    the number of runs.
    """
    digests: dict[str, str] = {}
    out: list[RunTask] = []
    whole = hashlib.sha256(f"swarmpc {__version__}\n".encode())
    for task in tasks:
        if task.scenario not in digests:
            raw = read_bounded(task.scenario, _SCENARIO_BYTES)
            digests[task.scenario] = hashlib.sha256(raw).hexdigest()
        text = json.dumps([__version__, task.scenario, digests[task.scenario], task.overrides])
        print_ = hashlib.sha256(text.encode("utf-8", "surrogatepass")).hexdigest()[:32]
        out.append(dataclasses.replace(task, fingerprint=print_))
        whole.update(f"{task.key} {print_}\n".encode("utf-8", "surrogatepass"))
    return out, whole.hexdigest()[:32]


def stamp_text(task: RunTask) -> str:
    """The content of a run folder's stamp file."""
    return json.dumps({"key": task.key, "fingerprint": task.fingerprint}) + "\n"


def _shape_problem(summary: Any, task: RunTask) -> str:
    if not isinstance(summary, dict):
        return f"summary.json is a JSON {type(summary).__name__}, not an object"
    if not isinstance(summary.get("tracking"), dict):
        return "summary.json has no 'tracking' object"
    seed = summary.get("seed")
    if not isinstance(seed, int) or isinstance(seed, bool) or seed != task.seed:
        return f"summary.json is of seed {seed!r}, not {task.seed}"
    uavs = summary.get("uavs")
    if not isinstance(uavs, list) or not uavs or not all(isinstance(u, str) for u in uavs):
        return "summary.json has no list of UAVs"
    return ""


def verify_run(folder: Path, task: RunTask) -> tuple[str, str, dict[str, Any]]:
    """Whether the run folder ``folder`` holds ``task``'s finished run.

    Returns
    -------
    tuple
        ``(verdict, reason, metrics)``: verdict ``"ok"`` (metrics: its flat summary),
        ``"stale"`` (a valid run of another fingerprint), ``"broken"`` (to be run again;
        reason says why) or ``"missing"``.
    """
    if not os.path.lexists(folder):
        return "missing", "", {}
    if folder.is_symlink() or not folder.is_dir():
        return "broken", f"{folder} is not a folder", {}
    if marker_kind(folder) != "run":
        return "broken", f"{folder} is not a run folder swarmpc wrote", {}
    try:
        for name in RUN_FILES:
            if not (folder / name).is_file() or (folder / name).is_symlink():
                return "broken", f"{name} is missing", {}
        # No stamp: a run of an older swarmpc, whose fingerprint is unknown ("stale").
        stamp = (
            json.loads(read_bounded_text(folder / STAMP, 4096))
            if os.path.lexists(folder / STAMP)
            else {"key": task.key}
        )
        if not isinstance(stamp, dict) or stamp.get("key") != task.key:
            return "broken", "its stamp names another run", {}
        summary = json.loads(read_bounded_text(folder / "summary.json"))
        problem = _shape_problem(summary, task)
        if problem:
            return "broken", problem, {}
        metrics = flatten_summary(summary)
    except SwarmpcError as error:
        return "broken", str(error), {}
    except (ValueError, TypeError, KeyError, AttributeError, RecursionError) as error:
        return "broken", f"summary.json is malformed ({type(error).__name__}: {error})", {}
    if stamp.get("fingerprint") != task.fingerprint:
        return "stale", "made with other settings", metrics
    return "ok", "", metrics


def remove_temporaries(runs: Path) -> None:
    """Temporary and half-replaced folders of runs killed without clean-up are garbage."""
    for pattern in (".*.tmp-*", ".*.old-*"):
        for stale in runs.glob(pattern):
            shutil.rmtree(stale, ignore_errors=True)


def _read_plan(out: Path) -> dict[str, Any]:
    if not (out / PLAN).is_file():
        return {}
    try:
        plan = json.loads(read_bounded_text(out / PLAN, MAX_CSV_BYTES))
    except (SwarmpcError, ValueError, RecursionError):
        return {}  # a plan cut short (disk full): the runs' stamps still decide
    return plan if isinstance(plan, dict) else {}


def _plan_text(tasks: Sequence[RunTask], fingerprint: str) -> str:
    runs = {
        t.key: {
            "scenario": t.scenario, "overrides": list(t.overrides), "fingerprint": t.fingerprint
        }
        for t in tasks
    }
    body = {"version": __version__, "fingerprint": fingerprint, "runs": runs}
    return json.dumps(body, indent=1) + "\n"


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_name(f".{path.name}.{secrets.token_hex(4)}.tmp")
    try:
        with open(tmp, "w", encoding="utf-8") as handle:
            handle.write(text)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _create(out: Path, tasks: Sequence[RunTask], fingerprint: str) -> SweepLock | None:
    """Make a new sweep folder whole (beside ``out``, then renamed); None if ``out`` appeared."""
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.parent / f".{out.name}.tmp-{secrets.token_hex(4)}"
    tmp.mkdir()
    lock = None
    try:
        write_marker(tmp, "sweep")
        lock = SweepLock(tmp)
        (tmp / "runs").mkdir()
        _write_atomic(tmp / PLAN, _plan_text(tasks, fingerprint))
        rename_noreplace(tmp, out)
    except FileExistsError:
        if lock is not None:
            lock.release()
        shutil.rmtree(tmp, ignore_errors=True)
        return None
    except BaseException:
        if lock is not None:
            lock.release()
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return lock


def _check_out(out: Path) -> None:
    if out.name in ("", ".", ".."):
        raise SwarmpcError(f"--out {out}: expected the path of a sweep folder, not {out}")
    if out.is_symlink():
        raise SwarmpcError(f"--out {out} is a symbolic link; give the sweep folder itself")
    found = enclosing_output(out)
    if found is not None:
        raise SwarmpcError(
            f"--out {out} is inside {found[0]}, a {found[1]} folder swarmpc wrote; output "
            "folders do not nest: choose a folder outside it"
        )
    if os.path.lexists(out):
        if not out.is_dir():
            raise SwarmpcError(f"--out {out}: exists and is not a folder")
        kind = marker_kind(out)
        if kind is not None and kind != "sweep":
            raise SwarmpcError(f"--out {out}: holds swarmpc output of kind {kind!r}, not a sweep")
        if kind is None and any(p.name != LOCK for p in out.iterdir()):
            raise SwarmpcError(f"--out {out}: a non-empty folder that is not a sweep folder")


def open_sweep_folder(
    out: Path, tasks: Sequence[RunTask], fingerprint: str, force: bool = False
) -> tuple[SweepLock, dict[str, tuple[str, str, dict[str, Any]]]]:
    """Create or reopen the sweep folder ``out`` and lock it; the verdict of every run.

    Returns
    -------
    tuple
        The held lock, and run key → :func:`verify_run`'s verdict (``"stale"`` only returned
        with ``force``: those runs are to be redone).

    Raises
    ------
    SwarmpcError
        If ``out`` is not a sweep folder (or inside another swarmpc folder), another sweep holds
        it, or without ``force`` its runs were made with other settings; if it cannot be
        created (then nothing of it is left).
    """
    out = Path(out)
    _check_out(out)
    try:
        lock = _create(out, tasks, fingerprint) if not os.path.lexists(out) else None
    except OSError as error:
        raise SwarmpcError(f"cannot create sweep folder {out}: {error.strerror}") from None
    if lock is not None:
        return lock, {t.key: ("missing", "", {}) for t in tasks}
    _check_out(out)  # it may have appeared meanwhile
    lock = SweepLock(out)
    try:
        verdicts = _reopen(out, tasks, fingerprint, force)
    except BaseException:
        lock.release()
        raise
    return lock, verdicts


def _reopen(
    out: Path, tasks: Sequence[RunTask], fingerprint: str, force: bool
) -> dict[str, tuple[str, str, dict[str, Any]]]:
    runs = out / "runs"
    try:
        if marker_kind(out) is None:  # an empty folder given as --out
            write_marker(out, "sweep")
        if runs.is_symlink() or (os.path.lexists(runs) and not runs.is_dir()):
            raise SwarmpcError(f"{runs} is not a folder (a file or a link); refused")
        for name in (PLAN, "runs.csv", "report.md", "report.html", "figures"):
            if (out / name).is_symlink():  # written through, it would land elsewhere
                raise SwarmpcError(f"{out / name} is a symbolic link; a sweep writes it itself")
        runs.mkdir(exist_ok=True)
        remove_temporaries(runs)
    except OSError as error:
        raise SwarmpcError(f"cannot prepare sweep folder {out}: {error.strerror}") from None
    previous = _read_plan(out).get("fingerprint")
    verdicts = {t.key: verify_run(runs / t.key, t) for t in tasks}
    stale = [key for key, v in verdicts.items() if v[0] == "stale"]
    changed = previous is not None and previous != fingerprint
    if (stale or changed) and not force:
        detail = (
            f"{len(stale)} of its finished runs differ, e.g. {stale[0]}"
            if stale
            else "the plan differs"
        )
        raise SwarmpcError(
            f"--out {out}: this sweep folder was made with other settings (the sweep file, a "
            f"scenario or the swarmpc version changed; {detail}); rerun with --force to keep "
            "the runs that still match and redo the others, or use another --out"
        )
    if force:
        planned = {t.key for t in tasks}
        for folder in runs.iterdir():
            if folder.name not in planned and (folder / STAMP).is_file():
                if marker_kind(folder) == "run":
                    shutil.rmtree(folder)
    try:
        _write_atomic(out / PLAN, _plan_text(tasks, fingerprint))
    except OSError as error:
        raise SwarmpcError(f"cannot write {out / PLAN}: {error.strerror}") from None
    return verdicts


class RunsTable:
    """``runs.csv``, rebuilt whole at the start and the end, one fsync'd line per run between.

    Between rebuilds rows are in completion order under the columns of the last rebuild (a
    metric that first appears meanwhile gets its column at the end).
    """

    def __init__(
        self,
        path: Path,
        tasks: Sequence[RunTask],
        grid_values: Mapping[str, Mapping[str, Any]],
        grid_keys: Sequence[str],
        results: Mapping[str, tuple[str, str, Mapping[str, Any]]],
    ) -> None:
        self.path, self.tasks, self.grid_values = path, tasks, grid_values
        self.grid_keys, self.results = grid_keys, results
        self.columns: list[str] = []

    def rebuild(self) -> None:
        """Write the whole table in plan order."""
        _write_atomic(
            self.path, runs_csv_text(self.tasks, self.grid_values, self.grid_keys, self.results)
        )
        self.columns = metric_columns(self.tasks, self.results)

    def append(self, task: RunTask) -> None:
        """Add ``task``'s row (its result must be in ``results``) as one fsync'd line."""
        result = self.results[task.key]
        if not self.columns and result[2]:
            self.rebuild()  # the first metrics: a header with their columns
            return
        values = self.grid_values.get(task.case, {})
        line = runs_csv_row(task, values, self.grid_keys, result, self.columns)
        with open(self.path, "a", encoding="utf-8") as handle:
            handle.write(line)
            handle.flush()
            os.fsync(handle.fileno())
