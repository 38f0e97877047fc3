"""The argument parser of ``swarmpc``: every command and its options."""

from __future__ import annotations

import argparse
from pathlib import Path

from swarmpc import __version__
from swarmpc.cli.common import _Parser
from swarmpc.report.names import BACKENDS
from swarmpc.sim.names import INPROCESS, TRANSPORTS

DESCRIPTION = (
    "Command-line front end: swarmpc run | agent | sweep | reproduce | plot | animate | ...."
)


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
    description = DESCRIPTION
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
        "zone violated, formation not held)",
    )
    run.add_argument(
        "--transport",
        choices=TRANSPORTS,
        default=INPROCESS,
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
    run.add_argument(
        "--key-file",
        type=Path,
        default=None,
        help="zenoh: the run key (64 hex digits, mode 0600), shared with the agents started by "
        "hand; default a new key that only the agents this run starts get",
    )
    run.add_argument(
        "--zenoh-config",
        type=Path,
        default=None,
        metavar="FILE",
        help="zenoh: a Zenoh configuration file (JSON5) to start from, e.g. TLS (the world and "
        "the agents it starts)",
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
    agent.add_argument(
        "--key-file",
        type=Path,
        default=None,
        help="the run key the world was given (64 hex digits; the file must have mode 0600)",
    )
    agent.add_argument(
        "--key-fd",
        type=int,
        default=None,
        metavar="FD",
        help="read the run key from this inherited pipe (used by the world for its agents)",
    )
    agent.add_argument(
        "--zenoh-config",
        type=Path,
        default=None,
        metavar="FILE",
        help="a Zenoh configuration file (JSON5) to start from, e.g. TLS",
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

    cmp_ = command("compare", "overlay the figures and tabulate the metrics of runs of one swarm")
    cmp_.add_argument("runs", nargs="+", type=Path, help="results folders (at least two)")
    cmp_.add_argument("--out", required=True, type=Path, help="folder for figures and tables")
    cmp_.add_argument("--force", action="store_true", help="write into a non-empty --out")

    exp = command("export", "write a results folder's tables in another format")
    exp.add_argument("folder", type=Path, help="results folder written by `swarmpc run`")
    exp.add_argument("--parquet", action="store_true", help="Parquet files (needs pyarrow)")
    exp.add_argument("--out", type=Path, default=None, help="folder (default FOLDER/parquet)")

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
    view = anim.add_mutually_exclusive_group()
    view.add_argument(
        "--follow",
        action="store_const",
        const=True,
        dest="follow",
        default=None,
        help="a view centred on the formation that moves with it (the default when the "
        "formation would be a few pixels wide in a view of the whole track)",
    )
    view.add_argument(
        "--whole-track",
        action="store_const",
        const=False,
        dest="follow",
        help="a fixed view of the whole track (the default for a formation that fills it)",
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
    rep.add_argument(
        "--robustness",
        action="store_true",
        help="add a section: the examples on a JSBSim aircraft and in wind with noisy sensing, "
        "over the same seeds (needs swarmpc[jsbsim]; about a minute a seed)",
    )

    swp = command("sweep", "run a scenario over a grid or list of cases and seeds")
    swp.add_argument("sweep", help="sweep TOML file, or the name of a shipped sweep")
    swp.add_argument("--out", required=True, type=Path, help="sweep folder (rerun to resume)")
    swp.add_argument("--backend", choices=BACKENDS, default=BACKENDS[0])
    swp.add_argument("--workers", type=_positive, default=None, help="runs at once (default cores)")
    swp.add_argument("--address", default=None, help="Ray cluster to join, e.g. auto or HOST:6379")
    swp.add_argument("--figures", action="store_true", help="draw each run's figures")
    swp.add_argument(
        "--force", action="store_true",
        help="resume a folder made with other settings: keep the runs that match, redo others",
    )  # fmt: skip
    swp.add_argument(
        "--set", action="append", default=[], metavar="FIELD=VALUE", help="override in every run"
    )
    return p
