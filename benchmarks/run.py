"""Run the swarmpc benchmarks and write ``benchmarks/RESULTS.md`` from the measurements.

Usage::

    python benchmarks/run.py            # full run (about 15 minutes on 2 cores)
    python benchmarks/run.py --quick    # smoke check, writes benchmarks/RESULTS-quick.md

Sections: (1) FHOCP solves of every registered optimizer and a plain numpy GWO yardstick on
fixed snapshots, against J_ref from a many-start IPOPT solve, and (1b) CGWO's options on the
same snapshots; (2) the shipped examples as whole
``swarmpc run`` processes; (3) time per step against the number of UAVs; (4) a pyinstrument
profile of the Example 1 closed loop. See ``benchmarks/README.md``.
"""

from __future__ import annotations

import argparse
import re
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bench_cgwo_options import OptionRow, options_benchmark
from bench_common import machine_info
from bench_fhocp import (
    YARDSTICK,
    YARDSTICK_COMPILED,
    Snapshot,
    SolverRow,
    example1_snapshot,
    example3_snapshot,
    fhocp_benchmark,
    reference_solutions,
    synthetic_zone_snapshot,
    yardstick_burst_ms,
)
from bench_loop import (
    LoopRow,
    ScalingRow,
    closed_loop_benchmark,
    fit_slope,
    profile_closed_loop,
    scaling_benchmark,
)
from bench_yardstick import YardResults
from bench_yardstick import fit_slope as fit_slope_grid
from bench_yardstick import measure as yardstick_measure
from bench_yardstick import section as yardstick_section
from swarmpc.config.catalog import shipped_scenarios
from swarmpc.cost.kernel import kernel_threads, set_kernel_threads

__all__ = ["Config", "fhocp_benchmark", "main", "render", "run"]

HERE = Path(__file__).resolve().parent
EXAMPLE1 = "example1-circle-cgwo-v1"


@dataclass(frozen=True)
class Config:
    """How much to measure."""

    mode: str
    seeds: int
    loop_repeats: int
    loop_steps: int | None  # None: the scenario's own steps
    scaling_sizes: tuple[int, ...]
    scaling_steps: int
    profile_steps: int
    yard_rounds: int
    yard_grid_steps: int
    yard_sizes: tuple[int, ...]  # N of the scale table
    yard_scale_steps: int


FULL = Config(
    "full",
    seeds=20,
    loop_repeats=3,
    loop_steps=None,
    scaling_sizes=(3, 10, 30, 100),
    scaling_steps=10,
    profile_steps=400,
    yard_rounds=5,  # the machine's speed drifts within minutes: more rounds, a steadier median
    yard_grid_steps=100,
    yard_sizes=(10, 30, 100, 300, 1000),
    yard_scale_steps=6,
)
QUICK = Config(
    "quick",
    seeds=3,
    loop_repeats=1,
    loop_steps=20,
    scaling_sizes=(3, 10, 30),
    scaling_steps=3,
    profile_steps=20,
    yard_rounds=1,
    yard_grid_steps=3,
    yard_sizes=(10, 30),
    yard_scale_steps=3,
)


@dataclass
class Results:
    config: Config
    machine: dict[str, str]
    snapshots: list[Snapshot]
    references: dict[str, list[tuple[np.ndarray, float]]]
    fhocp: list[SolverRow]
    options: list[OptionRow]
    loop: list[LoopRow]
    scaling: list[ScalingRow]
    profile: tuple[str, str, str]
    yard: YardResults | None
    seconds: float


def _log(message: str) -> None:
    print(f"[bench] {message}", file=sys.stderr, flush=True)


