"""Generality benchmark: any swarm with the default cost and solver (issue 11, SPEC section 10).

Every case is a scenario file with **no ``[cost]`` and no ``[solver]`` table**, built from
N UAVs, a formation ``shape``, a communication ``topology``, a reference (a straight line, the
same line with a no-fly zone centred on the path straight ahead, or a circle) and a seed. The
UAVs start near their slots (each displaced by a seeded random offset of about a fifth of the
spacing, headings within ±5°, speeds 125–145 m/s). Each case runs in closed loop, writes its run
folder, and is measured **from the files the run writes** (``summary.json`` and ``centre.csv``):

- convergence time: the first time after which the centre error stays within 20 m;
- final slot error: the largest distance of any UAV from its slot over the last quarter;
- worst link error: the largest link distance error over the last quarter;
- minimum separation: the smallest distance between any two UAVs over the run;
- zone clearance: the smallest d − R to any zone (negative: entered);
- chatter: the larger of the two inputs' mean |Δu| per step / range after convergence
  (over the whole run if it never converged).

A case **passes** when it meets every must-show threshold of issue 11: converged by 150 s (by
the end, for a shorter run), slot and link errors ≤ 20 m (slots ≤ 30 m at N = 100), minimum
separation ≥ 80 m, chatter ≤ 0.05, no zone entered.

**The design.** The full factorial (8 sizes × 6 shapes × 5 topologies × 3 references × 5
seeds = 3600 runs; a 400-step run of 8 UAVs takes minutes) cannot be run, so the default
``--design latin`` runs, at every size, max(#shapes, #topologies) = 6 cases: case j at the
i-th size takes shape j, topology (j + i) mod 5 and reference (j + 2i) mod 3. So every shape and
every topology appears at every size, every reference at every size (twice), and over the sizes
every shape meets every topology and every reference. 8 × 6 cases × 5 seeds = 240 runs.
``--design full`` is the factorial, ``--design zip`` pairs the k-th entry of each list.

**Running it.** ``--workers K`` runs K cases at once in a process pool (one compiled-kernel
thread per worker, as ``swarmpc sweep`` does). Each finished run is appended to the CSV
(``--csv``, flushed at once), so an interrupted benchmark loses nothing: ``--resume`` reads
the CSV and starts only the runs missing from it. ``--max-minutes M`` starts no new run after
M minutes, waits for the ones running and writes the table of what is done. The markdown
table (``--out``, ``--results``) is written from the CSV; ``--table-only`` writes it without
running anything. Not a timed test; ``tests/test_bench_generality.py`` runs a few short cases.

    python benchmarks/bench_generality.py --workers 2 --csv /tmp/generality.csv \\
        --results benchmarks/RESULTS.md                        # the design (hours)
    python benchmarks/bench_generality.py --workers 2 --csv /tmp/generality.csv --resume \\
        --max-minutes 60 --results benchmarks/RESULTS.md       # continue, one hour at most
    python benchmarks/bench_generality.py --sizes 4 6 --seeds 1 --steps 120 \\
        --csv /tmp/small.csv --out /tmp/generality.md          # a reduced one
"""

from __future__ import annotations

import argparse
import csv
import itertools
import math
import sys
import tempfile
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, wait
from pathlib import Path
from typing import Any

import numpy as np

from generality_results import (
    SECTION,
    Case,
    Metrics,
    ResultsFileError,
    Thresholds,
    Verdict,
    append_result,
    evaluate,
    markdown,
    read_results,
    splice_section,
)
from swarmpc.config import generators
from swarmpc.config.load import parse_scenario
from swarmpc.io.metrics import settling_time
from swarmpc.io.summary import read_summary
from swarmpc.io.write import write_run
from swarmpc.report.worker_pool import guarded_pool, stop_pool
from swarmpc.sim.loop import simulate

__all__ = [
    "SECTION", "Case", "Metrics", "Thresholds", "Verdict", "case_data", "design", "evaluate",
    "main", "markdown", "measure", "run_case", "run_cases", "splice_section",
]  # fmt: skip

