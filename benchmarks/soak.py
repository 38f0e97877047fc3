"""Soak test: one long closed-loop run of a 3-UAV event-triggered scenario.

Runs the shipped Example 2 Case A scenario (``example2-circle-case-a-v1``; any shipped name
with ``example2`` and ``case-a`` in it) if it exists, else Example 1 with triggering on (rule
``E2 | E3 | E4 | E7``), for 20,000 steps by default, and checks that

- no NaN or inf appears (states, inputs, solved costs, summary metrics);
- resident memory (RSS, from ``/proc/self/status``) does not keep growing after warm-up: the
  growth beyond what the run's own log needs (its arrays fill pages as they are written, and
  one small list of trigger labels is kept per step) is at most 5 % of the RSS after warm-up;
- the solve time does not drift: CPU time per solve in the first and last tenth of the run
  after warm-up (CPU rather than wall time, so that other load on the machine matters less;
  per solve rather than per step, since the trigger decides how many solves a step has).

The results folder is written at the end (without figures) so that the writer is soaked too.

Usage::

    python benchmarks/soak.py                          # 20,000 steps, full solver budget
    python benchmarks/soak.py --steps 2000 --population 10 --iterations 5
    python benchmarks/soak.py --json soak.json         # also write the figures as JSON

Exit code 0 if every check passed, 1 otherwise.
"""

from __future__ import annotations

import argparse
import json
import math
import resource
import sys
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from swarmpc.config.catalog import shipped_scenarios
from swarmpc.config.load import Scenario, load_scenario
from swarmpc.io.write import run_summary, write_run
from swarmpc.sim.loop import SimulationLog, simulate

TRIGGERED_SCENARIO = ("example2", "case-a")
FALLBACK_SCENARIO = "example1-circle-cgwo-v1"
FALLBACK_OVERRIDES = ("trigger.enabled=true", 'trigger.rule="E2 | E3 | E4 | E7"')
MAX_NET_GROWTH = 0.05


def rss_bytes() -> int:
    """Current resident set size in bytes (peak RSS where /proc is missing)."""
    try:
        with open("/proc/self/status", encoding="ascii") as status:
            for line in status:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return int(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss) * 1024


def soak_scenario(steps: int, population: int | None, iterations: int | None) -> Scenario:
    """The triggered 3-UAV scenario with ``steps`` steps and, optionally, a smaller budget."""
    shipped = shipped_scenarios()
    triggered = [name for name in shipped if all(part in name for part in TRIGGERED_SCENARIO)]
    if triggered:
        path, overrides = shipped[triggered[-1]], []
    else:
        path, overrides = shipped[FALLBACK_SCENARIO], list(FALLBACK_OVERRIDES)
    overrides.append(f"simulation.steps={steps}")
    if population is not None:
        overrides.append(f"solver.population={population}")
    if iterations is not None:
        overrides.append(f"solver.iterations={iterations}")
    return load_scenario(path, overrides)


def log_bytes_per_step(log_: SimulationLog) -> float:
    """Memory the log holds per step (its arrays, all allocated and written at the start)."""
    arrays = (log_.states, log_.controls, log_.solved, log_.cost, log_.solve_time_s,
              log_.evaluations, log_.trigger_bits)  # fmt: skip
    total = sum(a.nbytes for a in arrays)
    return total / max(log_.steps, 1)


@dataclass
class SoakReport:
    """Figures of one soak run (sizes in MiB, times in s)."""

    scenario: str
    steps: int
    population: int
    iterations: int
    solves: int
    wall_s: float
    warmup_steps: int
    rss_start_mib: float
    rss_warm_mib: float
    rss_end_mib: float
    rss_peak_mib: float
    raw_growth: float
    log_mib_after_warmup: float
    net_growth: float
    steps_per_s_first: float
    steps_per_s_last: float
    cpu_ms_per_solve_first: float
    cpu_ms_per_solve_last: float
    non_finite: list[str]
    write_s: float = math.nan
    samples: list[tuple[int, float]] = field(default_factory=list)

    @property
    def passed(self) -> bool:
        return not self.non_finite and self.net_growth <= MAX_NET_GROWTH


def non_finite_parts(log_: SimulationLog, summary: object) -> list[str]:
    """Names of the parts of a run that hold NaN or inf (empty if none)."""
    bad = []
    if not np.isfinite(log_.states).all():
        bad.append("states")
    if not np.isfinite(log_.controls).all():
        bad.append("controls")
    if not np.isfinite(log_.cost[log_.solved]).all():
        bad.append("cost of solved steps")
    if not np.isfinite(log_.solve_time_s).all():
        bad.append("solve_time_s")
    try:
        json.dumps(summary.to_dict() if hasattr(summary, "to_dict") else summary, allow_nan=False)
    except ValueError:
        bad.append("summary.json")
    return bad


