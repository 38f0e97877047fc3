"""Which of two equivalent compiled forms, serial or parallel, is faster on this machine now.

The parallel forms pay only while both cores are free; on a busy machine their threads wait for
each other. :class:`Pace` keeps a moving average of each form's time per row and says which to
run, trying the slower one now and then (used by :mod:`swarmpc.cost.kernel`).
"""

from __future__ import annotations

import math

__all__ = ["PARALLEL_GAIN", "PROBE_FIRST", "PROBE_LAST", "Pace"]

PROBE_FIRST = 16
PROBE_LAST = 1024
# The parallel form is chosen only when it takes at most this fraction of the serial form's
# time. Its threads take cores from whatever else runs: with two Example 1 runs at once on two
# cores, each run's parallel solve took as long as its serial one (3.9 ms) but slowed the other
# run, which its own timing cannot see; so a tie goes to the serial form.
PARALLEL_GAIN = 0.9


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
    on the choice (both kernels give the same bits)."""

    def __init__(self) -> None:
        self.ns = {False: math.nan, True: math.nan}  # parallel? -> ns per row
        self.calls = 0
        self.wait = PROBE_FIRST
        self.next_try = 0

    def choose(self) -> tuple[bool, bool]:
        """``(parallel, trying)``: the kernel to run, and whether it is a try of the slower."""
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