SIZES = (4, 6, 8, 10, 20, 30, 50, 100)
SHAPES = generators.SHAPES
TOPOLOGIES = ("chain", "ring", "star", "grid", "nearest")
REFERENCES = ("line", "line+zone", "circle")
DESIGNS = ("latin", "full", "zip")
SPEED_MPS = 135.0
ZONE_RADIUS_M = 500.0


# --- building a case ---------------------------------------------------------------------------


def _circle_radius(slots: Sequence[tuple[float, float]]) -> float:
    # Wide enough that the outermost slot flies below 180 m/s and the innermost above 90 m/s.
    reach = max(math.hypot(a, b) for a, b in slots)
    return max(6000.0, 4.0 * reach)


def case_data(case: Case, steps: int, dt_s: float = 0.5) -> dict[str, Any]:
    """The scenario (as TOML data) of ``case``: no [cost] and no [solver] table."""
    rng = np.random.default_rng([case.seed, case.n, 11])
    slots = generators.shape_offsets(case.shape, case.n, case.spacing_m)
    duration = steps * dt_s
    if case.reference == "circle":
        radius = _circle_radius(slots)
        reference = {"kind": "circle", "center_m": [0.0, -radius], "radius_m": radius,
                     "speed_mps": SPEED_MPS, "clockwise": True,
                     "start_angle_deg": 90.0}  # fmt: skip
    else:
        reference = {"kind": "line", "start_m": [0.0, 0.0], "heading_deg": 0.0,
                     "speed_mps": SPEED_MPS}  # fmt: skip
    # Both references start at the origin heading +x, so slot (along, left) is at (along, left).
    apart = 1.5 * 100.0  # no two UAVs start closer than this (m)
    for _ in range(100):
        jitter = rng.normal(0.0, 0.2 * case.spacing_m, size=(case.n, 2))
        starts = np.array(slots) + jitter
        closest = generators.closest_pair([tuple(p) for p in starts])
        if closest is None or closest[0] >= apart:
            break
    else:
        # Large formations rarely get a whole draw with every pair apart (a 100-UAV grid once
        # started a pair 12.6 m apart): shrink the last draw until they are (slots are further).
        for scale in np.linspace(0.9, 0.0, 10):
            starts = np.array(slots) + scale * jitter
            if generators.closest_pair([tuple(p) for p in starts])[0] >= apart:
                break
    uavs = [
        {
            "name": f"uav{k + 1}",
            "position_m": [float(starts[k, 0]), float(starts[k, 1])],
            "heading_deg": float(rng.uniform(-5.0, 5.0)),
            "speed_mps": float(rng.uniform(125.0, 145.0)),
        }
        for k in range(case.n)
    ]
    communication: dict[str, Any] = {"topology": case.topology}
    if case.topology == "nearest":
        communication["neighbours"] = 2
    data: dict[str, Any] = {
        "name": f"generality-n{case.n}-{case.shape}-{case.topology}-{case.reference}-v1",
        "simulation": {"dt_s": dt_s, "steps": steps, "seed": case.seed},
        "uav": uavs,
        "communication": communication,
        "reference": reference,
        "formation": {"shape": case.shape, "spacing_m": case.spacing_m},
    }
    if case.reference == "line+zone":
        # Centred on the path, reached after about 40 % of the run, and at least 3 km ahead of
        # the formation's front slot (a 100-UAV column reaches 15 km ahead of its centre).
        front = max(along for along, _ in slots)
        ahead = max(0.4 * SPEED_MPS * duration, front + 3000.0)
        data["no_fly_zone"] = [{"center_m": [ahead, 0.0], "radius_m": ZONE_RADIUS_M}]
    return data


