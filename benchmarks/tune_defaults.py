"""Measure the default cost and solver on generated swarms (issue 11, SPEC section 10).

Generates scenarios that set no ``[cost]`` and no ``[solver]`` table, with explicit
``offsets_m`` and ``links``: shapes line / vee / column / box / circle, topologies chain / ring
/ star / grid / nearest (k = 2), line and circle references, optionally a zone centred on the
path straight ahead; runs them and prints one Markdown row per case:

- ``t_c``: centre convergence time, the first time after which the centre error stays < 20 m;
- ``slot``: last-quarter worst distance of a UAV to its slot r_p + R(θ_ref) o_i;
- ``link``: last-quarter worst |d_ij − d_ij^des| over the links;
- ``min d``: minimum pairwise distance over the run;
- ``zone``: minimum distance to a zone's edge (negative: entered);
- ``chat a``, ``chat ω``: input chatter, mean |Δu| per step / input range, second half of the run;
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

import numpy as np

from swarmpc.config.load import apply_overrides, parse_scenario
from swarmpc.sim.build import build_setup
from swarmpc.sim.loop import simulate

SHAPES = ("line", "vee", "column", "box", "circle")
TOPOLOGIES = ("chain", "ring", "star", "grid", "nearest")
REFERENCES = ("line", "circle")
SPEED = 135.0
CIRCLE_RADIUS = 8000.0


def offsets(shape: str, n: int, spacing: float) -> np.ndarray:
    """Slot offsets ``(n, 2)`` [along, left] in m (not yet centred)."""
    k = np.arange(n, dtype=float)
    if shape == "line":
        return np.stack((0.0 * k, (k - (n - 1) / 2) * spacing), axis=1)
    if shape == "column":
        return np.stack((-k * spacing, 0.0 * k), axis=1)
    if shape == "vee":
        pair = np.ceil(k / 2)
        side = np.where(k % 2 == 1, 1.0, -1.0)
        angle = math.radians(45.0)
        return np.stack((-pair * spacing * math.cos(angle), side * pair * spacing), axis=1)
    if shape == "box":
        cols = math.ceil(math.sqrt(n))
        r, c = k // cols, k % cols
        return np.stack((-r * spacing, (c - (cols - 1) / 2) * spacing), axis=1)
    if shape == "circle":
        radius = max(spacing, spacing * n / (2 * math.pi))
        a = 2 * math.pi * k / n
        return np.stack((radius * np.cos(a), radius * np.sin(a)), axis=1)
    raise ValueError(shape)


def links(topology: str, slots: np.ndarray) -> list[tuple[int, int]]:
    """Undirected, connected links by UAV index."""
    n = len(slots)
    if topology == "chain":
        out = {(k, k + 1) for k in range(n - 1)}
    elif topology == "ring":
        out = {(k, k + 1) for k in range(n - 1)} | ({(0, n - 1)} if n > 2 else set())
    elif topology == "star":
        out = {(0, k) for k in range(1, n)}
    elif topology == "grid":
        cols = math.ceil(math.sqrt(n))
        out = {(k, k + 1) for k in range(n - 1) if (k + 1) % cols}
        out |= {(k, k + cols) for k in range(n - cols)}
    elif topology == "nearest":
        d = np.linalg.norm(slots[:, None] - slots[None], axis=-1)
        np.fill_diagonal(d, np.inf)
        out = {tuple(sorted((i, int(j)))) for i in range(n) for j in np.argsort(d[i])[:2]}
    else:
        raise ValueError(topology)
    return _connect(sorted(out), slots)


def _connect(edges: list[Any], slots: np.ndarray) -> list[tuple[int, int]]:
    """Join the components of ``edges`` by their closest slots (nearest-k can split)."""
    n = len(slots)
    edges = [tuple(e) for e in edges]
    while True:
        comp = list(range(n))

        def root(i: int, comp: list[int] = comp) -> int:
            while comp[i] != i:
                i = comp[i]
            return i

        for i, j in edges:
            comp[root(i)] = root(j)
        groups = {root(i) for i in range(n)}
        if len(groups) == 1:
            return edges
        first = [i for i in range(n) if root(i) == root(0)]
        rest = [i for i in range(n) if root(i) != root(0)]
        d = np.linalg.norm(slots[first][:, None] - slots[rest][None], axis=-1)
        a, b = np.unravel_index(np.argmin(d), d.shape)
        edges.append(tuple(sorted((first[a], rest[b]))))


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
    """A scenario that sets no [cost] and no [solver] table."""
    rng = np.random.default_rng([case.seed, case.n])
    slots = offsets(case.shape, case.n, spacing)
    slots = slots - slots.mean(axis=0)
    names = [f"u{k:03d}" for k in range(case.n)]
    if case.reference == "line":
        reference: dict[str, Any] = {
            "kind": "line", "start_m": [0.0, 0.0], "heading_deg": 0.0, "speed_mps": SPEED,
        }  # fmt: skip
    else:
        reference = {
            "kind": "circle", "center_m": [0.0, CIRCLE_RADIUS], "radius_m": CIRCLE_RADIUS,
            "speed_mps": SPEED, "clockwise": False, "start_angle_deg": -90.0,
        }  # fmt: skip
    # Start near the slots at t = 0 (centre at the origin, heading +x), scattered.
    start = slots + rng.uniform(-100.0, 100.0, slots.shape)
    uavs = [
        {
            "name": name,
            "position_m": [float(p[0]), float(p[1])],
            "heading_deg": float(rng.uniform(-5.0, 5.0)),
            "speed_mps": float(rng.uniform(125.0, 145.0)),
        }
        for name, p in zip(names, start, strict=True)
    ]
    data: dict[str, Any] = {
        "name": f"tune-{case.n}-{case.shape}-{case.topology}-{case.reference}",
        "simulation": {"dt_s": 0.5, "steps": steps, "seed": case.seed},
        "uav": uavs,
        "communication": {"links": [[names[i], names[j]] for i, j in links(case.topology, slots)]},
        "reference": reference,
        "formation": {
            "offsets_m": {n: [float(o[0]), float(o[1])] for n, o in zip(names, slots, strict=True)}
        },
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
    scenario = parse_scenario(apply_overrides(scenario_data(case, steps, spacing), overrides))
    start = time.perf_counter()
    log = simulate(scenario)
    wall = time.perf_counter() - start
    setup = build_setup(scenario)
    dt = scenario.simulation.dt_s
    times = np.arange(steps + 1) * dt
    ref = setup.reference.position(times)  # (T+1, 2)
    heading = setup.reference.heading(times)
    pos = log.states[:, :, :2]  # (T+1, A, 2)
    centre_err = np.linalg.norm(pos.mean(axis=1) - ref, axis=-1)
    bad = np.flatnonzero(centre_err >= 20.0)
    t_c = 0.0 if bad.size == 0 else (math.inf if bad[-1] == steps else (bad[-1] + 1) * dt)
    off = np.array([dict(scenario.formation.offsets_m)[n] for n in log.names])  # (A, 2)
    c, s = np.cos(heading)[:, None], np.sin(heading)[:, None]
    slot = ref[:, None, :] + np.stack(
        (c * off[None, :, 0] - s * off[None, :, 1], s * off[None, :, 0] + c * off[None, :, 1]),
        axis=-1,
    )
    last = slice(3 * (steps + 1) // 4, None)
    slot_err = float(np.linalg.norm(pos - slot, axis=-1)[last].max())
    index = {n: k for k, n in enumerate(log.names)}
    link_err = 0.0
    for a, b in scenario.communication.links:
        i, j = index[a], index[b]
        want = float(np.linalg.norm(off[i] - off[j]))
        got = np.linalg.norm(pos[:, i] - pos[:, j], axis=-1)[last]
        link_err = max(link_err, float(np.abs(got - want).max()))
    d = np.linalg.norm(pos[:, :, None] - pos[:, None], axis=-1)
    iu = np.triu_indices(len(log.names), 1)
    min_d = float(d[:, iu[0], iu[1]].min()) if iu[0].size else math.inf
    zone = math.inf
    for z in scenario.no_fly_zones:
        gap = np.linalg.norm(pos - np.asarray(z.center_m), axis=-1) - z.radius_m
        zone = min(zone, float(gap.min()))
    lim = scenario.limits
    half = log.controls[steps // 2 :]
    du = np.abs(np.diff(half, axis=0)).mean(axis=(0, 1))
    ranges = np.array([np.ptp(lim.accel_mps2), np.ptp(lim.yaw_rate_radps)])
    chat = du / ranges
    return {
        "t_c": t_c, "slot": slot_err, "link": link_err, "min_d": min_d, "zone": zone,
        "chat_a": float(chat[0]), "chat_w": float(chat[1]), "s_step": wall / steps,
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
