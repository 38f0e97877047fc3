"""What the CLI modules share: exit codes, the argument-error parser, progress and interrupts."""

from __future__ import annotations

import argparse
from typing import Any

from swarmpc import interrupts
from swarmpc.errors import SwarmpcError

EXIT_OK, EXIT_INTERNAL, EXIT_INPUT, EXIT_INTERRUPTED, EXIT_TERMINATED = 0, 1, 2, 130, 143
EXIT_TOLERANCE = 3  # `run --strict`: the run ended outside its tolerances
EXIT_RUNS_FAILED = 4  # `sweep`: every run was tried and at least one failed (see runs.csv)
# Commands during which SIGINT/SIGTERM only set a flag, acted on at safe points;
# `reproduce` keeps the exceptions, which stop its worker pool promptly (with one job it
# records them itself: swarmpc.report.reproduce).
_FLAGGED = ("run", "validate", "scenarios", "plot", "animate", "init")

# A message longer than this is cut: a hostile scenario must not flood the terminal.
_MAX_MESSAGE_LINES, _MAX_LINE_CHARS = 3, 300


class _ArgumentError(SwarmpcError):
    pass


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        raise _ArgumentError(f"{self.prog}: {message}")


class _Terminated(KeyboardInterrupt):
    """SIGTERM, turned into an exception so that it takes the same clean path as Ctrl-C."""


def _progress(enabled: bool, total: int, desc: str) -> Any:
    # A bar on a terminal; without one (a log, CI) a few plain lines instead.
    from swarmpc.io.progress_text import progress_reporter

    return progress_reporter(enabled, total, desc)


def _step_done(bar: Any) -> None:
    bar.update(1)
    interrupts.check()  # the simulation loop's safe point


def _check_interrupt(outcome: str) -> None:
    """:func:`interrupts.check`, with ``outcome`` (what is on disk) for the message."""
    try:
        interrupts.check()
    except KeyboardInterrupt as exc:
        exc.swarmpc_outcome = outcome  # type: ignore[attr-defined]
        raise
