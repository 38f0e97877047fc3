"""The generality benchmark's cases and its pass/fail evaluation (not convergence: short runs).

``benchmarks/bench_generality.py`` holds each run against the must-show thresholds of issue 11;
these tests check that the evaluation says pass exactly when every threshold is met, that the
cases are the files the issue asks for, that the design covers every shape, topology and
reference at every size, that the metrics come from the run's files, and that the CSV of
finished runs resumes an interrupted benchmark without losing or repeating a run.
"""

from __future__ import annotations

import dataclasses
import json
import os
import signal
import subprocess
import sys
import time

import pytest

from benchmark_modules import benchmark_module
from swarmpc.config.load import parse_scenario
from swarmpc.io.summary import read_summary


@pytest.fixture(scope="module")
def bench():
    with benchmark_module("bench_generality", "generality_results") as module:
        yield module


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


def test_zipped_and_full_designs(bench):
    picked = bench.design([4, 6], ["line", "vee", "box"], ["chain"], ["line"], 2, kind="zip")
    assert [(c.n, c.shape, c.seed) for c in picked] == [
        (4, "line", 0), (4, "line", 1), (6, "vee", 0), (6, "vee", 1), (4, "box", 0), (4, "box", 1),
    ]  # fmt: skip
    assert len(bench.design([4, 6], ["line", "vee"], ["chain", "ring"], ["line"], 1, "full")) == 8
    with pytest.raises(ValueError, match="design 'square'"):
        bench.design([4], ["line"], ["chain"], ["line"], 1, kind="square")


def test_the_latin_design_covers_every_shape_topology_and_reference_at_every_size(bench):
    todo = bench.design(bench.SIZES, bench.SHAPES, bench.TOPOLOGIES, bench.REFERENCES, 5)
    per_size = max(len(bench.SHAPES), len(bench.TOPOLOGIES))
    assert len(todo) == len(bench.SIZES) * per_size * 5 == 240  # not the 3600 of the factorial
    assert len(set(todo)) == len(todo)
    for n in bench.SIZES:
        at = [c for c in todo if c.n == n]
        assert {c.shape for c in at} == set(bench.SHAPES)
        assert {c.topology for c in at} == set(bench.TOPOLOGIES)
        assert {c.reference for c in at} == set(bench.REFERENCES)
        for combination in {(c.shape, c.topology, c.reference) for c in at}:
            assert sorted(c.seed for c in at if (c.shape, c.topology, c.reference) == combination) \
                == [0, 1, 2, 3, 4]  # fmt: skip
    # Over the sizes every shape meets every topology and every reference.
    assert {(c.shape, c.topology) for c in todo} == {
        (s, t) for s in bench.SHAPES for t in bench.TOPOLOGIES
    }
    assert {(c.shape, c.reference) for c in todo} == {
        (s, r) for s in bench.SHAPES for r in bench.REFERENCES
    }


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


CHEAP = {"solver": {"population": 6, "iterations": 2}, "mpc": {"horizon": 3, "kernel": "numpy"}}


def test_the_csv_round_trips_and_a_cut_last_line_is_dropped(bench, tmp_path):
    import generality_results as results

    path = tmp_path / "runs.csv"
    assert results.read_results(path) == []
    case = bench.Case(6, "vee", "ring", "line+zone", seed=3)
    metrics = [good(bench), good(bench, convergence_s=None, zone_clearance_m=None, chatter=0.3)]
    for m in metrics:
        results.append_result(path, case, 400, m)
    assert results.read_results(path) == [(case, 400, m) for m in metrics]
    with path.open("a", encoding="utf-8") as handle:
        handle.write("6,vee,ring,line")  # killed while writing the third row
    assert results.read_results(path) == [(case, 400, m) for m in metrics]
    assert path.read_text(encoding="utf-8").endswith("\n")  # appending continues cleanly
    path.write_text("n,shape\n4,line\n", encoding="utf-8")
    with pytest.raises(results.ResultsFileError, match="expected"):
        results.read_results(path)


