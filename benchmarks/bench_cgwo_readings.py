"""Readings of the paper's CGWO (issue 17): which one shows the paper's reported behaviour?

Usage (each part runs in well under 3 minutes on the 2-core machine)::

    python benchmarks/bench_cgwo_readings.py snapshots [--seeds 20]
    python benchmarks/bench_cgwo_readings.py curves [--seeds 20] [--figure docs/cgwo-curves.png]
    python benchmarks/bench_cgwo_readings.py closed [--seeds 10] [--steps 120]

``snapshots``: J/J_ref (median [quartiles] over UAVs × seeds) of every reading of
:data:`READINGS` at its own budget E, beside GWO and PSO given the same E evaluations (30 wolves or
particles, (E − 30)/30 iterations), on the Example 1 step-0 and Example 3 zone snapshots of
``bench_fhocp`` (J_ref: many-start IPOPT, as there). ``curves``: best cost / J_ref against
evaluations at Example 1 step 0 (median and quartiles over UAVs × seeds), each reading against
PSO and GWO run for the same evaluations, and the share of the budget where the reading's median
lies below PSO's. ``closed``: Example 1 closed loop, seeds 0..n−1, ``steps`` steps: convergence
time (centre error at or below ε_p = 6 m and staying, ``settling_time``) of each reading against
PSO (the shipped ``example1-circle-pso-v1``). Prints Markdown tables.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from bench_fhocp import Snapshot, example1_snapshot, example3_snapshot, reference_solutions
from swarmpc.config.catalog import resolve_scenario_path
from swarmpc.config.load import load_scenario
from swarmpc.cost.kernel import set_kernel_threads
from swarmpc.io.metrics import compute_series, settling_time
from swarmpc.optimizers.base import Optimizer, minimize
from swarmpc.optimizers.cgwo import CGWO, CGWOParams
from swarmpc.optimizers.gwo import GWO
from swarmpc.optimizers.pso import PSO
from swarmpc.sim.loop import simulate

__all__ = ["READINGS", "closed_loop", "curves", "evaluations_of", "snapshot_ratios"]

WOLVES = 30

# Label → [solver.cgwo] options; the first is SPEC section 5 as first built.
READINGS: dict[str, dict[str, Any]] = {
    "R0 first reading (wolves, carrier, chaotic-only)": {
        "chaotic_search_around": "wolves",
        "chaotic_search": "carrier",
        "chaotic_map": "logistic",
        "greedy_selection": "chaotic",
        "greedy_rule": "if_better",
    },
    "R1 DE greedy on every move": {
        "chaotic_search_around": "wolves",
        "chaotic_search": "carrier",
        "chaotic_map": "logistic",
        "greedy_selection": "every_move",
    },
    "R2 ξ_G chooses (threshold)": {
        "chaotic_search_around": "wolves",
        "chaotic_search": "carrier",
        "chaotic_map": "logistic",
        "greedy_rule": "threshold",
    },
    "R3 local search around leaders": {
        "chaotic_search_around": "leaders",
        "chaotic_search": "local",
        "chaotic_map": "logistic",
        "greedy_selection": "chaotic",
    },
    "R4 local search around the best": {
        "chaotic_search_around": "best",
        "chaotic_search": "local",
        "chaotic_map": "logistic",
        "greedy_selection": "chaotic",
    },
    "R5 every move + local around leaders": {
        "chaotic_search_around": "leaders",
        "chaotic_search": "local",
        "chaotic_map": "logistic",
        "greedy_selection": "every_move",
    },
    "R6 every move + local around the best": {
        "chaotic_search_around": "best",
        "chaotic_search": "local",
        "chaotic_map": "logistic",
        "greedy_selection": "every_move",
    },
    "R7 R6 with the sinusoidal map": {
        "chaotic_search_around": "best",
        "chaotic_search": "local",
        "greedy_selection": "every_move",
        "chaotic_map": "sinusoidal",
    },
    "R8 R5 with the sinusoidal map": {
        "chaotic_search_around": "leaders",
        "chaotic_search": "local",
        "greedy_selection": "every_move",
        "chaotic_map": "sinusoidal",
    },
}


# Every option a reading may set, at the first reading's value: each row states all of them,
# whatever the defaults of CGWOParams are.
FIRST = READINGS["R0 first reading (wolves, carrier, chaotic-only)"]


def options(label: str) -> dict[str, Any]:
    """The full ``[solver.cgwo]`` reading options of ``label``."""
    return {**FIRST, **READINGS[label]}


def reading(label: str, **extra: Any) -> CGWO:
    """CGWO at the SPEC budget (30 wolves, 30 iterations, C_max 5) under one reading."""
    return CGWO(WOLVES, 30, params=CGWOParams(**{**options(label), **extra}))


def evaluations_of(optimizer: CGWO) -> int:
    """2P + t_max·(P + K·C_max): the rows a CGWO solve evaluates."""
    P, p = optimizer.population_size, optimizer.params
    return 2 * P + optimizer.iterations * (P + p.centres(P) * p.chaotic_search_steps)


def baseline(name: str, evaluations: int) -> Optimizer[Any]:
    """GWO or PSO with 30 members spending ``evaluations`` (P + iterations·P) rows."""
    iterations = max((evaluations - WOLVES) // WOLVES, 1)
    return GWO(WOLVES, iterations) if name == "gwo" else PSO(WOLVES, iterations)


def references(snap: Snapshot, cache: str | None) -> list[float]:
    """J_ref per UAV of ``snap`` (many-start IPOPT), read from / kept in ``cache`` (.json)."""
    import json
    from pathlib import Path

    known: dict[str, list[float]] = {}
    if cache and Path(cache).exists():
        known = json.loads(Path(cache).read_text())
    if snap.label not in known:
        known[snap.label] = [c for _, c in reference_solutions(snap)]
        if cache:
            Path(cache).write_text(json.dumps(known))
    return known[snap.label]


def _solves(
    optimizer: Optimizer[Any], snap: Snapshot, seeds: int
) -> list[tuple[int, np.ndarray, int]]:
    """(UAV, trace, evaluations) of every UAV × seed."""
    out = []
    for k, p in enumerate(snap.problems):
        f = snap.objective(k)
        for seed in range(seeds):
            r = minimize(
                optimizer, f, snap.setup.bounds, np.random.default_rng([seed, k]), p.warm_start
            )
            out.append((k, np.asarray(r.trace), r.evaluations))
    return out


def _quart(values: list[float]) -> str:
    q1, q2, q3 = np.percentile(values, [25, 50, 75])
    return f"{q2:.4f} [{q1:.4f}–{q3:.4f}]"


def snapshot_ratios(
    seeds: int, log: Callable[[str], None], labels: list[str], cache: str | None = None
) -> str:
    """The Markdown table of J/J_ref of every reading and its equal-evaluation baselines."""
    snaps = [example1_snapshot()]
    # The zone snapshot of benchmarks/RESULTS.md sections 1 and 5 (step 113): the closed loop up
    # to it runs CGWO's first reading, so the snapshot does not move with the default.
    zone = example3_snapshot(overrides=[f'solver.cgwo.{k}="{v}"' for k, v in FIRST.items()])
    if zone is not None:
        snaps.append(zone)
    refs = {}
    for s in snaps:
        log(f"J_ref of {s.label}")
        refs[s.label] = references(s, cache)
    header = "| optimizer | evaluations | " + " | ".join(f"J/J_ref, {s.label}" for s in snaps)
    lines = [header + " |", "| --- | --- |" + " --- |" * len(snaps)]
    done: set[tuple[str, int]] = set()
    for label in labels:
        opt = reading(label)
        E = evaluations_of(opt)
        rows: list[tuple[str, Optimizer[Any]]] = [(label, opt)]
        for base in ("gwo", "pso"):
            if (base, E) not in done:
                done.add((base, E))
                rows.append((f"{base.upper()} at equal evaluations", baseline(base, E)))
        for name, o in rows:
            log(f"{name} ({E})")
            cells = []
            for s in snaps:
                solved = _solves(o, s, seeds)
                cells.append(_quart([tr[-1] / refs[s.label][k] for k, tr, _ in solved]))
                used = solved[0][2]
            lines.append(f"| {name} | {used} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _curve(
    solved: list[tuple[int, np.ndarray, int]],
    first: int,
    per_it: int,
    refs: list[float],
    grid: np.ndarray,
) -> np.ndarray:
    """Quartiles (3, len(grid)) of best/J_ref at each grid evaluation count (step function)."""
    values = []
    for k, trace, _ in solved:
        at = first + per_it * np.arange(trace.shape[0])
        idx = np.searchsorted(at, grid, side="right") - 1
        v = np.where(idx >= 0, trace[np.clip(idx, 0, None)], np.nan) / refs[k]
        values.append(v)
    return np.nanpercentile(np.array(values), [25, 50, 75], axis=0)


def curves(
    seeds: int,
    figure: str | None,
    log: Callable[[str], None],
    labels: list[str],
    cache: str | None = None,
) -> str:
    """Best-cost-vs-evaluations at Example 1 step 0 of every reading against PSO and GWO."""
    snap = example1_snapshot()
    log("J_ref")
    refs = references(snap, cache)
    lines = [
        "| reading | evaluations | share of the budget below PSO (median) | below GWO | "
        "median J/J_ref at 25 % / 50 % / 100 % of the budget (reading; PSO) |",
        "| --- | --- | --- | --- | --- |",
    ]
    plotted: dict[str, np.ndarray] = {}
    for label in labels:
        opt = reading(label)
        E = evaluations_of(opt)
        P, p = opt.population_size, opt.params
        grid = np.linspace(2 * P, E, 200)
        log(f"{label} ({E})")
        mine = _curve(
            _solves(opt, snap, seeds), 2 * P, P + p.centres(P) * p.chaotic_search_steps, refs, grid
        )
        others = {}
        for base in ("pso", "gwo"):
            o = baseline(base, E)
            others[base] = _curve(_solves(o, snap, seeds), WOLVES, WOLVES, refs, grid)
        below = {b: float(np.mean(mine[1] < q[1])) for b, q in others.items()}
        pick = [round(f * (len(grid) - 1)) for f in (0.25, 0.5, 1.0)]
        at = " / ".join(f"{mine[1][i]:.4f}; {others['pso'][1][i]:.4f}" for i in pick)
        lines.append(f"| {label} | {E} | {below['pso']:.0%} | {below['gwo']:.0%} | {at} |")
        plotted[label] = np.vstack((grid, mine))
        plotted[f"PSO at {E}"] = np.vstack((grid, others["pso"]))
        plotted[f"GWO at {E}"] = np.vstack((grid, others["gwo"]))
    if figure:
        _plot(plotted, figure)
    return "\n".join(lines)


def _plot(curves_: dict[str, np.ndarray], path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 5))
    wanted = [k for k in curves_ if k.startswith(("R0", "R7"))]
    budgets = {str(curves_[k][0][-1].astype(int)) for k in wanted}
    wanted += [k for k in curves_ if k.split(" at ")[-1] in budgets and not k.startswith("R")]
    for key in dict.fromkeys(wanted):
        grid, q1, q2, q3 = curves_[key]
        (line,) = ax.plot(grid, q2 - 1.0, label=key)
        ax.fill_between(grid, q1 - 1.0, q3 - 1.0, color=line.get_color(), alpha=0.15)
    ax.set_yscale("log")
    ax.set_xlabel("evaluations")
    ax.set_ylabel("best cost / J_ref − 1 (median, quartiles over UAVs × seeds)")
    ax.set_title("Example 1, step 0: best cost against evaluations")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def _convergence(name: str, seed: int, steps: int, options: dict[str, Any] | None) -> float:
    overrides = [f"simulation.steps={steps}", f"simulation.seed={seed}"]
    if options is not None:
        overrides += [f'solver.cgwo.{k}="{v}"' for k, v in options.items()]
    scenario = load_scenario(resolve_scenario_path(name), overrides)
    log = simulate(scenario)
    pos = log.states[: log.steps, :, :2]
    series = compute_series(scenario, log.names, pos, log.reference, log.reference_heading)
    conv = settling_time(series.centre_error, scenario.trigger.tracking_m, log.dt)
    return np.inf if conv is None else conv


def closed_loop(seeds: int, steps: int, labels: list[str], log: Callable[[str], None]) -> str:
    """Example 1 convergence time of PSO and each reading over seeds 0..seeds−1."""
    log("PSO")
    pso = [_convergence("example1-circle-pso-v1", s, steps, None) for s in range(seeds)]
    lines = [
        "| solver | convergence time per seed 0.." + f"{seeds - 1} (s) | faster / tie / slower"
        " than PSO |",
        "| --- | --- | --- |",
        f"| PSO | {', '.join(f'{v:g}' for v in pso)} | |",
    ]
    for label in labels:
        log(label)
        mine = [
            _convergence("example1-circle-cgwo-v1", s, steps, options(label)) for s in range(seeds)
        ]
        f = sum(m < q for m, q in zip(mine, pso, strict=True))
        t = sum(m == q for m, q in zip(mine, pso, strict=True))
        lines.append(
            f"| {label} | {', '.join(f'{v:g}' for v in mine)} | {f} / {t} / {seeds - f - t} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("part", choices=("snapshots", "curves", "closed"))
    parser.add_argument("--seeds", type=int, default=None)
    parser.add_argument("--steps", type=int, default=120)
    parser.add_argument("--figure", default=None)
    parser.add_argument("--cache", default=None, help="JSON file keeping J_ref between runs")
    parser.add_argument("--readings", default=None, help="comma-separated R numbers, e.g. R0,R5")
    parser.add_argument("--threads", type=int, default=1, help="cost kernel threads (default 1)")
    args = parser.parse_args(argv)
    set_kernel_threads(args.threads)
    t0 = time.perf_counter()

    def log(text: str) -> None:
        print(f"[{time.perf_counter() - t0:6.1f} s] {text}", file=sys.stderr, flush=True)

    labels = list(READINGS)
    if args.readings:
        keep = set(args.readings.split(","))
        labels = [k for k in labels if k.split()[0] in keep]
    if args.part == "snapshots":
        print(snapshot_ratios(args.seeds or 20, log, labels, args.cache))
    elif args.part == "curves":
        print(curves(args.seeds or 20, args.figure, log, labels, args.cache))
    else:
        print(closed_loop(args.seeds or 10, args.steps, labels, log))
    log("done")
    return 0


if __name__ == "__main__":
    sys.exit(main())
