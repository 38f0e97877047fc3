"""Optimizer overhead of one closed-loop solve: ``minimize_many`` with a trivially cheap objective.

The closed loop calls ``minimize_many(optimizer, objective, bounds, rngs, warm_starts)`` once per
step for the A agents that solve. With an objective that costs next to nothing,
``(X**2).sum(-1)`` on the (A, B, D) candidates, that call is almost all optimizer: ask/tell
bookkeeping, moves and chaotic search. The problem has the closed loop's shape: horizon H = 10,
D = 2H = 20 (acceleration ±5 m/s² and turn-rate ±0.1 rad/s boxes as in the paper examples), warm
start zero, every registered population optimizer at its default budget (P = 30, 30 iterations;
CGWO with C_max = 5, 5460 evaluations per agent).

Each repeat times the whole call and, inside it, the objective calls; the optimizer-only time is
the difference. Printed per algorithm and A: the median and range of the optimizer-only time in
ms per call, the median per agent, and the median of the whole call.

Run ``python benchmarks/bench_optimizer_overhead.py [--repeats N] [--agents 1,3,10,30]
[--algorithms cgwo,gwo,pso] [--kernel auto|numpy]``; ``--kernel numpy`` switches off CGWO's
compiled steps (:mod:`swarmpc.optimizers.compiled`). It measures only; it asserts nothing. The
same script runs against older versions of the package (it needs only ``registry``, ``Bounds``
and ``minimize_many``).
"""

from __future__ import annotations

import argparse
import contextlib
import time
from collections.abc import Iterator, Sequence

import numpy as np

from swarmpc.optimizers import registry
from swarmpc.optimizers.base import Bounds, minimize_many

HORIZON = 10
ALGORITHMS = ("cgwo", "gwo", "pso")
AGENTS = (1, 3, 10, 30)


def problem_bounds(horizon: int = HORIZON) -> Bounds:
    """The box of the paper's local problem: accelerations ±5 m/s², turn rates ±0.1 rad/s."""
    return Bounds(
        np.r_[np.full(horizon, -5.0), np.full(horizon, -0.1)],
        np.r_[np.full(horizon, 5.0), np.full(horizon, 0.1)],
    )


def cheap_objective(x: np.ndarray) -> np.ndarray:
    """Sum of squares, (A, B, D) -> (A, B): as close to free as an objective of that shape gets."""
    return (x**2).sum(-1)


class TimedObjective:
    """:func:`cheap_objective` that adds up the time spent in it."""

    def __init__(self) -> None:
        self.seconds = 0.0

    def __call__(self, x: np.ndarray) -> np.ndarray:
        t0 = time.perf_counter()
        f = cheap_objective(x)
        self.seconds += time.perf_counter() - t0
        return f


def time_solve(name: str, agents: int, repeats: int) -> tuple[np.ndarray, np.ndarray]:
    """Seconds per ``minimize_many`` call for ``agents`` problems: (whole call, objective only),
    each of shape (repeats,)."""
    optimizer = registry.make(name, 30, 30, None)
    bounds = problem_bounds()
    warm = np.zeros((agents, bounds.dim))
    # Warm-up: imports, compiled code, caches.
    minimize_many(optimizer, cheap_objective, bounds, [np.random.default_rng(0)], warm[:1])
    total, inside = np.empty(repeats), np.empty(repeats)
    for repeat in range(repeats):
        rngs = [np.random.default_rng([repeat, k, 1]) for k in range(agents)]
        objective = TimedObjective()
        t0 = time.perf_counter()
        minimize_many(optimizer, objective, bounds, rngs, warm)
        total[repeat] = time.perf_counter() - t0
        inside[repeat] = objective.seconds
    return total, inside


@contextlib.contextmanager
def kernel(choice: str) -> Iterator[None]:
    """CGWO's compiled steps as chosen (``"auto"``: as installed); older versions lack them."""
    try:
        from swarmpc.optimizers import compiled
    except ImportError:
        yield
        return
    if choice == "auto":
        yield
    else:
        with compiled.use_compiled(False):
            yield


def main(argv: Sequence[str] | None = None) -> int:
    """Print the overhead table; returns 0."""
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--repeats", type=int, default=30)
    parser.add_argument("--agents", default=",".join(str(a) for a in AGENTS))
    parser.add_argument("--algorithms", default=",".join(ALGORITHMS))
    parser.add_argument("--kernel", choices=("auto", "numpy"), default="auto")
    args = parser.parse_args(argv)
    counts = [int(a) for a in args.agents.split(",")]
    names = args.algorithms.split(",")
    header = (
        f"{'algorithm':<10}{'A':>4}{'optimizer ms/call: median [min-max]':>38}"
        f"{'ms/agent':>10}{'whole call ms':>15}"
    )
    print(header)
    print("-" * len(header))
    with kernel(args.kernel):
        for name in names:
            for agents in counts:
                repeats = max(5, args.repeats // max(1, agents // 3))
                total, inside = time_solve(name, agents, repeats)
                own = (total - inside) * 1e3
                median = float(np.median(own))
                spread = f"{median:.2f} [{own.min():.2f}-{own.max():.2f}]"
                whole = float(np.median(total)) * 1e3
                print(f"{name:<10}{agents:>4}{spread:>38}{median / agents:>10.2f}{whole:>15.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