def run(config: Config) -> Results:
    """Measure everything ``config`` asks for."""
    t0 = time.perf_counter()
    machine = machine_info()
    _log("snapshots")
    snapshots = [example1_snapshot()]
    zone = example3_snapshot()
    snapshots.append(zone if zone is not None else synthetic_zone_snapshot())
    _log("J_ref (many-start IPOPT)")
    references = {s.label: reference_solutions(s) for s in snapshots}
    _log(f"FHOCP benchmark, {config.seeds} seeds")
    # One kernel thread, like the numpy yardstick and IPOPT: the times per solve compare the
    # algorithms, not the cores (the closed-loop section measures both thread counts).
    threads = kernel_threads()
    set_kernel_threads(1)
    try:
        fhocp = fhocp_benchmark(snapshots, config.seeds, references=references)
        _log("CGWO options")
        options = options_benchmark(snapshots, config.seeds, references, full=config.mode == "full")
    finally:
        set_kernel_threads(threads)
    names = list(shipped_scenarios())
    _log(f"closed loop: {len(names)} shipped scenarios x {config.loop_repeats}")
    ex1_snapshot = snapshots[0]
    loop = closed_loop_benchmark(
        names,
        config.loop_repeats,
        config.loop_steps,
        single_thread=[EXAMPLE1],
        yardstick=lambda: yardstick_burst_ms(ex1_snapshot),
    )
    _log(f"scaling: N = {config.scaling_sizes}")
    scaling = scaling_benchmark(config.scaling_sizes, config.scaling_steps)
    _log("fixed yardstick: Example 1 and a 100-UAV grid, paired rounds")
    yard = yardstick_measure(
        config.yard_rounds, config.yard_grid_steps, config.yard_sizes, config.yard_scale_steps
    )
    _log("profile")
    profile = _profile(config.profile_steps)
    return Results(
        config,
        machine,
        snapshots,
        references,
        fhocp,
        options,
        loop,
        scaling,
        profile,
        yard,
        time.perf_counter() - t0,
    )


def _profile(steps: int) -> tuple[str, str, str]:
    return profile_closed_loop(EXAMPLE1, steps)


# -- rendering ----------------------------------------------------------------------------------
def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "|" + "|".join(" --- " for _ in header) + "|"]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return out


def _yardstick_ms(rows: Sequence[SolverRow], snapshot: str) -> float:
    for r in rows:
        if r.snapshot == snapshot and r.optimizer == YARDSTICK:
            return r.ms.median
    raise KeyError(snapshot)


def render(res: Results) -> str:
    """The Markdown report."""
    cfg = res.config
    ex1 = res.snapshots[0].label
    yard_ms = _yardstick_ms(res.fhocp, ex1)
    lines = [
        "# swarmpc benchmark results",
        "",
        f"Written by `python benchmarks/run.py{' --quick' if cfg.mode == 'quick' else ''}` "
        f"({cfg.mode} mode, {res.seconds / 60:.1f} min). Every number below was measured in that "
        "run; none is edited by hand. The machine is shared and noisy, so compare ratios measured "
        "in the same run rather than absolute times across runs.",
        "",
        "## Machine",
        "",
        *_table(
            ["", ""],
            [[k, v] for k, v in res.machine.items() if k != "load"]
            + [["load average at start (1/5/15 min)", res.machine["load"]]],
        ),
        "",
    ]
    lines += _headline(res, yard_ms)
    lines += _fhocp_section(res)
    lines += _options_section(res)
    lines += _loop_section(res, yard_ms)
    lines += yardstick_section(res.yard)
    lines += _scaling_section(res)
    lines += _profile_section(res)
    return "\n".join(lines) + "\n"


