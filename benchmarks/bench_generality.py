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
separation ≥ 80 m, chatter ≤ 0.05, no zone entered. Not a timed test; ``tests/test_bench_
generality.py`` runs a few short cases to check the evaluation.

    python benchmarks/bench_generality.py                      # the full grid (hours)
    python benchmarks/bench_generality.py --sizes 4 6 --shapes line vee --topologies chain \\
        --seeds 1 --steps 120 --out /tmp/generality.md         # a reduced one
"""

from __future__ import annotations

import argparse
import csv
import itertools
import math
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from swarmpc.config import generators
from swarmpc.config.load import parse_scenario
from swarmpc.io.metrics import settling_time
from swarmpc.io.summary import read_summary
from swarmpc.io.write import write_run
from swarmpc.sim.loop import simulate

SIZES = (4, 6, 8, 10, 20, 30, 50, 100)
SHAPES = generators.SHAPES
TOPOLOGIES = ("chain", "ring", "star", "grid", "nearest")
REFERENCES = ("line", "line+zone", "circle")
SPEED_MPS = 135.0
ZONE_RADIUS_M = 500.0


@dataclass(frozen=True)
class Thresholds:
    """The must-show thresholds of issue 11."""

    converge_within_m: float = 20.0
    converge_by_s: float = 150.0
    slot_m: float = 20.0
    slot_m_at_100: float = 30.0
    link_m: float = 20.0
    min_separation_m: float = 80.0
    chatter: float = 0.05

    def slot_limit(self, n: int) -> float:
        """The slot error limit for N UAVs (30 m at N = 100, 20 m below)."""
        return self.slot_m_at_100 if n >= 100 else self.slot_m


@dataclass(frozen=True)
class Case:
    """One benchmark case."""

    n: int
    shape: str
    topology: str
    reference: str  # one of REFERENCES
    seed: int
    spacing_m: float = 300.0

    @property
    def label(self) -> str:
        return f"N={self.n} {self.shape}/{self.topology} {self.reference} seed {self.seed}"


@dataclass(frozen=True)
class Metrics:
    """What one run measured (from its files); None where it does not apply or never happened."""

    n: int
    duration_s: float
    convergence_s: float | None
    slot_error_m: float
    link_error_m: float
    min_separation_m: float | None
    zone_clearance_m: float | None
    zone_violations: int
    chatter: float
    wall_s: float = 0.0


@dataclass(frozen=True)
class Verdict:
    """Each check's outcome and the names of the failed ones."""

    checks: dict[str, bool]

    @property
    def passed(self) -> bool:
        return all(self.checks.values())

    @property
    def failed(self) -> tuple[str, ...]:
        return tuple(name for name, ok in self.checks.items() if not ok)


def evaluate(m: Metrics, t: Thresholds = Thresholds()) -> Verdict:
    """Hold one run's metrics against the thresholds (a shorter run must converge by its end)."""
    by = min(t.converge_by_s, m.duration_s)
    return Verdict(
        {
            "converged": m.convergence_s is not None and m.convergence_s <= by,
            "slots": m.slot_error_m <= t.slot_limit(m.n),
            "links": m.link_error_m <= t.link_m,
            "separation": m.min_separation_m is None or m.min_separation_m >= t.min_separation_m,
            "chatter": m.chatter <= t.chatter,
            "zones": m.zone_violations == 0,
        }
    )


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
    for _ in range(100):
        jitter = rng.normal(0.0, 0.2 * case.spacing_m, size=(case.n, 2))
        starts = np.array(slots) + jitter
        closest = generators.closest_pair([tuple(p) for p in starts])
        if closest is None or closest[0] >= 1.5 * 100.0:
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
        # Centred on the path, reached after about 40 % of the run (at least 3 km ahead).
        ahead = max(3000.0, 0.4 * SPEED_MPS * duration)
        data["no_fly_zone"] = [{"center_m": [ahead, 0.0], "radius_m": ZONE_RADIUS_M}]
    return data


def measure(folder: Path, t: Thresholds = Thresholds(), wall_s: float = 0.0) -> Metrics:
    """The metrics of the run folder ``folder``, from ``summary.json`` and ``centre.csv``."""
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
    write_run(log_, folder, figures=False, force=True)
    return measure(folder, wall_s=wall)


# --- the table ---------------------------------------------------------------------------------


def _cell(values: Sequence[float | None], fmt: str, none: str = "never") -> str:
    """Median [min–max] of ``values``; None counts as ``none`` (e.g. never converged)."""
    known = [v for v in values if v is not None]
    if not known:
        return none
    never = f", {len(values) - len(known)} {none}" if len(known) < len(values) else ""
    lo, med, hi = min(known), float(np.median(known)), max(known)
    body = format(med, fmt) if lo == hi else f"{med:{fmt}} [{lo:{fmt}}–{hi:{fmt}}]"
    return body + never


