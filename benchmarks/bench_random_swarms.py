"""Random swarms: user-like scenario files off the generality design, with the defaults.

The generality benchmark (``bench_generality.py``) runs a fixed design: sizes 4–100, UAVs
started near their slots with headings within ±5°, 300 m spacing, one zone on the path. This
one draws each scenario from a seed, the way users write their own files, to find what the
design does not cover. Every draw is a file with **no ``[cost]`` and no ``[solver]`` table**:

- N from {3, 5, 7, 9, 12, 15, 16, 25, 36}; spacing from {150, 200, 300, 500, 800} m (150 m is
  1.5 × the default ``min_separation_m``);
- a generated shape (line, vee with an angle of 20–70°, column, box, grid, circle) or explicit
  ``offsets_m`` grown at random (each new slot ``spacing_m`` from one already placed and at
  least 0.95 ``spacing_m`` from every other);
- a generated topology (chain, ring, star, complete up to N = 16, grid, nearest with k = 2–4),
  ``range_m`` links (1.2–2.5 spacings; redrawn until connected) or explicit ``links`` (a random
  spanning tree plus up to N/2 extra links);
- a line reference (any heading, starting anywhere within 3 km of the origin) or, one time in
  three, a circle (radius 1–2 × that of the generality design, either direction), at
  100–170 m/s;
- the UAVs start round their slots (three times in ten round the slots of another shape, so
  the swarm must re-form), the whole swarm displaced by N(0, 300 m) per axis and each UAV by
  N(0, 0.2 spacing), no two closer than 150 m; headings within ±15° of the reference's, speeds
  within ±15 m/s of it;
- none, one or two zones (radius 300–900 m): the first on the path ahead, 0.8–1.3 × as far as
  the generality design puts it; the second off the path by up to the formation's reach.

Each run is held against the same thresholds as the generality benchmark (issue 11's must-show
lines, :func:`generality_results.evaluate`) and also records the ``swarmpc validate`` set-up
warnings of its file and the ``WARNING:`` kinds the run itself printed, so that the table shows
whether every failing run said so. Not a timed test; ``tests/test_bench_random_swarms.py``
checks the draws.

    python benchmarks/bench_random_swarms.py --seeds 0 30 --workers 2 \\
        --csv benchmarks/random-swarms.csv --out /tmp/random.md
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from bench_generality import measure, run_cases
from generality_results import Metrics, evaluate
from swarmpc.config import generators
from swarmpc.config.feasibility import check_setup
from swarmpc.config.load import parse_scenario
from swarmpc.core.topology import components
from swarmpc.io.checks import check_tolerances
from swarmpc.io.summary import read_summary
from swarmpc.io.write import write_run
from swarmpc.sim.loop import simulate

__all__ = ["Draw", "Outcome", "draw", "main", "markdown", "run_draw"]

SIZES = (3, 5, 7, 9, 12, 15, 16, 25, 36)
SPACINGS_M = (150.0, 200.0, 300.0, 500.0, 800.0)
SHAPES = (*generators.SHAPES, "random")
TOPOLOGIES = ("chain", "ring", "star", "complete", "grid", "nearest", "range", "explicit")
COMPLETE_UP_TO = 16
START_APART_M = 150.0
STEPS = 400
DT_S = 0.5


@dataclass(frozen=True)
class Draw:
    """One drawn scenario: its TOML data (``data``) and a one-line description."""

    seed: int
    data: dict[str, Any]
    label: str


def _grown(rng: np.random.Generator, n: int, spacing: float) -> list[tuple[float, float]]:
    points = [(0.0, 0.0)]
    while len(points) < n:
        base = points[int(rng.integers(len(points)))]
        angle = rng.uniform(0.0, 2.0 * math.pi)
        p = (base[0] + spacing * math.cos(angle), base[1] + spacing * math.sin(angle))
        if all(math.dist(p, q) >= 0.95 * spacing for q in points):
            points.append(p)
    cx, cy = np.mean(points, axis=0)
    return [(float(x - cx), float(y - cy)) for x, y in points]


def _world(start: Sequence[float], heading: float, local: np.ndarray) -> np.ndarray:
    """Reference-frame points ``local (N, 2)`` [along, left] → world, ``(N, 2)``."""
    c, s = math.cos(heading), math.sin(heading)
    x = start[0] + local[:, 0] * c - local[:, 1] * s
    y = start[1] + local[:, 0] * s + local[:, 1] * c
    return np.stack([x, y], axis=1)


def _connected(n: int, links: Sequence[tuple[int, int]]) -> bool:
    return len(components(range(n), links)) == 1


def draw(seed: int, steps: int = STEPS) -> Draw:
    """The scenario of ``seed`` (see the module docstring); deterministic in ``seed``."""
    rng = np.random.default_rng([seed, 777])
    n = int(rng.choice(SIZES))
    shape = str(rng.choice(SHAPES))
    topology = str(rng.choice(TOPOLOGIES))
    if topology == "complete" and n > COMPLETE_UP_TO:
        topology = "ring"
    spacing = float(rng.choice(SPACINGS_M))
    vee = float(rng.uniform(20.0, 70.0))
    if shape == "random":
        slots = _grown(rng, n, spacing)
    else:
        slots = generators.shape_offsets(shape, n, spacing, vee if shape == "vee" else 45.0)
    speed = float(rng.uniform(100.0, 170.0))
    heading = math.radians(float(rng.uniform(0.0, 360.0)))
    start = [float(rng.uniform(-3000.0, 3000.0)), float(rng.uniform(-3000.0, 3000.0))]
    reach = max(math.hypot(a, b) for a, b in slots)
    circle = bool(rng.random() < 1.0 / 3.0)
    reference: dict[str, Any]
    if circle:
        radius = max(6000.0, 4.0 * reach) * float(rng.uniform(1.0, 2.0))
        clockwise = bool(rng.random() < 0.5)
        side = -1.0 if clockwise else 1.0  # the centre lies to the right of a clockwise turn
        centre = [start[0] - side * radius * math.sin(heading),
                  start[1] + side * radius * math.cos(heading)]  # fmt: skip
        angle0 = math.atan2(start[1] - centre[1], start[0] - centre[0])
        reference = {"kind": "circle", "center_m": centre, "radius_m": radius,
                     "speed_mps": speed, "clockwise": clockwise,
                     "start_angle_deg": math.degrees(angle0)}  # fmt: skip
    else:
        reference = {"kind": "line", "start_m": start, "heading_deg": math.degrees(heading),
                     "speed_mps": speed}  # fmt: skip
    start_shape = None
    if shape != "random" and rng.random() < 0.3:
        start_shape = str(rng.choice([s for s in generators.SHAPES if s != shape]))
        start_slots = np.array(generators.shape_offsets(start_shape, n, spacing))
    else:
        start_slots = np.array(slots)
    shift = rng.normal(0.0, 300.0, size=2)
    for _ in range(200):
        local = start_slots + shift + rng.normal(0.0, 0.2 * spacing, size=(n, 2))
        world = _world(start, heading, local)
        closest = generators.closest_pair([tuple(p) for p in world])
        if closest is None or closest[0] >= START_APART_M:
            break
    else:
        world = _world(start, heading, start_slots + shift)
    uavs = [
        {
            "name": f"u{k + 1}",
            "position_m": [float(world[k, 0]), float(world[k, 1])],
            "heading_deg": math.degrees(heading) + float(rng.uniform(-15.0, 15.0)),
            "speed_mps": float(np.clip(speed + rng.uniform(-15.0, 15.0), 85.0, 195.0)),
        }
        for k in range(n)
    ]
    names = [u["name"] for u in uavs]
    communication: dict[str, Any]
    if topology == "explicit":
        links = [(k, int(rng.integers(k))) for k in range(1, n)]
        for _ in range(int(rng.integers(0, n // 2 + 1))):
            a, b = (int(v) for v in rng.choice(n, 2, replace=False))
            if (a, b) not in links and (b, a) not in links:
                links.append((a, b))
        communication = {"links": [[names[a], names[b]] for a, b in links]}
    elif topology == "range":
        factor = float(rng.uniform(1.2, 2.5))
        while not _connected(n, generators.topology_links(None, slots, range_m=factor * spacing)):
            factor *= 1.25
        communication = {"range_m": factor * spacing}
    else:
        communication = {"topology": topology}
        if topology == "nearest":
            communication["neighbours"] = int(rng.integers(2, 5))
    formation: dict[str, Any]
    if shape == "random":
        formation = {"offsets_m": {names[k]: list(slots[k]) for k in range(n)}}
    else:
        formation = {"shape": shape, "spacing_m": spacing}
        if shape == "vee":
            formation["vee_angle_deg"] = vee
    data: dict[str, Any] = {
        "name": f"random-swarm-{seed}-v1",
        "simulation": {"dt_s": DT_S, "steps": steps, "seed": seed},
        "uav": uavs,
        "communication": communication,
        "reference": reference,
        "formation": formation,
    }
    zones = []
    for z in range(int(rng.choice([0, 1, 1, 2]))):
        radius = float(rng.uniform(300.0, 900.0))
        lateral = 0.0 if z == 0 else float(rng.uniform(-1.0, 1.0)) * reach
        if circle:
            travel = float(rng.uniform(0.3, 0.6)) * speed * steps * DT_S / reference["radius_m"]
            a1 = angle0 - travel if reference["clockwise"] else angle0 + travel
            rho = reference["radius_m"] + lateral
            centre_z = [centre[0] + rho * math.cos(a1), centre[1] + rho * math.sin(a1)]
        else:
            front = max(a for a, _ in slots)
            along = max(0.4 * speed * steps * DT_S, front + 3000.0) * float(rng.uniform(0.8, 1.3))
            centre_z = [float(v) for v in _world(start, heading, np.array([[along, lateral]]))[0]]
        zones.append({"center_m": centre_z, "radius_m": radius})
    if zones:
        data["no_fly_zone"] = zones
    starts = f"<-{start_shape}" if start_shape else ""
    label = (f"N={n} {shape}{starts}/{topology} {spacing:g} m, "
             f"{'circle' if circle else 'line'} {speed:.0f} m/s, {len(zones)} zone(s)")  # fmt: skip
    return Draw(seed, data, label)


@dataclass(frozen=True)
class Outcome:
    """A finished draw: its metrics, the set-up warnings of its file and the run's warnings."""

    seed: int
    label: str
    metrics: Metrics
    setup_warnings: tuple[str, ...]
    run_warnings: tuple[str, ...]