def measure(folder: Path, t: Thresholds | None = None, wall_s: float = 0.0) -> Metrics:
    """The metrics of the run folder ``folder``, from ``summary.json`` and ``centre.csv``."""
    t = t or Thresholds()
    s = read_summary(folder)
    with (folder / "centre.csv").open(encoding="utf-8") as handle:
        error = np.array([float(row["error_m"]) for row in csv.DictReader(handle)])
    conv = settling_time(error, t.converge_within_m, s.dt_s)
    chatter = s.chatter
    assert chatter is not None and s.separation is not None
    parts = [
        c.after_convergence if conv is not None and c.after_convergence is not None else c.overall
        for c in (chatter.accel, chatter.yaw_rate)
    ]
    zones = s.no_fly_zones
    return Metrics(
        n=len(s.uavs),
        duration_s=s.steps * s.dt_s,
        convergence_s=conv,
        slot_error_m=max(e.max_last_quarter_m for e in s.slots.values()),
        link_error_m=max(
            (m.max_abs_distance_error_last_quarter_m for m in s.links.values()), default=0.0
        ),
        min_separation_m=s.separation.min_distance_m,
        zone_clearance_m=min(z.min_clearance_m for z in zones) if zones else None,
        zone_violations=sum(z.violations for z in zones),
        chatter=max(parts),
        wall_s=wall_s,
    )


def run_case(
    case: Case, steps: int, workdir: Path, overrides: dict[str, Any] | None = None
) -> Metrics:
    """Run ``case`` for ``steps`` steps, write its folder under ``workdir``, measure it.

    ``overrides`` (table → fields) are merged into the scenario data: only for tests that need
    a cheaper solver; the benchmark itself runs the defaults.
    """
    data = case_data(case, steps)
    for table, fields in (overrides or {}).items():
        data.setdefault(table, {}).update(fields)
    scenario = parse_scenario(data, source=case.label)
    t0 = time.perf_counter()
    log_ = simulate(scenario)
    wall = time.perf_counter() - t0
    folder = workdir / f"{case.n}-{case.shape}-{case.topology}-{case.reference}-{case.seed}"
    write_run(log_, folder, force=True)
    return measure(folder, wall_s=wall)


# --- the design --------------------------------------------------------------------------------


def design(
    sizes: Sequence[int],
    shapes: Sequence[str],
    topologies: Sequence[str],
    references: Sequence[str],
    seeds: int,
    kind: str = "latin",
) -> list[Case]:
    """The cases to run, each with seeds 0 .. ``seeds`` − 1 (see the module docstring).

    ``latin``: at the i-th size (counted over :data:`SIZES` and ``sizes`` together), case
    j = 0 .. max(#shapes, #topologies) − 1 takes shape j, topology (j + i) and reference
    (j + 2i), each index modulo its list's length. ``full``: the
    product of the lists, in that order. ``zip``: the k-th case takes the k-th entry of each
    list (shorter lists cycle), for a reduced run over chosen combinations.
    """
    if kind == "full":
        return [
            Case(n, shape, topology, reference, seed)
            for n, shape, topology, reference, seed in itertools.product(
                sizes, shapes, topologies, references, range(seeds)
            )
        ]
    if kind == "zip":
        count = max(len(sizes), len(shapes), len(topologies), len(references))
        return [
            Case(sizes[k % len(sizes)], shapes[k % len(shapes)],
                 topologies[k % len(topologies)], references[k % len(references)], seed)
            for k in range(count)
            for seed in range(seeds)
        ]  # fmt: skip
    if kind != "latin":
        raise ValueError(f"design {kind!r}; expected one of {', '.join(DESIGNS)}")
    per_size = max(len(shapes), len(topologies))
    # i counts the sizes of the full design, so that a size keeps its cases in a reduced run.
    index = {n: i for i, n in enumerate(sorted(set(SIZES) | set(sizes)))}
    return [
        Case(n, shapes[j % len(shapes)], topologies[(j + i) % len(topologies)],
             references[(j + 2 * i) % len(references)], seed)
        for n in sizes
        for i in [index[n]]
        for j in range(per_size)
        for seed in range(seeds)
    ]  # fmt: skip


# --- running cases -----------------------------------------------------------------------------


def run_isolated(case: Case, steps: int, overrides: dict[str, Any] | None = None) -> Metrics:
    """:func:`run_case` in a temporary folder of its own (removed after measuring)."""
    with tempfile.TemporaryDirectory(prefix="swarmpc-generality-") as work:
        return run_case(case, steps, Path(work), overrides)


