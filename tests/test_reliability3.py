"""Sweeps and folders that never write outside, mix or lose a user's work; one test (or a few)
per finding of the adversarial review, numbered as there (1-9)."""

from __future__ import annotations

import builtins
import csv
import errno
import io
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from signals import alive, descendants
from swarmpc.cli import main

SCENARIO = "example1-circle-cgwo-v1"
QUICK_SET = "[set]\nsimulation.steps = 3\nsolver.iterations = 3\nsolver.population = 6\n"
RUN_QUICK = ("--set", "simulation.steps=2", "--no-figures")
ENV = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}


def _sweep_file(folder: Path, body: str, name: str = "s.toml") -> Path:
    path = folder / name
    path.write_text(body, encoding="utf-8")
    return path


def _rows(out: Path) -> list[dict[str, str]]:
    with (out / "runs.csv").open(encoding="utf-8") as handle:
        return list(csv.DictReader(handle))


def _cli(capsys: pytest.CaptureFixture[str], *argv: object) -> tuple[int, str]:
    code = main(["-q", *map(str, argv)])
    return code, capsys.readouterr().err


def _limit_memory() -> None:
    # A reader that does not refuse /dev/zero must hit this, not the machine's OOM killer.
    import resource

    resource.setrlimit(resource.RLIMIT_DATA, (3 * 2**30, 3 * 2**30))


def _subprocess(*argv: object, timeout: float = 60) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "swarmpc", "-q", *map(str, argv)],
        capture_output=True, text=True, timeout=timeout, env=ENV, preexec_fn=_limit_memory,
    )  # fmt: skip


def _fake_run(folder: Path, seed: int = 0, rms: float = 123.0) -> Path:
    """A folder with a run's marker and files, as another command might have left it."""
    folder.mkdir(parents=True)
    (folder / ".swarmpc-output").write_text('{"kind": "run", "version": "0"}\n')
    for name in ("scenario.toml", "trajectory.csv"):
        (folder / name).write_text("x\n")
    summary = {"seed": seed, "uavs": ["a"], "tracking": {"final_rms_m": rms}}
    (folder / "summary.json").write_text(json.dumps(summary))
    (folder / "notes.txt").write_text("theirs")
    return folder


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("r3") / "run"
    assert main(["-q", "run", SCENARIO, "--out", str(out), *RUN_QUICK]) == 0
    return out


# --- 1. writes outside --out -------------------------------------------------------------------


def test_1_grid_keys_with_slashes_dots_and_newlines_give_safe_distinct_names(
    tmp_path: Path,
) -> None:
    from swarmpc.report.sweep import load_sweep, plan_tasks

    path = _sweep_file(
        tmp_path,
        f'scenario = "{SCENARIO}"\nseeds = 1\n[grid]\n'
        '"uav.u/../../../../victim.heading_deg" = [1, 2]\n'
        '"uav.w/../../../../victim.heading_deg" = [3]\n'
        '"a\\nb" = ["x/y", "x-y", "../.."]\n',
    )
    spec = load_sweep(path)
    names = [c.name for c in spec.cases]
    assert len(set(names)) == len(names) == 6
    runs = (tmp_path / "out" / "runs").resolve()
    for task in plan_tasks(spec):
        assert "/" not in task.key and "\n" not in task.key and not task.key.startswith(".")
        assert (runs / task.key).resolve().parent == runs


