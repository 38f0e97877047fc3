"""Command-line front end: ``swarmpc run | agent | sweep | reproduce | plot | animate | ...``.

The CLI owns the terminal: progress on stderr, a short summary at the end. Input errors exit with
code 2 and a one-to-three line message; internal errors exit with 1 (``--debug`` shows the
traceback); ``run --strict`` exits with 3 when the run ended outside its tolerances (each is
printed as a ``WARNING:`` line either way); Ctrl-C exits with 130 and SIGTERM with 143 after one
line. ``init FILE`` writes a commented template scenario. An interrupted run leaves its output
folder complete or absent (see :func:`swarmpc.io.write.atomic_folder`).
"""

from __future__ import annotations

import argparse
import contextlib
import logging
import os
import signal
import sys
import threading
import time
import traceback
from collections.abc import Iterator, Sequence
from pathlib import Path
from types import FrameType
from typing import Any

from swarmpc import __version__, interrupts
from swarmpc.errors import SwarmpcError

__all__ = ["entry_point", "main"]

EXIT_OK, EXIT_INTERNAL, EXIT_INPUT, EXIT_INTERRUPTED, EXIT_TERMINATED = 0, 1, 2, 130, 143
EXIT_TOLERANCE = 3  # `run --strict`: the run ended outside its tolerances
# Commands during which SIGINT/SIGTERM only set a flag, acted on at safe points (issue 16);
# `reproduce` keeps the exceptions, which stop its worker pool promptly.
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


def _common(default: object) -> _Parser:
    # The global flags are accepted before and after the command; the sub-parsers' copies
    # default to SUPPRESS so they do not undo a flag given before the command.
    common = _Parser(add_help=False)
    common.add_argument(
        "--debug", action="store_true", default=default, help="show tracebacks of internal errors"
    )
    common.add_argument(
        "-q", "--quiet", action="store_true", default=default, help="no progress bar"
    )
    return common


def _positive(text: str) -> int:
    """argparse type: an integer >= 1."""
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: expected an integer >= 1")
    return value


_MAX_FPS = 60


def _fps(text: str) -> int:
    """argparse type: frames per second, an integer in 1.._MAX_FPS."""
    try:
        value = int(text)
    except ValueError:
        value = 0
    if not 1 <= value <= _MAX_FPS:
        raise argparse.ArgumentTypeError(f"{text!r}: expected an integer from 1 to {_MAX_FPS}")
    return value


