"""``swarmpc reproduce``: run every paper example and write a report with our numbers beside the
paper's (docs/results.md lists the statements checked).

Runs go to ``OUT/runs/<run>``; comparison figures to ``OUT/figures``; the report to
``OUT/report.md`` and ``OUT/report.html``. The whole folder is assembled under a temporary name
and renamed into place at the end.
"""

from __future__ import annotations

import contextlib
import logging
import multiprocessing
import os
import signal
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from swarmpc import __version__, interrupts
from swarmpc.config.catalog import resolve_scenario_path
from swarmpc.io.progress_text import progress_reporter
from swarmpc.io.write import atomic_folder
from swarmpc.report.context import context_lines
from swarmpc.report.document import Table, write_report
from swarmpc.report.run_folders import load_summaries, seed_label
from swarmpc.report.targets import TARGET_HEADERS, targets_rows

__all__ = ["RUNS", "ReproduceReport", "RunSpec", "reproduce"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class RunSpec:
    """One run of the reproduction: a shipped scenario plus overrides."""

    label: str
    scenario: str
    overrides: tuple[str, ...] = ()


UNTRIGGERED = ("trigger.enabled=false",)
RUNS: tuple[RunSpec, ...] = (
    RunSpec("example1-cgwo", "example1-circle-cgwo-v1"),
    RunSpec("example1-pso", "example1-circle-pso-v1"),
    RunSpec("example2-case-a", "example2-circle-case-a-v1"),
    RunSpec("example2-case-b", "example2-circle-case-b-v1"),
    RunSpec("example2-case-c", "example2-circle-case-c-v1"),
    RunSpec("example2-case-d", "example2-circle-case-d-v1"),
    # Without triggering, Cases C and D are the same run as Case A (their thresholds are unused),
    # so only A and B are run untriggered.
    RunSpec("example2-case-a-untriggered", "example2-circle-case-a-v1", UNTRIGGERED),
    RunSpec("example2-case-b-untriggered", "example2-circle-case-b-v1", UNTRIGGERED),
    RunSpec("example3", "example3-line-nofly-v1"),
    RunSpec("example3-untriggered", "example3-line-nofly-v1", UNTRIGGERED),
)


@dataclass(frozen=True)
class ReproduceReport:
    """Where the report went and the terminal summary table."""

    folder: Path
    markdown: Path
    html: Path
    terminal_table: str


def _run_one(
    spec: RunSpec,
    folder: Path,
    overrides: Sequence[str],
    seed: int | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> tuple[str, float]:
    # Top-level function: executed in worker processes. With a seed (reproduce --seeds K > 1)
    # the run folder is <label>-s<seed>; ``progress`` goes to the simulation loop.
    from swarmpc.config.load import load_scenario
    from swarmpc.io.write import write_run
    from swarmpc.sim.loop import simulate
    from swarmpc.viz.figures import write_run_figures

    extra = () if seed is None else (f"simulation.seed={seed}",)
    scenario = load_scenario(
        resolve_scenario_path(spec.scenario), [*spec.overrides, *overrides, *extra]
    )
    result = simulate(scenario, progress)
    name = seed_label(spec.label, seed)
    # Over several seeds the report draws the per-run figures of seed 0 only; the other
    # folders skip them (`swarmpc plot FOLDER` draws them from the folder alone).
    write_run(result, folder / name, figure_writer=None if seed else write_run_figures)
    return name, result.wall_time_s


def _safe_point(step: int, steps: int) -> None:
    interrupts.check()


def _worker_init(threads: int) -> None:
    # Interrupts are the parent's business: it stops the workers (SIGTERM, which must kill a
    # worker at once and silently) and then cleans up.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    from swarmpc.cost.kernel import set_kernel_threads

    set_kernel_threads(threads)


def _select(only: Sequence[str]) -> list[RunSpec]:
    from swarmpc.errors import SwarmpcError

    if not only:
        return list(RUNS)
    chosen = [r for r in RUNS if any(o in r.label for o in only)]
    if not chosen:
        raise SwarmpcError(
            f"--only {list(only)}: matches no run, expected part of one of "
            f"{', '.join(r.label for r in RUNS)}"
        )
    return chosen


def reproduce(
    out: Path,
    force: bool = False,
    only: Sequence[str] = (),
    overrides: Sequence[str] = (),
    jobs: int | None = None,
    threads: int | None = None,
    show_progress: bool = False,
    on_run_done: Callable[[str], None] | None = None,
    seeds: int = 1,
    command: str | None = None,
    robustness: bool = False,
) -> ReproduceReport:
    """Run the paper examples and write ``report.md`` / ``report.html`` into ``out``.

    Parameters
    ----------
    out
        Report folder; must not exist unless ``force``.
    only
        Substrings selecting runs by label (all runs when empty).
    overrides
        ``--set`` overrides applied to every run (e.g. ``simulation.steps=40`` for a quick look).
    jobs
        Worker processes (default: the number of cores). Results do not depend on it.
    threads
        Threads of the compiled cost kernel in each worker (default: the cores shared out
        among the workers, at least 1). Results do not depend on it.
    seeds
        K: with K > 1 every run is repeated with ``simulation.seed`` 0..K-1 into
        ``runs/<label>-s<seed>`` and each claim is stated as a fraction of seeds.
    show_progress
        Progress on stderr: a bar on a terminal, a few plain lines elsewhere (a log).
    command
        The command line that asked for the report, shown in its context block.
    robustness
        Add the robustness section (:mod:`swarmpc.report.robustness`): the examples on a
        JSBSim aircraft and in wind with noisy sensing, over the same K seeds, into
        ``runs/robustness/`` (in this process, after the paper's runs).
    """
    started = time.perf_counter()
    specs = _select(only)
    if seeds < 1:
        from swarmpc.errors import SwarmpcError

        raise SwarmpcError(f"--seeds {seeds}: expected an integer >= 1")
    items = [(s, None if seeds == 1 else k) for s in specs for k in range(seeds)]
    # Validate every scenario before starting any work: a bad override fails fast.
    from swarmpc.config.load import load_scenario

    scenario_seeds = set()
    for spec in specs:
        checked = load_scenario(resolve_scenario_path(spec.scenario), [*spec.overrides, *overrides])
        scenario_seeds.add(checked.simulation.seed)
    cores = os.cpu_count() or 1
    jobs = max(1, min(jobs or cores, len(items)))
    per_worker = max(1, threads or cores // jobs)
    out = Path(out)
    # In this process, a signal is only recorded and acted on at safe points (every step,
    # between runs, before the commit): raised at once it could land in a callback of numba's
    # compiler and be printed and lost. A pool's parent keeps the exceptions, which stop it.
    in_process = jobs == 1
    guard = interrupts.flag_signals() if in_process else contextlib.nullcontext()
    with atomic_folder(out, force=force, kind="reproduce") as tmp, guard:
        runs_dir = tmp / "runs"
        runs_dir.mkdir()
        bar = progress_reporter(show_progress, len(items), "paper examples", unit="run")
        walls: dict[str, float] = {}
        try:
            if jobs == 1:
                if threads is not None:  # in this process: only when asked for
                    from swarmpc.cost.kernel import set_kernel_threads

                    set_kernel_threads(threads)
                for spec, seed in items:
                    label, wall = _run_one(spec, runs_dir, overrides, seed, _safe_point)
                    walls[label] = wall
                    bar.update(1)
                    interrupts.check()
            else:
                pool = multiprocessing.get_context().Pool(
                    jobs, initializer=_worker_init, initargs=(per_worker,)
                )
                try:
                    pending = [
                        pool.apply_async(_run_one, (s, runs_dir, overrides, k)) for s, k in items
                    ]
                    for result in pending:
                        label, wall = result.get()
                        walls[label] = wall
                        bar.update(1)
                        if on_run_done is not None:
                            on_run_done(label)
                finally:
                    # Stop every worker before atomic_folder removes the folder they write in
                    # (Ctrl-C, SIGTERM or a failed run); after a success this only reaps them.
                    pool.terminate()
                    pool.join()
        finally:
            bar.close()
        # Imported here: the figures (matplotlib) load only once the runs are done.
        from swarmpc.report.sections import build_sections

        sections, table = build_sections(tmp, [s.label for s in specs], walls, seeds)
        if robustness:
            from swarmpc.report.robustness import robustness_section
            from swarmpc.viz.plant import save_plant_tracking

            section = robustness_section(
                runs_dir / "robustness", seeds, overrides, save_plant_tracking, on_run_done
            )
            sections = [*sections, section]
        used = sorted(scenario_seeds) if seeds == 1 else list(range(seeds))
        context = context_lines(
            __version__,
            used,
            time.perf_counter() - started,
            command,
            len(items),
            jobs,
        )
        intro = _INTRO + "\n\n" + "\n".join(context)
        md, html = write_report(
            tmp, "swarmpc: reproduction of the paper's examples", sections, intro_md=intro
        )
        interrupts.check()  # the last safe point before the folder is committed
    return ReproduceReport(out, out / md.name, out / html.name, table)


_INTRO = (
    "Wang, Zhang, Cai, Zhao and Wu, *Multi-UAV coordination control by chaotic grey wolf "
    "optimization based distributed MPC with event-triggered strategy*, Chinese Journal of "
    "Aeronautics 33(11), 2020. Every number below was measured by this run; the paper's "
    "values are quoted from its text (the copy we worked from had lost its tables and some "
    "equations; docs/method.md states what we reconstructed). Each run's folder under `runs/` "
    "holds its resolved scenario, CSV logs, `summary.json` and figures."
)


__all__ += ["TARGET_HEADERS", "Table", "load_summaries", "targets_rows"]