def run_draw(seed: int, steps: int, overrides: dict[str, Any] | None = None) -> Outcome:
    """Run the draw of ``seed`` in a temporary folder, measure it from its files."""
    d = draw(seed, steps)
    data = d.data
    for table, values in (overrides or {}).items():
        data.setdefault(table, {}).update(values)
    scenario = parse_scenario(data, source=d.label)
    setup = tuple(w.kind for w in check_setup(scenario))
    t0 = time.perf_counter()
    log = simulate(scenario)
    wall = time.perf_counter() - t0
    with tempfile.TemporaryDirectory(prefix="swarmpc-random-") as work:
        folder = Path(work) / "run"
        write_run(log, folder, force=True)
        metrics = measure(folder, wall_s=wall)
        warned = tuple(w.kind for w in check_tolerances(read_summary(folder)))
    return Outcome(seed, d.label, metrics, setup, warned)


# --- the CSV and the table ---------------------------------------------------------------------

_METRICS = tuple(f.name for f in fields(Metrics))
COLUMNS = ("seed", "label", "steps", *_METRICS, "setup_warnings", "run_warnings", "failed")


def _cell(value: object) -> str:
    if value is None:
        return ""
    return repr(value) if isinstance(value, float) else str(value)


def append(path: Path, outcome: Outcome, steps: int) -> None:
    """Append one outcome to the CSV at ``path`` (header first in a new file), flushed."""
    new = not path.exists() or path.stat().st_size == 0
    with path.open("a", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        if new:
            writer.writerow(COLUMNS)
        m = outcome.metrics
        writer.writerow([
            outcome.seed, outcome.label, steps, *(_cell(getattr(m, k)) for k in _METRICS),
            " ".join(outcome.setup_warnings), " ".join(outcome.run_warnings),
            " ".join(evaluate(m).failed),
        ])  # fmt: skip
        handle.flush()


def _metric(name: str, text: str) -> Any:
    if text == "":
        return None
    return int(text) if name in ("n", "zone_violations") else float(text)


def read(path: Path) -> list[tuple[Outcome, int]]:
    """The outcomes (and their steps) in the CSV at ``path``; [] when it does not exist."""
    if not path.exists():
        return []
    with path.open(newline="", encoding="utf-8") as handle:
        rows = list(csv.DictReader(handle))
    if rows and tuple(rows[0]) != COLUMNS:
        raise ValueError(f"{path}: columns {tuple(rows[0])}, expected {COLUMNS}")
    return [
        (
            Outcome(
                int(r["seed"]), r["label"],
                Metrics(**{k: _metric(k, r[k]) for k in _METRICS}),
                tuple(r["setup_warnings"].split()), tuple(r["run_warnings"].split()),
            ),
            int(r["steps"]),
        )
        for r in rows
    ]  # fmt: skip


def _fmt(value: float | None, digits: int = 1) -> str:
    return "—" if value is None else f"{value:.{digits}f}"


def markdown(outcomes: Sequence[Outcome]) -> str:
    """A table of the outcomes, one row per draw, and the counts under it."""
    lines = [
        "| seed | scenario | converged (s) | slot (m) | link (m) | closest (m) | zone (m) "
        "| chatter | failed | validate warned | run warned |",
        "| ---: | --- | ---: | ---: | ---: | ---: | ---: | ---: | --- | --- | --- |",
    ]
    passed = silent = 0
    for o in sorted(outcomes, key=lambda o: o.seed):
        m = o.metrics
        failed = evaluate(m).failed
        passed += not failed
        silent += bool(failed) and not o.run_warnings and not o.setup_warnings
        converged = "never" if m.convergence_s is None else _fmt(m.convergence_s)
        lines.append(
            f"| {o.seed} | {o.label} | {converged} "
            f"| {_fmt(m.slot_error_m)} | {_fmt(m.link_error_m)} | {_fmt(m.min_separation_m, 0)} "
            f"| {_fmt(m.zone_clearance_m, 2)} | {m.chatter:.3f} | {', '.join(failed) or '—'} "
            f"| {', '.join(o.setup_warnings) or '—'} | {', '.join(o.run_warnings) or '—'} |"
        )
    lines += [
        "",
        f"{passed} of {len(outcomes)} draws pass every threshold; {len(outcomes) - passed} fail, "
        f"{silent} of them without any warning (from `validate` or the run).",
        "",
    ]
    return "\n".join(lines)


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    p.add_argument("--seeds", type=int, nargs=2, default=[0, 30], metavar=("FIRST", "STOP"),
                   help="draw the seeds FIRST .. STOP - 1 (default 0 30)")  # fmt: skip
    p.add_argument("--steps", type=int, default=STEPS, help=f"steps of 0.5 s (default {STEPS})")
    p.add_argument("--csv", type=Path, default=Path("random-swarms.csv"),
                   help="finished draws go here; its seeds are not run again")  # fmt: skip
    p.add_argument("--workers", type=int, default=1, help="runs at once (default 1)")
    p.add_argument("--max-minutes", type=float, default=None,
                   help="start no run after this many minutes")  # fmt: skip
    p.add_argument("--out", type=Path, default=None, help="write the markdown table here")
    p.add_argument("--show", action="store_true", help="print the draws, run nothing")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    p = _parser()
    args = p.parse_args(argv)
    first, stop = args.seeds
    if not 0 <= first < stop:
        p.error(f"--seeds: {first} {stop}, expected 0 <= FIRST < STOP")
    for name, low in (("steps", 4), ("workers", 1)):
        if getattr(args, name) < low:
            p.error(f"--{name}: {getattr(args, name)}, expected an integer >= {low}")
    seeds = range(first, stop)
    if args.show:
        for seed in seeds:
            print(seed, draw(seed, args.steps).label)
        return 0
    try:
        held = {o.seed: o for o, steps in read(args.csv) if steps == args.steps}
    except (ValueError, KeyError, OSError) as error:
        print(f"error: --csv: {error}", file=sys.stderr)
        return 2
    todo = [s for s in seeds if s not in held]
    print(f"{len(seeds)} draws, {len(seeds) - len(todo)} in {args.csv}, {len(todo)} to run on "
          f"{args.workers} worker(s)", file=sys.stderr)  # fmt: skip
    deadline = None if args.max_minutes is None else time.monotonic() + 60.0 * args.max_minutes
    from swarmpc.cost.kernel import set_kernel_threads

    set_kernel_threads(1)  # one core per run, as the pool's workers (results do not depend on it)
    for k, (seed, outcome) in enumerate(
        run_cases(todo, args.steps, args.workers, deadline, runner=run_draw), 1
    ):
        if isinstance(outcome, str):
            print(f"[{k}/{len(todo)}] seed {seed}: ERROR {outcome}", file=sys.stderr)
            continue
        append(args.csv, outcome, args.steps)
        held[seed] = outcome
        failed = evaluate(outcome.metrics).failed
        print(f"[{k}/{len(todo)}] seed {seed} {outcome.label}: "
              f"{'FAIL ' + ', '.join(failed) if failed else 'pass'}", file=sys.stderr)  # fmt: skip
    text = markdown([held[s] for s in seeds if s in held])
    if args.out is not None:
        tmp = args.out.with_name(args.out.name + ".tmp")
        tmp.write_text(text, encoding="utf-8")
        tmp.replace(args.out)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
