"""SIGINT as an interactive shell delivers it, whatever the test runner inherited.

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
