"""Command-line front end: ``swarmpc run | plot | animate | reproduce | scenarios | validate``.

The CLI owns the terminal: progress on stderr, a short summary at the end. Input errors exit with
code 2 and a one-to-three line message; internal errors exit with 1 (``--debug`` shows the
traceback); Ctrl-C exits with 130 after one line.
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from . import __version__
from .errors import SwarmpcError

__all__ = ["entry_point", "main"]

EXIT_OK, EXIT_INTERNAL, EXIT_INPUT, EXIT_INTERRUPTED = 0, 1, 2, 130


class _ArgumentError(SwarmpcError):
    pass


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # type: ignore[override]
        raise _ArgumentError(f"{self.prog}: {message}")


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog="swarmpc", description=__doc__.splitlines()[0])
    p.add_argument("--version", action="version", version=f"swarmpc {__version__}")
    p.add_argument("--debug", action="store_true", help="show tracebacks of internal errors")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    run = sub.add_parser("run", help="run one scenario and write its results folder")
    run.add_argument("scenario", help="scenario TOML file, or the name of a shipped scenario")
    run.add_argument("--out", required=True, type=Path, help="results folder to create")
    run.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE",
                     help="override a scenario field, e.g. solver.algorithm=pso (repeatable)")
    run.add_argument("--no-figures", action="store_true", help="skip the figures")
    run.add_argument("--force", action="store_true", help="replace an existing results folder")

    val = sub.add_parser("validate", help="check a scenario file and print the resolved scenario")
    val.add_argument("scenario")
    val.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE")

    sub.add_parser("scenarios", help="list the shipped scenarios")

    plot = sub.add_parser("plot", help="(re)draw a results folder's figures from the folder alone")
    plot.add_argument("folder", type=Path)

    anim = sub.add_parser("animate", help="write a GIF of the formation flying")
    anim.add_argument("folder", type=Path)
    anim.add_argument("--out", type=Path, default=None, help="GIF path (default FOLDER/formation.gif)")
    anim.add_argument("--fps", type=int, default=15)

    rep = sub.add_parser("reproduce", help="run every paper example and write a report")
    rep.add_argument("--out", type=Path, default=Path("results"), help="report folder (default results)")
    rep.add_argument("--force", action="store_true", help="replace an existing report folder")
    rep.add_argument("--only", action="append", default=[], metavar="NAME",
                     help="run only the runs whose name contains NAME (repeatable)")
    rep.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE",
                     help="override a field in every run, e.g. simulation.steps=40")
    rep.add_argument("--jobs", type=int, default=None, help="worker processes (default: cores)")
    return p


def _progress(enabled: bool, total: int, desc: str):  # type: ignore[no-untyped-def]
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit="step", disable=not enabled, file=sys.stderr,
                leave=False, dynamic_ncols=True)


def _cmd_run(args: argparse.Namespace) -> int:
    from .catalog import resolve_scenario_path
    from .results import run_summary, write_run
    from .scenario import load_scenario
    from .sim import simulate
    from .summary_text import format_summary

    scenario = load_scenario(resolve_scenario_path(args.scenario), args.set)
    if args.out.exists() and not args.force:
        raise SwarmpcError(f"output folder {args.out} exists; pass --force to replace it")
    bar = _progress(not args.quiet, scenario.simulation.steps, scenario.name)
    try:
        log_ = simulate(scenario, progress=lambda done, total: bar.update(1))
    finally:
        bar.close()
    write_run(log_, args.out, figures=not args.no_figures, force=args.force)
    print(format_summary(run_summary(log_)))
    print(f"results: {args.out}")
    return EXIT_OK


def _cmd_validate(args: argparse.Namespace) -> int:
    from .catalog import resolve_scenario_path
    from .scenario import dump_scenario, load_scenario

    scenario = load_scenario(resolve_scenario_path(args.scenario), args.set)
    sys.stdout.write(dump_scenario(scenario))
    return EXIT_OK


def _cmd_scenarios(args: argparse.Namespace) -> int:
    from .catalog import shipped_scenarios
    from .scenario import load_scenario

    for name, path in shipped_scenarios().items():
        print(f"{name:40s} {load_scenario(path).description}")
    return EXIT_OK


def _cmd_plot(args: argparse.Namespace) -> int:
    from .plots import save_run_figures
    from .rundata import RunData

    paths = save_run_figures(RunData.load(args.folder), args.folder)
    print(f"wrote {len(paths)} figures to {args.folder / 'figures'}")
    return EXIT_OK


def _cmd_animate(args: argparse.Namespace) -> int:
    from .animate import write_animation
    from .rundata import RunData

    out = args.out or args.folder / "formation.gif"
    write_animation(RunData.load(args.folder), out, fps=args.fps)
    print(f"wrote {out}")
    return EXIT_OK


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from .reproduce import reproduce

    t0 = time.perf_counter()
    report = reproduce(args.out, force=args.force, only=args.only, overrides=args.set,
                       jobs=args.jobs, show_progress=not args.quiet)
    print(report.terminal_table)
    print(f"report: {report.markdown} and {report.html} ({time.perf_counter() - t0:.1f} s)")
    return EXIT_OK


COMMANDS = {
    "run": _cmd_run,
    "validate": _cmd_validate,
    "scenarios": _cmd_scenarios,
    "plot": _cmd_plot,
    "animate": _cmd_animate,
    "reproduce": _cmd_reproduce,
}


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit code (never raises for user errors)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in argv
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    try:
        args = _parser().parse_args(argv)
        return COMMANDS[args.command](args)
    except SwarmpcError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_INPUT
    except KeyboardInterrupt:
        print("interrupted; no partial results were kept", file=sys.stderr)
        return EXIT_INTERRUPTED
    except SystemExit as exc:  # --help and --version
        return int(exc.code or 0)
    except Exception as exc:
        if debug:
            raise
        print(f"internal error: {type(exc).__name__}: {exc} (rerun with --debug for the traceback)",
              file=sys.stderr)
        return EXIT_INTERNAL


def entry_point() -> None:
    """Console-script entry point."""
    sys.exit(main())
