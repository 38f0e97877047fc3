"""Speed against the fixed yardstick of SPEC section 13 (issue 14's targets).

``../shared/yardstick/yardstick.py`` (beside the repository) is a plain numpy GWO on a fixed
problem: it measures the machine, not swarmpc. Each round runs it as a subprocess, then, right
after, every variant below as a whole ``swarmpc run … --no-figures`` process; a variant's ratio
is (its wall time / its UAV-solves) ÷ that round's yardstick ms per solve, so both sides of the
ratio see the same machine load. Median [min–max] over the rounds.

Variants: Example 1 CGWO with the default ``--threads`` and with one thread (what a sweep worker
gets), and a 10 × 10 grid of 100 UAVs at 300 m with grid links and the default cost and solver,
every UAV solving every step (``trigger.enabled = false``). Then the scale table: the time per
step of such grids of N = 10 … 1000 UAVs in one process (``swarmpc.sim.loop.simulate``), the
fraction of real time it runs at (the 0.5 s step over the time a step takes), fitted log-log.

    python benchmarks/bench_yardstick.py             # prints the Markdown section
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import tomli_w

from bench_common import Spread, spread
from bench_generality import Case, case_data
from bench_loop import run_example
from swarmpc.config.catalog import resolve_scenario_path
from swarmpc.config.load import Scenario, load_scenario, parse_scenario
from swarmpc.sim.loop import simulate

__all__ = [
    "YARDSTICK_DIR",
    "FloorRow",
    "GridScaling",
    "YardRow",
    "fixed_yardstick_ms",
    "floor_benchmark",
    "yardstick_benchmark",
]

HERE = Path(__file__).resolve().parent
# ../shared/yardstick from the repository's root; SWARMPC_YARDSTICK_DIR points elsewhere (a
# worktree that is not beside shared/).
YARDSTICK_DIR = Path(
    os.environ.get("SWARMPC_YARDSTICK_DIR", HERE.parent.parent / "shared" / "yardstick")
)
EXAMPLE1 = "example1-circle-cgwo-v1"


def fixed_yardstick_ms(folder: Path = YARDSTICK_DIR) -> float:
    """The yardstick's median ms per solve (the last line it prints)."""
    done = subprocess.run(
        [sys.executable, str(folder / "yardstick.py")], capture_output=True, text=True, check=True
    )
    return float(done.stdout.strip().splitlines()[-1])


@dataclass(frozen=True)
class YardRow:
    """One variant over the rounds."""

    label: str
    threads: int | None  # ``--threads`` (None: the default)
    steps: int
    uav_solves: int
    kernel_threads: int
    wall_s: Spread
    cpu_s: Spread
    ms_per_solve: Spread
    ratio: Spread  # paired with the round's yardstick


@dataclass(frozen=True)
class GridScaling:
    """Time per step of an N-UAV grid (grid links, defaults, every UAV solving)."""

    n: int
    links: int
    s_per_step: Spread
    dt_s: float = 0.5

    @property
    def real_time(self) -> float:
        """The fraction of real time: the step's period over the median time a step takes."""
        return self.dt_s / self.s_per_step.median


def grid_data(n_side: int, steps: int, n: int | None = None) -> dict[str, object]:
    """The scenario of an n_side × n_side grid (or of ``n`` UAVs in the generators' grid, rows
    as near square as N allows) at 300 m, grid links, defaults, no trigger."""
    n = n_side * n_side if n is None else n
    case = Case(n=n, shape="grid", topology="grid", reference="line", seed=0)
    data = case_data(case, steps)
    data["name"] = f"grid{n}-bench"
    data["trigger"] = {"enabled": False}
    return data