def _parser() -> argparse.ArgumentParser:
    # The module docstring is reST; the help shows it without the ``literal`` markup.
    description = __doc__.splitlines()[0].replace("``", "")
    p = _Parser(prog="swarmpc", description=description, parents=[_common(False)])
    p.add_argument("--version", action="version", version=f"swarmpc {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    shared = [_common(argparse.SUPPRESS)]

    def command(name: str, help_text: str) -> argparse.ArgumentParser:
        return sub.add_parser(name, help=help_text, parents=shared)

    run = command("run", "run one scenario and write its results folder")
    run.add_argument("scenario", help="scenario TOML file, or the name of a shipped scenario")
    run.add_argument("--out", required=True, type=Path, help="results folder to create")
    run.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="FIELD=VALUE",
        help="override a scenario field, e.g. solver.algorithm=pso (repeatable)",
    )
    run.add_argument("--no-figures", action="store_true", help="skip the figures")
    run.add_argument(
        "--threads",
        type=_positive,
        default=None,
        help="threads of the compiled cost kernel (default: all cores; results do not change)",
    )
    run.add_argument("--force", action="store_true", help="replace an existing results folder")
    run.add_argument(
        "--strict",
        action="store_true",
        help="exit 3 if the run ends outside its tolerances (not converged, separation or "
        "zone violated)",
    )
    run.add_argument(
        "--transport",
        choices=("inprocess", "zenoh"),
        default="inprocess",
        help="inprocess (default) or zenoh: one agent process per UAV (docs/networking.md)",
    )
    run.add_argument("--listen", default=None, help="zenoh: the world's endpoint")
    run.add_argument("--run", default=None, dest="run_id", help="zenoh: run id of the keys")
    run.add_argument(
        "--external",
        action="append",
        default=[],
        metavar="UAV",
        help="zenoh: a UAV whose agent is started by hand with `swarmpc agent` (repeatable)",
    )

    agent = command("agent", "run one UAV's agent process of a networked run (zenoh)")
    agent.add_argument("scenario", help="scenario TOML file, or the name of a shipped scenario")
    agent.add_argument("--uav", required=True, help="the UAV this agent controls")
    agent.add_argument(
        "--connect", required=True, action="append", help="the world's endpoint (repeatable)"
    )
    agent.add_argument("--run", default="swarmpc", dest="run_id", help="run id (default swarmpc)")
    agent.add_argument(
        "--listen",
        action="append",
        default=None,
        help="this agent's endpoint for its neighbours (default tcp/127.0.0.1:0)",
    )
    agent.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE")

    val = command("validate", "check a scenario file and print the resolved scenario")
    val.add_argument("scenario", help="scenario TOML file, or the name of a shipped scenario")
    val.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE")
    val.add_argument("--out", type=Path, default=None, help="also check this results folder")
    val.add_argument("--force", action="store_true", help="as `run --force` would")

    scen = command("scenarios", "list the shipped scenarios, where they are and how to copy one")
    scen.add_argument("--show", metavar="NAME", help="print the file of one shipped scenario")
    init = command("init", "write a commented template scenario file")
    init.add_argument("file", type=Path, help="the file to create (never overwritten)")


    plot = command("plot", "(re)draw a results folder's figures from the folder alone")
    plot.add_argument("folder", type=Path, help="results folder written by `swarmpc run`")

    anim = command("animate", "write a GIF (or MP4) of the formation flying")
    anim.add_argument("folder", type=Path, help="results folder written by `swarmpc run`")
    anim.add_argument(
        "--out",
        type=Path,
        default=None,
        help="output file, .gif or .mp4 (MP4 needs ffmpeg on PATH; default FOLDER/formation.gif)",
    )
    anim.add_argument(
        "--fps",
        type=_fps,
        default=15,
        help=f"frames per second, 1 to {_MAX_FPS} (default 15)",
    )
    anim.add_argument(
        "--follow",
        action="store_true",
        help="a view centred on the formation that moves with it (default: the whole track)",
    )
    anim.add_argument("--force", action="store_true", help="replace an existing GIF")

    rep = command("reproduce", "run every paper example and write a report")
    rep.add_argument(
        "--out", type=Path, default=Path("results"), help="report folder (default results)"
    )
    rep.add_argument("--force", action="store_true", help="replace an existing report folder")
    rep.add_argument(
        "--only",
        action="append",
        default=[],
        metavar="NAME",
        help="run only the runs whose name contains NAME (repeatable)",
    )
    rep.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="FIELD=VALUE",
        help="override a field in every run, e.g. simulation.steps=40",
    )
    rep.add_argument(
        "--jobs", type=_positive, default=None, help="worker processes (default: cores)"
    )
    rep.add_argument(
        "--threads",
        type=_positive,
        default=None,
        help="threads of the compiled cost kernel per worker (default: cores / jobs)",
    )
    rep.add_argument(
        "--seeds", type=_positive, default=1, help="run every example over seeds 0..K-1 (default 1)"
    )

    swp = command("sweep", "run a scenario over a grid or list of cases and seeds")
    swp.add_argument("sweep", help="sweep TOML file, or the name of a shipped sweep")
    swp.add_argument("--out", required=True, type=Path, help="sweep folder (rerun to resume)")
    swp.add_argument("--backend", choices=("process", "ray"), default="process")
    swp.add_argument("--workers", type=_positive, default=None, help="runs at once (default cores)")
    swp.add_argument("--address", default=None, help="Ray cluster to join, e.g. auto or HOST:6379")
    swp.add_argument("--figures", action="store_true", help="draw each run's figures")
    swp.add_argument(
        "--set", action="append", default=[], metavar="FIELD=VALUE", help="override in every run"
    )
    return p


def _progress(enabled: bool, total: int, desc: str) -> Any:
    # A bar on a terminal; without one (a log, CI) a few plain lines instead.
    from swarmpc.io.progress_text import progress_reporter

    return progress_reporter(enabled, total, desc)


def _cmd_run(args: argparse.Namespace) -> int:
    from swarmpc.config.catalog import resolve_scenario_path
    from swarmpc.config.load import load_scenario
    from swarmpc.io.checks import check_tolerances
    from swarmpc.io.summary_text import format_summary
    from swarmpc.io.write import check_target, run_summary, write_run
    from swarmpc.sim.loop import simulate

    if args.transport != "zenoh":
        given = [f for f, v in (("--listen", args.listen), ("--run", args.run_id)) if v]
        if given or args.external:
            flag = (given or ["--external"])[0]
            raise SwarmpcError(f"{flag}: only with --transport zenoh")
    elif args.threads is not None:
        raise SwarmpcError("--threads: with --transport zenoh each agent uses one kernel thread")
    scenario = load_scenario(resolve_scenario_path(args.scenario), args.set)
    check_target(args.out, args.force)  # before simulating, not after
    if args.threads is not None:
        from swarmpc.cost.kernel import set_kernel_threads

        set_kernel_threads(args.threads)
    bar = _progress(not args.quiet, scenario.simulation.steps, scenario.name)
    try:
        interrupts.check()
        if args.transport == "zenoh":
            from swarmpc.sim.world import run_networked

            log_ = run_networked(
                scenario, lambda done, total: _step_done(bar), args.listen, args.run_id,
                args.external,
            )  # fmt: skip
        else:
            log_ = simulate(scenario, progress=lambda done, total: _step_done(bar))
    finally:
        bar.close()
    for event in (log_.network or {}).get("events", []):  # type: ignore[attr-defined]
        if "unexpectedly" in event:
            print(f"WARNING: {event}", file=sys.stderr)
    write_run(log_, args.out, figures=not args.no_figures, force=args.force)
    kept = f"the results folder {args.out} is complete (the signal came after it was written)"
    _check_interrupt(kept)
    summary = run_summary(log_)
    print(format_summary(summary))
    print(f"results: {args.out}")
    warnings = check_tolerances(summary)
    for warning in warnings:
        print(f"WARNING: {warning.message}", file=sys.stderr)
    _check_interrupt(kept)
    return EXIT_TOLERANCE if warnings and args.strict else EXIT_OK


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


