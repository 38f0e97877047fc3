"""CGWO's options on the FHOCP snapshots: which settings of SPEC section 5 close the gap to J_ref.

Every variant runs at CGWO's default budget (30 wolves, 30 iterations, C_max 5: 5460
evaluations) on the same snapshots, seeds and J_ref as section 1 of the report; only the
``[solver.cgwo]`` options change. Two rows are not CGWO and are there to show what the same
budget buys elsewhere: plain GWO moves for all 5460 evaluations (30 wolves, 181 iterations)
and CGWO with the chaotic search off for the same number of evaluations (180 iterations).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from bench_fhocp import Snapshot, SolverRow, fhocp_benchmark
from swarmpc.optimizers.cgwo import CGWO, CGWOParams
from swarmpc.optimizers.chaos_maps import CHAOTIC_MAPS
from swarmpc.optimizers.gwo import GWO

__all__ = ["OptionRow", "cgwo_variants", "options_benchmark"]

# 5460 evaluations as pack moves only: GWO 30 + 181·30, CGWO (2P initial points) 60 + 180·30.
GWO_ITERATIONS = 181
CGWO_ITERATIONS = 180


def cgwo_variants(full: bool) -> dict[str, Any]:
    """Label → optimizer. ``full``: every chaotic map and the combined settings; otherwise the
    default and a handful of single changes (for the quick mode)."""
    variants: dict[str, Any] = {"defaults (logistic, carrier, decaying, fitness, λ_p 0.2)": CGWO()}
    maps: list[str] = []
    if full:  # one row per map function (gauss and mouse are one map under two names)
        seen = {CHAOTIC_MAPS["logistic"]}
        for name, function in CHAOTIC_MAPS.items():
            if function not in seen:
                seen.add(function)
                maps.append(name)
    else:
        maps = ["sinusoidal"]
    for name in maps:
        variants[f"chaotic_map = {name}"] = CGWO(params=CGWOParams(chaotic_map=name))
    singles: list[tuple[str, dict[str, Any]]] = [
        ("chaotic_a = pure", {"chaotic_a": "pure"}),
        ("chaotic_search = local", {"chaotic_search": "local"}),
    ]
    if full:
        singles += [
            ("leader_weights = equal", {"leader_weights": "equal"}),
            ("personal_best_weight = 0", {"personal_best_weight": 0.0}),
            ("personal_best_weight = 0.5", {"personal_best_weight": 0.5}),
            ("greedy_threshold = 1", {"greedy_threshold": 1.0}),
            ("greedy_threshold = 0", {"greedy_threshold": 0.0}),
            (
                "sinusoidal, local, personal_best_weight = 0",
                {
                    "chaotic_map": "sinusoidal",
                    "chaotic_search": "local",
                    "personal_best_weight": 0.0,
                },
            ),
            (
                "sinusoidal, carrier, chaotic_a = pure",
                {"chaotic_map": "sinusoidal", "chaotic_a": "pure"},
            ),
            (
                "logistic, local, pure, personal_best_weight = 0",
                {"chaotic_search": "local", "chaotic_a": "pure", "personal_best_weight": 0.0},
            ),
        ]
    for label, options in singles:
        variants[label] = CGWO(params=CGWOParams(**options))
    it = GWO_ITERATIONS
    variants[f"not CGWO: GWO, 30 wolves × {it} iterations"] = GWO(30, it)
    it = CGWO_ITERATIONS
    variants[f"not CGWO: CGWO with the chaotic search off (C_max 0), {it} iterations"] = CGWO(
        30, it, params=CGWOParams(chaotic_search_steps=0)
    )
    return variants


@dataclass(frozen=True)
class OptionRow:
    """One variant on every snapshot."""

    label: str
    evaluations: int
    by_snapshot: dict[str, SolverRow]


def options_benchmark(
    snapshots: Sequence[Snapshot],
    seeds: int,
    references: dict[str, list[tuple[np.ndarray, float]]],
    full: bool = True,
) -> list[OptionRow]:
    """J/J_ref of every variant of :func:`cgwo_variants` on every snapshot (seeds 0..seeds−1)."""
    variants = cgwo_variants(full)
    solved = fhocp_benchmark(snapshots, seeds, variants, references)
    rows = []
    for label in variants:
        mine = {r.snapshot: r for r in solved if r.optimizer == label}
        evaluations = int(next(iter(mine.values())).evaluations.median)
        rows.append(OptionRow(label, evaluations, mine))
    return rows
