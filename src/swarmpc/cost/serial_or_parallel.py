"""Which of two equivalent compiled forms, serial or parallel, is faster on this machine now.

The parallel forms pay only while both cores are free; on a busy machine their threads wait for
each other. :class:`Pace` keeps a moving average of each form's time per row and says which to
run, trying the slower one now and then (used by :mod:`swarmpc.cost.kernel`). Neither the
parallel form nor a try of it runs while no core is free (:func:`spare_cores`): on a busy
machine it only loses, and its threads take a core from the other work.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable

__all__ = ["PARALLEL_GAIN", "PROBE_FIRST", "PROBE_LAST", "Pace", "spare_cores"]

PROBE_FIRST = 16
PROBE_LAST = 1024
# The parallel form is chosen only when it takes at most this fraction of the serial form's
# time. Its threads take cores from whatever else runs: with two Example 1 runs at once on two
# cores, each run's parallel solve took as long as its serial one (3.9 ms) but slowed the other
# run, which its own timing cannot see; so a tie goes to the serial form.
PARALLEL_GAIN = 0.9


def spare_cores(loadavg: str = "/proc/loadavg") -> int | None:
    """Cores free for more threads now, besides the one this thread runs on: the logical CPUs
    this process may use less one, at most the machine's CPUs less the tasks running or
    runnable now (the fourth field of ``/proc/loadavg``, which counts this thread). None where
    that is unknown (no ``/proc``): then the measured times alone decide.

    One read of a small file (microseconds): a snapshot, taken at every choice, so that the
    threads follow the load as it comes and goes."""
    try:
        fd = os.open(loadavg, os.O_RDONLY)  # os.read: a few µs, a third of open()'s
        try:
            text = os.read(fd, 256)
        finally:
            os.close(fd)
        running = int(text.split()[3].split(b"/")[0])
    except (OSError, ValueError, IndexError):
        return None
    total, usable = _cpus()
    return max(0, min(usable - 1, total - running))


def _cpus() -> tuple[int, int]:
    """The machine's logical CPUs and those this process may run on (read once)."""
    global _cpu_counts  # a fact of the machine, read once
    if _cpu_counts is None:
        total = os.cpu_count() or 1
        usable = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else total
        _cpu_counts = (total, usable)
    return _cpu_counts


_cpu_counts: tuple[int, int] | None = None


class Pace:
    """Which kernel is faster now: measured time per row of the serial and the parallel
    kernel (moving averages), and when to try the slower one again.

    The parallel kernel pays only while both cores are free: on a busy machine its threads
    wait for each other (measured 6-10 times slower than the serial kernel with one other busy
    process on the 2-core development machine). So every call runs the kernel measured faster
    (the parallel one only if it takes at most :data:`PARALLEL_GAIN` of the serial one's time),
    and now and then one call runs the other, to notice when the load changes; a try that
    loses doubles the wait before the next (from :data:`PROBE_FIRST` up to :data:`PROBE_LAST`
    calls), so a slow kernel costs at most about one call in a thousand. Results never depend
    on the choice (both kernels give the same bits).

    ``spare()`` (default :func:`spare_cores`) is asked before every run of the parallel kernel,
    its first and its tries included: with no core free now (0) the serial kernel runs, and
    the call counts for nothing (no try is spent, the wait goes on). So with another busy
    process on a 2-core machine the parallel kernel is never loaded nor run, and the default
    threads are as fast as one."""

    def __init__(self, spare: Callable[[], int | None] = spare_cores) -> None:
        self.ns = {False: math.nan, True: math.nan}  # parallel? -> ns per row
        self.calls = 0
        self.wait = PROBE_FIRST
        self.next_try = 0
        self.spare = spare

    def choose(self) -> tuple[bool, bool]:
        """``(parallel, trying)``: the kernel to run, and whether it is a try of the slower."""
        parallel, trying = self._choose()
        if parallel and self.spare() == 0:  # no core free now: the threads would only wait
            if trying:
                self.next_try += 1  # the try is put off to the next call
            return False, False
        return parallel, trying

    def _choose(self) -> tuple[bool, bool]:
        self.calls += 1
        for parallel in (False, True):  # each measured once before any choice
            if math.isnan(self.ns[parallel]):
                return parallel, False
        faster = self._parallel_pays()
        if self.calls >= self.next_try:
            return not faster, True
        return faster, False

    def _parallel_pays(self) -> bool:
        return bool(self.ns[True] < PARALLEL_GAIN * self.ns[False])

    def record(self, parallel: bool, trying: bool, seconds: float, rows: int) -> None:
        """Fold one call's time into the averages."""
        ns = seconds * 1e9 / max(rows, 1)
        old = self.ns[parallel]
        # A try is a fresh look at a kernel not run for a while: its old average is stale.
        fresh = trying or math.isnan(old)
        self.ns[parallel] = ns if fresh else old + 0.25 * (ns - old)
        if trying:
            won = self._parallel_pays() == parallel
            self.wait = PROBE_FIRST if won else min(2 * self.wait, PROBE_LAST)
            self.next_try = self.calls + self.wait