def test_a_resumed_run_starts_only_the_missing_cases_and_the_table_reads_the_csv(
    bench, tmp_path, monkeypatch, capsys
):
    ran = []

    def fake_run(case, steps, overrides=None):  # the evaluation is tested above, on real runs
        ran.append(case)
        return good(bench, n=case.n, duration_s=steps * 0.5, convergence_s=1.0,
                    slot_error_m=float(case.seed))  # fmt: skip

    monkeypatch.setattr(bench, "run_isolated", fake_run)
    csv_path, out = tmp_path / "runs.csv", tmp_path / "table.md"
    args = ["--sizes", "4", "6", "--seeds", "2", "--steps", "8", "--csv", str(csv_path),
            "--out", str(out)]  # fmt: skip
    assert bench.main([*args, "--max-minutes", "1e-9"]) == 0  # the budget is gone at once
    assert ran == [] and "0 of 24 runs" in out.read_text(encoding="utf-8")
    bench.main([*args[:-4], "--csv", str(csv_path), "--sizes", "4"])  # a first, partial run
    assert len(ran) == 12
    assert bench.main(args) == 2  # the CSV holds runs: resuming must be asked for
    assert "pass --resume" in capsys.readouterr().err
    assert bench.main([*args, "--resume"]) == 0
    assert len(ran) == 24 and len(set(ran)) == 24  # the 12 of N = 6 only, none twice
    table = out.read_text(encoding="utf-8")
    assert "**24 of 24 runs pass** (N = 4: 12/12, N = 6: 12/12)." in table
    assert "| 4 | box |" in table and "| 0.5 [0.0–1.0] |" in table  # slot error over 2 seeds
    ran.clear()
    assert bench.main([*args, "--table-only"]) == 0 and ran == []
    assert out.read_text(encoding="utf-8").startswith(table.split("24 of 24 runs of")[0])


def test_a_pool_of_two_workers_runs_two_cases(bench):
    todo = [bench.Case(4, "box", "star", "line", 0), bench.Case(3, "line", "chain", "line", 1)]
    got = dict(bench.run_cases(todo, steps=4, workers=2, overrides=CHEAP))
    assert set(got) == set(todo)
    assert {m.n for m in got.values()} == {3, 4}
    one = bench.run_isolated(todo[1], steps=4, overrides=CHEAP)
    assert dataclasses.replace(one, wall_s=0.0) == dataclasses.replace(got[todo[1]], wall_s=0.0)


def test_a_run_that_raises_is_reported_not_recorded(bench, tmp_path, monkeypatch, capsys):
    def flaky(case, steps, overrides=None):
        if case.shape == "vee":
            raise RuntimeError("solver blew up")
        return good(bench, n=case.n, duration_s=steps * 0.5, convergence_s=1.0)

    monkeypatch.setattr(bench, "run_isolated", flaky)
    csv_path, out = tmp_path / "runs.csv", tmp_path / "table.md"
    argv = ["--sizes", "4", "--seeds", "1", "--steps", "8", "--csv", str(csv_path),
            "--out", str(out)]  # fmt: skip
    assert bench.main(argv) == 0
    assert "N=4 vee/" in capsys.readouterr().err.split("ERROR RuntimeError: solver blew up")[0]
    import generality_results as results

    assert {c.shape for c, _, _ in results.read_results(csv_path)} == set(bench.SHAPES) - {"vee"}
    assert "5 of 6 runs of the latin design done (1 not done, 1 of them failed)" in out.read_text()


_ORPHAN_SCRIPT = """
import sys, time
sys.path[:0] = [{bench!r}, {here!r}]
import bench_generality, slow_runner
for _ in bench_generality.run_cases([1, 2], 1, workers=2, runner=slow_runner.run):
    pass
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_a_killed_benchmark_takes_its_pool_workers_with_it(tmp_path):
    from benchmark_modules import BENCH
    from signals import alive, descendants

    (tmp_path / "slow_runner.py").write_text(
        "import time\n\ndef run(case, steps, overrides=None):\n    time.sleep(120)\n"
    )
    script = _ORPHAN_SCRIPT.format(bench=str(BENCH), here=str(tmp_path))
    parent = subprocess.Popen([sys.executable, "-c", script], start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        while len(descendants(parent.pid)) < 3 and time.monotonic() < deadline:
            time.sleep(0.1)  # the fork server and two workers (and the resource tracker)
        time.sleep(1.0)  # the workers' guards are set as they start
        family = descendants(parent.pid)
        assert len(family) >= 3, family
        parent.send_signal(signal.SIGKILL)  # no clean-up runs in the parent
        parent.wait(timeout=10)
        deadline = time.monotonic() + 10
        while alive(family) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not alive(family), "pool workers outlived the killed benchmark"
    finally:
        parent.kill()
        parent.wait()
        for pid in alive(descendants(parent.pid)):
            os.kill(pid, signal.SIGKILL)