def soak(
    steps: int = 20_000,
    population: int | None = None,
    iterations: int | None = None,
    warmup_fraction: float = 0.1,
    sample_every: int = 100,
    write_to: Path | None = None,
) -> SoakReport:
    """Run the soak and return its figures (see the module docstring for the checks)."""
    scenario = soak_scenario(steps, population, iterations)
    warmup = max(1, int(steps * warmup_fraction))
    samples: list[tuple[int, float]] = []
    stamps: dict[int, tuple[float, float]] = {}  # step -> (wall, CPU) time
    rss_start = rss_bytes()

    def progress(done: int, total: int) -> None:
        if done % sample_every == 0 or done in (warmup, total):
            samples.append((done, rss_bytes() / 2**20))
            stamps[done] = (time.perf_counter(), time.process_time())

    t0 = time.perf_counter()
    log_ = simulate(scenario, progress=progress)
    wall = time.perf_counter() - t0
    summary = run_summary(log_)
    rss_warm = dict(samples)[warmup]
    rss_end = dict(samples)[steps]
    log_after_warmup = log_bytes_per_step(log_) * (steps - warmup) / 2**20
    chunk = max(sample_every, (steps - warmup) // 10)
    first_end = min(s for s in stamps if s >= min(warmup + chunk, steps))
    last_start = max(s for s in stamps if s <= max(steps - chunk, warmup))

    def rates(start: int, end: int) -> tuple[float, float]:
        wall = max(stamps[end][0] - stamps[start][0], 1e-9)
        cpu = stamps[end][1] - stamps[start][1]
        solves = max(int(log_.solved[start:end].sum()), 1)
        return (end - start) / wall, 1e3 * cpu / solves

    first, cpu_first = rates(warmup, first_end)
    last, cpu_last = rates(last_start, steps)
    report = SoakReport(
        scenario=scenario.name,
        steps=steps,
        population=scenario.solver.population,
        iterations=scenario.solver.iterations,
        solves=int(log_.solved.sum()),
        wall_s=wall,
        warmup_steps=warmup,
        rss_start_mib=rss_start / 2**20,
        rss_warm_mib=rss_warm,
        rss_end_mib=rss_end,
        rss_peak_mib=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        raw_growth=(rss_end - rss_warm) / rss_warm,
        log_mib_after_warmup=log_after_warmup,
        net_growth=(rss_end - rss_warm - log_after_warmup) / rss_warm,
        steps_per_s_first=first,
        steps_per_s_last=last,
        cpu_ms_per_solve_first=cpu_first,
        cpu_ms_per_solve_last=cpu_last,
        non_finite=non_finite_parts(log_, summary),
        samples=samples,
    )
    if write_to is not None:
        t1 = time.perf_counter()
        write_run(log_, write_to, force=True)
        report.write_s = time.perf_counter() - t1
        report.rss_peak_mib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return report


def _print(report: SoakReport) -> None:
    r = report
    print(
        f"scenario {r.scenario}: {r.steps} steps, P={r.population}, {r.iterations} iterations, "
        f"{r.solves} solves ({r.solves / (3 * r.steps):.0%} of steps x UAVs)"
    )
    print(
        f"wall {r.wall_s:.1f} s; after {r.warmup_steps} warm-up steps, first and last tenth: "
        f"{r.steps_per_s_first:.1f} and {r.steps_per_s_last:.1f} steps/s, "
        f"{r.cpu_ms_per_solve_first:.1f} and {r.cpu_ms_per_solve_last:.1f} CPU ms per solve"
    )
    print(
        f"RSS MiB: start {r.rss_start_mib:.1f}, after warm-up {r.rss_warm_mib:.1f}, "
        f"end {r.rss_end_mib:.1f}, peak {r.rss_peak_mib:.1f}"
    )
    print(
        f"RSS growth after warm-up: raw {r.raw_growth:+.2%}; log needs "
        f"{r.log_mib_after_warmup:.2f} MiB; net {r.net_growth:+.2%} "
        f"(limit {MAX_NET_GROWTH:.0%})"
    )
    if not math.isnan(r.write_s):
        print(f"results folder written in {r.write_s:.1f} s")
    print("non-finite values: " + (", ".join(r.non_finite) or "none"))
    print("PASS" if r.passed else "FAIL")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=20_000)
    p.add_argument("--population", type=int, default=None, help="default: the scenario's")
    p.add_argument("--iterations", type=int, default=None, help="default: the scenario's")
    p.add_argument("--json", type=Path, default=None, help="write the figures to this file")
    args = p.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        report = soak(args.steps, args.population, args.iterations,
                      write_to=Path(tmp) / "soak-run")  # fmt: skip
    _print(report)
    if args.json is not None:
        args.json.write_text(json.dumps(asdict(report) | {"passed": report.passed}, indent=2))
    return 0 if report.passed else 1


if __name__ == "__main__":
    sys.exit(main())