def test_1_a_run_folder_linked_outside_is_neither_counted_nor_replaced(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _sweep_file(tmp_path, f'scenario = "{SCENARIO}"\nseeds = 1\n{QUICK_SET}')
    out = tmp_path / "out"
    (out / "runs").mkdir(parents=True)
    (out / ".swarmpc-output").write_text('{"kind": "sweep", "version": "0"}\n')
    victim = _fake_run(tmp_path / "elsewhere" / "victim")
    (out / "runs" / "base-s0").symlink_to(victim)
    code, err = _cli(capsys, "sweep", path, "--out", out, "--workers", "1")
    assert code == 4, err  # the run failed, named; nothing was counted from outside
    (row,) = _rows(out)
    assert row["status"] == "failed" and "outside" in row["error"]
    assert (victim / "notes.txt").read_text() == "theirs"
    assert json.loads((victim / "summary.json").read_text())["tracking"]["final_rms_m"] == 123.0


def test_1_a_sweep_file_linked_outside_is_refused_before_any_run(
    finished_sweep: tuple[Path, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path, done = finished_sweep
    out = tmp_path / "out"
    shutil.copytree(done, out, symlinks=True)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    shutil.rmtree(out / "figures")
    (out / "figures").symlink_to(elsewhere)  # the report would draw its figures there
    code, err = _cli(capsys, "sweep", path, "--out", out, "--workers", "1")
    assert code == 2 and "figures is a symbolic link" in err, err
    assert list(elsewhere.iterdir()) == []


# --- 2. --force replaces only the same kind; no nesting ----------------------------------------


def test_2_run_force_never_replaces_a_sweep_or_a_reproduction(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    for kind in ("sweep", "reproduce"):
        folder = tmp_path / kind
        (folder / "runs").mkdir(parents=True)
        (folder / ".swarmpc-output").write_text(json.dumps({"kind": kind, "version": "0"}))
        (folder / "runs.csv").write_text("case,seed\n")
        code, err = _cli(capsys, "run", SCENARIO, "--out", folder, "--force", *RUN_QUICK)
        assert code == 2 and f"holds a {kind} folder" in err, err
        assert (folder / "runs.csv").read_text() == "case,seed\n"
        assert json.loads((folder / ".swarmpc-output").read_text())["kind"] == kind


def test_2_reproduce_force_never_replaces_a_run(
    run_folder: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    copy = tmp_path / "run"
    shutil.copytree(run_folder, copy)
    code, err = _cli(capsys, "reproduce", "--out", copy, "--force", "--only", "example1")
    assert code == 2 and "holds a run folder" in err, err
    assert (copy / "summary.json").is_file()


def test_2_run_folders_do_not_nest(
    run_folder: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    outer = tmp_path / "outer"
    shutil.copytree(run_folder, outer)
    code, err = _cli(capsys, "run", SCENARIO, "--out", outer / "inner", *RUN_QUICK)
    assert code == 2 and "do not nest" in err, err
    assert not (outer / "inner").exists()
    # And a folder holding another swarmpc folder is never replaced (the nested one would go).
    shutil.copytree(run_folder, outer / "figures" / "nested")
    code, err = _cli(capsys, "run", SCENARIO, "--out", outer, "--force", *RUN_QUICK)
    assert code == 2 and "holds another swarmpc folder" in err, err
    assert (outer / "figures" / "nested" / "summary.json").is_file()


# --- 3. two sweeps into one folder -------------------------------------------------------------


def test_3_a_second_sweep_into_a_folder_in_use_is_refused(tmp_path: Path) -> None:
    slow = _sweep_file(
        tmp_path, f'scenario = "{SCENARIO}"\nseeds = 2\n[set]\nsimulation.steps = 60\n', "a.toml"
    )
    other = _sweep_file(tmp_path, f'scenario = "{SCENARIO}"\nseeds = 2\n{QUICK_SET}', "b.toml")
    out = tmp_path / "out"
    first = subprocess.Popen(
        [sys.executable, "-m", "swarmpc", "-q", "sweep", str(slow), "--out", str(out),
         "--workers", "1"],
        env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        deadline = time.monotonic() + 60
        while not (out / ".swarmpc-output").is_file() and time.monotonic() < deadline:
            time.sleep(0.05)
        second = _subprocess("sweep", other, "--out", out, "--workers", "1")
        assert second.returncode == 2, second.stderr
        assert "another sweep" in second.stderr and "Traceback" not in second.stderr
        _, err = first.communicate(timeout=120)
        assert first.returncode == 0, err
    finally:
        first.kill()
        first.wait()
    plan = json.loads((out / "plan.json").read_text())
    assert all("simulation.steps=60" in run["overrides"] for run in plan["runs"].values())
    assert len(_rows(out)) == 2


# --- 4. a resume checks what it resumes --------------------------------------------------------


def test_4_a_changed_scenario_file_is_refused_on_resume_and_redone_with_force(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from swarmpc.config.load import dump_scenario, load_scenario

    scenario = tmp_path / "my.toml"
    scenario.write_text(dump_scenario(load_scenario(SCENARIO)), encoding="utf-8")
    path = _sweep_file(tmp_path, f'scenario = "my.toml"\nseeds = 1\n{QUICK_SET}')
    out = tmp_path / "out"
    assert _cli(capsys, "sweep", path, "--out", out, "--workers", "1")[0] == 0
    first = _rows(out)
    scenario.write_text(scenario.read_text().replace("dt_s = 0.5", "dt_s = 0.1"))
    code, err = _cli(capsys, "sweep", path, "--out", out, "--workers", "1")
    assert code == 2 and "other settings" in err and "--force" in err, err
    assert _rows(out) == first  # untouched
    code, err = _cli(capsys, "sweep", path, "--out", out, "--workers", "1", "--force")
    assert code == 0, err
    summary = json.loads((out / "runs" / "base-s0" / "summary.json").read_text())
    assert summary["dt_s"] == 0.1  # redone with the new set-up, not mixed with the old one


# --- 5. plot / animate read only regular files -------------------------------------------------


def _broken_copies(run_folder: Path, tmp_path: Path) -> dict[str, tuple[Path, str]]:
    """Label → (a copy of the run folder with one hostile file, the file the error names)."""
    cases: dict[str, tuple[Path, str]] = {}

    def copy(label: str) -> Path:
        folder = tmp_path / label
        shutil.copytree(run_folder, folder)
        return folder

    f = copy("binary")
    (f / "trajectory.csv").write_bytes(b"\x00\xff\xfe" * 1000)
    cases["binary"] = (f, "trajectory.csv")
    f = copy("deep")
    (f / "summary.json").write_text("[" * 200_000 + "]" * 200_000)
    cases["deep"] = (f, "summary.json")
    f = copy("digits")
    (f / "summary.json").write_text('{"steps": ' + "9" * 5000 + "}")
    cases["digits"] = (f, "summary.json")
    f = copy("folder")
    (f / "links.csv").unlink()
    (f / "links.csv").mkdir()
    cases["folder"] = (f, "links.csv")
    return cases


def test_5_plot_refuses_hostile_files_with_exit_2_naming_them(
    run_folder: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    for label, (folder, name) in _broken_copies(run_folder, tmp_path).items():
        code, err = _cli(capsys, "plot", folder)
        assert code == 2 and name in err and "internal error" not in err, (label, err)
    f = tmp_path / "figures-file"
    shutil.copytree(run_folder, f)
    (f / "figures").write_text("not a folder")
    code, err = _cli(capsys, "plot", f)
    assert code == 2 and "figures" in err and "internal error" not in err, err


def test_5_a_fifo_or_a_device_is_never_read(run_folder: Path, tmp_path: Path) -> None:
    fifo = tmp_path / "fifo"
    shutil.copytree(run_folder, fifo)
    (fifo / "trajectory.csv").unlink()
    os.mkfifo(fifo / "trajectory.csv")
    zero = tmp_path / "zero"
    shutil.copytree(run_folder, zero)
    (zero / "scenario.toml").unlink()
    (zero / "scenario.toml").symlink_to("/dev/zero")
    for folder, name in ((fifo, "trajectory.csv"), (zero, "scenario.toml")):
        for command in (("plot", folder), ("animate", folder, "--out", tmp_path / "a.gif")):
            done = _subprocess(*command, timeout=60)  # a hang or a 24 GB read fails here
            assert done.returncode == 2, done.stderr
            assert name in done.stderr and "not a regular file" in done.stderr, done.stderr


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write a read-only folder")
def test_5_a_read_only_run_folder_is_exit_2(
    run_folder: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    f = tmp_path / "ro"
    shutil.copytree(run_folder, f)
    os.chmod(f, 0o555)
    try:
        code, err = _cli(capsys, "plot", f)
    finally:
        os.chmod(f, 0o755)
    assert code == 2 and "not writable" in err, err


# --- 6. sweep scale ----------------------------------------------------------------------------


def test_6_a_grid_beyond_the_cap_is_refused_at_once(tmp_path: Path) -> None:
    grid = "".join(f'"uav.uav1.speed_mps_{k}" = [1, 2, 3, 4]\n' for k in range(20))
    path = _sweep_file(tmp_path, f'scenario = "{SCENARIO}"\nseeds = 1\n[grid]\n{grid}')
    t0 = time.perf_counter()
    done = _subprocess("sweep", path, "--out", tmp_path / "out", timeout=30)
    assert done.returncode == 2 and "at most 100,000 cases" in done.stderr, done.stderr
    assert time.perf_counter() - t0 < 30
    assert not (tmp_path / "out").exists()


def test_6_planning_is_linear_in_the_cases(tmp_path: Path) -> None:
    # 3^10 = 59 049 cases whose names all share one long prefix (truncated alike): naming
    # them by counting up suffixes is quadratic (minutes); linear it is a second or two.
    grid = "".join(f'"solver.a_very_long_parameter_name_{k}" = [1, 2, 3]\n' for k in range(10))
    path = _sweep_file(tmp_path, f'scenario = "{SCENARIO}"\nseeds = 1\n[grid]\n{grid}')
    code = (
        "import sys; from swarmpc.report.sweep import load_sweep, plan_tasks; "
        "s = load_sweep(sys.argv[1]); t = plan_tasks(s); "
        "print(len({c.name for c in s.cases}), len({x.key for x in t}))"
    )
    done = subprocess.run(
        [sys.executable, "-c", code, str(path)], capture_output=True, text=True, timeout=40,
        env=ENV,
    )  # fmt: skip
    assert done.stdout.split() == ["59049", "59049"], done.stderr


def test_6_runs_csv_is_appended_a_line_per_run_not_rewritten(tmp_path: Path) -> None:
    from swarmpc.report import sweep_folder
    from swarmpc.report.sweep import RunTask

    tasks = [RunTask(f"c{k}", 0, "x", ()) for k in range(100_000)]
    results = {t.key: ("ok", "", {"m": 1.0}) for t in tasks[:99_999]}
    table = sweep_folder.RunsTable(tmp_path / "runs.csv", tasks, {}, (), results)
    table.rebuild()
    results[tasks[-1].key] = ("ok", "", {"m": 2.0})
    t0 = time.perf_counter()
    table.append(tasks[-1])
    assert time.perf_counter() - t0 < 0.05
    text = (tmp_path / "runs.csv").read_text()
    assert text.count("\n") == 100_001 and text.endswith("c99999,0,ok,,2.0\n")


# --- 7. sweep faults ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def finished_sweep(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    base = tmp_path_factory.mktemp("r3sweep")
    path = _sweep_file(base, f'scenario = "{SCENARIO}"\nseeds = 3\n{QUICK_SET}')
    out = base / "out"
    assert main(["-q", "sweep", str(path), "--out", str(out), "--workers", "1"]) == 0
    return path, out


def test_7_bad_summaries_of_finished_runs_are_run_again(
    finished_sweep: tuple[Path, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    path, out = finished_sweep
    before = {r["seed"]: r["centre_error_final_rms_m"] for r in _rows(out)}
    runs = out / "runs"
    text = (runs / "base-s0" / "summary.json").read_text()
    (runs / "base-s0" / "summary.json").write_text(text[: len(text) // 2])
    (runs / "base-s1" / "summary.json").write_text("[]")
    (runs / "base-s2" / "summary.json").write_text('{"tracking": "oops"}')
    code, err = _cli(capsys, "sweep", path, "--out", out, "--workers", "1")
    assert code == 0 and "Traceback" not in err, err
    rows = _rows(out)
    assert [r["status"] for r in rows] == ["ok"] * 3
    assert {r["seed"]: r["centre_error_final_rms_m"] for r in rows} == before


def test_7_a_sweep_whose_runs_all_failed_exits_non_zero(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _sweep_file(
        tmp_path, f'scenario = "{SCENARIO}"\nseeds = 2\n{QUICK_SET}solver.algorithm = "nope"\n'
    )
    code, err = _cli(capsys, "sweep", path, "--out", tmp_path / "out", "--workers", "1")
    assert code == 4 and "2 of 2 runs failed" in err, err


def test_7_disk_full_at_the_plan_leaves_no_half_made_folder(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    path = _sweep_file(tmp_path, f'scenario = "{SCENARIO}"\nseeds = 1\n{QUICK_SET}')
    real_open = builtins.open

    def full_open(file: object, mode: str = "r", *args: object, **kwargs: object) -> object:
        if "plan" in os.path.basename(str(file)) and "w" in mode:  # plan.json or its temporary
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(file))
        return real_open(file, mode, *args, **kwargs)  # type: ignore[call-overload]

    monkeypatch.setattr(builtins, "open", full_open)
    monkeypatch.setattr(io, "open", full_open)
    code, err = _cli(capsys, "sweep", path, "--out", tmp_path / "out", "--workers", "1")
    monkeypatch.undo()
    assert code == 2 and "No space left" in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_7_killed_sweep_takes_its_workers_and_sigterm_exits_143(tmp_path: Path) -> None:
    body = f'scenario = "{SCENARIO}"\nseeds = 4\n[set]\nsimulation.steps = 400\n'
    path = _sweep_file(tmp_path, body)
    for sig, out in ((signal.SIGKILL, tmp_path / "killed"), (signal.SIGTERM, tmp_path / "term")):
        sweep = subprocess.Popen(
            [sys.executable, "-m", "swarmpc", "-q", "sweep", str(path), "--out", str(out),
             "--workers", "2"],
            env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        )  # fmt: skip
        try:
            deadline = time.monotonic() + 60
            while len(descendants(sweep.pid)) < 4 and time.monotonic() < deadline:
                time.sleep(0.1)  # tracker, fork server and two workers
            time.sleep(2.0)
            family = descendants(sweep.pid)
            sweep.send_signal(sig)
            _, err = sweep.communicate(timeout=60)
            deadline = time.monotonic() + 10
            while alive(family) and time.monotonic() < deadline:
                time.sleep(0.1)
            assert not alive(family), f"{sig!r}: processes left running"
            if sig == signal.SIGTERM:
                assert sweep.returncode == 143, err
                assert "resource_tracker" not in err and "Traceback" not in err, err
        finally:
            sweep.kill()
            sweep.wait()
            for pid in alive(descendants(sweep.pid)):
                os.kill(pid, signal.SIGKILL)


# --- 8. inputs ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "override",
    ["uav.uav1.heading_deg=1e300", "uav.uav1.heading_deg=1e17", "uav.uav1.heading_deg=-3601",
     "reference.start_angle_deg=1e20"],
)  # fmt: skip
def test_8_angles_beyond_ten_turns_are_refused_by_validate_and_run(
    override: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    field = override.split("=")[0].replace("uav.uav1", "uav[0]")
    for argv in (("validate", SCENARIO), ("run", SCENARIO, "--out", tmp_path / "o", *RUN_QUICK)):
        code, err = _cli(capsys, *argv, "--set", override)
        assert code == 2 and field in err and "3600" in err, (argv, err)
    assert not (tmp_path / "o").exists()


def test_8_integers_of_thousands_of_digits_are_input_errors(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    digits = "9" * 5000
    code, err = _cli(capsys, "validate", SCENARIO, "--set", f"uav.uav1.heading_deg={digits}")
    assert code == 2 and "uav[0].heading_deg" in err, err
    code, err = _cli(capsys, "validate", SCENARIO, "--set", f"uav.{digits}.speed_mps=1")
    assert code == 2 and "--set" in err, err
    path = tmp_path / "big.toml"
    path.write_text(f'name = "big"\nx = {digits}\n')
    code, err = _cli(capsys, "validate", path)
    assert code == 2 and "big.toml:2" in err, err


def test_8_validate_and_run_run_the_same_checks(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, err = _cli(capsys, "validate", SCENARIO, "--set", "simulation.dt_s=100")
    assert code == 0 and "internal error" not in err, err
    crowded = ("--set", "safety.min_separation_m=5000")
    code, validate_err = _cli(capsys, "validate", SCENARIO, *crowded)
    warnings = [line for line in validate_err.splitlines() if line.startswith("WARNING")]
    assert code == 0 and warnings
    code, run_err = _cli(capsys, "run", SCENARIO, "--out", tmp_path / "o", *crowded, *RUN_QUICK)
    assert code == 0, run_err
    assert all(line in run_err for line in warnings), run_err


# --- 9. API ------------------------------------------------------------------------------------


def test_9_api_type_errors_name_the_argument(tmp_path: Path) -> None:
    import swarmpc

    with pytest.raises(TypeError, match=r"'overrides'.*sequence"):
        swarmpc.load_scenario(SCENARIO, overrides="simulation.steps=3")  # type: ignore[arg-type]
    with pytest.raises(TypeError, match=r"'overrides\[0\]'"):
        swarmpc.load_scenario(SCENARIO, overrides=[3])  # type: ignore[list-item]
    with pytest.raises(TypeError, match="'path'"):
        swarmpc.load_scenario(42)  # type: ignore[arg-type]
    with pytest.raises(TypeError, match=r"'scenario'.*Scenario"):
        swarmpc.simulate("example1")  # type: ignore[arg-type]
    with pytest.raises(TypeError, match=r"'log_'.*SimulationLog"):
        swarmpc.write_run("log", tmp_path / "o")  # type: ignore[arg-type]
    with pytest.raises(TypeError, match="'folder'"):
        swarmpc.RunData.load(3.5)  # type: ignore[arg-type]
    assert not (tmp_path / "o").exists()


def test_9_load_scenario_accepts_a_mapping_validated_like_a_file() -> None:
    import tomllib

    import swarmpc
    from swarmpc.config.load import dump_scenario
    from swarmpc.errors import ScenarioError

    from_file = swarmpc.load_scenario(SCENARIO, ["simulation.steps=3"])
    data = tomllib.loads(dump_scenario(swarmpc.load_scenario(SCENARIO)))
    assert swarmpc.load_scenario(data, ("simulation.steps=3",)) == from_file
    data["simulation"]["dt_s"] = -1.0
    with pytest.raises(ScenarioError, match=r"simulation.dt_s"):
        swarmpc.load_scenario(data)
    data["simulation"]["dt_s"] = None  # no TOML value: refused as a file could not hold it
    with pytest.raises(ScenarioError):
        swarmpc.load_scenario(data)


def test_9_write_run_to_an_empty_path_is_refused_and_leaves_nothing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import swarmpc
    from swarmpc.errors import SwarmpcError

    log = swarmpc.simulate(swarmpc.load_scenario(SCENARIO, ["simulation.steps=2"]))
    monkeypatch.chdir(tmp_path)
    for out in ("", ".", ".."):
        with pytest.raises(SwarmpcError, match="names no folder"):
            swarmpc.write_run(log, out, figures=False)
    assert list(tmp_path.iterdir()) == []
