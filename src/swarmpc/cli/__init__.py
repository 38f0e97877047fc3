"""Command-line front end: ``swarmpc run | agent | sweep | reproduce | plot | animate | ...``.

The CLI owns the terminal: progress on stderr, a short summary at the end. Input errors exit with
code 2 and a one-to-three line message; internal errors exit with 1 (``--debug`` shows the
traceback); ``run --strict`` exits with 3 when the run ended outside its tolerances (each is
printed as a ``WARNING:`` line either way); Ctrl-C exits with 130 and SIGTERM with 143 after one
line. ``init FILE`` writes a commented template scenario. An interrupted run leaves its output
folder complete or absent (see :func:`swarmpc.io.write.atomic_folder`).
"""

from __future__ import annotations

import contextlib
import gc
import logging
import os
import signal
import sys
import threading
import traceback
from collections.abc import Iterator, Sequence
from types import FrameType

from swarmpc import interrupts
from swarmpc.cli import run_commands
from swarmpc.cli.common import (
    _FLAGGED,
    _MAX_LINE_CHARS,
    _MAX_MESSAGE_LINES,
    EXIT_INPUT,
    EXIT_INTERNAL,
    EXIT_INTERRUPTED,
    EXIT_TERMINATED,
    _check_interrupt,
    _Terminated,
)
from swarmpc.cli.common import EXIT_OK as EXIT_OK
from swarmpc.cli.common import EXIT_TOLERANCE as EXIT_TOLERANCE
from swarmpc.cli.numba_start import skip_numba_blas_probe
from swarmpc.cli.output_commands import (
    _cmd_animate,
    _cmd_compare,
    _cmd_export,
    _cmd_plot,
    _cmd_reproduce,
    _cmd_sweep,
)
from swarmpc.cli.parser import _parser
from swarmpc.cli.run_commands import _cmd_agent, _cmd_init, _cmd_run, _cmd_scenarios, _cmd_validate
from swarmpc.errors import SwarmpcError

__all__ = ["entry_point", "main"]


COMMANDS = {
    "run": _cmd_run,
    "agent": _cmd_agent,
    "validate": _cmd_validate,
    "init": _cmd_init,
    "scenarios": _cmd_scenarios,
    "plot": _cmd_plot,
    "animate": _cmd_animate,
    "reproduce": _cmd_reproduce,
    "sweep": _cmd_sweep,
    "compare": _cmd_compare,
    "export": _cmd_export,
}


def _short(text: str) -> str:
    """``text`` cut to at most three lines of at most 300 characters each."""
    lines = text.splitlines() or [""]
    if len(lines) > _MAX_MESSAGE_LINES:
        lines = [*lines[: _MAX_MESSAGE_LINES - 1], lines[_MAX_MESSAGE_LINES - 1] + " ..."]
    return "\n".join(
        line if len(line) <= _MAX_LINE_CHARS else line[: _MAX_LINE_CHARS - 3] + "..."
        for line in lines
    )


def _raise_terminated(signum: int, frame: FrameType | None) -> None:
    raise _Terminated


@contextlib.contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    """While inside, SIGTERM raises :class:`_Terminated` (a KeyboardInterrupt).

    Python's default SIGTERM action kills the process at once, which would leave a
    half-written temporary folder behind; as an exception it unwinds through the same
    clean-up as Ctrl-C. Signal handlers can only be set from the main thread, so elsewhere
    (e.g. ``main`` called from a worker thread) nothing changes.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL if previous is None else previous)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit code (never raises for user errors).

    Exit codes: 0 success; 1 internal error (a short message, or the traceback with
    ``--debug``); 2 input error (a one-to-three line message); 130 interrupted by Ctrl-C
    (SIGINT), 143 by SIGTERM.
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    try:
        with _sigterm_as_interrupt():
            args = _parser().parse_args(argv)
            if args.command not in _FLAGGED:
                return COMMANDS[args.command](args)
            with interrupts.flag_signals():
                code = COMMANDS[args.command](args)
                _check_interrupt("the command had finished: its output is complete")
                return code
    except SwarmpcError as exc:
        print(_short(f"error: {exc}"), file=sys.stderr)
        return EXIT_INPUT
    except KeyboardInterrupt as exc:
        term = isinstance(exc, _Terminated) or getattr(exc, "signum", None) == signal.SIGTERM
        kept = getattr(exc, "swarmpc_kept", None)
        outcome = getattr(exc, "swarmpc_outcome", None) or (
            f"the results folder {kept} is complete (the signal came after it was written)"
            if kept is not None
            else "no partial results were kept"
        )
        print(f"{'terminated' if term else 'interrupted'}; {outcome}", file=sys.stderr)
        return EXIT_TERMINATED if term else EXIT_INTERRUPTED
    except BrokenPipeError:
        # The reader of stdout went away (`swarmpc scenarios | head -1`): nothing to report.
        # Point stdout at devnull so that flushing it at exit does not fail again.
        with contextlib.suppress(OSError, ValueError):  # stdout may have no file descriptor
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_INTERNAL
    except MemoryError as exc:
        # Sizes come from the scenario (steps, horizon, population), so this is an input error.
        print(
            _short(
                f"error: out of memory ({exc or 'MemoryError'}); reduce simulation.steps, "
                "mpc.horizon or solver.population"
            ),
            file=sys.stderr,
        )
        return EXIT_INPUT
    except SystemExit as exc:  # --help and --version
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    except Exception as exc:
        if debug:
            traceback.print_exc(file=sys.stderr)
        else:
            text = f"internal error: {type(exc).__name__}: {exc}"
            notes = "".join(f"; {note}" for note in getattr(exc, "__notes__", ()))
            text = _short(text) + " (rerun with --debug for the traceback)" + notes
            print(text, file=sys.stderr)
        return EXIT_INTERNAL


def entry_point() -> None:
    """Console-script entry point."""
    # This process is the CLI's: numba's start without scipy, and the collector leaves what the
    # start made out of its later passes (see run_commands._progress_freezing).
    skip_numba_blas_probe()
    run_commands.FREEZE_AFTER_START = True
    code = main()
    if threading.current_thread() is threading.main_thread():
        # Everything is done and reported: a signal while the interpreter shuts down must not
        # turn a finished command into a traceback or a kill by signal.
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, signal.SIG_IGN)
    if code in (EXIT_INTERRUPTED, EXIT_TERMINATED):
        # Everything was cleaned up on the way out of `main`. An interrupt that landed inside
        # a compiler callback can leave the interpreter's shutdown to crash (seen: SIGSEGV or
        # death by SIGINT after `reproduce` was interrupted), so the exit code would lie.
        for stream in (sys.stdout, sys.stderr):
            with contextlib.suppress(OSError, ValueError):
                stream.flush()
        logging.shutdown()
        os._exit(code)
    # The command is done and its output written. Shutting down, the interpreter would walk
    # every object (numba's compiler state is 100 000 of them) in its last garbage
    # collections: 0.2-0.3 s after every run. Frozen objects are left out of those passes;
    # exit handlers still run and the memory goes back to the system all the same.
    gc.freeze()
    sys.exit(code)
