"""Sweep throughput: runs per minute on the process pool with 1 and 2 workers, and Ray's cost.

Not a test: it measures and prints (or, with ``--write``, replaces the "Sweeps" section of
``benchmarks/RESULTS.md``). The run is a short Example 1 (``--steps`` steps, population and
iterations 10, no figures), so the numbers weigh the sweep machinery (worker start, task
dispatch, folder writing) more than a long run would; the speed-up with workers is that of
short runs, an upper bound on the overhead share.

    python benchmarks/bench_sweep.py [--runs 8] [--steps 10] [--write]
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import re
import shutil
import tempfile
import time
from pathlib import Path

from bench_common import REPO, machine_info
from swarmpc.report.sweep import SweepCase, SweepSpec
from swarmpc.report.sweep_backends import run_sweep

SECTION = "## 5. Sweeps (`bench_sweep.py`)"


def _spec(runs: int, steps: int) -> SweepSpec:
    from swarmpc.config.catalog import resolve_scenario_path

    scenario = str(resolve_scenario_path("example1-circle-cgwo-v1"))
    overrides = (
        f"simulation.steps={steps}",
        "solver.population=10",
        "solver.iterations=10",
    )
    return SweepSpec("bench", "", scenario, tuple(range(runs)), (),
                     (SweepCase("base", overrides, (), scenario),))  # fmt: skip


def _sweep_seconds(backend: str, workers: int, runs: int, steps: int) -> tuple[float, float, float]:
    """(total s, s until the first run finished, steady runs/min).

    Steady: between the ``workers``-th finished run and the last one, so that workers
    finishing their first runs together (after starting together) do not inflate it.
    """
    folder = Path(tempfile.mkdtemp(prefix="bench-sweep-"))
    stamps: list[float] = []

    def progress(done: int, total: int, failed: int) -> None:
        if done:
            stamps.append(time.perf_counter())

    try:
        t0 = time.perf_counter()
        result = run_sweep(_spec(runs, steps), folder / "out", backend=backend, workers=workers,
                           report=False, on_progress=progress)  # fmt: skip
        elapsed = time.perf_counter() - t0
        if result.ran != runs or result.failed:
            raise RuntimeError(f"{backend}: {result}")
        w = min(workers, len(stamps)) - 1
        span = stamps[-1] - stamps[w]
        steady = (len(stamps) - 1 - w) / span * 60 if span > 0 else 0.0
        return elapsed, stamps[0] - t0, steady
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def _noop() -> None:
    return None


def _ray_overhead(tasks: int) -> tuple[float, float] | None:
    """(seconds to start a local Ray, ms per no-op task round trip), or None without Ray."""
    try:
        import ray
    except ImportError:
        return None
    t0 = time.perf_counter()
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    started = time.perf_counter() - t0
    try:
        remote = ray.remote(num_cpus=1)(_noop)
        ray.get([remote.remote() for _ in range(10)])  # warm the workers
        t1 = time.perf_counter()
        ray.get([remote.remote() for _ in range(tasks)])
        per_task_ms = (time.perf_counter() - t1) / tasks * 1e3
    finally:
        ray.shutdown()
    return started, per_task_ms


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=8)
    parser.add_argument("--steps", type=int, default=10)
    parser.add_argument("--write", action="store_true", help="update benchmarks/RESULTS.md")
    args = parser.parse_args()
    info = machine_info()
    rows = []
    for backend, workers in (("process", 1), ("process", 2), ("ray", 2)):
        if backend == "ray" and importlib.util.find_spec("ray") is None:
            continue
        seconds, first, steady = _sweep_seconds(backend, workers, args.runs, args.steps)
        rows.append((backend, workers, seconds, args.runs / seconds * 60, first, steady))
        print(f"{backend} x{workers}: {args.runs} runs in {seconds:.1f} s "
              f"= {args.runs / seconds * 60:.1f} runs/min; first after {first:.1f} s, "
              f"then {steady:.1f} runs/min")  # fmt: skip
    base = next(r for r in rows if r[:2] == ("process", 1))
    overhead = _ray_overhead(200)
    lines = [
        SECTION,
        "",
        f"Measured {info['date']} at commit {info['commit']}, load average {info['load']} "
        f"({info['cores']}). Each sweep: {args.runs} runs of Example 1 with "
        f"`simulation.steps={args.steps}`, population and iterations 10, no figures; time "
        "from `run_sweep` call to return (worker or cluster start included, report not). "
        "Steady: runs per minute from the moment every worker has finished one run to the "
        "end, i.e. without worker start-up.",
        "",
        "| backend | workers | wall s | runs / min | speed-up vs process x1 | first run done s "
        "| steady runs / min | steady speed-up |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    for backend, workers, seconds, rpm, first, steady in rows:
        lines.append(f"| {backend} | {workers} | {seconds:.1f} | {rpm:.1f} | "
                     f"{rpm / base[3]:.2f} | {first:.1f} | {steady:.1f} | "
                     f"{steady / base[5]:.2f} |")  # fmt: skip
    if overhead is not None:
        lines += [
            "",
            f"Ray: starting a local cluster (2 CPUs) took {overhead[0]:.1f} s; a no-op task "
            f"round trip costs {overhead[1]:.2f} ms per task (200 tasks, warm workers).",
        ]
    lines += [
        "",
        "With a load average above the core count the machine was shared with other work, and "
        "speed-ups with workers say little about the sweep; rerun on an idle machine to see "
        "them. Ray's runs return their files to the driver, which writes the folders, so part "
        "of each run's work moves to the driver process.",
    ]
    text = "\n".join(lines) + "\n"
    print(text)
    if args.write:
        path = REPO / "benchmarks" / "RESULTS.md"
        old = path.read_text(encoding="utf-8")
        pattern = re.compile(re.escape(SECTION) + r".*?(?=\n## |\Z)", re.DOTALL)
        if SECTION in old:
            new = pattern.sub(lambda _: text.rstrip("\n"), old)
        else:
            new = old.rstrip() + "\n\n" + text
        tmp = path.with_suffix(".md.tmp")
        tmp.write_text(new, encoding="utf-8")
        os.replace(tmp, path)


if __name__ == "__main__":
    main()
