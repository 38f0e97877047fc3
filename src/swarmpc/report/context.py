"""The context block of a report: what made it, when, on what machine, with which seeds.

A reader of a report needs to know what it is evidence of before reading its numbers: the
swarmpc version, the date, the machine (processor, cores, operating system, Python), the seeds,
the command that wrote it and how long that took.
"""

from __future__ import annotations

import datetime
import os
import platform
import shlex
import sys
from collections.abc import Sequence
from pathlib import Path

__all__ = ["command_line", "context_lines", "machine_description"]


def _processor() -> str:
    """The processor's model name (Linux: /proc/cpuinfo), else what :mod:`platform` knows."""
    cpuinfo = Path("/proc/cpuinfo")
    try:
        for line in cpuinfo.read_text(encoding="utf-8", errors="replace").splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine() or "unknown processor"


def machine_description() -> str:
    """E.g. ``"AMD EPYC 7B13, 2 cores; Linux 6.1 x86_64; Python 3.11.2"``."""
    cores = os.cpu_count() or 1
    return (
        f"{_processor()}, {cores} core{'s' if cores != 1 else ''}; "
        f"{platform.system()} {platform.release()} {platform.machine()}; "
        f"Python {platform.python_version()}"
    )


def command_line(argv: Sequence[str] | None = None) -> str:
    """The command as typed, ``swarmpc reproduce --out results`` (``argv``: ``sys.argv``)."""
    args = list(sys.argv if argv is None else argv)
    if not args:
        return "swarmpc"
    head = Path(args[0]).name
    program = "swarmpc" if head in ("swarmpc", "__main__.py", "-m", "-c") else head
    return shlex.join([program, *args[1:]])


def context_lines(
    version: str,
    seeds: Sequence[int],
    wall_time_s: float,
    command: str | None,
    runs: int,
    jobs: int,
) -> list[str]:
    """Markdown list items of the context block.

    Parameters
    ----------
    version
        swarmpc version.
    seeds
        The simulation seeds of the runs.
    wall_time_s
        Wall time from the start of the command to the report, s.
    command
        The command that wrote the report (None: not known, e.g. called from Python).
    runs, jobs
        Number of runs and of worker processes.
    """
    now = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")
    seed_text = ", ".join(str(s) for s in seeds) if len(seeds) <= 6 else (
        f"{seeds[0]}..{seeds[-1]} ({len(seeds)} seeds)")  # fmt: skip
    minutes = f" ({wall_time_s / 60:.1f} min)" if wall_time_s >= 120 else ""
    return [
        f"- **swarmpc** {version}, report written {now}",
        f"- **machine**: {machine_description()}",
        f"- **seeds**: {seed_text}",
        f"- **command**: `{command or '(called from Python: swarmpc.report.reproduce)'}`",
        f"- **wall time**: {wall_time_s:.0f} s{minutes} for {runs} runs in {jobs} "
        f"worker process{'es' if jobs != 1 else ''}, figures and report included",
    ]
