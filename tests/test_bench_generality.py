"""The generality benchmark's cases and its pass/fail evaluation (not convergence: short runs).

``benchmarks/bench_generality.py`` holds each run against the must-show thresholds of issue 11;
these tests check that the evaluation says pass exactly when every threshold is met, that the
cases are the files the issue asks for, and that the metrics come from the run's files.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import json
import sys
from pathlib import Path

import pytest

from swarmpc.config.load import parse_scenario
from swarmpc.io.summary import read_summary

BENCH = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_generality.py"


@pytest.fixture(scope="module")
def bench():
    spec = importlib.util.spec_from_file_location("swarmpc_bench_generality", BENCH)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up while it loads
    spec.loader.exec_module(module)
    yield module
    sys.modules.pop(spec.name, None)


def good(bench, **changes):
    base = bench.Metrics(
        n=6, duration_s=200.0, convergence_s=40.0, slot_error_m=5.0, link_error_m=6.0,
        min_separation_m=250.0, zone_clearance_m=300.0, zone_violations=0, chatter=0.01,
    )  # fmt: skip
    return dataclasses.replace(base, **changes)


def test_a_run_meeting_every_threshold_passes(bench):
    verdict = bench.evaluate(good(bench))
    assert verdict.passed and verdict.failed == ()
    assert set(verdict.checks) == {"converged", "slots", "links", "separation", "chatter", "zones"}


@pytest.mark.parametrize(
    ("changes", "failed"),
    [
        ({"convergence_s": None}, "converged"),
        ({"convergence_s": 150.5}, "converged"),
        ({"slot_error_m": 20.01}, "slots"),
        ({"link_error_m": 21.0}, "links"),
        ({"min_separation_m": 79.9}, "separation"),
        ({"chatter": 0.051}, "chatter"),
        ({"zone_violations": 1, "zone_clearance_m": -3.0}, "zones"),
    ],
)
def test_each_threshold_fails_its_own_check_only(bench, changes, failed):
    verdict = bench.evaluate(good(bench, **changes))
    assert not verdict.passed
    assert verdict.failed == (failed,)


def test_edges_and_special_cases(bench):
    ev = bench.evaluate
    assert ev(good(bench, convergence_s=150.0, slot_error_m=20.0, link_error_m=20.0,
                   min_separation_m=80.0, chatter=0.05)).passed  # fmt: skip
    # N = 100 may be 30 m off its slots; N = 50 may not.
    assert ev(good(bench, n=100, slot_error_m=29.0)).passed
    assert ev(good(bench, n=50, slot_error_m=29.0)).failed == ("slots",)
    # A 60 s run must have converged by its end.
    assert ev(good(bench, duration_s=60.0, convergence_s=59.5)).passed
    assert ev(good(bench, duration_s=60.0, convergence_s=None)).failed == ("converged",)
    # One UAV has no pairs to keep apart.
    assert ev(good(bench, n=1, min_separation_m=None)).passed


@pytest.mark.parametrize("reference", ["line", "line+zone", "circle"])
def test_cases_are_files_without_cost_or_solver_that_validate(bench, reference):
    case = bench.Case(6, "vee", "nearest", reference, seed=2)
    data = bench.case_data(case, steps=100)
    assert "cost" not in data and "solver" not in data
    s = parse_scenario(data)
    assert len(s.uavs) == 6 and s.communication.links
    if reference == "line+zone":
        (zone,) = s.no_fly_zones
        assert zone.center_m[1] == 0.0 and zone.center_m[0] >= 3000.0  # on the path, ahead
    assert data == bench.case_data(case, steps=100)  # seeded: the same case, the same file
    assert data != bench.case_data(dataclasses.replace(case, seed=3), steps=100)


def test_zipped_cases_pair_the_lists(bench):
    picked = bench.cases([4, 6], ["line", "vee", "box"], ["chain"], ["line"], seeds=2, zipped=True)
    assert [(c.n, c.shape, c.seed) for c in picked] == [
        (4, "line", 0), (4, "line", 1), (6, "vee", 0), (6, "vee", 1), (4, "box", 0), (4, "box", 1),
    ]  # fmt: skip
    assert len(bench.cases([4, 6], ["line", "vee"], ["chain", "ring"], ["line"], 1)) == 8


@pytest.mark.parametrize(
    "case", [("4", "box", "star", "line+zone"), ("5", "line", "chain", "line")], ids=str
)
def test_short_runs_are_measured_from_their_files_and_judged(bench, tmp_path, case):
    n, shape, topology, reference = case
    c = bench.Case(int(n), shape, topology, reference, seed=0)
    cheap = {"solver": {"population": 6, "iterations": 2}, "mpc": {"horizon": 3}}
    m = bench.run_case(c, steps=6, workdir=tmp_path, overrides=cheap)
    (folder,) = tmp_path.iterdir()
    s = read_summary(folder)
    assert m.n == int(n) and m.duration_s == 3.0
    assert m.min_separation_m == s.separation.min_distance_m
    assert m.slot_error_m == max(e.max_last_quarter_m for e in s.slots.values())
    assert m.zone_violations == sum(z.violations for z in s.no_fly_zones)
    verdict = bench.evaluate(m)
    expected = {
        "converged": m.convergence_s is not None and m.convergence_s <= 3.0,
        "slots": m.slot_error_m <= 20.0,
        "links": m.link_error_m <= 20.0,
        "separation": m.min_separation_m >= 80.0,
        "chatter": m.chatter <= 0.05,
        "zones": m.zone_violations == 0,
    }
    assert verdict.checks == expected
    table = bench.markdown([(c, m)], steps=6)
    row = next(line for line in table.splitlines() if line.startswith(f"| {n} | {shape} |"))
    assert f"| {int(verdict.passed)}/1 |" in row
    assert json.loads((folder / "summary.json").read_text())["name"].startswith("generality-")


def test_the_section_replaces_its_old_self_and_keeps_the_rest(bench):
    doc = "# R\n\n## 4. Profile\nx\n"
    first = bench.splice_section(doc, "## 7. Generality: a\nrows\n")
    assert first == "# R\n\n## 4. Profile\nx\n\n## 7. Generality: a\nrows\n"
    again = bench.splice_section(first + "## 8. Later\ny\n", "## 7. Generality: b\n")
    assert again == "# R\n\n## 4. Profile\nx\n\n## 7. Generality: b\n\n## 8. Later\ny\n"
