"""Where a sweep's runs execute: a local process pool or a Ray cluster, behind one interface.

A backend takes the pending :class:`~swarmpc.report.sweep.RunTask` list and yields one
:class:`~swarmpc.report.sweep.RunOutcome` per task as tasks finish; :func:`run_sweep` turns outcomes
into run folders, ``runs.csv`` rows and the report. Both backends run the same function
(:func:`swarmpc.report.sweep.execute_task`) with one kernel thread per worker, so the rows are the
same whichever ran them (timing columns aside).
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, wait
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

from swarmpc.errors import SwarmpcError
from swarmpc.io.folders import check_inside
from swarmpc.report.names import BACKENDS
from swarmpc.report.sweep import RunOutcome, RunTask, SweepSpec, plan_tasks
from swarmpc.report.sweep_folder import (
    STAMP,
    RunsTable,
    fingerprint_tasks,
    open_sweep_folder,
    remove_temporaries,
    stamp_text,
    verify_run,
)
from swarmpc.report.worker_pool import guarded_pool, stop_pool

__all__ = ["BACKENDS", "Backend", "SweepResult", "execute_task", "make_backend", "run_sweep"]

log = logging.getLogger(__name__)

# The files of a run folder a remote worker may return (io.write.run_files' names).
RUN_FILE_NAMES = frozenset(
    ("scenario.toml", "trajectory.csv", "reference.csv", "centre.csv", "links.csv",
     "traces.csv", "summary.json")
)  # fmt: skip


# --- executing one run (called in worker processes) --------------------------------------------


def execute_task(task: RunTask, runs_dir: str | None, figures: bool) -> RunOutcome:
    """Run one task. With ``runs_dir`` the folder is written there; without, the files are
    returned (for a cluster whose workers do not share the driver's disk).

    Any failure of the run (a bad override, an exception in the simulation) is returned as a
    failed outcome with its message; interrupts propagate.
    """
    from swarmpc.config.load import load_scenario
    from swarmpc.io.write import run_files, write_run
    from swarmpc.sim.loop import simulate
    from swarmpc.viz.figures import write_run_figures

    def finish(folder: Path) -> None:  # in the temporary folder, before it is committed
        (folder / STAMP).write_text(stamp_text(task), encoding="utf-8")
        if figures:
            write_run_figures(folder)

    try:
        scenario = load_scenario(task.scenario, task.overrides)
        if runs_dir is not None:  # before hours of simulation, not after
            check_inside(Path(runs_dir), Path(runs_dir) / task.key, "run folder")
        result = simulate(scenario)
        if runs_dir is None:
            return RunOutcome(task.key, True, files=run_files(result))
        write_run(result, Path(runs_dir) / task.key, force=True, figure_writer=finish)
    except Exception as error:  # recorded in runs.csv; one bad run must not stop the sweep
        text = str(error) if isinstance(error, SwarmpcError) else f"{type(error).__name__}: {error}"
        log.warning("run %s failed: %s", task.key, text)
        return RunOutcome(task.key, False, error=" ".join(text.split())[:500])
    return RunOutcome(task.key, True)


def write_returned_files(
    outcome: RunOutcome, task: RunTask, runs_dir: Path, figures: bool
) -> None:
    """Write a run folder from the files a remote worker returned (atomically)."""
    from swarmpc.io.write import atomic_folder

    assert outcome.files is not None
    check_inside(runs_dir, runs_dir / task.key, "run folder")
    with atomic_folder(runs_dir / task.key, force=True, kind="run") as tmp:
        for name, text in outcome.files.items():
            if name not in RUN_FILE_NAMES:  # a name from elsewhere never becomes a path
                raise SwarmpcError(f"run {task.key}: unexpected file {name!r} returned")
            (tmp / name).write_text(text, encoding="utf-8")
        (tmp / STAMP).write_text(stamp_text(task), encoding="utf-8")
        if figures:
            from swarmpc.io.read import RunData
            from swarmpc.viz.figures import save_run_figures

            save_run_figures(RunData.load(tmp), tmp)


class Backend(Protocol):
    """Runs tasks somewhere and yields their outcomes in completion order."""

    def run(self, tasks: Sequence[RunTask], runs_dir: Path, figures: bool) -> Iterator[RunOutcome]:
        """Yield one outcome per task; an outcome with ``files`` is written by the caller."""
        ...

    def close(self) -> None:
        """Cancel what has not started, stop the workers (also after an interrupt)."""
        ...


class ProcessBackend:
    """A local pool of ``workers`` guarded processes, one kernel thread each
    (:func:`~swarmpc.report.worker_pool.guarded_pool`: they die with the sweep)."""

    def __init__(self, workers: int) -> None:
        self.workers = workers
        self._futures: list[Future[RunOutcome]] = []
        self._pool = guarded_pool(workers, threads=1)

    def run(self, tasks: Sequence[RunTask], runs_dir: Path, figures: bool) -> Iterator[RunOutcome]:
        futures: dict[Future[RunOutcome], RunTask] = {
            self._pool.submit(execute_task, t, str(runs_dir), figures): t for t in tasks
        }
        self._futures = list(futures)
        remaining = set(futures)
        while remaining:
            done, remaining = wait(remaining, return_when=FIRST_COMPLETED)
            for future in sorted(done, key=lambda f: futures[f].key):
                task = futures[future]
                try:
                    yield future.result()
                except Exception as error:  # the worker died (killed, out of memory)
                    yield RunOutcome(task.key, False, error=f"worker failed: {error!r}"[:500])

    def close(self) -> None:
        # Unfinished runs are abandoned: their temporary folders are removed on the next start.
        stop_pool(self._pool, finished=all(f.done() for f in self._futures))
        self._futures = []


def _ray_task(task: RunTask) -> RunOutcome:
    from swarmpc.cost.kernel import set_kernel_threads

    set_kernel_threads(1)
    # The files come back to the driver, so workers need no disk shared with it.
    return execute_task(task, None, False)


class RayBackend:
    """Tasks on a Ray cluster: ``address`` joins one (``auto``: the one this node belongs to),
    without it a local cluster of ``workers`` CPUs is started and stopped again by :meth:`close`.

    ``in_flight`` caps the tasks submitted at once (on a joined cluster: ``--workers``, so a
    sweep can leave part of a shared cluster free); None submits them all and lets Ray queue.
    """

    def __init__(self, workers: int, address: str | None, in_flight: int | None = None) -> None:
        self._in_flight = in_flight
        try:
            import ray
        except ImportError:
            raise SwarmpcError(
                "--backend ray: the 'ray' package is not installed; "
                "install it with pip install 'swarmpc[ray]'"
            ) from None
        self._ray = ray
        common: dict[str, Any] = {"logging_level": logging.WARNING, "log_to_driver": False}
        try:
            if address:
                ray.init(address=address, **common)
            else:
                ray.init(num_cpus=workers, include_dashboard=False, **common)
        except ConnectionError as error:
            raise SwarmpcError(
                f"--address {address}: cannot join a Ray cluster ({error})"
            ) from None
        self._remote = ray.remote(num_cpus=1, max_retries=0)(_ray_task)
        self._refs: dict[Any, RunTask] = {}

    def run(self, tasks: Sequence[RunTask], runs_dir: Path, figures: bool) -> Iterator[RunOutcome]:
        ray = self._ray
        queue = list(tasks)
        limit = self._in_flight or len(queue)
        self._refs = {}
        while queue or self._refs:
            while queue and len(self._refs) < limit:
                task = queue.pop(0)
                self._refs[self._remote.remote(task)] = task
            ready, _ = ray.wait(list(self._refs), num_returns=1)
            for ref in ready:
                task = self._refs.pop(ref)
                try:
                    yield ray.get(ref)
                except Exception as error:  # the worker died or the task raised in Ray itself
                    yield RunOutcome(task.key, False, error=f"ray task failed: {error}"[:500])

    def close(self) -> None:
        for ref in self._refs:
            try:
                self._ray.cancel(ref, force=True)
            except Exception as error:  # already finished or its worker gone
                log.debug("cancel: %s", error)
        self._refs = {}
        self._ray.shutdown()


def make_backend(
    name: str, workers: int, address: str | None = None, in_flight: int | None = None
) -> Backend:
    """The backend called ``name`` (see :data:`BACKENDS`); ``in_flight`` see :class:`RayBackend`."""
    if name == "process":
        if address:
            raise SwarmpcError("--address: only used with --backend ray")
        return ProcessBackend(workers)
    if name == "ray":
        return RayBackend(workers, address, in_flight)
    raise SwarmpcError(f"--backend {name!r}: expected one of {', '.join(BACKENDS)}")


@dataclass(frozen=True)
class SweepResult:
    """Counts and paths of a finished sweep (``redone``: finished runs of other settings that
    ``force`` ran again)."""

    folder: Path
    total: int
    skipped: int
    ran: int
    failed: int
    markdown: Path | None
    html: Path | None
    redone: int = 0


def _verified(
    outcome: RunOutcome, task: RunTask, runs_dir: Path, figures: bool
) -> tuple[str, str, dict[str, Any]]:
    """A backend's outcome as a row: a run counts as ok only once its folder verifies."""
    if not outcome.ok:
        return "failed", outcome.error, {}
    try:
        if outcome.files is not None:
            write_returned_files(outcome, task, runs_dir, figures)
    except (SwarmpcError, OSError) as error:
        return "failed", f"cannot write the run folder: {error}"[:500], {}
    verdict, reason, metrics = verify_run(runs_dir / task.key, task)
    if verdict != "ok":
        return "failed", f"the run folder does not verify: {reason}"[:500], {}
    return "ok", "", metrics


def run_sweep(
    spec: SweepSpec,
    out: Path,
    backend: str = "process",
    workers: int | None = None,
    address: str | None = None,
    figures: bool = False,
    overrides: Sequence[str] = (),
    on_progress: Callable[[int, int, int], None] | None = None,
    report: bool = True,
    force: bool = False,
) -> SweepResult:
    """Run every unfinished run of ``spec`` into ``out`` and write ``runs.csv`` and the report.

    Parameters
    ----------
    out
        Sweep folder; created (whole or not at all), or reopened to resume (finished runs that
        verify are skipped). Locked while the sweep runs: a second sweep into it is refused.
    workers
        Worker processes or Ray CPUs (default: the cores of this machine).
    overrides
        ``--set`` overrides applied to every run.
    on_progress
        Called as ``(finished, to_run, failed)`` after each run (and once at the start).
    force
        Resume a folder made with other settings (another fingerprint, see
        :mod:`swarmpc.report.sweep_folder`): runs that still match are kept, others redone.

    Raises
    ------
    SwarmpcError
        If ``out`` is not a sweep folder, is locked by another sweep, or (without ``force``)
        holds runs of other settings.

    An interrupt (KeyboardInterrupt) cancels pending runs, stops the workers and propagates;
    finished runs and ``runs.csv`` stay.
    """
    out = Path(out)
    tasks, fingerprint = fingerprint_tasks(plan_tasks(spec, overrides))
    runs_dir = out / "runs"
    lock, verdicts = open_sweep_folder(out, tasks, fingerprint, force)
    try:
        grid_values = {c.name: dict(c.values) for c in spec.cases}
        results: dict[str, tuple[str, str, dict[str, Any]]] = {}
        todo: list[RunTask] = []
        redone = 0
        for task in tasks:
            verdict, reason, metrics = verdicts[task.key]
            if verdict == "ok":
                results[task.key] = ("ok", "", metrics)
            else:
                if verdict == "broken":
                    log.warning("run %s is run again: %s", task.key, reason)
                redone += verdict == "stale"
                todo.append(task)
        table = RunsTable(out / "runs.csv", tasks, grid_values, spec.grid_keys, results)
        table.rebuild()
        failed = _execute(todo, runs_dir, figures, backend, workers, address, results, table,
                          on_progress)  # fmt: skip
        table.rebuild()
        md = html = None
        if report:
            from swarmpc.report.sweep_report import write_sweep_report

            md, html = write_sweep_report(out, spec, tasks, results)
    finally:
        lock.release()
    return SweepResult(
        out, len(tasks), len(tasks) - len(todo), len(todo), failed, md, html, redone
    )


def _execute(
    todo: Sequence[RunTask],
    runs_dir: Path,
    figures: bool,
    backend: str,
    workers: int | None,
    address: str | None,
    results: dict[str, tuple[str, str, dict[str, Any]]],
    table: RunsTable,
    on_progress: Callable[[int, int, int], None] | None,
) -> int:
    """Run ``todo``, recording each outcome in ``results`` and ``table``; the failed count."""
    failed = 0
    if on_progress is not None:
        on_progress(0, len(todo), 0)
    if not todo:
        return 0
    by_key = {t.key: t for t in todo}
    n = max(1, min(workers or os.cpu_count() or 1, len(todo)))
    # On a joined cluster the cluster's CPUs set the pace; --workers, if given, caps it.
    runner = make_backend(backend, n, address, workers if address else None)
    try:
        for done, outcome in enumerate(runner.run(todo, runs_dir, figures), start=1):
            task = by_key[outcome.key]
            results[task.key] = _verified(outcome, task, runs_dir, figures)
            failed += results[task.key][0] != "ok"
            table.append(task)
            if on_progress is not None:
                on_progress(done, len(todo), failed)
    finally:
        runner.close()
        # Runs the stopped workers left half-written (after Ctrl-C): nothing to keep.
        remove_temporaries(runs_dir)
    return failed