def run_cases(
    todo: Sequence[Any],
    steps: int,
    workers: int = 1,
    deadline: float | None = None,
    overrides: dict[str, Any] | None = None,
    runner: Callable[[Any, int, dict[str, Any] | None], Any] | None = None,
) -> Iterator[tuple[Any, Any]]:
    """Run ``todo`` and yield each ``(case, metrics)`` as it finishes; a run that raised
    yields its error message instead (it is not recorded, so ``--resume`` tries it again).

    ``runner(case, steps, overrides)`` runs one case (None: :func:`run_isolated`, a
    :class:`Case` to its :class:`Metrics`); with workers it must be a module-level function.

    ``workers`` > 1: the package's guarded pool of that many processes, one kernel thread
    each, as ``swarmpc sweep`` runs (:func:`swarmpc.report.worker_pool.guarded_pool`: a clean
    interpreter per worker, started with this process's ``sys.path`` so that it finds this
    module and its records by the same names, and killed when this process ends, even by
    SIGKILL). ``deadline``
    (``time.monotonic()`` value): no run starts after it; the ones running finish.
    """
    run = runner or run_isolated

    def open_for(now: float) -> bool:
        return deadline is None or now < deadline

    if workers <= 1:
        for case in todo:
            if not open_for(time.monotonic()):
                return
            try:
                yield case, run(case, steps, overrides)
            except Exception as error:  # one broken case must not stop a run of hours
                yield case, f"{type(error).__name__}: {error}"
        return
    pool = guarded_pool(workers, threads=1)
    pending = list(todo)[::-1]
    running: dict[Future[Any], Any] = {}
    try:
        while pending or running:
            while pending and len(running) < workers and open_for(time.monotonic()):
                case = pending.pop()
                running[pool.submit(run, case, steps, overrides)] = case
            if not running:
                break
            done, _ = wait(running, return_when=FIRST_COMPLETED)
            for future in done:
                case = running.pop(future)
                try:
                    yield case, future.result()
                except Exception as error:  # the run raised, or its worker died
                    yield case, f"{type(error).__name__}: {error}"
    finally:
        # Interrupted, the runs in flight are abandoned (the CSV holds every finished one).
        stop_pool(pool, finished=not running)


def _key(case: Case) -> tuple[int, str, str, str, int, float]:
    return (case.n, case.shape, case.topology, case.reference, case.seed, case.spacing_m)


def write_table(
    results: Sequence[tuple[Case, Metrics]], steps: int, args: argparse.Namespace, note: str
) -> str:
    """The markdown section with ``note`` under it, written to ``--out`` / ``--results``."""
    text = markdown(results, steps) + note
    if args.out is not None:
        tmp = args.out.with_name(args.out.name + ".tmp")
        tmp.write_text(text, encoding="utf-8")
        tmp.replace(args.out)
    if args.results is not None:
        old = args.results.read_text(encoding="utf-8") if args.results.exists() else ""
        tmp = args.results.with_name(args.results.name + ".tmp")
        tmp.write_text(splice_section(old, text), encoding="utf-8")
        tmp.replace(args.results)
    return text


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    p.add_argument("--sizes", type=int, nargs="+", default=list(SIZES))
    p.add_argument("--shapes", nargs="+", default=list(SHAPES), choices=SHAPES)
    p.add_argument("--topologies", nargs="+", default=list(TOPOLOGIES),
                   choices=generators.TOPOLOGIES)  # fmt: skip
    p.add_argument("--references", nargs="+", default=list(REFERENCES), choices=REFERENCES)
    p.add_argument("--seeds", type=int, default=5, help="seeds per case (default 5)")
    p.add_argument("--steps", type=int, default=400, help="steps of 0.5 s (default 400: 200 s)")
    p.add_argument("--design", choices=DESIGNS, default="latin",
                   help="which combinations (default latin; see the module docstring)")  # fmt: skip
    p.add_argument("--zip", action="store_true", help="the same as --design zip")
    p.add_argument("--csv", type=Path, default=Path("generality.csv"),
                   help="finished runs are appended here (default generality.csv)")  # fmt: skip
    p.add_argument("--resume", action="store_true",
                   help="keep the runs in --csv, start only the missing ones")  # fmt: skip
    p.add_argument("--table-only", action="store_true",
                   help="write the table from --csv without running anything")  # fmt: skip
    p.add_argument("--workers", type=int, default=1, help="runs at once (default 1)")
    p.add_argument("--max-minutes", type=float, default=None,
                   help="start no run after this many minutes; write what is done")  # fmt: skip
    p.add_argument("--out", type=Path, default=None, help="write the markdown section here")
    p.add_argument("--results", type=Path, default=None,
                   help="replace (or add) the section in this file")  # fmt: skip
    p.add_argument("--threads", type=int, default=1,
                   help="kernel threads with --workers 1 (default 1; results do not depend "
                        "on it); every pool worker uses one")  # fmt: skip
    return p


