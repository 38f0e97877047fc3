"""``swarmpc sweep``: rows, resuming, failures, bad files, backends (issue 13, SPEC section 12)."""

from __future__ import annotations

import csv
import json
import time
from pathlib import Path

import pytest

from signals import default_sigint, descendants
from swarmpc.cli import main
from swarmpc.report.sweep import MARKER, TIMING_COLUMNS, flatten_summary, load_sweep, plan_tasks

QUICK = """
[set]
simulation.steps = 4
solver.iterations = 4
solver.population = 8
"""
HEAD = 'scenario = "example1-circle-cgwo-v1"\nseeds = 2\n'
GRID = (
    'name = "two-by-three"\nscenario = "example1-circle-cgwo-v1"\nseeds = 3\n'
    + QUICK
    + '[grid]\n"solver.algorithm" = ["cgwo", "pso"]\n'
)


def _rows(folder: Path) -> list[dict[str, str]]:
    with (folder / "runs.csv").open(encoding="utf-8") as f:
        return list(csv.DictReader(f))


def _untimed(rows: list[dict[str, str]]) -> list[dict[str, str]]:
    return [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in rows]


@pytest.fixture(scope="module")
def grid_sweep(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    base = tmp_path_factory.mktemp("sweep")
    path = base / "grid.toml"
    path.write_text(GRID, encoding="utf-8")
    out = base / "out"
    assert main(["-q", "sweep", str(path), "--out", str(out), "--workers", "2"]) == 0
    return path, out


def test_grid_of_two_algorithms_and_three_seeds_writes_six_rows(
    grid_sweep: tuple[Path, Path],
) -> None:
    _, out = grid_sweep
    rows = _rows(out)
    assert [(r["case"], r["seed"]) for r in rows] == [
        (c, s) for c in ("algorithm-cgwo", "algorithm-pso") for s in "012"
    ]
    assert {r["status"] for r in rows} == {"ok"}
    assert [r["solver.algorithm"] for r in rows] == ["cgwo"] * 3 + ["pso"] * 3
    for column in ("centre_error_final_rms_m", "solves_total", "wall_time_s"):
        assert all(float(r[column]) >= 0 for r in rows), column
    assert all(int(r["solves_total"]) == 4 * 3 for r in rows)  # solve every step, 3 UAVs
    # Each row is its run folder's summary, and seeds differ.
    for r in rows:
        summary = json.loads(
            (out / "runs" / f"{r['case']}-s{r['seed']}" / "summary.json").read_text()
        )
        assert summary["seed"] == int(r["seed"]) and summary["algorithm"] == r["solver.algorithm"]
        assert float(r["centre_error_final_rms_m"]) == summary["tracking"]["final_rms_m"]
    assert len({r["centre_error_final_rms_m"] for r in rows}) == 6
    assert json.loads((out / MARKER).read_text())["kind"] == "sweep"
    assert not list((out / "runs").glob("*/figures"))  # figures are off by default
    html = (out / "report.html").read_text(encoding="utf-8")
    assert "Medians" in html and "data:image/png;base64," in html
    assert "algorithm-pso" in (out / "report.md").read_text(encoding="utf-8")


def test_rerun_runs_nothing_and_resume_runs_only_the_missing(
    grid_sweep: tuple[Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    path, out = grid_sweep
    before = _rows(out)
    stamp = (out / "runs" / "algorithm-cgwo-s0" / "summary.json").stat().st_mtime_ns
    t0 = time.perf_counter()
    assert main(["-q", "sweep", str(path), "--out", str(out)]) == 0
    assert "6 already finished, 0 run now" in capsys.readouterr().out
    assert time.perf_counter() - t0 < 30  # the report only
    assert _rows(out) == before
    assert (out / "runs" / "algorithm-cgwo-s0" / "summary.json").stat().st_mtime_ns == stamp
    # An interrupted sweep: one run folder missing, one temporary folder of a killed worker.
    import shutil

    shutil.rmtree(out / "runs" / "algorithm-pso-s1")
    (out / "runs" / ".algorithm-pso-s2.tmp-dead").mkdir()
    assert main(["-q", "sweep", str(path), "--out", str(out), "--workers", "1"]) == 0
    assert "5 already finished, 1 run now" in capsys.readouterr().out
    assert _untimed(_rows(out)) == _untimed(before)  # same seed, same numbers
    assert not list((out / "runs").glob(".*"))


def test_a_failed_run_is_recorded_and_does_not_stop_the_sweep(tmp_path: Path) -> None:
    path = tmp_path / "cases.toml"
    path.write_text(
        'scenario = "example1-circle-cgwo-v1"\nseeds = [4]\n'
        + QUICK
        + '[[case]]\nname = "bad"\nset = { "solver.algorithm" = "nope" }\n'
        + '[[case]]\nname = "good"\n[case.set]\nsolver.algorithm = "pso"\n',
        encoding="utf-8",
    )
    out = tmp_path / "out"
    # Every run tried, one failed: exit 4 (EXIT_RUNS_FAILED), the rest of the sweep is kept.
    assert main(["-q", "sweep", str(path), "--out", str(out), "--workers", "1"]) == 4
    bad, good = _rows(out)
    assert (bad["case"], bad["seed"], bad["status"]) == ("bad", "4", "failed")
    assert "solver.algorithm" in bad["error"] and "nope" in bad["error"]
    assert bad["centre_error_final_rms_m"] == ""
    assert (good["status"], good["error"]) == ("ok", "")
    assert not (out / "runs" / "bad-s4").exists()
    assert "Failed runs" in (out / "report.md").read_text(encoding="utf-8")


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ('scenario = "example1-circle-cgwo-v1"\nseeds = 2\nsedes = 3\n', "sedes"),
        ('scenario = "example1-circle-cgwo-v1"\n', "seeds"),
        ('scenario = "example1-circle-cgwo-v1"\nseeds = -1\n', "seeds"),
        ('scenario = "example1-circle-cgwo-v1"\nseeds = [1, "a"]\n', "seeds"),
        ('scenario = "no-such-scenario"\nseeds = 2\n', "scenario"),
        (
            'scenario = "example1-circle-cgwo-v1"\nseeds = 2\n[grid]\n"solver.algorithm" = "pso"\n',
            "grid.solver.algorithm",
        ),
        (
            HEAD + '[grid]\na = [1]\n[[case]]\nname = "x"\n',
            "grid",
        ),
        (
            'scenario = "example1-circle-cgwo-v1"\nseeds = 2\n[[case]]\nname = "a/b"\n',
            "case[0].name",
        ),
        (
            HEAD + '[[case]]\nname = "a"\n[[case]]\nname = "a"\n',
            "case[1].name",
        ),
        (
            'scenario = "example1-circle-cgwo-v1"\nseeds = 2\n[[case]]\nname = "a"\nsett = {}\n',
            "case[0].sett",
        ),
        ("scenario = [\n", "TOML"),
    ],
)
def test_bad_sweep_file_exits_2_naming_the_field(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str, fragment: str
) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(text, encoding="utf-8")
    assert main(["-q", "sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and fragment in err and "Traceback" not in err
    assert not (tmp_path / "out").exists()


def test_out_folder_of_another_kind_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "s.toml"
    path.write_text('scenario = "example1-circle-cgwo-v1"\nseeds = 1\n', encoding="utf-8")
    out = tmp_path / "out"
    out.mkdir()
    (out / "something.txt").write_text("mine")
    assert main(["-q", "sweep", str(path), "--out", str(out)]) == 2
    assert "not a sweep folder" in capsys.readouterr().err


def test_grid_case_names_are_unique_and_safe(tmp_path: Path) -> None:
    path = tmp_path / "g.toml"
    path.write_text(
        'scenario = "example1-circle-cgwo-v1"\nseeds = [0, 5]\n[grid]\n'
        '"solver.population" = [8, 16]\n"mpc.horizon" = [5]\n'
        '"limits.speed_mps" = [[80.0, 200.0], [90, 210]]\n"reference.kind" = ["a b/c"]\n',
        encoding="utf-8",
    )
    spec = load_sweep(path)
    names = [c.name for c in spec.cases]
    assert len(names) == len(set(names)) == 4
    # A value that is not a plain word ("a b/c") is slugged and the name gets a hash of it.
    assert names[0].startswith("population-8_horizon-5_speed_mps-80.0-200.0_kind-a-b-c-")
    assert len(names[0].rsplit("-", 1)[1]) == 8
    tasks = plan_tasks(spec, ["simulation.steps=3"])
    assert [t.key for t in tasks][:2] == [f"{names[0]}-s0", f"{names[0]}-s5"]
    assert tasks[0].overrides[-2:] == ("simulation.steps=3", "simulation.seed=0")
    assert "limits.speed_mps=[80.0, 200.0]" in tasks[0].overrides


def test_flatten_summary_is_generic() -> None:
    summary = {
        "seed": 3,
        "uavs": ["a", "b"],
        "steps": 10,
        "tracking": {"convergence_time_s": None, "final_rms_m": 2.0, "new_metric_m": 1.5},
        "solves": {
            "a": {"total": 4, "per_condition": {"E2": 1}},
            "b": {"total": 6, "per_condition": {"E2": 2}},
        },
        "separation": {"min_distance_m": 120.0, "per_uav": {"a": 1.0, "b": 2.0}},
        "timing": {"uav_solves": 10, "wall_time_s": 1.0},
    }
    row = flatten_summary(summary)
    assert row["centre_convergence_s"] is None and row["centre_error_final_rms_m"] == 2.0
    assert row["tracking_new_metric_m"] == 1.5  # a metric added later appears by itself
    assert row["min_separation_m"] == 120.0 and row["solves_total"] == 10
    assert row["solves_max_per_uav"] == 6 and row["solves_E2"] == 3
    assert "seed" not in row and not any(k.startswith("separation_per_uav") for k in row)


def test_ray_backend_gives_the_same_rows(grid_sweep: tuple[Path, Path], tmp_path: Path) -> None:
    pytest.importorskip("ray", reason="ray is not installed (pip install 'swarmpc[ray]')")
    path, out = grid_sweep
    ray_out = tmp_path / "ray"
    assert (
        main(
            ["-q", "sweep", str(path), "--out", str(ray_out), "--backend", "ray", "--workers", "2"]
        )
        == 0
    )
    assert _untimed(_rows(ray_out)) == _untimed(_rows(out))

    def trajectory(folder: Path) -> list[dict[str, str]]:
        with (folder / "runs" / "algorithm-pso-s2" / "trajectory.csv").open() as f:
            return [{k: v for k, v in r.items() if k != "solve_time_s"} for r in csv.DictReader(f)]

    assert trajectory(ray_out) == trajectory(out)


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="needs /proc to find worker processes")
def test_ctrl_c_keeps_finished_runs_and_stops_the_workers(tmp_path: Path) -> None:
    import os
    import signal
    import subprocess
    import sys

    path = tmp_path / "seeds.toml"
    path.write_text(
        'scenario = "example1-circle-cgwo-v1"\nseeds = 8\n[set]\nsimulation.steps = 12\n'
        "solver.iterations = 4\nsolver.population = 8\n",
        encoding="utf-8",
    )
    out = tmp_path / "out"
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).parents[1] / "src")}
    process = subprocess.Popen(
        [sys.executable, "-m", "swarmpc", "-q", "sweep", str(path), "--out", str(out),
         "--workers", "1"],
        stderr=subprocess.PIPE, text=True, env=env, preexec_fn=default_sigint,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            if (out / "runs.csv").is_file() and len(_rows(out)) >= 1:
                break
            time.sleep(0.1)
        else:
            pytest.fail("no run finished within 120 s")
        workers = descendants(process.pid)
        process.send_signal(signal.SIGINT)
        _, err = process.communicate(timeout=30)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    assert process.returncode == 130, err
    assert "finished runs are kept" in err and "Traceback" not in err
    rows = _rows(out)
    assert 1 <= len(rows) < 8
    for r in rows:
        assert (out / "runs" / f"base-s{r['seed']}" / "summary.json").is_file()
    assert not list((out / "runs").glob(".*"))  # the run in flight left nothing behind

    def alive() -> list[int]:
        running = []
        for pid in workers:
            try:
                state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
            except OSError:
                continue
            if state != "Z":  # a zombie has stopped; init reaps it
                running.append(pid)
        return running

    deadline = time.monotonic() + 10  # the forkserver exits when it sees its parent gone
    while alive() and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not alive(), f"worker processes left running: {alive()}"


def test_shipped_optimizer_sweep_plans_every_case_with_a_valid_scenario() -> None:
    from swarmpc.config.load import load_scenario

    spec = load_sweep("optimizers-v1")
    assert len(spec.seeds) == 20
    algorithms = {c.name.rsplit("-", 1)[1] for c in spec.cases}
    assert algorithms == {"cgwo", "gwo", "pso", "ipopt"}
    assert len({Path(c.scenario).stem for c in spec.cases}) == 5
    tasks = plan_tasks(spec)
    assert len(tasks) == 20 * 20
    for task in tasks[:: len(spec.seeds)]:  # seed 0 of every case
        scenario = load_scenario(task.scenario, task.overrides)
        assert scenario.solver.algorithm == task.case.rsplit("-", 1)[1]
    sizes = {len(load_scenario(c.scenario).uavs) for c in spec.cases}
    assert sizes == {3, 6, 10}


def test_cases_without_any_scenario_are_an_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "s.toml"
    path.write_text(
        'seeds = 1\n[[case]]\nname = "a"\nscenario = "example1-circle-cgwo-v1"\n'
        '[[case]]\nname = "b"\n',
        encoding="utf-8",
    )
    assert main(["-q", "sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    assert "case[1].scenario" in capsys.readouterr().err


def test_grid_over_whole_tables_gives_overrides_the_scenario_accepts(tmp_path: Path) -> None:
    from swarmpc.config.load import load_scenario

    path = tmp_path / "shapes.toml"
    path.write_text(
        'scenario = "example1-circle-cgwo-v1"\nseeds = 1\n[grid]\n"formation.offsets_m" = [\n'
        "  { uav1 = [0.0, 1000.0], uav2 = [0.0, 0.0], uav3 = [0.0, -1000.0] },\n"
        "  { uav1 = [-700.0, 700.0], uav2 = [0.0, 0.0], uav3 = [-700.0, -700.0] },\n]\n",
        encoding="utf-8",
    )
    spec = load_sweep(path)
    assert len({c.name for c in spec.cases}) == 2
    second = plan_tasks(spec)[1]
    scenario = load_scenario(second.scenario, second.overrides)
    offsets = dict(scenario.formation.offsets_m)  # re-centred by the scenario: compare slots
    assert offsets["uav1"][0] - offsets["uav2"][0] == pytest.approx(-700.0)
    assert offsets["uav1"][1] - offsets["uav2"][1] == pytest.approx(700.0)
