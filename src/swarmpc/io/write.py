"""Write a run's output folder atomically (README, Usage).

The folder is assembled under a temporary name beside the target and renamed into place at
the end, so a reader sees either a complete folder or none. Every file is the same function of
the run: ``scenario.toml``, ``trajectory.csv``, ``reference.csv``, ``centre.csv``,
``links.csv``, ``traces.csv``, ``summary.json``, the marker ``.swarmpc-output`` and,
optionally, ``figures/``.

``--force`` replaces only a folder that carries the marker (:func:`is_swarmpc_output`), and
the commit never replaces a folder that appeared meanwhile (:func:`check_target`,
:mod:`swarmpc.io.noreplace`). A run whose folder cannot be written is saved elsewhere and the
error says where (:func:`write_run`).
"""

from __future__ import annotations

import csv
import dataclasses
import io
import logging
import os
import secrets
import shutil
import signal
import threading
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from types import FrameType
from typing import Any

import numpy as np

from swarmpc import __version__, interrupts
from swarmpc.config.load import dump_scenario
from swarmpc.errors import ArgumentTypeError, SwarmpcError, check_argument
from swarmpc.io.columns import (
    CENTRE_COLUMNS,
    LINK_COLUMNS,
    REFERENCE_COLUMNS,
    TRACE_COLUMNS,
    TRAJECTORY_COLUMNS,
)
from swarmpc.io.folders import (
    MARKER,
    OUTPUT_KINDS,
    check_target,
    is_swarmpc_output,
    marker_kind,
    write_marker,
)
from swarmpc.io.metrics import RunArrays, Series, compute_series, summarise
from swarmpc.io.noreplace import rename_noreplace
from swarmpc.io.plant_columns import plant_columns
from swarmpc.io.summary import Summary, network_from_dict
from swarmpc.sim.loop import SimulationLog
from swarmpc.sim.names import LATE_LABELS

__all__ = [
    "MARKER",
    "OUTPUT_KINDS",
    "atomic_folder",
    "check_target",
    "is_swarmpc_output",
    "run_summary",
    "write_marker",
    "write_run",
]

log = logging.getLogger(__name__)


def _late_label(late: Any, t: int, k: int, labels: tuple[str, ...]) -> str:
    """The triggers cell: the fired labels, or what a step whose control did not come from a
    solve of that step says instead (:data:`swarmpc.sim.names.LATE_LABELS`)."""
    return LATE_LABELS[late[t, k]] if late is not None and late[t, k] else ";".join(labels)


def _f(value: float) -> str:
    # repr gives the shortest string that round-trips, so files are bit-faithful.
    return repr(float(value))


def series_of(log_: SimulationLog) -> Series:
    return compute_series(
        log_.scenario,
        log_.names,
        log_.states[:-1, :, :2],
        log_.reference,
        log_.reference_heading,
    )


def run_summary(log_: SimulationLog, series: Series | None = None) -> Summary:
    """The summary metrics of a run (the content of ``summary.json``)."""
    check_argument("run_summary", "log_", log_, SimulationLog, "a SimulationLog (from simulate)")
    run = RunArrays(
        names=log_.names,
        states=log_.states,
        controls=log_.controls,
        solved=log_.solved,
        triggers=log_.triggers,
        evaluations=log_.evaluations,
        solve_time_s=log_.solve_time_s,
        wall_time_s=log_.wall_time_s,
        kernel=log_.kernel,
        kernel_threads=log_.kernel_threads,
        fallback=log_.fallback,
    )
    summary = summarise(log_.scenario, run, series or series_of(log_), __version__)
    if log_.network is None:
        return summary
    return dataclasses.replace(summary, network=network_from_dict(log_.network))


