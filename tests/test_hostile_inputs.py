"""``benchmarks/hostile_inputs.py --quick``: hostile folders, files and flags replayed against the
CLI end nowhere but in an input error (about a minute: each trial is its own process)."""

from __future__ import annotations

import sys

import pytest

from benchmark_modules import benchmark_module


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="FIFOs, /dev/zero and /proc")
def test_quick_hostile_inputs_give_no_traceback_hang_or_write_outside() -> None:
    with benchmark_module("hostile_inputs") as hostile:
        tally = hostile.main(["--quick"])
    assert tally.tried >= 8
    assert tally.line().endswith(
        "0 tracebacks, 0 hangs, 0 writes outside --out, 0 runs lost or mixed"
    ), tally.problems
    assert not tally.unexpected, tally.unexpected