def yardstick_benchmark(
    rounds: int = 5, grid_steps: int = 20, folder: Path = YARDSTICK_DIR
) -> tuple[list[YardRow], list[float]]:
    """The variants' rows and the yardstick's ms per round."""
    with tempfile.TemporaryDirectory(prefix="swarmpc-yard-") as tmp:
        grid_file = Path(tmp) / "grid100.toml"
        grid_file.write_text(tomli_w.dumps(grid_data(10, grid_steps)), encoding="utf-8")
        grid = f"100 UAVs, 10 × 10 grid, grid links, defaults, {grid_steps} steps"
        example = f"Example 1 CGWO ({EXAMPLE1})"
        variants: list[tuple[str, str, int | None]] = [
            (example, EXAMPLE1, None),
            (example, EXAMPLE1, 1),
            (grid, str(grid_file), None),
        ]
        runs: dict[int, list] = {i: [] for i in range(len(variants))}
        yard: list[float] = []
        for _ in range(rounds):
            yard.append(fixed_yardstick_ms(folder))
            for i, (_, name, threads) in enumerate(variants):
                runs[i].append(run_example(name, (), threads))
    rows = []
    for i, (label, name, threads) in enumerate(variants):
        done = runs[i]
        steps = grid_steps if name.endswith(".toml") else 400
        rows.append(
            YardRow(
                label=label,
                threads=threads,
                steps=steps,
                uav_solves=done[0].solves,
                kernel_threads=done[0].kernel_threads,
                wall_s=spread([r.wall_s for r in done]),
                cpu_s=spread([r.cpu_s for r in done]),
                ms_per_solve=spread([1e3 * r.wall_s / r.solves for r in done]),
                ratio=spread(
                    [1e3 * r.wall_s / r.solves / y for r, y in zip(done, yard, strict=True)]
                ),
            )
        )
    return rows, yard


@dataclass(frozen=True)
class FloorRow:
    """A part of a run's time that no change to swarmpc's steps can remove, over the rounds:
    its seconds and, paired with the round's yardstick, what it alone costs of the ratio."""

    label: str
    seconds: Spread
    ratio: Spread  # (seconds / solves) ÷ the round's yardstick ms, × 1e3
    solves: int  # the UAV-solves the ratio spreads it over


# A process that loads one function from numba's on-disk cache and calls it, with the console
# entry point's start (numba's BLAS probe skipped): the least any compiled swarmpc run pays.
_NUMBA_FLOOR = """\
from swarmpc.cli.numba_start import skip_numba_blas_probe
skip_numba_blas_probe()
import numba
@numba.njit(cache=True)
def one(x):
    return x + 1.0
one(1.0)
"""


