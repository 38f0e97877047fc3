"""IPOPT in the closed loop with interpreted or compiled derivatives, CGWO beside it.

Each run is one ``swarmpc.sim.loop.simulate`` of a shipped example (seed 0, cost kernel on one
thread) in a fresh process, so numba's and CasADi's set-up counts the same for every mode.
Modes: ``cgwo``; ``interpreted`` (IPOPT, CasADi's virtual machine); ``cold`` (IPOPT with
``derivatives = "compiled"`` and an empty cache, so the compile is inside the run); ``warm``
(compiled, library already in the cache). Prints one line per run and the medians per mode.

    PYTHONPATH=src python benchmarks/bench_ipopt_derivatives.py example1-circle-cgwo-v1 \\
        --steps 40 --repeats 3 --modes cgwo interpreted cold warm

Figures: benchmarks/RESULTS.md section 9.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

MODES = ("cgwo", "interpreted", "cold", "warm")


def one_run(scenario: str, steps: int, mode: str) -> dict[str, float]:
    """Run the scenario once in this process; the figures of the run."""
    from swarmpc.config.load import load_scenario
    from swarmpc.cost.kernel import set_kernel_threads
    from swarmpc.io.write import series_of
    from swarmpc.sim.loop import simulate

    overrides = [f"simulation.steps={steps}", "simulation.seed=0"]
    if mode != "cgwo":
        overrides.append("solver.algorithm=ipopt")
        derivatives = "interpreted" if mode == "interpreted" else "compiled"
        overrides.append(f'solver.ipopt.derivatives="{derivatives}"')
    set_kernel_threads(1)
    s = load_scenario(scenario, overrides)
    start = time.perf_counter()
    log = simulate(s)
    wall = time.perf_counter() - start
    solved = log.solved.astype(bool)
    times = log.solve_time_s[solved]
    series = series_of(log)  # as summary.json computes it
    return {
        "solves": float(times.size),
        "median_ms": 1e3 * float(np.median(times)),
        "mean_ms": 1e3 * float(np.mean(times)),  # includes the compile (inside a first solve)
        "wall_s": wall,
        "mean_cost": float(np.mean(log.cost[solved])),
        "centre_error_m": float(series.centre_error[-1]),
        # CPU of the whole process and its children (the C compiler), less sensitive to the
        # load of a shared machine than the wall times
        "cpu_s": sum(
            resource.getrusage(who).ru_utime + resource.getrusage(who).ru_stime
            for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)
        ),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario")
    parser.add_argument("--steps", type=int, default=40)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--modes", nargs="+", choices=MODES, default=list(MODES))
    parser.add_argument("--child", choices=MODES, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child:
        print(json.dumps(one_run(args.scenario, args.steps, args.child)))
        return 0
    rows: dict[str, list[dict[str, float]]] = {m: [] for m in args.modes}
    command = [sys.executable, __file__, args.scenario, "--steps", str(args.steps), "--child"]
    with tempfile.TemporaryDirectory(prefix="swarmpc-bench-cache-") as cache:
        for repeat in range(args.repeats):
            for mode in args.modes:
                env = dict(os.environ)
                # an empty cache for every cold run, one shared by the warm runs
                folder = Path(cache) / (f"cold-{repeat}" if mode == "cold" else "shared")
                env["SWARMPC_CACHE_DIR"] = str(folder)
                if mode == "warm" and not (folder / "ipopt").is_dir():
                    # fill the cache once, outside the timed runs
                    subprocess.run([*command, "warm"], env=env, check=True, capture_output=True)
                done = subprocess.run(
                    [*command, mode], env=env, check=True, capture_output=True, text=True
                )
                row = json.loads(done.stdout.strip().splitlines()[-1])
                rows[mode].append(row)
                print(mode, repeat, json.dumps(row), flush=True)
    print(f"medians over {args.repeats} runs, {args.scenario}, {args.steps} steps:")
    for mode, runs in rows.items():
        keys = runs[0].keys()
        medians = {k: round(float(np.median([r[k] for r in runs])), 4) for k in keys}
        print(mode, json.dumps(medians))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
