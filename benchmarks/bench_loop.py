"""Closed-loop benchmarks: shipped examples as whole processes, scaling in N, and a profile."""

from __future__ import annotations

import json
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from bench_common import Spread, line_scenario, spread
from swarmpc.config.catalog import resolve_scenario_path
from swarmpc.config.load import load_scenario, parse_scenario
from swarmpc.sim.loop import simulate

__all__ = [
    "LoopRow",
    "RunTiming",
    "ScalingRow",
    "closed_loop_benchmark",
    "fit_slope",
    "profile_closed_loop",
    "scaling_benchmark",
]


@dataclass(frozen=True)
class LoopRow:
    """One shipped example run as ``swarmpc run NAME --out DIR --no-figures``."""

    scenario: str
    algorithm: str
    threads: int | None  # ``--threads`` (None: the default, every core)
    steps: int
    uav_solves: int
    wall_s: Spread
    cpu_s: Spread  # user + system time of the process
    solves_per_s: Spread
    s_per_solve: Spread
    kernel_threads: int = 1  # what the runs recorded in summary.json
    # (wall / UAV-solves) ÷ the yardstick's time per solve measured in the same round, and
    # those yardstick times (ms); None without a yardstick.
    paired_ratio: Spread | None = None
    yardstick_ms: Spread | None = None


def _swarmpc_command() -> list[str]:
    script = Path(sys.executable).with_name("swarmpc")
    if script.exists():
        return [str(script)]
    found = shutil.which("swarmpc")
    return [found] if found else [sys.executable, "-m", "swarmpc"]


def _children_cpu_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


@dataclass(frozen=True)
class RunTiming:
    """One ``swarmpc run`` process: wall and CPU time (user + system) and, from its
    ``summary.json``, the UAV-solves, the algorithm and the kernel threads."""

    wall_s: float
    cpu_s: float
    solves: int
    algorithm: str
    kernel_threads: int


def run_example(name: str, overrides: Sequence[str] = (), threads: int | None = None) -> RunTiming:
    """Run a scenario as ``swarmpc --quiet run NAME --out TMP --no-figures [--threads N]``."""
    with tempfile.TemporaryDirectory(prefix="swarmpc-bench-") as tmp:
        out = Path(tmp) / "run"
        cmd = [*_swarmpc_command(), "--quiet", "run", name, "--out", str(out), "--no-figures"]
        if threads is not None:
            cmd += ["--threads", str(threads)]
        for item in overrides:
            cmd += ["--set", item]
        cpu0 = _children_cpu_s()
        t0 = time.perf_counter()
        done = subprocess.run(cmd, capture_output=True, text=True, check=False)
        wall = time.perf_counter() - t0
        cpu = _children_cpu_s() - cpu0
        if done.returncode != 0:
            raise RuntimeError(f"{' '.join(cmd)} failed ({done.returncode}): {done.stderr[-2000:]}")
        summary = json.loads((out / "summary.json").read_text())
    solves = sum(int(v["total"]) for v in summary["solves"].values())
    return RunTiming(
        wall, cpu, solves, str(summary.get("algorithm", "?")), int(summary["kernel_threads"])
    )


def closed_loop_benchmark(
    names: Sequence[str],
    repeats: int,
    steps: int | None = None,
    single_thread: Sequence[str] = (),
    yardstick: Callable[[], float] | None = None,
) -> list[LoopRow]:
    """Run every named scenario ``repeats`` times as a subprocess (optionally fewer steps).

    The scenarios in ``single_thread`` are also run with ``--threads 1``. The runs are
    interleaved (one of each, then the next round), so that a change in the machine's load
    affects every row alike. ``yardstick()`` (ms per yardstick solve), if given, runs at the
    start of every round; each row's ratio is then paired round by round.
    """
    variants: list[tuple[str, int | None]] = [(n, None) for n in names]
    variants += [(n, 1) for n in single_thread]
    overrides = [f"simulation.steps={steps}"] if steps is not None else []
    runs: dict[tuple[str, int | None], list[RunTiming]] = {v: [] for v in variants}
    yard: list[float] = []
    for _ in range(repeats):
        if yardstick is not None:
            yard.append(yardstick())
        for name, threads in variants:
            runs[name, threads].append(run_example(name, overrides, threads))
    rows = []
    for (name, threads), done in runs.items():
        walls = [r.wall_s for r in done]
        solves = done[0].solves
        n_steps = steps or load_scenario(resolve_scenario_path(name)).simulation.steps
        rows.append(
            LoopRow(
                scenario=name,
                algorithm=done[0].algorithm,
                threads=threads,
                steps=n_steps,
                uav_solves=solves,
                wall_s=spread(walls),
                cpu_s=spread([r.cpu_s for r in done]),
                solves_per_s=spread([r.solves / r.wall_s for r in done]),
                s_per_solve=spread([r.wall_s / r.solves for r in done]),
                kernel_threads=done[0].kernel_threads,
                paired_ratio=_paired(done, yard),
                yardstick_ms=spread(yard) if yard else None,
            )
        )
    return rows


def _paired(done: Sequence[RunTiming], yard: Sequence[float]) -> Spread | None:
    """(wall ms / UAV-solves) ÷ the same round's yardstick ms, over the rounds."""
    if not yard:
        return None
    return spread([1e3 * r.wall_s / r.solves / y for r, y in zip(done, yard, strict=True)])


@dataclass(frozen=True)
class ScalingRow:
    """Time per closed-loop step for N UAVs."""

    n_uavs: int
    links: int
    steps: int
    step_s: Spread
    per_uav_ms: Spread