def _cmd_agent(args: argparse.Namespace) -> int:
    from swarmpc.config.catalog import resolve_scenario_path
    from swarmpc.config.load import load_scenario
    from swarmpc.sim.agent_process import run_agent

    scenario = load_scenario(resolve_scenario_path(args.scenario), args.set)
    listen = args.listen or ["tcp/127.0.0.1:0"]
    try:
        run_agent(scenario, args.uav, args.connect, args.run_id, listen)
    except KeyboardInterrupt:  # Ctrl-C reaches the world and its agents: the world reports it
        return EXIT_INTERRUPTED
    return EXIT_OK


def _cmd_validate(args: argparse.Namespace) -> int:
    from swarmpc.config.catalog import resolve_scenario_path
    from swarmpc.config.feasibility import check_setup
    from swarmpc.config.load import dump_scenario, load_scenario

    scenario = load_scenario(resolve_scenario_path(args.scenario), args.set)
    if args.out is not None:
        from swarmpc.io.write import check_target

        check_target(args.out, args.force)
    sys.stdout.write(dump_scenario(scenario))
    for warning in check_setup(scenario):
        print(f"WARNING: {warning.message}", file=sys.stderr)
    return EXIT_OK


def _cmd_init(args: argparse.Namespace) -> int:
    from swarmpc.config.template import TEMPLATE

    target: Path = args.file
    if target.exists() or target.is_symlink():
        raise SwarmpcError(f"{target} exists; init never overwrites a file")
    tmp = target.with_name(f".{target.name}.tmp-{os.getpid()}")
    try:
        tmp.write_text(TEMPLATE, encoding="utf-8")
        # A hard link fails if the target appeared meanwhile: written whole, never over a file.
        os.link(tmp, target)
    except FileExistsError:
        raise SwarmpcError(f"{target} exists; init never overwrites a file") from None
    except OSError as error:
        raise SwarmpcError(f"cannot write {target}: {error.strerror or error}") from None
    finally:
        tmp.unlink(missing_ok=True)
    print(f"wrote {target}; check it with `swarmpc validate {target}`")
    return EXIT_OK


def _cmd_scenarios(args: argparse.Namespace) -> int:
    from swarmpc.config.catalog import resolve_scenario_path, shipped_scenarios
    from swarmpc.config.load import load_scenario

    shipped = shipped_scenarios()
    if args.show is not None:
        if args.show.removesuffix(".toml") not in shipped:
            raise SwarmpcError(
                f"--show {args.show!r}: not a shipped scenario (shipped: {', '.join(shipped)})"
            )
        sys.stdout.write(resolve_scenario_path(args.show).read_text(encoding="utf-8"))
        return EXIT_OK
    for name, path in shipped.items():
        print(f"{name:40s} {load_scenario(path).description}")
    if shipped:
        first = next(iter(shipped))
        print(f"\nfiles in {next(iter(shipped.values())).parent}")
        print(f"copy one to edit it:  swarmpc scenarios --show {first} > my.toml")
    return EXIT_OK


def _cmd_plot(args: argparse.Namespace) -> int:
    from swarmpc.io.read import RunData
    from swarmpc.viz.figures import save_run_figures

    run = RunData.load(args.folder)
    _check_interrupt("nothing was written")
    try:
        paths = save_run_figures(run, args.folder)
    except KeyboardInterrupt as exc:
        where = args.folder / "figures"
        exc.swarmpc_outcome = f"the figures in {where} may be partly redrawn"  # type: ignore[attr-defined]
        raise
    print(f"wrote {len(paths)} figures to {args.folder / 'figures'}")
    return EXIT_OK


def _cmd_animate(args: argparse.Namespace) -> int:
    from swarmpc.io.read import RunData
    from swarmpc.viz.animate import check_animation_path, write_animation

    out = args.out or args.folder / "formation.gif"
    check_animation_path(out, force=args.force)  # before rendering: exits 2 on a bad --out
    write_animation(RunData.load(args.folder), out, fps=args.fps, follow=args.follow,
                    force=args.force)  # fmt: skip
    _check_interrupt(f"{out} is complete (the signal came after it was written)")
    print(f"wrote {out}")
    return EXIT_OK


def _cmd_reproduce(args: argparse.Namespace) -> int:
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
        )
    except KeyboardInterrupt:
        progress.close()
        print(
            f"interrupted; finished runs are kept in {args.out} (rerun the sweep to resume)",
            file=sys.stderr,
        )
        return EXIT_INTERRUPTED
    finally:
        progress.close()
    print(
        f"{result.total} runs: {result.skipped} already finished, {result.ran} run now, "
        f"{result.failed} failed"
    )
    print(f"runs: {args.out / 'runs.csv'}; report: {result.markdown} and {result.html}")
    return EXIT_OK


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
    sys.exit(code)
