"""The random-swarms benchmark's draws, its CSV and its table (not convergence: short runs).

``benchmarks/bench_random_swarms.py`` draws user-like scenario files off the generality
design; these tests check that a draw is a deterministic function of its seed, that every draw
is a valid file with the defaults (no ``[cost]``, no ``[solver]``), that the draws cover every
shape, topology form and reference, that the starts keep the stated distances and headings,
and that outcomes survive the CSV and are counted right in the table.
"""

from __future__ import annotations

import dataclasses
import math

import pytest

from benchmark_modules import benchmark_module
from swarmpc.config.load import parse_scenario

SEEDS = range(60)


@pytest.fixture(scope="module")
def bench():
    with benchmark_module("bench_random_swarms", "bench_generality", "generality_results") as m:
        yield m


@pytest.fixture(scope="module")
def draws(bench):
    return [bench.draw(seed) for seed in SEEDS]


def test_a_draw_is_a_function_of_its_seed(bench, draws):
    assert bench.draw(7) == draws[7]
    assert draws[7] != draws[8]


def test_every_draw_is_a_valid_file_with_the_default_cost_and_solver(draws):
    for d in draws:
        assert "cost" not in d.data and "solver" not in d.data
        scenario = parse_scenario(d.data, source=d.label)
        assert len(scenario.uavs) == len(d.data["uav"])


def test_the_draws_cover_every_shape_topology_form_and_reference(bench, draws):
    shapes, forms, references = set(), set(), set()
    for d in draws:
        formation, com = d.data["formation"], d.data["communication"]
        shapes.add(formation.get("shape", "random"))
        forms.add(com.get("topology") or ("range" if "range_m" in com else "explicit"))
        references.add(d.data["reference"]["kind"])
    assert shapes == set(bench.SHAPES)
    assert forms == set(bench.TOPOLOGIES)
    assert references == {"line", "circle"}
    assert any("<-" in d.label for d in draws)  # some swarms start in another shape
    assert any(len(d.data.get("no_fly_zone", [])) == 2 for d in draws)


def test_starts_keep_their_distance_and_headings_near_the_reference(bench, draws):
    for d in draws:
        points = [u["position_m"] for u in d.data["uav"]]
        closest = min(math.dist(p, q) for i, p in enumerate(points) for q in points[:i])
        assert closest >= bench.START_APART_M - 1e-9, d.label
        ref = d.data["reference"]
        if ref["kind"] == "line":
            for u in d.data["uav"]:
                turn = (u["heading_deg"] - ref["heading_deg"] + 180.0) % 360.0 - 180.0
                assert abs(turn) <= 15.0 + 1e-9


def test_the_first_zone_of_a_line_lies_on_the_path_ahead(draws):
    checked = 0
    for d in draws:
        ref, zones = d.data["reference"], d.data.get("no_fly_zone", [])
        if ref["kind"] != "line" or not zones:
            continue
        h = math.radians(ref["heading_deg"])
        dx = zones[0]["center_m"][0] - ref["start_m"][0]
        dy = zones[0]["center_m"][1] - ref["start_m"][1]
        assert abs(-dx * math.sin(h) + dy * math.cos(h)) < 1e-6  # on the line
        assert dx * math.cos(h) + dy * math.sin(h) > 3000.0  # ahead of every slot
        checked += 1
    assert checked >= 10


def test_an_outcome_is_measured_from_the_files_and_survives_the_csv(bench, tmp_path):
    cheap = {"solver": {"population": 6, "iterations": 2}, "mpc": {"horizon": 4}}
    outcome = bench.run_draw(5, 8, cheap)
    assert outcome.seed == 5 and outcome.label == bench.draw(5, 8).label
    assert outcome.metrics.duration_s == 4.0 and outcome.metrics.n == 9
    assert "convergence" in outcome.run_warnings  # 4 s from scattered starts: not converged
    path = tmp_path / "r.csv"
    bench.append(path, outcome, 8)
    bench.append(path, dataclasses.replace(outcome, seed=6), 8)
    (first, steps), (second, _) = bench.read(path)
    assert steps == 8 and first == outcome and second.seed == 6


def test_the_table_counts_failures_and_the_silent_ones(bench, draws):
    ok = bench.Metrics(n=5, duration_s=200.0, convergence_s=40.0, slot_error_m=1.0,
                       link_error_m=1.0, min_separation_m=200.0, zone_clearance_m=None,
                       zone_violations=0, chatter=0.001)  # fmt: skip
    close = dataclasses.replace(ok, min_separation_m=50.0)
    outcomes = [
        bench.Outcome(0, draws[0].label, ok, (), ()),
        bench.Outcome(1, draws[1].label, close, (), ("separation",)),
        bench.Outcome(2, draws[2].label, close, (), ()),
    ]
    text = bench.markdown(outcomes)
    assert "1 of 3 draws pass every threshold; 2 fail, 1 of them without any warning" in text
    assert text.count("\n| ") == 4  # the header and one row per draw