def _headline(res: Results, yard_ms: float) -> list[str]:
    out = ["## Headline", ""]
    if res.yard is not None:
        parts = [
            f"{r.label.split(' (')[0].split(',')[0]}, "
            f"{'default threads' if r.threads is None else f'--threads {r.threads}'}: "
            f"**{r.ratio.fmt(2)}** ({r.ms_per_solve.fmt(3)} ms per UAV-solve, CPU "
            f"{r.cpu_s.median:.1f} s for {r.wall_s.median:.1f} s wall)"
            for r in res.yard.rows
        ]
        out.append(
            "- **Against the fixed yardstick** (`../shared/yardstick`, section 2b; targets "
            "≤ 0.07 for Example 1, ≤ 0.10 for the 100-UAV grid): " + "; ".join(parts) + "."
        )
        if len(res.yard.scaling) >= 2:
            out.append(
                f"- **Scale table** (defaults, grid links, in-process): time per step ∝ "
                f"N^{fit_slope_grid(res.yard.scaling):.2f} for N = "
                f"{', '.join(str(g.n) for g in res.yard.scaling)}; "
                f"{res.yard.scaling[-1].n} UAVs at {res.yard.scaling[-1].real_time:.2f} of "
                "real time."
            )
    ex1 = next((r for r in res.loop if r.scenario == EXAMPLE1 and r.threads is None), None)
    one = next((r for r in res.loop if r.scenario == EXAMPLE1 and r.threads == 1), None)
    if ex1 is not None:
        out.append(
            f"- **Closed loop vs the suite's own yardstick** (`swarmpc run {EXAMPLE1} "
            "--no-figures`, whole "
            f"process, compiled kernel on {_threads(ex1)}): {ex1.s_per_solve.fmt(3, 1e3)} ms per "
            f"UAV-solve; {_ratio_text(ex1, yard_ms)} (target ≤ 0.2, aim 0.15). The process used "
            f"{ex1.cpu_s.median:.2f} s of CPU for {ex1.wall_s.median:.2f} s of wall time."
        )
        if one is not None:
            out.append(
                f"- The same on one thread (`--threads 1`, what each worker of a process pool "
                f"gets): {one.s_per_solve.fmt(3, 1e3)} ms per UAV-solve; "
                f"{_ratio_text(one, yard_ms)}."
            )
        compiled = next(
            (r.ms.median for r in res.fhocp
             if r.snapshot == res.snapshots[0].label and r.optimizer == YARDSTICK_COMPILED),
            None,
        )  # fmt: skip
        if compiled is not None:
            out.append(
                f"- The same yardstick GWO on the compiled cost kernel takes {compiled:.1f} ms per "
                f"solve; against it the closed loop's ratio is "
                f"**{ex1.s_per_solve.median * 1e3 / compiled:.2f}** (what batching alone buys)."
            )
    for snap in res.snapshots:
        parts = [
            f"{r.optimizer} {r.ratio.median:.4f}" for r in res.fhocp if r.snapshot == snap.label
        ]
        out.append(
            f"- **J/J_ref** (median over UAVs × seeds), {snap.label}: "
            + ", ".join(parts)
            + " (CGWO target ≤ 1.01)."
        )
    if len(res.scaling) >= 2:
        out.append(
            f"- **Scaling**: time per step ∝ N^{fit_slope(res.scaling):.2f} for N = "
            f"{', '.join(str(r.n_uavs) for r in res.scaling)} (chain topology, ≤ 2 neighbours)."
        )
    return [*out, ""]


def _fhocp_section(res: Results) -> list[str]:
    cfg = res.config
    out = [
        "## 1. FHOCP solves on fixed snapshots",
        "",
        "Each UAV's local problem is solved alone (single-UAV objective on the compiled cost "
        "kernel, run on one thread; the warm start of the closed loop in the first batch), "
        f"once per seed for {cfg.seeds} seeds; "
        "every registered optimizer at its default budget. Values are median [min–max] over "
        "UAVs × seeds. J_ref is the best of a many-start IPOPT solve of the same cost (512 "
        "screened points, 32 IPOPT starts, tol 1e-10); J/J_ref < 1 would mean an optimizer beat "
        "it. The yardstick is a plain vectorised numpy GWO in `benchmarks/bench_fhocp.py` (30 "
        "wolves, one batched cost call per iteration, 5460 evaluations). A warm-up solve runs "
        "before timing (IPOPT compiles its solver then). IPOPT's evaluations count the numpy "
        "screening rows plus IPOPT's own cost evaluations (gradient and Hessian evaluations "
        "not counted).",
        "",
    ]
    for snap in res.snapshots:
        out += [f"### {snap.label}", "", f"Snapshot: {snap.note}.", ""]
        refs = res.references[snap.label]
        ref_rows = []
        for k, p in enumerate(snap.problems):
            x, cost = refs[k]
            terms = snap.breakdown(k, x)
            ref_rows.append(
                [
                    p.name,
                    f"{cost:.6g}",
                    f"{terms['no_fly']:.4g}",
                    f"{terms['tracking']:.4g}",
                    f"{terms['distance']:.4g}",
                    f"{terms['angle']:.4g}",
                ]
            )
        out += _table(
            ["UAV", "J_ref", "no-fly term at x_ref", "tracking", "distance", "angle"], ref_rows
        )
        out.append("")
        rows = [r for r in res.fhocp if r.snapshot == snap.label]
        out += _table(
            ["optimizer", "budget", "ms per solve", "evaluations", "evaluations/s", "J/J_ref"],
            [
                [
                    r.optimizer,
                    r.budget,
                    r.ms.fmt(3),
                    r.evaluations.fmt(4),
                    r.evals_per_s.fmt(3),
                    r.ratio.fmt(5),
                ]
                for r in rows
            ],
        )
        out += ["", "Median J/J_ref per UAV:", ""]
        uavs = [p.name for p in snap.problems]
        out += _table(
            ["optimizer", *uavs],
            [[r.optimizer, *(f"{r.ratio_per_uav[u]:.5f}" for u in uavs)] for r in rows],
        )
        out.append("")
    return out


