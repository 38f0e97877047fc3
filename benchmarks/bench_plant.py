"""Plants: the examples on the JSBSim f16, in wind with noisy sensing, a 30-UAV formation on
JSBSim, and what JSBSim costs next to the controller (``benchmarks/RESULTS.md`` section 11).

Usage::

    python benchmarks/bench_plant.py --part cost       # 10 UAVs x 400 steps, plant vs controller
    python benchmarks/bench_plant.py --part cost --plants jsbsim   # the JSBSim run only
    python benchmarks/bench_plant.py --part examples   # Examples 1 and 3 on JSBSim
    python benchmarks/bench_plant.py --part wind --seeds 10
    python benchmarks/bench_plant.py --part n30        # 30 UAVs, box/grid, line+zone, on JSBSim

Each part prints its Markdown table. The targets are those of ``swarmpc reproduce
--robustness`` (:mod:`swarmpc.report.robustness`): link distance and centre errors ≤ 20 m over
the last quarter, no zone entry, no pair below ``safety.min_separation_m``.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from bench_generality import Case, case_data, evaluate, measure
from swarmpc.config.load import Scenario, load_scenario, parse_scenario
from swarmpc.io.write import write_run
from swarmpc.plant.base import PlantFailure
from swarmpc.report.robustness import CONTROLLER_DEFAULTS, JSBSIM, WIND, run_targets
from swarmpc.sim.loop import log_of
from swarmpc.sim.stepper import Stepper

EXAMPLES = (("Example 1", "example1-circle-cgwo-v1"), ("Example 3", "example3-line-nofly-v1"))
CONTROLLERS = (("paper settings (the shipped file)", ()), ("swarmpc defaults", CONTROLLER_DEFAULTS))


def _fly(scenario: Scenario) -> tuple[object, float, float, str]:
    """Run ``scenario`` with a stepper: (log, wall s, plant s, failure)."""
    stepper = Stepper(scenario)
    t0 = time.perf_counter()
    failure = ""
    try:
        stepper.reset()
        while not stepper.done:
            stepper.step()
    except PlantFailure as error:
        failure = str(error)
    finally:
        stepper.close()
    return log_of(stepper), time.perf_counter() - t0, stepper.plant_time_s, failure


def _row(label: str, controller: str, log_: object, failure: str) -> str:
    m = run_targets(log_, failure)  # type: ignore[arg-type]
    met = m.met
    cells = [
        label, controller, f"{m.link_error_m:.1f}", f"{m.centre_error_m:.1f}", str(m.zone_steps),
        f"{m.closest_m:.0f} / {m.min_separation_m:g}",
        "all met" if all(met.values()) else "not met: " + ", ".join(k for k, v in met.items()
                                                                     if not v),
    ]  # fmt: skip
    if failure:
        cells[-1] += f" ({failure[:80]})"
    return "| " + " | ".join(cells) + " |"


HEADER = (
    "| run | controller | link error m | centre error m | zone UAV-steps | closest pair m / min "
    "| targets |\n| --- | --- | --- | --- | --- | --- | --- |"
)


def examples() -> None:
    print(HEADER)
    for label, name in EXAMPLES:
        for controller, overrides in CONTROLLERS:
            scenario = load_scenario(name, [*overrides, *JSBSIM])
            log_, wall, plant, failure = _fly(scenario)
            print(_row(f"{label} on JSBSim", controller, log_, failure), flush=True)
            print(f"<!-- wall {wall:.1f} s, plant {plant:.1f} s -->", flush=True)


def wind(seeds: int, which: str = "both") -> None:
    print(HEADER)
    chosen = [c for k, c in zip(("paper", "defaults"), CONTROLLERS, strict=True)
              if which in (k, "both")]  # fmt: skip
    for label, name in EXAMPLES:
        for controller, overrides in chosen:
            met = 0
            for seed in range(seeds):
                scenario = load_scenario(name, [*overrides, *WIND, f"simulation.seed={seed}"])
                log_, _, _, failure = _fly(scenario)
                m = run_targets(log_, failure)  # type: ignore[arg-type]
                met += all(m.met.values())
                print(_row(f"{label} in wind, seed {seed}", controller, log_, failure),
                      flush=True)  # fmt: skip
            print(f"<!-- {label}, {controller}: {met}/{seeds} seeds met every target -->",
                  flush=True)  # fmt: skip


def cost(plants: tuple[str, ...] = ("prediction", "jsbsim")) -> None:
    case = Case(10, "box", "grid", "line", 0)
    print("| plant | wall s | plant s | controller s (wall − plant) |\n| --- | --- | --- | --- |")
    for plant in plants:
        data = case_data(case, 400)
        data["plant"] = {"model": plant}
        _, wall, plant_s, _ = _fly(parse_scenario(data))
        print(f"| {plant} | {wall:.1f} | {plant_s:.2f} | {wall - plant_s:.1f} |", flush=True)


def n30() -> None:
    case = Case(30, "box", "grid", "line+zone", 0)
    data = case_data(case, 400)
    data["plant"] = {"model": "jsbsim"}
    log_, wall, plant_s, failure = _fly(parse_scenario(data))
    print(HEADER)
    print(_row("30 UAVs box/grid line+zone on JSBSim", "swarmpc defaults", log_, failure))
    with tempfile.TemporaryDirectory() as tmp:
        write_run(log_, Path(tmp) / "run")  # type: ignore[arg-type]
        m = measure(Path(tmp) / "run", wall_s=wall)
        print(f"<!-- generality verdict: {evaluate(m)} ; metrics {m} -->")
    print(f"<!-- wall {wall:.1f} s, plant {plant_s:.1f} s, failure {failure!r} -->")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--part", choices=("cost", "examples", "wind", "n30"), required=True)
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--controller", choices=("paper", "defaults", "both"), default="both")
    parser.add_argument("--plants", nargs="+", choices=("prediction", "jsbsim"),
                        default=["prediction", "jsbsim"], help="--part cost: the plants to time")
    args = parser.parse_args()
    if args.part == "cost":
        cost(tuple(args.plants))
    elif args.part == "examples":
        examples()
    elif args.part == "wind":
        wind(args.seeds, args.controller)
    else:
        n30()


if __name__ == "__main__":
    main()
