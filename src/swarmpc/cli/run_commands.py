"""The commands that run or inspect one scenario.

``run``, ``agent``, ``validate``, ``init``, ``scenarios``.
"""

from __future__ import annotations

import argparse
import gc
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from swarmpc import interrupts
from swarmpc.cli.common import (
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_TOLERANCE,
    _check_interrupt,
    _progress,
    _step_done,
)
from swarmpc.errors import SwarmpcError


def _cmd_run(args: argparse.Namespace) -> int:
    from swarmpc.api import write_run
    from swarmpc.config.catalog import resolve_scenario_path
    from swarmpc.config.load import load_scenario
    from swarmpc.io.checks import check_network, check_tolerances
    from swarmpc.io.summary_text import format_summary
    from swarmpc.io.write import check_target, run_summary
    from swarmpc.plant.base import PlantFailure
    from swarmpc.sim.loop import simulate

    if args.transport != "zenoh":
        options = (
            ("--listen", args.listen), ("--run", args.run_id), ("--key-file", args.key_file),
            ("--zenoh-config", args.zenoh_config),
        )  # fmt: skip
        given = [f for f, v in options if v]
        if given or args.external:
            flag = (given or ["--external"])[0]
            raise SwarmpcError(f"{flag}: only with --transport zenoh")
    elif args.threads is not None:
        raise SwarmpcError("--threads: with --transport zenoh each agent uses one kernel thread")
    scenario = load_scenario(resolve_scenario_path(args.scenario), args.set)
    check_target(args.out, args.force, kind="run")  # before simulating, not after
    _setup_warnings(scenario)  # the same checks as `validate`
    key = _run_key(args)
    if args.threads is not None:
        from swarmpc.cost.kernel import set_kernel_threads

        set_kernel_threads(args.threads)
    bar = _progress(not args.quiet, scenario.simulation.steps, scenario.name)
    failure = None
    try:
        interrupts.check()
        if args.transport == "zenoh":
            from swarmpc.sim.world import run_networked

            log_ = run_networked(
                scenario, _progress_freezing(bar), args.listen, args.run_id,
                args.external, key, args.zenoh_config,
            )  # fmt: skip
        else:
            log_ = simulate(scenario, progress=_progress_freezing(bar))
    except PlantFailure as error:  # an aircraft could not follow: write the steps before it
        if error.log is None:
            raise
        failure, log_ = error, error.log
    finally:
        bar.close()
    for event in (log_.network or {}).get("events", []):  # type: ignore[attr-defined]
        if "unexpectedly" in event:
            print(f"WARNING: {event}", file=sys.stderr)
    write_run(log_, args.out, figures=not args.no_figures, force=args.force)
    if failure is not None:
        raise SwarmpcError(
            f"{failure}; the run stopped there and {args.out} holds its first {log_.steps} steps"
        )
    kept = f"the results folder {args.out} is complete (the signal came after it was written)"
    _check_interrupt(kept)
    summary = run_summary(log_)
    print(format_summary(summary))
    print(f"results: {args.out}")
    for message in check_network(summary):  # not a tolerance: --strict does not count it
        print(f"WARNING: {message}", file=sys.stderr)
    warnings = check_tolerances(summary)
    for warning in warnings:
        print(f"WARNING: {warning.message}", file=sys.stderr)
    _check_interrupt(kept)
    return EXIT_TOLERANCE if warnings and args.strict else EXIT_OK


# Set by the console entry point (the process is the CLI's); `main` called from other code, a
# test for one, leaves the collector of its process alone.
FREEZE_AFTER_START = False


def _progress_freezing(bar: Any) -> Callable[[int, int], None]:
    """The loop's progress callback: the bar and the interrupt check, and after the first step
    :func:`gc.freeze`. By then the process holds what it keeps to the end (the modules, numba's
    loaded code and its compiler's state: some 200 000 objects); frozen, they are left out of
    the collector's later full passes, which walked them all (78 ms once in a 400-step Example
    1 run) and freed nothing. The young generations are collected first, so only garbage the
    full passes of the start had already missed is frozen; objects made later are collected
    as before. Only in the console entry point's process (:data:`FREEZE_AFTER_START`)."""

    def progress(done: int, total: int) -> None:
        if done == 1 and FREEZE_AFTER_START:
            gc.collect(1)
            gc.freeze()
        _step_done(bar)

    return progress


def _run_key(args: argparse.Namespace) -> bytes | None:
    """The key of ``swarmpc run --key-file`` (None: the world makes one); with ``--external``
    the key file is required, and the world says how the hand-started agents join."""
    if args.transport != "zenoh" or (args.key_file is None and not args.external):
        return None
    from swarmpc.sim.auth import read_key_file

    if args.key_file is None:
        from swarmpc.sim.auth import KEY_FILE_RECIPE

        raise SwarmpcError(
            f"--external {', '.join(args.external)}: agents started by hand need the run key; "
            f"make a key file with\n  {KEY_FILE_RECIPE}\nand give it to this run and to every "
            "`swarmpc agent` with --key-file FILE"
        )
    key = read_key_file(args.key_file)
    if args.external:
        where = args.listen or "the world's endpoint"
        run = args.run_id or "swarmpc"
        print(
            f"agents started by hand: swarmpc agent SCENARIO --uav NAME --connect {where} "
            f"--run {run} --key-file FILE (a copy of {args.key_file}, mode 0600)",
            file=sys.stderr,
        )
    return key


def _cmd_agent(args: argparse.Namespace) -> int:
    from swarmpc.config.catalog import resolve_scenario_path
    from swarmpc.config.load import load_scenario
    from swarmpc.sim.agent_process import run_agent
    from swarmpc.sim.auth import KEY_FILE_RECIPE, read_key_fd, read_key_file

    if (args.key_file is None) == (args.key_fd is None):
        raise SwarmpcError(
            "--key-file: give the run's key file (or --key-fd, not both); make one with "
            f"{KEY_FILE_RECIPE} and give the same file to `swarmpc run --key-file`"
        )
    key = read_key_file(args.key_file) if args.key_file is not None else read_key_fd(args.key_fd)
    scenario = load_scenario(resolve_scenario_path(args.scenario), args.set)
    listen = args.listen or ["tcp/127.0.0.1:0"]
    try:
        run_agent(
            scenario, args.uav, args.connect, args.run_id, listen, key,
            zenoh_config=args.zenoh_config,
        )  # fmt: skip
    except KeyboardInterrupt:  # Ctrl-C reaches the world and its agents: the world reports it
        return EXIT_INTERRUPTED
    return EXIT_OK


def _cmd_validate(args: argparse.Namespace) -> int:
    from swarmpc.config.catalog import resolve_scenario_path
    from swarmpc.config.load import dump_scenario, load_scenario

    scenario = load_scenario(resolve_scenario_path(args.scenario), args.set)
    if args.out is not None:
        from swarmpc.io.write import check_target

        check_target(args.out, args.force, kind="run")
    sys.stdout.write(dump_scenario(scenario))
    _setup_warnings(scenario)
    return EXIT_OK


def _setup_warnings(scenario: Any) -> None:
    """Print the set-up checks' warnings (``run`` and ``validate`` alike)."""
    from swarmpc.config.feasibility import check_setup
    from swarmpc.plant.build import tracking_margin

    for warning in check_setup(scenario, tracking_margin(scenario)):
        print(f"WARNING: {warning.message}", file=sys.stderr)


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