def _options_section(res: Results) -> list[str]:
    labels = [s.label for s in res.snapshots]
    out = [
        "### 1b. CGWO's options on the same snapshots",
        "",
        "Every `[solver.cgwo]` option of SPEC section 5 changed at CGWO's default budget (30 "
        "wolves, 30 iterations, C_max 5), on the same snapshots, seeds and J_ref as above "
        "(`benchmarks/bench_cgwo_options.py`). The last two rows are not CGWO: they spend the "
        "same evaluations on pack moves only, to show where the budget goes. Median [min–max] "
        "of J/J_ref over UAVs × seeds.",
        "",
    ]
    rows = [
        [
            r.label,
            str(r.evaluations),
            *(r.by_snapshot[label].ratio.fmt(5) for label in labels),
        ]
        for r in res.options
    ]
    out += _table(["variant", "evaluations", *(f"J/J_ref, {lb}" for lb in labels)], rows)
    cgwo = [r for r in res.options if not r.label.startswith("not CGWO")]
    if cgwo and labels:
        last = labels[-1]
        best = min(cgwo, key=lambda r: r.by_snapshot[last].ratio.median)
        out += [
            "",
            f"Best CGWO variant on {last}: {best.label}, "
            f"{best.by_snapshot[last].ratio.median:.4f} (target ≤ 1.01).",
        ]
    return [*out, ""]


def _ratio_text(row: LoopRow, yard_ms: float) -> str:
    """The ratio paired round by round (if measured), then against section 1's yardstick."""
    single = row.s_per_solve.median * 1e3 / yard_ms
    section1 = f"to section 1's yardstick ({yard_ms:.1f} ms per solve)"
    if row.paired_ratio is None:
        return f"ratio {section1} **{single:.2f}**"
    return (
        f"ratio to a yardstick burst run just before each round **{row.paired_ratio.fmt(2)}**, "
        f"{section1} {single:.2f}"
    )


def _threads(row: LoopRow) -> str:
    n = row.kernel_threads
    return "1 thread" if n == 1 else f"{n} threads"


def _yard_rounds(res: Results) -> str:
    times = next((r.yardstick_ms for r in res.loop if r.yardstick_ms is not None), None)
    return "" if times is None else f" (yardstick per round: {times.fmt(3)} ms)"


def _loop_section(res: Results, yard_ms: float) -> list[str]:
    cfg = res.config
    steps = "their own number of steps" if cfg.loop_steps is None else f"{cfg.loop_steps} steps"
    out = [
        "## 2. Closed loop: shipped examples",
        "",
        f"`swarmpc --quiet run NAME --out TMP --no-figures` as a subprocess, {steps}, "
        f"{cfg.loop_repeats} run(s) each; wall time of the whole process (interpreter start-up, "
        "imports, simulation and writing the results) and its CPU time (user + system; above "
        "the wall time when the compiled cost kernel runs on several threads). The runs are "
        "interleaved, one of each row per round. Median [min–max]. The second last column is "
        f"(wall / UAV-solves) ÷ the yardstick's time per 5460-evaluation solve on the Example 1 "
        f"snapshot ({yard_ms:.1f} ms, section 1); the last pairs each round with a burst of "
        "yardstick solves (every UAV of that snapshot × 4 seeds) run just before it, so that "
        "both sides of the ratio see the same machine load"
        f"{_yard_rounds(res)}. The issue's target for Example 1 CGWO is ≤ 0.2.",
        "",
    ]
    rows = [
        [
            r.scenario,
            r.algorithm,
            _threads(r),
            str(r.steps),
            str(r.uav_solves),
            r.wall_s.fmt(3),
            r.cpu_s.fmt(3),
            r.solves_per_s.fmt(3),
            r.s_per_solve.fmt(3, 1e3),
            f"{r.s_per_solve.median * 1e3 / yard_ms:.2f}",
            r.paired_ratio.fmt(2) if r.paired_ratio is not None else "–",
        ]
        for r in res.loop
    ]
    out += _table(
        [
            "scenario",
            "algorithm",
            "kernel threads",
            "steps",
            "UAV-solves",
            "wall s",
            "CPU s",
            "UAV-solves/s",
            "wall ms per UAV-solve",
            "ratio vs yardstick",
            "paired ratio",
        ],
        rows,
    )
    if cfg.loop_steps is not None:
        out += ["", "Quick mode: shortened runs, so start-up weighs more than in a full run."]
    return [*out, ""]


