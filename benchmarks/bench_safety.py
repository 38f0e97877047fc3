"""Safety benchmark: swarms whose paths must cross, with the defaults only.

Every case is a scenario with **no ``[cost]``, ``[solver]`` or ``[mpc]`` table** (the defaults:
``min_separation_m = 100``, a 40-step horizon in blocks of 4) whose UAVs start where their paths
to their slots must cross or pass close:

- ``mirror``: a line abreast whose UAVs start mirrored (UAV k in slot N + 1 − k's place);
- ``group-swap``: the two halves of a line abreast start on each other's side;
- ``reversed-column``: a column whose UAVs start in the reverse order of their slots;
- ``block-ring``: a dense block (150 m apart) forming a wide ring (a circle shape);
- ``merge``: two columns side by side, 600 m apart, merging into one column;
- ``head-on``: a line abreast whose second half starts 3 km ahead heading back at the first;
- ``rotate``: a line abreast whose slots are a 90° turn of the starts (a column to a line);
- ``antipodal``: a ring (300 m slot spacing) whose UAVs start in the opposite slot, so every
  path crosses the centre;
- ``shuffle``: a grid (250 m) whose UAVs start in a random permutation of the slots.

Each runs for 240 steps (120 s) with ``--strict`` thresholds read from ``summary.json``: the
closest pair over the run (``min_separation_m``), the steps below 100 m and below the collision
distance (30 m), the fallbacks flown and the zone entries. A run **passes** when no pair comes
below ``min_separation_m``; with faults — ``--loss 0.3`` (message loss, in-process), or
``--crash-at 10 --transport zenoh`` (uav2's agent process killed at 10 s, its UAV flying the
rest of its last plan) — the target is no pair below ``collision_m``.

    python benchmarks/bench_safety.py --workers 2 --csv /tmp/safety.csv --out /tmp/safety.md
    python benchmarks/bench_safety.py --loss 0.3 --csv /tmp/safety-loss.csv
    python benchmarks/bench_safety.py --geometries mirror --sizes 4 6 --seeds 2   # a few

Not a timed test; ``tests/test_bench_safety.py`` runs one short case.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_generality import run_cases
from swarmpc import simulate, write_run
from swarmpc.config import generators
from swarmpc.config.load import parse_scenario
from swarmpc.io.summary import read_summary

SPEED_MPS = 135.0
STEPS = 240


@dataclass(frozen=True)
class Case:
    geometry: str
    n: int
    topology: str
    seed: int
    loss: float = 0.0
    crash_s: float | None = None  # uav2's agent crashes then (no restart)
    transport: str = "inprocess"

    @property
    def label(self) -> str:
        crash = "" if self.crash_s is None else f"-crash{self.crash_s:g}"
        return (f"{self.geometry}-n{self.n}-{self.topology}-s{self.seed}-loss{self.loss:g}"
                f"{crash}-{self.transport}")  # fmt: skip


def _line(n: int, spacing: float) -> list[tuple[float, float]]:
    return [(0.0, (n - 1) / 2 * spacing - k * spacing) for k in range(n)]


def _mirror(n: int, rng: np.random.Generator) -> tuple[str, float, list[tuple[float, float]]]:
    slots = _line(n, 200.0)
    return "line", 200.0, slots[::-1]


def _group_swap(n: int, rng: np.random.Generator) -> tuple[str, float, list[tuple[float, float]]]:
    slots = _line(n, 200.0)
    half = n // 2
    return "line", 200.0, slots[half:] + slots[:half]


def _reversed_column(
    n: int, rng: np.random.Generator
) -> tuple[str, float, list[tuple[float, float]]]:
    slots = generators.shape_offsets("column", n, 400.0)
    return "column", 400.0, list(slots)[::-1]


def _block_ring(n: int, rng: np.random.Generator) -> tuple[str, float, list[tuple[float, float]]]:
    side = math.ceil(math.sqrt(n))
    block = [((k // side) * 150.0, (k % side) * 150.0) for k in range(n)]
    order = rng.permutation(n)
    return "circle", 400.0, [block[int(i)] for i in order]


def _merge(n: int, rng: np.random.Generator) -> tuple[str, float, list[tuple[float, float]]]:
    per = (n + 1) // 2
    starts = [(-k * 400.0, 300.0) for k in range(per)] + [
        (-k * 400.0 - 200.0, -300.0) for k in range(n - per)
    ]
    return "column", 400.0, starts


def _head_on(n: int, rng: np.random.Generator) -> tuple[str, float, list[tuple[float, float]]]:
    slots = _line(n, 300.0)
    return "line", 300.0, [(0.0 if k % 2 == 0 else 3000.0, y) for k, (_, y) in enumerate(slots)]


def _rotate(n: int, rng: np.random.Generator) -> tuple[str, float, list[tuple[float, float]]]:
    slots = _line(n, 250.0)
    return "line", 250.0, [(-y, 0.0) for _, y in slots]


def _antipodal(n: int, rng: np.random.Generator) -> tuple[str, float, list[tuple[float, float]]]:
    slots = generators.shape_offsets("circle", n, 300.0)
    return "circle", 300.0, [(-a, -b) for a, b in slots]


def _shuffle(n: int, rng: np.random.Generator) -> tuple[str, float, list[tuple[float, float]]]:
    slots = list(generators.shape_offsets("grid", n, 250.0))
    order = rng.permutation(n)
    return "grid", 250.0, [slots[int(i)] for i in order]


GEOMETRIES: dict[str, Callable[[int, np.random.Generator], Any]] = {
    "mirror": _mirror,
    "group-swap": _group_swap,
    "reversed-column": _reversed_column,
    "block-ring": _block_ring,
    "merge": _merge,
    "head-on": _head_on,
    "rotate": _rotate,
    "antipodal": _antipodal,
    "shuffle": _shuffle,
}


def case_data(case: Case, steps: int = STEPS) -> dict[str, Any]:
    """The scenario (as TOML data) of ``case``: defaults but for the swarm and its starts."""
    rng = np.random.default_rng([case.seed, case.n, 29])
    shape, spacing, starts = GEOMETRIES[case.geometry](case.n, rng)
    head_on = case.geometry == "head-on"
    uavs = []
    for k, (x, y) in enumerate(starts):
        jitter = rng.normal(0.0, 10.0, size=2)
        back = head_on and k % 2 == 1
        uavs.append({
            "name": f"uav{k + 1}",
            "position_m": [float(x + jitter[0]), float(y + jitter[1])],
            "heading_deg": float((180.0 if back else 0.0) + rng.uniform(-3.0, 3.0)),
            "speed_mps": float(rng.uniform(130.0, 140.0)),
        })  # fmt: skip
    communication: dict[str, Any] = {"topology": case.topology}
    if case.topology == "nearest":
        communication["neighbours"] = 2
    data: dict[str, Any] = {
        "name": f"safety-{case.geometry}-n{case.n}-v1",
        "simulation": {"steps": steps, "seed": case.seed},
        "uav": uavs,
        "communication": communication,
        "reference": {"kind": "line", "start_m": [0.0, 0.0], "heading_deg": 0.0,
                      "speed_mps": SPEED_MPS},
        "formation": {"shape": shape, "spacing_m": spacing},
    }
    network: dict[str, Any] = {}
    if case.loss > 0.0:
        network["loss"] = case.loss
    if case.crash_s is not None:
        network["crash"] = [{"uav": "uav2", "at_s": case.crash_s}]
    if network:
        data["network"] = network
    return data


def run_case(case: Case, steps: int, overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    """Run ``case`` in a temporary folder; its safety metrics from ``summary.json``."""
    data = case_data(case, steps)
    for table, fields in (overrides or {}).items():
        data.setdefault(table, {}).update(fields)
    scenario = parse_scenario(data, source=case.label)
    t0 = time.perf_counter()
    if case.transport == "zenoh":
        from swarmpc.sim.world import run_networked

        log_ = run_networked(scenario)
    else:
        log_ = simulate(scenario)
    wall = time.perf_counter() - t0
    with tempfile.TemporaryDirectory(prefix="swarmpc-safety-") as work:
        folder = Path(work) / "run"
        write_run(log_, folder)
        s = read_summary(folder)
    sep = s.separation
    assert sep is not None
    zones = sum(z.violations for z in s.no_fly_zones)
    # (getattr: the benchmark also measures earlier versions of swarmpc, without these fields)
    return {
        "min_separation_m": sep.min_distance_m,
        "steps_below_min": sep.steps_below,
        "steps_below_collision": getattr(sep, "steps_below_collision", ""),
        "fallbacks": getattr(sep, "fallbacks", ""),
        "zone_entries": zones,
        "converged_s": s.tracking.convergence_time_s,
        "wall_s": wall,
    }


def design(
    geometries: Sequence[str],
    sizes: Sequence[int],
    seeds: int,
    loss: float,
    crash_s: float | None = None,
    transport: str = "inprocess",
) -> list[Case]:
    """Every geometry at every size, with a topology chosen per size (complete up to 6 UAVs,
    then chain, nearest and ring in turn), over ``seeds`` seeds."""
    cases = []
    for g in geometries:
        for i, n in enumerate(sizes):
            topology = "complete" if n <= 6 else ("chain", "nearest", "ring")[i % 3]
            for seed in range(seeds):
                cases.append(Case(g, n, topology, seed, loss, crash_s, transport))
    return cases


FIELDS = ["geometry", "n", "topology", "seed", "loss", "crash_s", "transport",
          "min_separation_m", "steps_below_min", "steps_below_collision", "fallbacks",
          "zone_entries", "converged_s", "wall_s"]  # fmt: skip


def table(rows: Sequence[dict[str, Any]], target_m: float) -> str:
    """Markdown: per geometry and size, the worst closest pair over seeds and the passes."""
    groups: dict[tuple[str, int, str], list[dict[str, Any]]] = {}
    for r in rows:
        groups.setdefault((r["geometry"], int(r["n"]), r["topology"]), []).append(r)
    lines = [
        f"| geometry | N | topology | seeds | closest pair (worst seed) m | runs ≥ {target_m:g} m |"
        " fallback steps (median) | zone entries |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for (g, n, topo), rs in sorted(groups.items()):
        mins = [float(r["min_separation_m"]) for r in rs]
        ok = sum(m >= target_m for m in mins)
        fb = float(np.median([float(r["fallbacks"] or 0) for r in rs]))
        zones = sum(int(r["zone_entries"]) for r in rs)
        lines.append(f"| {g} | {n} | {topo} | {len(rs)} | {min(mins):.1f} | {ok} / {len(rs)} |"
                     f" {fb:g} | {zones} |")  # fmt: skip
    total = len(rows)
    ok = sum(float(r["min_separation_m"]) >= target_m for r in rows)
    lines.append(f"\n{ok} of {total} runs kept every pair at least {target_m:g} m apart.")
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--geometries", nargs="+", default=list(GEOMETRIES), choices=list(GEOMETRIES))
    p.add_argument("--sizes", nargs="+", type=int, default=[4, 6, 10])
    p.add_argument("--seeds", type=int, default=5)
    p.add_argument("--steps", type=int, default=STEPS)
    p.add_argument("--loss", type=float, default=0.0)
    p.add_argument("--crash-at", type=float, default=None, help="uav2's agent crashes then (s)")
    p.add_argument("--transport", choices=["inprocess", "zenoh"], default="inprocess")
    p.add_argument("--workers", type=int, default=1)
    p.add_argument("--csv", type=Path, required=True)
    p.add_argument("--out", type=Path)
    args = p.parse_args(argv)
    cases = design(args.geometries, args.sizes, args.seeds, args.loss, args.crash_at,
                   args.transport)  # fmt: skip
    done: set[str] = set()
    if args.csv.exists():
        with args.csv.open(encoding="utf-8") as handle:
            done = {Case(r["geometry"], int(r["n"]), r["topology"], int(r["seed"]),
                         float(r["loss"]), float(r["crash_s"]) if r["crash_s"] else None,
                         r["transport"]).label for r in csv.DictReader(handle)}  # fmt: skip
    todo = [c for c in cases if c.label not in done]
    new = not args.csv.exists()
    with args.csv.open("a", encoding="utf-8", newline="") as handle:
        writer = csv.DictWriter(handle, FIELDS)
        if new:
            writer.writeheader()
        for case, metrics in run_cases(todo, args.steps, args.workers, runner=run_case):
            if isinstance(metrics, str):
                print(f"{case.label}: {metrics}", file=sys.stderr)
                continue
            row = {"geometry": case.geometry, "n": case.n, "topology": case.topology,
                   "seed": case.seed, "loss": case.loss, "crash_s": case.crash_s or "",
                   "transport": case.transport, **metrics}  # fmt: skip
            writer.writerow(row)
            handle.flush()
            print(f"{case.label}: closest {metrics['min_separation_m']:.1f} m, "
                  f"fallbacks {metrics['fallbacks']}", flush=True)  # fmt: skip
    with args.csv.open(encoding="utf-8") as handle:
        crash = "" if args.crash_at is None else str(args.crash_at)
        rows = [r for r in csv.DictReader(handle) if float(r["loss"]) == args.loss
                and r["transport"] == args.transport and r["crash_s"] == crash]  # fmt: skip
    faulty = args.loss > 0 or args.crash_at is not None
    text = table(rows, 30.0 if faulty else 100.0)
    if args.out:
        args.out.write_text(text, encoding="utf-8")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