def _process_s(args: Sequence[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(args, check=True, capture_output=True)
    return time.perf_counter() - t0


def _fused_ms_per_solve(scenario: Scenario) -> float:
    """The fused CGWO solves' wall time alone, ms per UAV-solve, of a closed loop in this
    process (default threads; a second run, the first having loaded the compiled code)."""
    from swarmpc.optimizers import fused

    simulate(scenario)
    spent = [0.0]
    solve = fused.solve

    def timed(*args: object) -> tuple[np.ndarray, ...]:
        t0 = time.perf_counter()
        try:
            return solve(*args)  # type: ignore[arg-type]
        finally:
            spent[0] += time.perf_counter() - t0

    fused.solve = timed  # type: ignore[assignment]
    try:
        log = simulate(scenario)
    finally:
        fused.solve = solve  # type: ignore[assignment]
    solves = int(np.asarray(log.solved).sum())
    return 1e3 * spent[0] / solves


def floor_benchmark(
    rounds: int = 5, grid_steps: int = 20, folder: Path = YARDSTICK_DIR
) -> list[FloorRow]:
    """What the targets leave for swarmpc's own steps. Each round: the yardstick, then a
    process that imports numpy, one that starts numba and calls one cached function (through
    the CLI's start), a 1-step Example 1 run (the three spread over Example 1's 1200
    UAV-solves), and the fused CGWO solves alone of a 100-UAV grid in this process."""
    solves = 1200  # Example 1: 400 steps × 3 UAVs
    grid = parse_scenario(grid_data(10, grid_steps))
    example = load_scenario(resolve_scenario_path(EXAMPLE1))
    with tempfile.TemporaryDirectory(prefix="swarmpc-floor-") as tmp:
        script = Path(tmp) / "numba_floor.py"
        script.write_text(_NUMBA_FLOOR, encoding="utf-8")
        _process_s([sys.executable, str(script)])  # compiles and caches it: not timed
        parts: dict[str, list[float]] = {}
        yard: list[float] = []
        for _ in range(rounds):
            yard.append(fixed_yardstick_ms(folder))
            parts.setdefault("python", []).append(
                _process_s([sys.executable, "-c", "import numpy"]))  # fmt: skip
            parts.setdefault("numba", []).append(_process_s([sys.executable, str(script)]))
            parts.setdefault("one step", []).append(
                run_example(EXAMPLE1, ("simulation.steps=1",)).wall_s)  # fmt: skip
            parts.setdefault("example kernel", []).append(_fused_ms_per_solve(example))
            parts.setdefault("kernel", []).append(_fused_ms_per_solve(grid))
    labels = {
        "python": ("a Python process that imports NumPy", solves),
        "numba": ("a process that starts numba and calls one cached compiled function", solves),
        "one step": ("Example 1, 1 step (`--set simulation.steps=1`), whole process", solves),
        "example kernel": ("Example 1 (400 steps): the fused CGWO solves alone, ms per "
                           "UAV-solve, default threads", 1),
        "kernel": (
            f"100-UAV grid ({grid_steps} steps): the fused CGWO solves alone, ms per "
            "UAV-solve, default threads",
            1,
        ),
    }
    rows = []
    for key, (label, n) in labels.items():
        values = parts[key]
        per = [(1e3 * v / n if n > 1 else v) / y for v, y in zip(values, yard, strict=True)]
        rows.append(FloorRow(label, spread(values), spread(per), n))
    return rows


def floor_markdown(rows: Sequence[FloorRow]) -> list[str]:
    """The floors' table (none without rows)."""
    if not rows:
        return []
    out = [
        "",
        "**What the targets leave** (the same rounds' machine, each row paired with a yardstick "
        "run just before it). The first three rows are whole processes, as Example 1's ratio "
        "counts them: their seconds spread over Example 1's 1200 UAV-solves give the part of "
        "its ratio they take before any step of swarmpc runs (target 0.07). The last two are "
        "the compiled solves alone, in one process, without the Python of the steps or the "
        "process's start: Example 1's (what its 1200 UAV-solves add to the 1-step run's "
        "share) and the 100-UAV grid's (target 0.10):",
        "",
        "| part | seconds (or ms per UAV-solve) | its ratio to the yardstick |",
        "| --- | --- | --- |",
    ]
    for r in rows:
        out.append(f"| {r.label} | {r.seconds.fmt(3)} | **{r.ratio.fmt(3)}** |")
    return out


SCALE_SIZES = (10, 30, 100, 300, 1000)
"""N of the scale table."""


def grid_scaling(sizes: Sequence[int] = SCALE_SIZES, steps: int = 6) -> list[GridScaling]:
    """Time per step (after the first, which includes set-up) of N-UAV grids with grid links."""
    out = []
    for n in sizes:
        scenario = parse_scenario(grid_data(0, steps, n=n))
        stamps: list[float] = []

        def tick(done: int, total: int, stamps: list[float] = stamps) -> None:
            stamps.append(time.perf_counter())

        simulate(scenario, progress=tick)
        per_step = np.diff(stamps)
        out.append(GridScaling(n, len(scenario.communication.links), spread(per_step),
                               scenario.simulation.dt_s))  # fmt: skip
    return out


def fit_slope(rows: Sequence[GridScaling]) -> float:
    """Log-log slope of the median time per step against N."""
    n = np.log([r.n for r in rows])
    t = np.log([r.s_per_step.median for r in rows])
    return float(np.polyfit(n, t, 1)[0])


def markdown(
    rows: Sequence[YardRow], yard: Sequence[float], scaling: Sequence[GridScaling]
) -> list[str]:
    """The section's lines."""
    out = [
        "## 2b. Against the fixed yardstick (`../shared/yardstick`, issue 14)",
        "",
        "Each round: `../shared/yardstick/yardstick.py` (a plain numpy GWO on a fixed problem, "
        f"median ms per 5460-evaluation solve: {spread(yard).fmt(3)} over {len(yard)} rounds), "
        "then "
        "each row as a whole `swarmpc --quiet run … --no-figures` process; ratio = (wall / "
        "UAV-solves) ÷ that round's yardstick ms. Targets: ≤ 0.07 for Example 1 with the "
        "default threads (stretch 0.05) and ≤ 0.10 for the 100-UAV grid of 100 steps. CPU is "
        "user + system time of the process.",
        "",
        "| run | --threads | kernel threads used | steps | UAV-solves | wall s | CPU s "
        "| ms per UAV-solve | ratio to the yardstick |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        out.append(
            f"| {r.label} | {'default' if r.threads is None else r.threads} | {r.kernel_threads} "
            f"| {r.steps} | {r.uav_solves} | {r.wall_s.fmt(3)} | {r.cpu_s.fmt(3)} "
            f"| {r.ms_per_solve.fmt(3)} | **{r.ratio.fmt(2)}** |"
        )
    if scaling:
        out += [
            "",
            "**Scale table.** Grids of N UAVs at 300 m (rows as near square as N allows), grid "
            "links (at most 4 neighbours), the defaults (H = 40 in blocks of 4, separation, "
            "the sense range), every UAV solving every step, in one process "
            "(`swarmpc.sim.loop.simulate`, default threads); the steps after the first, median "
            "[min–max]; real time = the 0.5 s step ÷ the median time per step:",
            "",
            "| N | links | steps timed | s per step | ms per UAV per step "
            "| fraction of real time |",
            "| --- | --- | --- | --- | --- | --- |",
        ]
        for g in scaling:
            per_uav = spread([1e3 * g.s_per_step.median / g.n])
            out.append(
                f"| {g.n} | {g.links} | {g.s_per_step.count} | {g.s_per_step.fmt(3)} "
                f"| {per_uav.fmt(3)} | {g.real_time:.2f} |"
            )
        slope = fit_slope(scaling)  # 1: linear
        out += ["", f"Fitted log-log slope of time per step against N: **{slope:.2f}**."]
    return [*out, ""]


@dataclass(frozen=True)
class YardResults:
    """The section's measurements (None: the yardstick folder is absent)."""

    rows: list[YardRow]
    yard_ms: list[float]
    scaling: list[GridScaling]
    floors: list[FloorRow] = field(default_factory=list)


def measure(
    rounds: int = 5,
    grid_steps: int = 100,
    sizes: Sequence[int] = SCALE_SIZES,
    scale_steps: int = 6,
) -> YardResults | None:
    """Every measurement of the section, or None without the yardstick."""
    if not (YARDSTICK_DIR / "yardstick.py").is_file():
        return None
    rows, yard = yardstick_benchmark(rounds, grid_steps)
    floors = floor_benchmark(rounds, min(grid_steps, 20))
    return YardResults(rows, yard, grid_scaling(sizes, steps=scale_steps), floors)


def section(res: YardResults | None) -> list[str]:
    """The section, or a note when the yardstick folder is absent."""
    if res is None:
        return [
            "## 2b. Against the fixed yardstick (`../shared/yardstick`, issue 14)",
            "",
            f"Skipped: {YARDSTICK_DIR} is absent on this machine.",
            "",
        ]
    return [*markdown(res.rows, res.yard_ms, res.scaling)[:-1], *floor_markdown(res.floors), ""]


if __name__ == "__main__":
    print("\n".join(section(measure())))
