"""Workers that die with their sweep, however the sweep ends (even SIGKILL).

A worker of a process pool is a child of the pool's fork server, not of the sweep, and a
killed parent runs no clean-up: left alone its workers would go on running and writing into
the sweep folder. :func:`guard_worker`, called in each worker as it starts, does two things:
on Linux it asks for SIGKILL when its parent (the fork server) ends (``prctl
PR_SET_PDEATHSIG``, through ctypes), and everywhere it starts a watchdog thread that checks
twice a second that the sweep process still exists (the same pid with the same start time,
so a reused pid does not count) and kills its own process if not. What the killed worker
was writing is a temporary folder, removed when the sweep is resumed.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import logging
import os
import signal
import sys
import threading
import time

__all__ = ["guard_worker", "process_token", "release_semaphore"]

log = logging.getLogger(__name__)

_PR_SET_PDEATHSIG = 1
POLL_S = 0.5


def _stat(pid: int) -> list[str]:
    """The fields of ``/proc/<pid>/stat`` after the command name (state first), or []."""
    try:
        with open(f"/proc/{pid}/stat", "rb") as handle:
            text = handle.read().decode("ascii", "replace")
    except OSError:
        return []
    return text.rpartition(")")[2].split()


def process_token(pid: int) -> str:
    """What identifies process ``pid`` beyond its number: its start time (Linux), else ``""``."""
    fields = _stat(pid)
    return fields[19] if len(fields) > 19 else ""


def _alive(pid: int, token: str) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    if not token:
        return True
    fields = _stat(pid)  # a zombie (killed, not yet reaped) is gone all the same
    return len(fields) > 19 and fields[0] not in ("Z", "X") and fields[19] == token


def _parent_death_signal() -> None:
    if not sys.platform.startswith("linux"):
        return
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        if libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0) != 0:
            log.debug("prctl(PR_SET_PDEATHSIG) failed: errno %d", ctypes.get_errno())
    except (OSError, AttributeError) as error:
        log.debug("no prctl: %s", error)


def _watch(pid: int, token: str) -> None:
    while _alive(pid, token):
        time.sleep(POLL_S)
    os.kill(os.getpid(), signal.SIGKILL)


def guard_worker(sweep_pid: int, sweep_token: str) -> None:
    """Make this worker process die when the sweep ``sweep_pid`` (with ``sweep_token``) ends."""
    parent = os.getppid()
    _parent_death_signal()
    if os.getppid() != parent or not _alive(sweep_pid, sweep_token):
        os.kill(os.getpid(), signal.SIGKILL)  # gone before the guard was set
    threading.Thread(target=_watch, args=(sweep_pid, sweep_token), daemon=True,
                     name="swarmpc-sweep-watchdog").start()  # fmt: skip


def release_semaphore(lock: object) -> None:
    """Unlink the named semaphore of a multiprocessing ``lock`` now (it stays usable here).

    Its finalizer (unlink and tell the resource tracker) runs at once instead of at exit: a
    process that ends by a signal or ``os._exit`` runs no finalizers, and the tracker would
    then print a "leaked semaphore" warning on the terminal.
    """
    from multiprocessing import util

    if lock is None:
        return
    for finalizer in list(getattr(util, "_finalizer_registry", {}).values()):
        ref = getattr(finalizer, "_weakref", None)
        if ref is not None and ref() is lock:
            finalizer()
            return
