"""Closed-loop benchmarks: shipped examples as whole processes, scaling in N, and a profile."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from bench_common import Spread, line_scenario, spread
from swarmpc.catalog import resolve_scenario_path
from swarmpc.scenario import load_scenario, parse_scenario
from swarmpc.sim import simulate

__all__ = [
    "LoopRow",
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
    steps: int
    uav_solves: int
    wall_s: Spread
    solves_per_s: Spread
    s_per_solve: Spread


def _swarmpc_command() -> list[str]:
    script = Path(sys.executable).with_name("swarmpc")
    if script.exists():
        return [str(script)]
    found = shutil.which("swarmpc")
    return [found] if found else [sys.executable, "-m", "swarmpc"]


def run_example(name: str, overrides: Sequence[str] = ()) -> tuple[float, int, str]:
    """Wall time of the whole process, UAV-solves from its ``summary.json``, and its algorithm."""
    with tempfile.TemporaryDirectory(prefix="swarmpc-bench-") as tmp:
        out = Path(tmp) / "run"
        cmd = [*_swarmpc_command(), "--quiet", "run", name, "--out", str(out), "--no-figures"]
        for item in overrides:
            cmd += ["--set", item]
        t0 = time.perf_counter()
        done = subprocess.run(cmd, capture_output=True, text=True, check=False)
        wall = time.perf_counter() - t0
        if done.returncode != 0:
            raise RuntimeError(f"{' '.join(cmd)} failed ({done.returncode}): {done.stderr[-2000:]}")
        summary = json.loads((out / "summary.json").read_text())
    solves = sum(int(v["total"]) for v in summary["solves"].values())
    return wall, solves, str(summary.get("algorithm", "?"))


def closed_loop_benchmark(
    names: Sequence[str], repeats: int, steps: int | None = None
) -> list[LoopRow]:
    """Run every named scenario ``repeats`` times as a subprocess (optionally fewer steps)."""
    rows = []
    for name in names:
        overrides = [f"simulation.steps={steps}"] if steps is not None else []
        runs = [run_example(name, overrides) for _ in range(repeats)]
        walls = [w for w, _, _ in runs]
        solves = runs[0][1]
        n_steps = steps or load_scenario(resolve_scenario_path(name)).simulation.steps
        rows.append(
            LoopRow(
                scenario=name,
                algorithm=runs[0][2],
                steps=n_steps,
                uav_solves=solves,
                wall_s=spread(walls),
                solves_per_s=spread([s / w for w, s, _ in runs]),
                s_per_solve=spread([w / s for w, s, _ in runs]),
            )
        )
    return rows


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
    :func:`swarmpc.sim.simulate` (in-process, so interpreter start-up is not counted).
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
    """pyinstrument profile of :func:`swarmpc.sim.simulate` on a shipped scenario.

    Returns the first ``lines`` lines of the call-tree text output, the ``lines`` functions
    with the most self time, and a one-line summary (duration, CPU time, samples, shares).
    """
    from pyinstrument import Profiler

    scenario = load_scenario(resolve_scenario_path(name), [f"simulation.steps={steps}"])
    profiler = Profiler(interval=0.001)
    profiler.start()
    simulate(scenario)
    session = profiler.stop()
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


_PARTS = {
    "cost objective (rollout + cost terms)": ("objective", "mpc.py"),
    "optimizer ask": ("ask", "cgwo.py"),
    "optimizer tell": ("tell", "cgwo.py"),
    "message exchange": ("exchange", "sim.py"),
    "trigger decisions": ("decide", "agent.py"),
}


def _shares(session: Any) -> dict[str, float]:
    """Share of the profiled time spent inside a few named functions (outermost calls only)."""
    root = session.root_frame()
    if root is None or root.time <= 0:
        return {}
    totals = dict.fromkeys(_PARTS, 0.0)

    def visit(frame: Any) -> None:
        for part, (function, file) in _PARTS.items():
            if frame.function == function and str(frame.file_path or "").endswith(file):
                totals[part] += frame.time
                return
        for child in frame.children:
            visit(child)

    visit(root)
    return {k: v / root.time for k, v in totals.items()}
