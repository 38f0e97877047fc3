"""Measure the default cost and solver on generated swarms (issue 11, SPEC section 10).

Generates scenarios that set no ``[cost]`` and no ``[solver]`` table, from the package's own
generators: ``[formation] shape`` (line / vee / column / box / grid / circle), ``[communication]
topology`` (chain / ring / star / complete / grid / nearest, k = 2) and ``[swarm]`` starts on
the slots, scattered by up to 100 m and ±5°; line and circle references, optionally a zone
centred on the path straight ahead. Runs them and prints one Markdown row per case, every
figure from the run's summary (:func:`swarmpc.io.write.run_summary`):

- ``t_c``: centre convergence time, the first time after which the centre error stays < 20 m;
- ``slot``: last-quarter worst distance of a UAV to its slot p_c + R(θ_ref) o_i;
- ``link``: last-quarter worst |d_ij − d_ij^des| over the links;
- ``min d``: minimum pairwise distance over the run;
- ``zone``: minimum distance to a zone's edge (negative: entered);
- ``chat a``, ``chat ω``: input chatter, mean |Δu| per step / input range, over the run;
- ``s/step``: wall time per step.

Usage (from the repository root)::

    PYTHONPATH=src python benchmarks/tune_defaults.py --n 4 6 --shape line vee --topology chain \
        --steps 300 --set cost.slot=2.0

Every experiment on the shared development machine should stay under ~3 minutes: sweep weights
at small N, confirm at N = 30 / 100 with short runs.
"""

from __future__ import annotations

import argparse
import itertools
import math
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from swarmpc.config import generators
from swarmpc.config.load import apply_overrides, parse_scenario
from swarmpc.io.metrics import settling_time
from swarmpc.io.write import run_summary, series_of
from swarmpc.sim.loop import simulate

SHAPES = generators.SHAPES
TOPOLOGIES = generators.TOPOLOGIES
REFERENCES = ("line", "circle")
SPEED = 135.0
CIRCLE_RADIUS = 8000.0
CONVERGED_M = 20.0


@dataclass(frozen=True)
class Case:
    n: int
    shape: str
    topology: str
    reference: str
    zone: bool
    seed: int

    @property
    def label(self) -> str:
        zone = "+zone" if self.zone else ""
        return f"N={self.n} {self.shape}/{self.topology} {self.reference}{zone} s{self.seed}"


def scenario_data(case: Case, steps: int, spacing: float) -> dict[str, Any]:
    """A scenario that sets no [cost] and no [solver] table; its formation, links and starts
    come from the package's generators (``shape``, ``topology``, ``[swarm]``)."""
    if case.reference == "line":
        reference: dict[str, Any] = {
            "kind": "line", "start_m": [0.0, 0.0], "heading_deg": 0.0, "speed_mps": SPEED,
        }  # fmt: skip
    else:
        reference = {
            "kind": "circle", "center_m": [0.0, CIRCLE_RADIUS], "radius_m": CIRCLE_RADIUS,
            "speed_mps": SPEED, "clockwise": False, "start_angle_deg": -90.0,
        }  # fmt: skip
    communication: dict[str, Any] = {"topology": case.topology}
    if case.topology == "nearest":
        communication["neighbours"] = 2
    data: dict[str, Any] = {
        "name": f"tune-{case.n}-{case.shape}-{case.topology}-{case.reference}",
        "simulation": {"dt_s": 0.5, "steps": steps, "seed": case.seed},
        # Near the slots at t = 0 (both references start at the origin heading +x), scattered.
        "swarm": {
            "count": case.n, "start": "slots", "scatter_m": 100.0, "heading_scatter_deg": 5.0,
            "speed_mps": SPEED,
        },
        "communication": communication,
        "reference": reference,
        "formation": {"shape": case.shape, "spacing_m": spacing},
        "trigger": {},
    }
    if case.zone:
        # Centred on the reference path, reached at t = 60 s.
        if case.reference == "line":
            centre = [SPEED * 60.0, 0.0]
        else:
            angle = -math.pi / 2 + SPEED * 60.0 / CIRCLE_RADIUS
            centre = [
                CIRCLE_RADIUS * math.cos(angle),
                CIRCLE_RADIUS + CIRCLE_RADIUS * math.sin(angle),
            ]
        data["no_fly_zone"] = [{"center_m": centre, "radius_m": 600.0, "safe_factor": 1.5}]
    return data


def measure(case: Case, steps: int, spacing: float, overrides: Sequence[str]) -> dict[str, float]:
    """Run ``case`` and give its row's figures (see the module's list)."""
    scenario = parse_scenario(apply_overrides(scenario_data(case, steps, spacing), overrides))
    start = time.perf_counter()
    log = simulate(scenario)
    wall = time.perf_counter() - start
    series = series_of(log)
    summary = run_summary(log, series)
    t_c = settling_time(series.centre_error, CONVERGED_M, scenario.simulation.dt_s)
    chatter, separation = summary.chatter, summary.separation
    assert chatter is not None and separation is not None
    links = summary.links.values()
    zones = summary.no_fly_zones
    return {
        "t_c": math.inf if t_c is None else t_c,
        "slot": max(e.max_last_quarter_m for e in summary.slots.values()),
        "link": max((m.max_abs_distance_error_last_quarter_m for m in links), default=0.0),
        "min_d": separation.min_distance_m,
        "zone": min((z.min_clearance_m for z in zones), default=math.inf),
        "chat_a": chatter.accel.overall, "chat_w": chatter.yaw_rate.overall,
        "s_step": wall / steps,
    }  # fmt: skip


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--n", type=int, nargs="+", default=[4, 6])
    parser.add_argument("--shape", nargs="+", default=["line"], choices=SHAPES)
    parser.add_argument("--topology", nargs="+", default=["chain"], choices=TOPOLOGIES)
    parser.add_argument("--reference", nargs="+", default=["line"], choices=REFERENCES)
    parser.add_argument("--zone", action="store_true", help="add a zone centred on the path")
    parser.add_argument("--seeds", type=int, default=1)
    parser.add_argument("--steps", type=int, default=400)
    parser.add_argument("--spacing", type=float, default=300.0)
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = parser.parse_args(argv)
    print("| case | t_c s | slot m | link m | min d m | zone m | chat a | chat ω | s/step |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for n, shape, topology, reference, seed in itertools.product(
        args.n, args.shape, args.topology, args.reference, range(args.seeds)
    ):
        case = Case(n, shape, topology, reference, args.zone, seed)
        m = measure(case, args.steps, args.spacing, args.set)
        print(
            f"| {case.label} | {m['t_c']:.1f} | {m['slot']:.1f} | {m['link']:.1f} | "
            f"{m['min_d']:.0f} | {m['zone']:.0f} | {m['chat_a']:.3f} | {m['chat_w']:.3f} | "
            f"{m['s_step']:.3f} |",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