def _scaling_section(res: Results) -> list[str]:
    cfg = res.config
    out = [
        "## 3. Scaling in the number of UAVs",
        "",
        f"N UAVs line abreast (1000 m apart, a few tens of metres off their slots), chain "
        f"topology (≤ 2 neighbours), straight line reference at 135 m/s, every UAV solving every "
        f"step with CGWO at its default budget (30 wolves, 30 iterations, C_max 5), "
        f"{cfg.scaling_steps} steps, in-process (`swarmpc.sim.loop.simulate`); time per step taken "
        "between progress callbacks, median [min–max] over the steps.",
        "",
    ]
    out += _table(
        ["N", "links", "steps", "s per step", "ms per UAV per step"],
        [
            [str(r.n_uavs), str(r.links), str(r.steps), r.step_s.fmt(3), r.per_uav_ms.fmt(3)]
            for r in res.scaling
        ],
    )
    if len(res.scaling) >= 2:
        out += [
            "",
            f"Fitted log-log slope of time per step against N: **{fit_slope(res.scaling):.2f}** "
            "(1 = linear).",
        ]
    return [*out, ""]


def _profile_section(res: Results) -> list[str]:
    tree, flat, summary = res.profile
    return [
        "## 4. Profile of the Example 1 closed loop",
        "",
        f"pyinstrument (1 ms sampling, wall clock) of `swarmpc.sim.loop.simulate` on "
        f"`{EXAMPLE1}` for "
        f"{res.config.profile_steps} steps, the compiled kernel on one thread, after a 2-step "
        f"warm-up ({summary}). pyinstrument cannot see the Python caller of compiled numba "
        "code, so the time in compiled code is the self time of the Python function that "
        "calls it (`solve` in `optimizers/fused.py`: a whole CGWO solve with the cost kernel, "
        "fused; `KernelObjective.__call__` in `cost/kernel.py`: the kernel called alone, as "
        "for the other optimizers). Top of the call tree:",
        "",
        "```text",
        tree,
        "```",
        "",
        "Functions with the most self time (their own code, callees excluded; '<built-in>' are "
        "numpy C calls):",
        "",
        "```text",
        flat,
        "```",
        "",
    ]


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--quick", action="store_true", help="fast smoke check (fewer seeds, steps)"
    )
    parser.add_argument(
        "--out",
        type=Path,
        default=None,
        help="report path (default RESULTS.md, or RESULTS-quick.md with --quick)",
    )
    args = parser.parse_args(argv)
    config = QUICK if args.quick else FULL
    out = args.out or HERE / ("RESULTS-quick.md" if args.quick else "RESULTS.md")
    text = render(run(config)) + _kept_sections(out)
    tmp = out.with_suffix(out.suffix + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(out)
    _log(f"wrote {out}")
    return 0


def _kept_sections(path: Path) -> str:
    """Sections 5 and later of an existing report: other scripts write them (bench_sweep.py,
    bench_network.py, bench_generality.py, bench_cgwo_readings.py), so a full run keeps them."""
    if not path.is_file():
        return ""
    text = path.read_text(encoding="utf-8")
    match = re.search(r"^## (?:[5-9]|\d{2,})\. ", text, flags=re.M)
    return "" if match is None else "\n" + text[match.start() :]


if __name__ == "__main__":
    raise SystemExit(main())
