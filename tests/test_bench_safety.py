"""The safety benchmark's geometries, one short case end to end, and a crossing that tries to
break the separation guarantee: a ring whose UAVs all start in the opposite slot."""

from __future__ import annotations

import math

import numpy as np
import pytest

from benchmark_modules import benchmark_module
from swarmpc.config import generators


@pytest.fixture(scope="module")
def bench():
    with benchmark_module("bench_safety", "bench_generality", "generality_results") as module:
        yield module


@pytest.mark.parametrize("n", [4, 7, 16])
def test_every_geometry_starts_each_uav_off_its_slot_with_paths_that_cross(bench, n):
    for name, make in bench.GEOMETRIES.items():
        shape, spacing, starts = make(n, np.random.default_rng(0))
        assert len(starts) == n, name
        slots = list(generators.shape_offsets(shape, n, spacing))
        moved = sum(math.dist(s, o) > 1.0 for s, o in zip(starts, slots, strict=True))
        # Every case but the merge (its columns are a start, not a permutation) moves UAVs.
        assert moved >= (0 if name == "merge" else 2), (name, moved)
        pairs = [math.dist(a, b) for k, a in enumerate(starts) for b in starts[k + 1:]]
        assert min(pairs) >= 140.0, (name, min(pairs))  # no start inside the keep-out


def test_one_short_case_reports_its_safety_metrics(bench):
    row = bench.run_case(bench.Case("mirror", 4, "complete", 0), 40)
    assert set(row) >= {"min_separation_m", "steps_below_min", "fallbacks", "zone_entries"}
    assert row["min_separation_m"] >= 100.0 and row["steps_below_min"] == 0
    assert row["zone_entries"] == 0


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1])
def test_a_ring_of_eight_swapping_to_the_opposite_slots_keeps_the_minimum(bench, seed):
    # Every path crosses the centre of the ring within the same few seconds.
    row = bench.run_case(bench.Case("antipodal", 8, "nearest", seed), 120)
    assert row["min_separation_m"] >= 100.0, row
