"""Smoke test of ``benchmarks/run.py``: the FHOCP benchmark runs end to end (no timing asserted)."""

from __future__ import annotations

import dataclasses
import importlib.util
import math
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"


@pytest.fixture(scope="module")
def bench(request):
    pytest.importorskip("casadi")  # J_ref is a many-start IPOPT solve
    sys.path.insert(0, str(BENCH))  # run.py imports its sibling modules, as when run as a script
    request.addfinalizer(lambda: sys.path.remove(str(BENCH)))
    spec = importlib.util.spec_from_file_location("swarmpc_benchmarks_run", BENCH / "run.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up while it loads
    request.addfinalizer(lambda: sys.modules.pop(spec.name, None))
    spec.loader.exec_module(module)
    return module


def test_fhocp_benchmark_runs_on_two_seeds(bench):
    from bench_fhocp import YARDSTICK, example1_snapshot, synthetic_zone_snapshot
    from swarmpc.optimizers import registry

    snapshots = [example1_snapshot(), synthetic_zone_snapshot()]
    optimizers = {
        n: registry.make(n, population_size=6, iterations=2) for n in registry.available()
    }
    optimizers[YARDSTICK] = None
    rows = bench.fhocp_benchmark(snapshots, seeds=2, optimizers=optimizers)
    assert {(r.snapshot, r.optimizer) for r in rows} == {
        (s.label, n) for s in snapshots for n in optimizers
    }
    for r in rows:
        assert r.ms.count == 2 * len(snapshots[0].problems)
        assert r.evaluations.median > 0
        assert math.isfinite(r.ratio.median) and r.ratio.low > 0
        assert set(r.ratio_per_uav) == {"uav1", "uav2", "uav3"}
    yardstick = next(r for r in rows if r.optimizer == YARDSTICK)
    assert yardstick.evaluations.median == 5460


def test_report_renders(bench):
    from bench_cgwo_options import options_benchmark
    from bench_common import spread
    from bench_fhocp import synthetic_zone_snapshot
    from bench_loop import LoopRow, ScalingRow
    from swarmpc.optimizers import registry

    snap = synthetic_zone_snapshot()
    refs = {snap.label: bench.reference_solutions(snap, starts=2, screening=8)}
    rows = bench.fhocp_benchmark(
        [snap], 1, {"cgwo": registry.make("cgwo", 4, 1), bench.YARDSTICK: None}, refs
    )
    options = options_benchmark([snap], 1, refs, full=False)
    s = spread([1.0, 2.0, 3.0])
    loop = [
        LoopRow(
            "example1-circle-cgwo-v1",
            "cgwo",
            None,
            5,
            15,
            s,
            s,
            s,
            s,
            2,
            paired_ratio=s,
            yardstick_ms=s,
        ),
        LoopRow("example1-circle-cgwo-v1", "cgwo", 1, 5, 15, s, s, s, s, kernel_threads=1),
    ]
    scaling = [ScalingRow(3, 2, 2, s, s), ScalingRow(10, 9, 2, spread([3.0, 4.0]), s)]
    from bench_yardstick import FloorRow, GridScaling, YardResults, YardRow

    yard = YardResults(
        [YardRow("Example 1 CGWO", None, 400, 1200, 2, s, s, s, spread([0.08, 0.09]))],
        [40.0, 41.0],
        [GridScaling(16, 24, spread([1.0])), GridScaling(36, 60, spread([2.4]))],
        [FloorRow("numba's start", spread([0.4]), spread([0.031]), 1200)],
    )
    results = bench.Results(
        bench.QUICK,
        {"cpu": "x", "load": "0 0 0"},
        [snap],
        refs,
        rows,
        options,
        loop,
        scaling,
        ("tree", "flat", "1.0"),
        yard,
        1.0,
    )
    text = bench.render(results)
    assert "## 2b. Against the fixed yardstick" in text and "**0.085 [0.080–0.090]**" in text
    assert "Against the fixed yardstick" in text.split("## 1.")[0]  # in the headline
    assert "Fitted log-log slope of time per step against N: **1.08**" in text
    assert "fraction of real time" in text and "Scale table" in text
    assert "**What the targets leave**" in text and "| numba's start | 0.400 | **0.0310** |" in text
    skipped = bench.render(dataclasses.replace(results, yard=None))
    assert "Skipped:" in skipped and "is absent on this machine" in skipped
    assert "## 1. FHOCP" in text and "ratio vs yardstick" in text and "slope" in text
    assert "### 1b. CGWO's options" in text and "chaotic_search = local" in text
    assert "Best CGWO variant on Synthetic zone ahead" in text
    assert (
        "compiled kernel on 2 threads" in text
        and "yardstick burst run just before each round" in text
        and "(`--threads 1`" in text
    )
    assert "| example1-circle-cgwo-v1 | cgwo | 1 thread | 5 | 15 |" in text


def test_closed_loop_rows_and_profile(bench):
    from bench_loop import closed_loop_benchmark, profile_closed_loop

    rows = closed_loop_benchmark(
        ["example1-circle-pso-v1"],
        1,
        steps=3,
        single_thread=["example1-circle-pso-v1"],
        yardstick=lambda: 2.0,
    )
    assert [r.threads for r in rows] == [None, 1]
    assert rows[1].kernel_threads == 1
    for r in rows:
        assert r.uav_solves == 9 and r.wall_s.median > 0 and r.cpu_s.median > 0
        assert r.yardstick_ms.median == 2.0
        assert r.paired_ratio.median == pytest.approx(1e3 * r.s_per_solve.median / 2.0)
    tree, flat, summary = profile_closed_loop("example1-circle-pso-v1", 3, lines=10)
    assert "simulate" in tree and "%" in flat and "cost kernel called alone" in summary