def _check(p: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    for name, low in (("seeds", 1), ("steps", 4), ("workers", 1), ("threads", 1)):
        value = getattr(args, name)
        if value < low:
            p.error(f"--{name.replace('_', '-')}: {value}, expected an integer >= {low}")
    if args.max_minutes is not None and not args.max_minutes > 0:
        p.error(f"--max-minutes: {args.max_minutes}, expected a number > 0")
    if args.workers > 1 and args.threads > 1:
        p.error(f"--threads {args.threads} with --workers {args.workers}: pool workers use one")
    if any(n < 1 for n in args.sizes):
        p.error(f"--sizes: {args.sizes}, expected integers >= 1")


def main(argv: Sequence[str] | None = None) -> int:
    p = _parser()
    args = p.parse_args(argv)
    _check(p, args)
    kind = "zip" if args.zip else args.design
    todo = design(args.sizes, args.shapes, args.topologies, args.references, args.seeds, kind)
    try:
        held = read_results(args.csv)
    except (ResultsFileError, OSError) as error:
        print(f"error: --csv: {error}", file=sys.stderr)
        return 2
    if held and not (args.resume or args.table_only):
        print(f"error: --csv {args.csv}: holds {len(held)} runs already; pass --resume to "
              "continue them, or choose another file", file=sys.stderr)  # fmt: skip
        return 2
    wanted = {_key(c) for c in todo}
    done = {_key(c): (c, m) for c, steps, m in held if steps == args.steps and _key(c) in wanted}
    other = len(held) - len(done)
    if other:
        print(f"--csv: {other} runs of other cases or --steps are left out of the table",
              file=sys.stderr)  # fmt: skip
    start = time.monotonic()
    missing = [c for c in todo if _key(c) not in done]
    failures = 0
    if not args.table_only:
        from swarmpc.cost.kernel import set_kernel_threads

        set_kernel_threads(args.threads if args.workers == 1 else 1)
        deadline = None if args.max_minutes is None else start + 60.0 * args.max_minutes
        print(f"{len(todo)} runs in the design, {len(done)} in {args.csv}, {len(missing)} "
              f"to run on {args.workers} worker(s)", file=sys.stderr)  # fmt: skip
        try:
            for k, (case, m) in enumerate(
                run_cases(missing, args.steps, args.workers, deadline), 1
            ):
                if isinstance(m, str):
                    failures += 1
                    print(f"[{k}/{len(missing)}] {case.label}: ERROR {m}", file=sys.stderr)
                    continue
                append_result(args.csv, case, args.steps, m)
                done[_key(case)] = (case, m)
                verdict = evaluate(m)
                print(
                    f"[{k}/{len(missing)}] {case.label}: {'pass' if verdict.passed else 'FAIL'} "
                    f"{', '.join(verdict.failed)} ({m.wall_s:.1f} s)",
                    file=sys.stderr,
                )
        except KeyboardInterrupt:
            print(f"interrupted: {len(done)} runs in {args.csv}; --resume continues",
                  file=sys.stderr)  # fmt: skip
            return 130
    results = [done[_key(c)] for c in todo if _key(c) in done]
    left = len(todo) - len(results)
    wall = sum(m.wall_s for _, m in results)
    note = (f"{len(results)} of {len(todo)} runs of the {kind} design done"
            + (f" ({left} not done, {failures} of them failed)" if left else "")
            + f"; {wall:.0f} s of simulation in all, {wall / max(len(results), 1):.0f} s per "
            "run.\n")  # fmt: skip
    print(write_table(results, args.steps, args, note))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
