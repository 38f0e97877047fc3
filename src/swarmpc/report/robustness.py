"""The robustness section of ``swarmpc reproduce --robustness``: the paper's examples flown on a
JSBSim aircraft and in wind with noisy sensing, over seeds, in the targets-table form.

Each case is a shipped example with swarmpc's controller defaults (:data:`CONTROLLER_DEFAULTS`:
the cost, horizon and move blocking the library chooses for any swarm, which the example files
set back to the paper's values) on a plant or disturbance (:data:`CASES`). Its targets, over the
last quarter of the run: every link's distance within 20 m of the desired one, the formation
centre within 20 m of the reference, no step inside a no-fly zone and no pair closer than
``safety.min_separation_m``. The table gives, for each case and target, the fraction of seeds
that met it and the worst value over the seeds.
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from swarmpc import interrupts
from swarmpc.config.catalog import resolve_scenario_path
from swarmpc.config.load import load_scenario
from swarmpc.io.write import series_of, write_run
from swarmpc.plant.base import PlantFailure
from swarmpc.report.document import ReportSection, Table
from swarmpc.sim.loop import SimulationLog, simulate

__all__ = [
    "CASES",
    "CONTROLLER_DEFAULTS",
    "ROBUSTNESS_HEADERS",
    "RobustnessCase",
    "TargetsMet",
    "robustness_section",
    "run_targets",
]

log = logging.getLogger(__name__)

LINK_TARGET_M = 20.0
CENTRE_TARGET_M = 20.0

# The library's defaults (docs/method.md) that the paper's example files override.
CONTROLLER_DEFAULTS = (
    "cost.angle=0.1", "cost.rate=10.0", "cost.slot=1.0", "cost.no_fly_depth=1.0",
    "safety.min_separation_m=100.0", "mpc.horizon=40", "mpc.block_steps=4",
    "trigger.max_interval_steps=40",
)  # fmt: skip
JSBSIM = ('plant.model="jsbsim"',)
WIND = (
    "disturbance.wind_mps=15.0", "disturbance.wind_from_deg=225.0", "disturbance.gust_mps=3.0",
    "sensing.position_noise_m=5.0",
)  # fmt: skip


@dataclass(frozen=True)
class RobustnessCase:
    """One case: a label, a shipped scenario and its overrides."""

    label: str
    scenario: str
    overrides: tuple[str, ...]


CASES = (
    RobustnessCase("example1-jsbsim", "example1-circle-cgwo-v1", CONTROLLER_DEFAULTS + JSBSIM),
    RobustnessCase("example3-jsbsim", "example3-line-nofly-v1", CONTROLLER_DEFAULTS + JSBSIM),
    RobustnessCase("example1-wind", "example1-circle-cgwo-v1", CONTROLLER_DEFAULTS + WIND),
    RobustnessCase("example3-wind", "example3-line-nofly-v1", CONTROLLER_DEFAULTS + WIND),
)


@dataclass(frozen=True)
class TargetsMet:
    """The measured values of one run (m; counts) and whether each target was met.

    ``failure`` is the plant's error when an aircraft could not follow (then nothing is met).
    """

    link_error_m: float
    centre_error_m: float
    zone_steps: int
    closest_m: float
    min_separation_m: float
    failure: str = ""

    @property
    def met(self) -> dict[str, bool]:
        ok = not self.failure
        return {
            "link": ok and self.link_error_m <= LINK_TARGET_M,
            "centre": ok and self.centre_error_m <= CENTRE_TARGET_M,
            "zones": ok and self.zone_steps == 0,
            "separation": ok and self.closest_m >= self.min_separation_m,
        }


def run_targets(log_: SimulationLog, failure: str = "") -> TargetsMet:
    """The targets' values of a run: the largest link-distance and centre errors over the last
    quarter, UAV-steps inside a zone and the closest pair over the whole run."""
    series = series_of(log_)
    q = max(1, log_.steps // 4)
    link = float(np.max(np.abs(series.distance[-q:] - series.desired_distance[None])))
    centre = float(np.max(series.centre_error[-q:]))
    positions = log_.states[:, :, :2]
    inside = 0
    times = np.arange(positions.shape[0])[:, None] * log_.scenario.simulation.dt_s
    for zone in log_.scenario.no_fly_zones:
        inside += int(np.sum(zone.signed_distance_m(positions, times) > 0.0))
    diff = positions[:, :, None, :] - positions[:, None, :, :]
    dist = np.linalg.norm(diff, axis=-1)
    a = len(log_.names)
    dist[:, np.arange(a), np.arange(a)] = np.inf
    closest = float(dist.min())
    return TargetsMet(link, centre, inside, closest, log_.scenario.safety.min_separation_m,
                      failure)  # fmt: skip


ROBUSTNESS_HEADERS = ("case", "target", "seeds meeting it", "worst over seeds", "verdict")


def _run_case(
    case: RobustnessCase, seed: int, runs_dir: Path, overrides: Sequence[str]
) -> TargetsMet:
    scenario = load_scenario(
        resolve_scenario_path(case.scenario),
        [*case.overrides, *overrides, f"simulation.seed={seed}"],
    )
    failure = ""
    try:
        result = simulate(scenario, lambda done, total: interrupts.check())
    except PlantFailure as error:
        if error.log is None:
            return TargetsMet(np.inf, np.inf, 0, 0.0, scenario.safety.min_separation_m, str(error))
        result, failure = error.log, str(error)
    write_run(result, runs_dir / f"{case.label}-s{seed}")
    return run_targets(result, failure)


def robustness_section(
    runs_dir: Path,
    seeds: int,
    overrides: Sequence[str] = (),
    figure: Callable[[Path], Path] | None = None,
    on_run_done: Callable[[str], None] | None = None,
) -> ReportSection:
    """Run every case over seeds 0..seeds-1 into ``runs_dir`` and build the section.

    ``figure(run_folder)`` draws the commanded-against-achieved figure of the first JSBSim run
    and returns its file (none without it).
    """
    runs_dir.mkdir(parents=True, exist_ok=True)
    rows: list[tuple[object, ...]] = []
    for case in CASES:
        results = []
        for seed in range(seeds):
            results.append(_run_case(case, seed, runs_dir, overrides))
            if on_run_done is not None:
                on_run_done(f"{case.label}-s{seed}")
        failed = [r.failure for r in results if r.failure]
        worst = {
            "link": (f"link distance error ≤ {LINK_TARGET_M:g} m, last quarter",
                     f"{max(r.link_error_m for r in results):.1f} m"),
            "centre": (f"centre error ≤ {CENTRE_TARGET_M:g} m, last quarter",
                       f"{max(r.centre_error_m for r in results):.1f} m"),
            "zones": ("no step inside a no-fly zone",
                      f"{max(r.zone_steps for r in results)} UAV-steps"),
            "separation": ("no pair below safety.min_separation_m",
                           f"{min(r.closest_m for r in results):.0f} m "
                           f"(min {results[0].min_separation_m:g} m)"),
        }  # fmt: skip
        for key, (what, value) in worst.items():
            met = sum(r.met[key] for r in results)
            verdict = "met" if met == seeds else ("not met" if met == 0 else "partly met")
            rows.append((case.label, what, f"{met}/{seeds}", value, verdict))
        if failed:
            rows.append((case.label, "aircraft followed", f"{seeds - len(failed)}/{seeds}",
                         failed[0][:120], "not met"))  # fmt: skip
    figures: tuple[Path, ...] = ()
    if figure is not None:
        figures = (figure(runs_dir / f"{CASES[0].label}-s0"),)
    text = (
        "The paper's examples with swarmpc's controller defaults, flown on a JSBSim f16 under "
        "the autopilot (`[plant] model = \"jsbsim\"`) and, on the controller's own model, in a "
        "15 m/s wind from the south-west with 3 m/s gusts and 5 m position noise. "
        f"{seeds} seed(s) each; the run folders are under `runs/robustness/`. "
        "The figure shows the commanded and the achieved inputs of one aircraft."
    )
    table = Table("Robustness: targets over seeds", ROBUSTNESS_HEADERS, tuple(rows))
    captions = ("Commanded and achieved inputs, example 1 on JSBSim",)[: len(figures)]
    return ReportSection("Robustness: another plant, wind and noisy sensing", text, (table,),
                         figures, captions)  # fmt: skip