def scaling_benchmark(
    sizes: Sequence[int], steps: int, population: int = 30, iterations: int = 30
) -> list[ScalingRow]:
    """N UAVs line abreast (1000 m), chain topology, straight line, CGWO solving every step.

    Each step's wall time is taken between consecutive progress callbacks of
    :func:`swarmpc.sim.loop.simulate` (in-process, so interpreter start-up is not counted).
    """
    rows = []
    solver = {"algorithm": "cgwo", "population": population, "iterations": iterations}
    for n in sizes:
        scenario = parse_scenario(
            line_scenario(n, name=f"bench-line-n{n}-v1", steps=steps, solver=solver)
        )
        stamps: list[float] = []

        def progress(done: int, total: int, stamps: list[float] = stamps) -> None:
            stamps.append(time.perf_counter())

        stamps.append(time.perf_counter())
        simulate(scenario, progress=progress)
        per_step = np.diff(np.asarray(stamps))
        rows.append(
            ScalingRow(
                n_uavs=n,
                links=n - 1,
                steps=steps,
                step_s=spread(per_step),
                per_uav_ms=spread(1e3 * per_step / n),
            )
        )
    return rows


def fit_slope(rows: Sequence[ScalingRow]) -> float:
    """Least-squares slope of log(median time per step) against log(N)."""
    n = np.log([r.n_uavs for r in rows])
    t = np.log([r.step_s.median for r in rows])
    return float(np.polyfit(n, t, 1)[0])


def profile_closed_loop(name: str, steps: int, lines: int = 25) -> tuple[str, str, str]:
    """pyinstrument profile of :func:`swarmpc.sim.loop.simulate` on a shipped scenario.

    The compiled kernel runs on one thread (pyinstrument samples the main thread only), after
    a 2-step warm-up run that loads the compiled code, so one-time start-up is not in it.
    Returns the first ``lines`` lines of the call-tree text output, the ``lines`` functions
    with the most self time, and a one-line summary (duration, CPU time, samples, shares).
    """
    from pyinstrument import Profiler

    from swarmpc.cost.kernel import kernel_threads, set_kernel_threads

    before = kernel_threads()
    set_kernel_threads(1)
    try:
        simulate(load_scenario(resolve_scenario_path(name), ["simulation.steps=2"]))
        scenario = load_scenario(resolve_scenario_path(name), [f"simulation.steps={steps}"])
        profiler = Profiler(interval=0.001)
        profiler.start()
        simulate(scenario)
        session = profiler.stop()
    finally:
        set_kernel_threads(before)
    tree = profiler.output_text(unicode=False, color=False)

    def head(text: str) -> str:
        body = text.splitlines()
        start = next((k + 1 for k, ln in enumerate(body) if ln.startswith("Profile at")), 0)
        kept = [ln for ln in body[start:] if ln.strip()]
        return "\n".join(kept[:lines])

    summary = (
        f"{session.duration:.2f} s wall, {session.cpu_time:.2f} s CPU, "
        f"{session.sample_count} samples"
    )
    shares = _shares(session)
    if shares:
        summary += "; " + ", ".join(f"{k} {v:.0%}" for k, v in shares.items())
    return head(tree), _self_times(session, lines), summary


def _self_times(session: Any, lines: int) -> str:
    """Time spent in each function's own code (not in its callees), largest first.

    pyinstrument puts a function's own time in a ``[self]`` child frame; it is credited to that
    function here, so the table names the function (file and line) rather than only its file.
    """
    root = session.root_frame()
    if root is None or root.time <= 0:
        return ""
    totals: dict[tuple[str, str, int], float] = {}

    def visit(frame: Any) -> None:
        real = [c for c in frame.children if c.function != "[self]"]
        if frame.function != "[self]":
            key = (frame.function, str(frame.file_path_short or ""), int(frame.line_no or 0))
            totals[key] = totals.get(key, 0.0) + frame.time - sum(c.time for c in real)
        for child in real:
            visit(child)

    visit(root)
    ranked = sorted(totals.items(), key=lambda kv: -kv[1])[:lines]
    return "\n".join(
        f"{t:8.3f} s {t / root.time:6.1%}  {fn}  {file}:{line}" for (fn, file, line), t in ranked
    )


# Parts of the closed loop: (function, file) of the outermost call, or (None, file) for every
# frame of a file. pyinstrument cannot see the Python caller of compiled numba code, so the
# kernels appear at the root of its tree under the name of the compiled Python function.
_PARTS: dict[str, tuple[str | None, str]] = {
    "fused CGWO solve with the cost kernel (compiled)": ("solve", "optimizers/fused.py"),
    "cost kernel called alone (compiled)": ("__call__", "cost/kernel.py"),
    "cost set-up per step": ("objective", "sim/build.py"),
    "optimizer ask (Python)": ("ask_many", "optimizers/cgwo.py"),
    "optimizer tell (Python)": ("tell_many", "optimizers/cgwo.py"),
    "compiled optimizer steps called alone": (None, "optimizers/compiled.py"),
    "local problems from messages": ("problem", "control/agent.py"),
    "message exchange": ("exchange", "sim/transport.py"),
    "trigger decisions": ("decide", "control/agent.py"),
}


def _shares(session: Any) -> dict[str, float]:
    """Share of the profiled time spent inside a few named functions (outermost calls only)."""
    root = session.root_frame()
    if root is None or root.time <= 0:
        return {}
    totals = dict.fromkeys(_PARTS, 0.0)

    def visit(frame: Any) -> None:
        for part, (function, file) in _PARTS.items():
            named = function is None or frame.function == function
            if named and str(frame.file_path or "").endswith(file):
                totals[part] += frame.time
                return
        for child in frame.children:
            visit(child)

    visit(root)
    return {k: v / root.time for k, v in totals.items()}