def _csv(rows: Iterator[list[str]] | list[list[str]], header: Sequence[str]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    w.writerows(rows)
    return buf.getvalue()


def _cells(columns: list[np.ndarray], t: int, k: int) -> list[str]:
    # A plant column's cell; NaN (no value in that row) is written empty.
    return ["" if np.isnan(c[t, k]) else _f(c[t, k]) for c in columns]


def _trajectory_rows(log_: SimulationLog, extra: list[np.ndarray]) -> Iterator[list[str]]:
    dt = log_.dt
    triggers = log_.triggers  # computed once: the property builds the label lists
    late = log_.late
    fallback = log_.fallback
    for t in range(log_.steps):
        for k, name in enumerate(log_.names):
            z = log_.states[t, k]
            u = log_.controls[t, k]
            solved = bool(log_.solved[t, k])
            yield [
                str(t),
                _f(t * dt),
                name,
                _f(z[0]),
                _f(z[1]),
                _f(z[2]),
                _f(z[3]),
                _f(u[0]),
                _f(u[1]),
                "1" if solved else "0",
                # Late or down: the UAV flew the next element of its last plan (docs/networking.md).
                _late_label(late, t, k, triggers[t][k]),
                _f(log_.cost[t, k]) if solved else "",
                _f(log_.solve_time_s[t, k]),
                str(int(log_.evaluations[t, k])),
                "1" if fallback is not None and fallback[t, k] else "0",
                *_cells(extra, t, k),
            ]
    # The final state (after the last input): step T, inputs and solve columns empty.
    t = log_.steps
    for k, name in enumerate(log_.names):
        z = log_.states[t, k]
        yield [str(t), _f(t * dt), name, *(_f(v) for v in z[:4]), *[""] * 8,
               *_cells(extra, t, k)]  # fmt: skip


def run_files(log_: SimulationLog) -> dict[str, str]:
    """Contents of every text file of the run folder, name → text."""
    series = series_of(log_)
    dt = log_.dt
    steps = range(log_.steps)

    def per_step(xy: np.ndarray, value: np.ndarray, columns: Sequence[str]) -> str:
        # One row a step: step, time, a point (T, 2) and one value (T,).
        rows = ([str(t), _f(t * dt), _f(xy[t, 0]), _f(xy[t, 1]), _f(value[t])] for t in steps)
        return _csv(rows, columns)

    reference = per_step(log_.reference, log_.reference_heading, REFERENCE_COLUMNS)
    centre = per_step(series.centre, series.centre_error, CENTRE_COLUMNS)
    link_rows = []
    for t in steps:
        for k, (a, b) in enumerate(series.pairs):
            link_rows.append(
                [
                    str(t),
                    _f(t * dt),
                    series.links[k],
                    a,
                    b,
                    _f(series.distance[t, k]),
                    _f(series.desired_distance_series[t, k]),
                    _f(series.angle_error[t, k]),
                ]
            )
    links = _csv(link_rows, LINK_COLUMNS)
    trace_rows = [
        ["0", name, str(i), _f(v)]
        for name in log_.names
        if name in log_.traces
        for i, v in enumerate(log_.traces[name])
    ]
    traces = _csv(trace_rows, TRACE_COLUMNS)
    summary = run_summary(log_, series).to_json()
    extra = plant_columns(log_)
    return {
        "scenario.toml": dump_scenario(log_.scenario),
        "trajectory.csv": _csv(
            _trajectory_rows(log_, list(extra.values())), [*TRAJECTORY_COLUMNS, *extra]
        ),
        "reference.csv": reference,
        "centre.csv": centre,
        "links.csv": links,
        "traces.csv": traces,
        "summary.json": summary,
    }


@contextmanager
def _deferred_signals() -> Iterator[None]:
    """Defer SIGINT and SIGTERM while a folder is committed or cleaned up.

    A signal that arrives inside is re-raised on leaving, so the interrupt still happens, but
    never between the two renames of a replacement or halfway through removing a temporary
    folder. Python runs signal handlers in the main thread only, so the handlers are swapped
    there (whichever thread the OS delivers the signal to); elsewhere nothing is deferred.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    received: list[int] = []

    def record(signum: int, frame: FrameType | None) -> None:
        received.append(signum)

    previous = {sig: signal.signal(sig, record) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, signal.SIG_DFL if handler is None else handler)
        if received:
            signal.raise_signal(received[0])


def _make_temp_folder(target: Path) -> Path:
    """A new empty folder ``.<name>.tmp-<random>`` beside ``target``, with umask permissions.

    ``tempfile.mkdtemp`` would create it with mode 0700, and the rename would hand that
    private mode on to the finished results folder.
    """
    for _ in range(100):
        tmp = target.parent / f".{target.name}.tmp-{secrets.token_hex(4)}"
        try:
            tmp.mkdir()
        except FileExistsError:
            continue
        return tmp
    raise SwarmpcError(f"cannot create a temporary folder beside {target}")


@contextmanager
def atomic_folder(
    target: Path, force: bool = False, kind: str | None = None
) -> Iterator[Path]:
    """Yield a temporary folder that replaces ``target`` when the block succeeds.

    If the block raises (or is interrupted: KeyboardInterrupt, or SIGTERM turned into one by
    the CLI), the temporary folder is removed and ``target`` is left as it was. An existing
    ``target`` is an error unless ``force`` is true, and even then only a folder swarmpc wrote
    is replaced (:func:`check_target`): the old folder is moved aside, the new one renamed
    into place and only then the old one deleted, so at every moment ``target`` is either the
    old complete folder or the new complete one. The final rename never replaces anything
    (:func:`swarmpc.io.noreplace.rename_noreplace`): a ``target`` that appeared while the block
    ran is kept and the commit fails. Signals are deferred during the commit and clean-up.

    Parameters
    ----------
    kind
        If given, :func:`write_marker` marks the new folder with it.

    Raises
    ------
    SwarmpcError
        If ``target`` may not be written (see :func:`check_target`), or appeared meanwhile.
    """
    target = Path(target)
    check_target(target, force, kind)
    tmp: Path | None = None
    committed = False
    try:
        # Created with signals deferred, so that once the folder exists `tmp` names it and
        # the clean-up below sees it (a signal right after mkdir would otherwise leak it).
        with _deferred_signals():
            try:
                target.parent.mkdir(parents=True, exist_ok=True)
                tmp = _make_temp_folder(target)
                if kind is not None:
                    write_marker(tmp, kind)
            except OSError as error:
                reason = error.strerror or type(error).__name__
                raise SwarmpcError(f"cannot create output folder {target}: {reason}") from None
        yield tmp
        with _deferred_signals():
            _commit(tmp, target, force)
            committed = True
    except BaseException as error:
        if committed and isinstance(error, KeyboardInterrupt):
            # The signal was deferred until the folder was complete: say so.
            error.swarmpc_kept = target  # type: ignore[attr-defined]
        if tmp is not None and not committed:
            with _deferred_signals():
                shutil.rmtree(tmp, ignore_errors=True)
        raise


def _commit(tmp: Path, target: Path, force: bool = False) -> None:
    """Rename ``tmp`` to ``target``; replace an existing ``target`` only with ``force``.

    The last rename never replaces: if another process created ``target`` meanwhile, it is
    kept and :class:`SwarmpcError` is raised (``tmp`` is left for the caller to remove).
    """
    appeared = SwarmpcError(
        f"output folder {target} was created by another process while this one was being "
        "written; it was left as it is"
    )
    if not (force and os.path.lexists(target)):
        try:
            rename_noreplace(tmp, target)
        except FileExistsError:
            raise appeared from None
        return
    # Still a folder swarmpc wrote, of the kind being written (the new folder's marker).
    check_target(target, force=True, kind=marker_kind(tmp))
    trash = target.parent / f".{target.name}.old-{secrets.token_hex(4)}"
    os.replace(target, trash)
    try:
        rename_noreplace(tmp, target)
    except FileExistsError:
        # Another process took the name between the two renames: keep both folders.
        raise SwarmpcError(
            f"output folder {target} was created by another process while it was being "
            f"replaced; the previous folder is kept as {trash}"
        ) from None
    except BaseException:
        os.replace(trash, target)
        raise
    shutil.rmtree(trash, ignore_errors=True)


def write_run(
    log_: SimulationLog,
    out: Path,
    force: bool = False,
    figure_writer: Callable[[Path], object] | None = None,
) -> Path:
    """Write the run folder ``out`` atomically and return its path.

    ``figure_writer(folder)``, if given, draws the figures into ``folder/figures`` (this layer
    draws nothing itself; :func:`swarmpc.write_run` passes
    :func:`swarmpc.viz.figures.write_run_figures`); without it the folder has no figures.
    Between files :func:`swarmpc.interrupts.check` is called, so a recorded signal stops the
    writing there.

    Raises
    ------
    SwarmpcError
        If the folder cannot be written (it must not exist unless ``force``, see
        :func:`check_target`). The finished simulation is not lost: it is saved to a rescue
        folder beside ``out`` (or in the system's temporary folder) and the message says
        where. Any other exception gets the same rescue and a note naming the folder.
        An ``out`` that can never name a folder (empty, ``.``, ``..``) is refused before
        anything is written (the caller still holds ``log_``).
    ArgumentTypeError
        If ``log_`` is not a :class:`SimulationLog` or ``out`` not a path.
    """
    check_argument("write_run", "log_", log_, SimulationLog, "a SimulationLog (from simulate)")
    check_argument("write_run", "out", out, (str, os.PathLike), "a path (str or os.PathLike)")
    out = Path(out)
    if out.name in ("", ".", ".."):
        raise SwarmpcError(
            f"write_run(): out={os.fspath(out)!r} names no folder to create; give the path of "
            "a new folder"
        )
    if figure_writer is not None and not callable(figure_writer):
        raise ArgumentTypeError("write_run", "figure_writer", figure_writer, "a callable or None")
    files: dict[str, str] | None = None
    try:
        files = run_files(log_)
        with atomic_folder(out, force=force, kind="run") as tmp:
            for name, text in files.items():
                interrupts.check()
                (tmp / name).write_text(text, encoding="utf-8")
            interrupts.check()
            if figure_writer is not None:
                figure_writer(tmp)
            interrupts.check()
    except Exception as error:
        from swarmpc.io.rescue import save_rescue

        rescue = save_rescue(log_, files, out)
        where = (
            f"the finished simulation was saved to {rescue[0]}"
            if rescue[0] is not None
            else f"the finished simulation could not be saved anywhere ({rescue[1]})"
        )
        if isinstance(error, OSError):
            reason = error.strerror or str(error)
            raise SwarmpcError(f"cannot write {out}: {reason}; {where}") from error
        if isinstance(error, SwarmpcError):
            raise SwarmpcError(f"{error}; {where}") from error
        error.add_note(where)
        raise
    log.info("wrote %s", out)
    return out
