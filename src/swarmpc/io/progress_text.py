"""Progress reporting for the CLI: a bar on a terminal, a few plain lines elsewhere.

A redrawn bar (carriage returns) is right for a terminal but floods a log file or CI output,
so when the stream is not a terminal :class:`PlainProgress` writes one short line at each
quarter of the work instead: at most five lines per run, however many steps it has.
"""

from __future__ import annotations

import sys
import time
from typing import Any, TextIO

__all__ = ["PlainProgress", "SilentProgress", "progress_reporter"]


class PlainProgress:
    """Write ``desc: 25% (100/400 steps, 3.1 s)`` lines at each quarter of ``total``.

    Has the ``update`` and ``close`` methods of a tqdm bar, which is all the CLI uses.

    Parameters
    ----------
    total
        Units of work in all.
    desc
        What is being done (the scenario name).
    stream
        Where the lines go.
    unit
        Name of one unit, e.g. ``"step"``.
    parts
        Number of lines over the whole run (one at each ``1/parts`` of the work).
    """

    def __init__(
        self, total: int, desc: str, stream: TextIO, unit: str = "step", parts: int = 4
    ) -> None:
        self.total, self.desc, self.stream, self.unit = max(total, 1), desc, stream, unit
        self.parts = parts
        self.done = 0
        self._next_part = 1
        self._t0 = time.perf_counter()

    def update(self, n: int = 1) -> None:
        """Record ``n`` more units done; write a line when a quarter is passed."""
        self.done += n
        passed = min(self.parts, self.done * self.parts // self.total)  # quarters passed
        if passed < self._next_part:
            return
        self._next_part = passed + 1
        elapsed = time.perf_counter() - self._t0
        percent = 100 * self.done // self.total
        self.stream.write(
            f"{self.desc}: {percent}% ({self.done}/{self.total} {self.unit}s, {elapsed:.1f} s)\n"
        )
        self.stream.flush()

    def close(self) -> None:
        """Nothing to clean up (the lines stay)."""


class SilentProgress:
    """The methods of a tqdm bar that the CLI uses, writing nothing (``--quiet``); without
    importing tqdm, which costs a quiet run 60 ms."""

    def __init__(self, unit: str = "step") -> None:
        self.n = 0
        self.unit = unit

    def update(self, n: int = 1) -> None:
        self.n += n

    def set_postfix_str(self, text: str) -> None:
        """Nothing to show."""

    def close(self) -> None:
        """Nothing to clean up."""


def progress_reporter(enabled: bool, total: int, desc: str, unit: str = "step") -> Any:
    """A tqdm bar on a terminal stderr, :class:`PlainProgress` otherwise (disabled:
    :class:`SilentProgress`)."""
    if not enabled:
        return SilentProgress(unit)
    stream = sys.stderr
    isatty = getattr(stream, "isatty", None)
    if enabled and not (isatty is not None and isatty()):
        return PlainProgress(total, desc, stream, unit)
    from tqdm import tqdm

    return tqdm(
        total=total,
        desc=desc,
        unit=unit,
        file=stream,
        leave=False,
        dynamic_ncols=True,
    )
