"""Signals as a flag: SIGINT and SIGTERM are recorded, and acted on at safe points.

A handler that raises (Python's default for SIGINT) can fire anywhere, including inside a
callback that C code made into Python (numba's compiler, matplotlib's renderer): there the
exception is printed as "Exception ignored on calling ctypes callback function" and lost, and
the run carries on as if nothing happened. Inside :func:`flag_signals` the handlers only
record the signal; the simulation loop, the folder writer and the figure code call
:func:`check` between units of work, which raises :class:`Interrupted` there.

Outside :func:`flag_signals` (library use) :func:`check` does nothing and signals keep
their usual behaviour.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType

__all__ = ["Interrupted", "check", "flag_signals", "pending"]

_SIGNALS = (signal.SIGINT, signal.SIGTERM)
_received: list[int] = []


class Interrupted(KeyboardInterrupt):
    """A recorded SIGINT or SIGTERM, raised at a safe point.

    Attributes
    ----------
    signum
        The signal number.
    """

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def _record(signum: int, frame: FrameType | None) -> None:
    # Only record: raising here could happen inside a C callback and be swallowed.
    _received.append(signum)


def pending() -> int | None:
    """The first signal recorded and not yet acted on, or ``None``."""
    return _received[0] if _received else None


def check() -> None:
    """Raise :class:`Interrupted` if a signal was recorded; call it at safe points."""
    if _received:
        raise Interrupted(_received[0])


@contextmanager
def flag_signals() -> Iterator[None]:
    """While inside, SIGINT and SIGTERM only set the flag that :func:`check` reads.

    Handlers can only be set from the main thread; elsewhere nothing changes. The previous
    handlers are restored on leaving, and the flag is cleared on entering and leaving.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _received.clear()
    previous = {sig: signal.signal(sig, _record) for sig in _SIGNALS}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, signal.SIG_DFL if handler is None else handler)
        _received.clear()