def markdown(
    results: Sequence[tuple[Case, Metrics]], steps: int, t: Thresholds = Thresholds()
) -> str:
    """The section for benchmarks/RESULTS.md: one row per case over its seeds."""
    groups: dict[tuple[int, str, str, str], list[Metrics]] = {}
    for case, m in results:
        groups.setdefault((case.n, case.shape, case.topology, case.reference), []).append(m)
    lines = [
        SECTION + ": any swarm with the defaults",
        "",
        f"`benchmarks/bench_generality.py`: files with no `[cost]` and no `[solver]` table, "
        f"{steps} steps of 0.5 s, slots {results[0][0].spacing_m:g} m apart, UAVs started near "
        "their slots. Median [min–max] over the seeds. Pass: converged within "
        f"{t.converge_within_m:g} m by {t.converge_by_s:g} s (by the end of a shorter run), "
        f"slot and link errors in the last quarter ≤ {t.slot_m:g} m ({t.slot_m_at_100:g} m "
        f"slots at N = 100), minimum separation ≥ {t.min_separation_m:g} m, chatter ≤ "
        f"{t.chatter:g}, no zone entered.",
        "",
        "| N | shape | topology | reference | converged s | slot err m | link err m | "
        "min sep m | zone clearance m | chatter | pass | failed checks |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    passed_total = 0
    for (n, shape, topology, reference), ms in groups.items():
        verdicts = [evaluate(m, t) for m in ms]
        passed = sum(v.passed for v in verdicts)
        passed_total += passed
        failed = sorted({name for v in verdicts for name in v.failed})
        lines.append(
            f"| {n} | {shape} | {topology} | {reference} | "
            f"{_cell([m.convergence_s for m in ms], '.1f')} | "
            f"{_cell([m.slot_error_m for m in ms], '.1f')} | "
            f"{_cell([m.link_error_m for m in ms], '.1f')} | "
            f"{_cell([m.min_separation_m for m in ms], '.0f')} | "
            f"{_cell([m.zone_clearance_m for m in ms], '.0f', none='—')} | "
            f"{_cell([m.chatter for m in ms], '.3f')} | {passed}/{len(ms)} | "
            f"{', '.join(failed) or '—'} |"
        )
    lines += ["", f"**{passed_total} of {len(results)} runs pass.**", ""]
    return "\n".join(lines)


SECTION = "## 7. Generality"


def splice_section(document: str, section: str) -> str:
    """``document`` with its generality section replaced by ``section`` (appended if absent)."""
    start = document.find(SECTION)
    if start < 0:
        return document.rstrip("\n") + "\n\n" + section
    end = document.find("\n## ", start + len(SECTION))
    rest = "" if end < 0 else document[end + 1 :]
    return document[:start] + section.rstrip("\n") + "\n\n" + rest


def cases(
    sizes: Sequence[int],
    shapes: Sequence[str],
    topologies: Sequence[str],
    references: Sequence[str],
    seeds: int,
    zipped: bool = False,
) -> list[Case]:
    """The product of the options, in that order; ``zipped``: the k-th case takes the k-th
    entry of each list (shorter lists cycle), for a reduced run over chosen combinations."""
    if zipped:
        count = max(len(sizes), len(shapes), len(topologies), len(references))
        return [
            Case(sizes[k % len(sizes)], shapes[k % len(shapes)],
                 topologies[k % len(topologies)], references[k % len(references)], seed)
            for k in range(count)
            for seed in range(seeds)
        ]  # fmt: skip
    return [
        Case(n, shape, topology, reference, seed)
        for n, shape, topology, reference, seed in itertools.product(
            sizes, shapes, topologies, references, range(seeds)
        )
    ]


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    p.add_argument("--sizes", type=int, nargs="+", default=list(SIZES))
    p.add_argument("--shapes", nargs="+", default=list(SHAPES), choices=SHAPES)
    p.add_argument("--topologies", nargs="+", default=list(TOPOLOGIES),
                   choices=generators.TOPOLOGIES)  # fmt: skip
    p.add_argument("--references", nargs="+", default=list(REFERENCES), choices=REFERENCES)
    p.add_argument("--seeds", type=int, default=5, help="seeds per case (default 5)")
    p.add_argument("--steps", type=int, default=400, help="steps of 0.5 s (default 400: 200 s)")
    p.add_argument("--out", type=Path, default=None, help="write the markdown section here")
    p.add_argument(
        "--results",
        type=Path,
        default=None,
        help="replace (or add) the section in this file, e.g. benchmarks/RESULTS.md",
    )
    p.add_argument(
        "--zip",
        action="store_true",
        help="pair the k-th size, shape, topology and reference instead of the full product",
    )
    p.add_argument(
        "--threads",
        type=int,
        default=1,
        help="threads of the compiled cost kernel (default 1; results do not depend on it)",
    )
    args = p.parse_args(argv)
    from swarmpc.cost.kernel import set_kernel_threads

    set_kernel_threads(args.threads)
    todo = cases(args.sizes, args.shapes, args.topologies, args.references, args.seeds, args.zip)
    results: list[tuple[Case, Metrics]] = []
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="swarmpc-generality-") as work:
        for k, case in enumerate(todo, 1):
            m = run_case(case, args.steps, Path(work))
            results.append((case, m))
            verdict = evaluate(m)
            print(
                f"[{k}/{len(todo)}] {case.label}: {'pass' if verdict.passed else 'FAIL'} "
                f"{', '.join(verdict.failed)} ({m.wall_s:.1f} s)",
                file=sys.stderr,
            )
    text = markdown(results, args.steps)
    text += f"Total wall time {time.perf_counter() - t0:.0f} s for {len(todo)} runs.\n"
    if args.out is not None:
        args.out.write_text(text, encoding="utf-8")
    if args.results is not None:
        old = args.results.read_text(encoding="utf-8") if args.results.exists() else ""
        tmp = args.results.with_suffix(args.results.suffix + ".tmp")
        tmp.write_text(splice_section(old, text), encoding="utf-8")
        tmp.replace(args.results)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
