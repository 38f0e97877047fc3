"""Signals and processes in tests: SIGINT as an interactive shell delivers it, whatever the test
runner inherited; killing process groups; the processes below a process and which still run.

A process started as a background job of a non-interactive shell (``cmd &``, as CI scripts and
nohup often are) inherits SIGINT ignored, and Python then never raises ``KeyboardInterrupt``;
the tests that press Ctrl-C test swarmpc's behaviour, so they restore the default first.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
from collections.abc import Iterable, Iterator
from pathlib import Path


def default_sigint() -> None:
    """SIGINT's default action; for ``subprocess.Popen(preexec_fn=...)``, so that the child
    Python installs its ``KeyboardInterrupt`` handler."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@contextlib.contextmanager
def python_sigint() -> Iterator[None]:
    """Python's own SIGINT handler (``KeyboardInterrupt``) in this process for the block."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def kill_groups(processes: Iterable[subprocess.Popen[bytes]]) -> None:
    """SIGKILL each process's whole group (it was started with ``start_new_session=True``) and
    reap it: no agent, world or child of theirs outlives a test."""
    for proc in processes:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)


def descendants(pid: int) -> set[int]:
    """Every process below ``pid`` (children, their children, ...), from /proc (Linux)."""
    children: dict[int, list[int]] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                ppid = int((entry / "stat").read_text().rpartition(")")[2].split()[1])
            except (OSError, ValueError, IndexError):
                continue
            children.setdefault(ppid, []).append(int(entry.name))
    found, todo = set(), [pid]
    while todo:
        for child in children.get(todo.pop(), []):
            found.add(child)
            todo.append(child)
    return found


def alive(pids: set[int]) -> set[int]:
    """The processes of ``pids`` still running (a zombie, killed and not yet reaped, is not)."""
    running = set()
    for pid in pids:
        try:
            state = Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split()[0]
        except OSError:
            continue
        if state != "Z":
            running.add(pid)
    return running
