"""The commands that draw or compose run folders: ``plot``, ``animate``, ``reproduce``, ``sweep``.
"""

from __future__ import annotations

import argparse
import os
import stat
import sys
import time
from pathlib import Path
from typing import Any

from swarmpc.cli.common import (
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_RUNS_FAILED,
    EXIT_TERMINATED,
    _check_interrupt,
    _progress,
    _Terminated,
)
from swarmpc.errors import SwarmpcError


def _writable_folder(folder: Path, what: str) -> None:
    """Refuse, before drawing, a ``folder`` to write in that is a file, a link or read-only."""
    if os.path.lexists(folder):
        if folder.is_symlink() or not folder.is_dir():
            raise SwarmpcError(f"{what} {folder} is not a folder (a file or a link is there)")
        if not os.access(folder, os.W_OK | os.X_OK):
            raise SwarmpcError(f"{what} {folder} is not writable")
    elif not os.access(folder.parent, os.W_OK | os.X_OK):
        raise SwarmpcError(f"cannot create {what} {folder}: {folder.parent} is not writable")


def _cmd_plot(args: argparse.Namespace) -> int:
    from swarmpc.io.read import RunData
    from swarmpc.viz.figures import save_run_figures

    run = RunData.load(args.folder)
    where = args.folder / "figures"
    _writable_folder(where, "figures folder")
    _check_interrupt("nothing was written")
    try:
        paths = save_run_figures(run, args.folder)
    except KeyboardInterrupt as exc:
        exc.swarmpc_outcome = f"the figures in {where} may be partly redrawn"  # type: ignore[attr-defined]
        raise
    except OSError as error:
        reason = error.strerror or str(error)
        raise SwarmpcError(f"cannot write the figures in {where}: {reason}") from None
    print(f"wrote {len(paths)} figures to {args.folder / 'figures'}")
    return EXIT_OK


def _cmd_animate(args: argparse.Namespace) -> int:
    from swarmpc.io.read import RunData
    from swarmpc.viz.animate import check_animation_path, write_animation

    out = args.out or args.folder / "formation.gif"
    if os.path.lexists(out) and not (out.is_symlink() or stat.S_ISREG(os.stat(out).st_mode)):
        # Not even opened: a FIFO would block, a device never end.
        raise SwarmpcError(f"animation {out} is not a regular file; it was left untouched")
    check_animation_path(out, force=args.force)  # before rendering: exits 2 on a bad --out
    run = RunData.load(args.folder)
    try:
        write_animation(run, out, fps=args.fps, follow=args.follow, force=args.force)
    except OSError as error:
        reason = error.strerror or str(error)
        raise SwarmpcError(f"cannot write the animation {out}: {reason}") from None
    _check_interrupt(f"{out} is complete (the signal came after it was written)")
    print(f"wrote {out}")
    return EXIT_OK


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from swarmpc.report.context import command_line
    from swarmpc.report.reproduce import reproduce

    t0 = time.perf_counter()
    report = reproduce(
        args.out,
        force=args.force,
        only=args.only,
        overrides=args.set,
        jobs=args.jobs,
        threads=args.threads,
        show_progress=not args.quiet,
        seeds=args.seeds,
        command=command_line(),
        robustness=args.robustness,
    )
    print(report.terminal_table)
    print(f"report: {report.markdown} and {report.html} ({time.perf_counter() - t0:.1f} s)")
    return EXIT_OK


class _SweepProgress:
    """A tqdm bar on a terminal; on a pipe or file, one plain line per finished run."""

    def __init__(self, enabled: bool) -> None:
        self.enabled, self.t0 = enabled, time.perf_counter()
        self.bar: Any = None

    def __call__(self, done: int, total: int, failed: int) -> None:
        if not self.enabled or total == 0:
            return
        if sys.stderr.isatty():
            if self.bar is None:
                self.bar = _progress(True, total, "sweep")
                self.bar.unit = "run"
            self.bar.n = done
            self.bar.set_postfix_str(f"{failed} failed" if failed else "", refresh=True)
        elif done:
            elapsed = time.perf_counter() - self.t0
            eta = elapsed / done * (total - done)
            print(
                f"sweep: {done}/{total} runs, {failed} failed, "
                f"{elapsed:.0f} s elapsed, eta {eta:.0f} s",
                file=sys.stderr,
            )

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _cmd_sweep(args: argparse.Namespace) -> int:
    from swarmpc.report.sweep import load_sweep
    from swarmpc.report.sweep_backends import run_sweep

    spec = load_sweep(args.sweep)
    if args.address and args.backend != "ray":
        raise SwarmpcError("--address: only used with --backend ray")
    progress = _SweepProgress(not args.quiet)
    try:
        result = run_sweep(
            spec,
            args.out,
            backend=args.backend,
            workers=args.workers,
            address=args.address,
            figures=args.figures,
            overrides=args.set,
            on_progress=progress,
            force=args.force,
        )
    except KeyboardInterrupt as exc:
        progress.close()
        term = isinstance(exc, _Terminated)
        print(
            f"{'terminated' if term else 'interrupted'}; finished runs are kept in {args.out} "
            "(rerun the sweep to resume)",
            file=sys.stderr,
        )
        return EXIT_TERMINATED if term else EXIT_INTERRUPTED
    finally:
        progress.close()
    redone = f" ({result.redone} of them redone: other settings)" if result.redone else ""
    print(
        f"{result.total} runs: {result.skipped} already finished, {result.ran} run now"
        f"{redone}, {result.failed} failed"
    )
    print(f"runs: {args.out / 'runs.csv'}; report: {result.markdown} and {result.html}")
    if result.failed:
        print(
            f"WARNING: {result.failed} of {result.total} runs failed (their errors are in "
            "runs.csv); rerun the sweep to retry them",
            file=sys.stderr,
        )
        return EXIT_RUNS_FAILED
    return EXIT_OK


def _cmd_compare(args: argparse.Namespace) -> int:
    from swarmpc.report.compare_runs import compare_runs

    result = compare_runs(args.runs, args.out, force=args.force)
    print(f"wrote {len(result.figures)} figures, {result.markdown.name} and {result.csv.name} "
          f"to {args.out}")  # fmt: skip
    print(result.markdown.read_text(encoding="utf-8").split("\n\nFigures")[0])
    return EXIT_OK


def _cmd_export(args: argparse.Namespace) -> int:
    from swarmpc.io.frames import export_parquet

    if not args.parquet:
        raise SwarmpcError("export: choose a format: --parquet")
    paths = export_parquet(args.folder, args.out)
    print(f"wrote {len(paths)} Parquet files to {paths[0].parent}")
    return EXIT_OK
