"""Time per step against N with separation on (issue 11: linear at a fixed neighbour count).

Grids of N UAVs at 300 m spacing (the ``grid`` shape) on the ``grid`` topology (4 neighbours
inside the grid), a straight-line reference, every other setting the default (H = 40 in blocks
of 4, CGWO 30 × 30, ``min_separation_m`` 100). Each size runs ``--steps`` closed-loop steps; the
first step (kernel load) is left out of the time. Times are CPU seconds of this process (one
kernel thread), so that a machine shared with other work still compares sizes fairly; wall
seconds are printed beside them. Also reported: the mean number of other UAVs
in a UAV's separation term at step 0, and the log-log slope of time per step against N (1:
linear, 2: quadratic).

    python benchmarks/bench_separation_scaling.py --sizes 16 36 64 100 --steps 11
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Sequence

import numpy as np

import bench_generality as bench
from bench_common import step_zero_problems
from swarmpc.config.load import parse_scenario


def time_per_step(n: int, steps: int) -> tuple[float, float, float]:
    """``(CPU s per step, wall s per step, mean others in a UAV's separation term at step 0)``
    for N = ``n``."""
    from swarmpc.sim.loop import simulate

    case = bench.Case(n, "grid", "grid", "line", seed=0)
    scenario = parse_scenario(bench.case_data(case, steps), source=case.label)
    _, problems = step_zero_problems(scenario)
    others = float(np.mean([p.data.others()[0].shape[0] for p in problems]))
    stamps: list[tuple[float, float]] = []
    simulate(
        scenario,
        progress=lambda done, total: stamps.append((time.process_time(), time.perf_counter())),
    )
    cpu, wall = ((b - a) / (len(stamps) - 1) for a, b in zip(stamps[0], stamps[-1], strict=True))
    return cpu, wall, others


def slope(sizes: Sequence[int], seconds: Sequence[float]) -> float:
    """Least-squares slope of log(seconds) against log(N)."""
    return float(np.polyfit(np.log(sizes), np.log(seconds), 1)[0])


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    p.add_argument("--sizes", type=int, nargs="+", default=[16, 36, 64, 100])
    p.add_argument("--steps", type=int, default=11, help="steps per size (the first is not timed)")
    args = p.parse_args(argv)
    if args.steps < 2:
        p.error(f"--steps: {args.steps}, expected at least 2 (the first step is not timed)")
    from swarmpc.cost.kernel import set_kernel_threads

    set_kernel_threads(1)
    rows = []
    for n in args.sizes:
        per_step, wall, others = time_per_step(n, args.steps)
        rows.append((n, per_step, others))
        print(
            f"N = {n:3d}: {per_step:.3f} CPU s per step ({wall:.3f} wall), "
            f"{1000.0 * per_step / n:.1f} ms per UAV-step, {others:.1f} others per term",
            file=sys.stderr,
        )
    print("| N | CPU s per step | ms per UAV-step | others per term (step 0) |")
    print("| --- | --- | --- | --- |")
    for n, per_step, others in rows:
        print(f"| {n} | {per_step:.3f} | {1000.0 * per_step / n:.1f} | {others:.1f} |")
    if len(rows) > 1 and all(math.isfinite(r[1]) and r[1] > 0 for r in rows):
        fit = slope([r[0] for r in rows], [r[1] for r in rows])
        print(f"\nLog-log slope of time per step against N: {fit:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
