"""The command line: exit codes, short messages, no tracebacks (issue 6, SPEC section 8).

``swarmpc.cli.main([...])`` returns the exit code and writes messages to stderr: 0 success,
1 internal error (one short line; the traceback only with ``--debug``), 2 input error (one to
three lines naming the field), 130 interrupted, 143 terminated (see ``test_interrupt.py``).
"""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
import tomllib
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
import tomli_w

import swarmpc
from swarmpc.cli import main
from swarmpc.config.catalog import shipped_scenarios
from swarmpc.io.columns import REFERENCE_COLUMNS, TRAJECTORY_COLUMNS
from swarmpc.io.write import write_marker
from swarmpc.sim import loop as sim

SEED_NAME = "example1-circle-cgwo-v1"
SEED_TEXT = shipped_scenarios()[SEED_NAME].read_text(encoding="utf-8")
RUN_FILES = ("scenario.toml", "trajectory.csv", "reference.csv", "summary.json")

Mutation = Callable[[dict[str, Any]], None]


def scenario_file(tmp_path: Path, mutate: Mutation | None = None, name: str = "s.toml") -> Path:
    """The seed scenario, changed by ``mutate``, written as TOML."""
    data = tomllib.loads(SEED_TEXT)
    if mutate is not None:
        mutate(data)
    path = tmp_path / name
    path.write_text(tomli_w.dumps(data), encoding="utf-8")
    return path


def cli(capsys: pytest.CaptureFixture[str], *argv: object) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def assert_short_error(err: str, *fragments: str) -> None:
    lines = err.strip().splitlines()
    assert 1 <= len(lines) <= 3, err
    assert lines[0].startswith("error: "), err
    assert "Traceback" not in err
    for fragment in fragments:
        assert fragment in err, (fragment, err)


def _set(*path_and_value: Any) -> Mutation:
    *path, value = path_and_value

    def mutate(data: dict[str, Any]) -> None:
        node: Any = data
        for part in path[:-1]:
            node = node[part]
        node[path[-1]] = value

    return mutate


def _delete_offset(data: dict[str, Any]) -> None:
    del data["formation"]["offsets_m"]["uav3"]


def _zone_on_uav1(data: dict[str, Any]) -> None:
    data["no_fly_zone"] = [{"center_m": [-300.0, 7300.0], "radius_m": 500.0}]


def _triggered(rule: str) -> Mutation:
    return _set("trigger", {"enabled": True, "rule": rule})


INPUT_ERRORS: dict[str, tuple[Mutation, tuple[str, ...]]] = {
    "unknown key": (_set("simulation", "stepz", 5), ("simulation.stepz", "did you mean 'steps'")),
    "unknown table": (_set("colour", {"red": 1}), ("colour",)),
    "wrong type": (_set("simulation", "steps", "many"), ("simulation.steps", "integer")),
    "bool for number": (_set("reference", "radius_m", True), ("reference.radius_m",)),
    "nan": (_set("uav", 0, "heading_deg", math.nan), ("uav[0].heading_deg", "finite")),
    "inf": (_set("reference", "radius_m", math.inf), ("reference.radius_m", "finite")),
    "-inf in a pair": (_set("uav", 1, "position_m", [0.0, -math.inf]), ("uav[1].position_m",)),
    "dt zero": (_set("simulation", "dt_s", 0.0), ("simulation.dt_s", "> 0")),
    "dt negative": (_set("simulation", "dt_s", -0.5), ("simulation.dt_s", "> 0")),
    "steps zero": (_set("simulation", "steps", 0), ("simulation.steps", ">= 1")),
    "steps negative": (_set("simulation", "steps", -3), ("simulation.steps", ">= 1")),
    "horizon zero": (_set("mpc", "horizon", 0), ("mpc.horizon", ">= 1")),
    "seed negative": (_set("simulation", "seed", -1), ("simulation.seed",)),
    "inverted speed limits": (_set("limits", "speed_mps", [200.0, 80.0]), ("limits.speed_mps",)),
    "inverted accel limits": (_set("limits", "accel_mps2", [5.0, -5.0]), ("limits.accel_mps2",)),
    "duplicate uav names": (_set("uav", 2, "name", "uav1"), ("uav[2].name", "unique")),
    "unknown uav in link": (
        _set("communication", "links", [["uav1", "uav9"], ["uav2", "uav3"]]),
        ("communication.links[0]", "uav9"),
    ),
    "self link": (_set("communication", "links", [["uav1", "uav1"]]), ("communication.links",)),
    "disconnected graph": (
        _set("communication", "links", [["uav1", "uav2"]]),
        ("communication.links", "2 groups"),
    ),
    "missing formation offset": (_delete_offset, ("formation.offsets_m", "uav3")),
    "unknown algorithm": (_set("solver", "algorithm", "adam"), ("solver.algorithm", "cgwo")),
    "unknown algorithm parameter": (_set("solver", "cgwo", "wolves", 3), ("solver.cgwo.wolves",)),
    "pso key under cgwo": (_set("solver", "cgwo", "inertia", 0.7), ("solver.cgwo.inertia",)),
    "population below 4": (_set("solver", "population", 3), ("solver.population", ">= 4")),
    "speed above limits": (_set("uav", 0, "speed_mps", 250.0), ("uav[0].speed_mps", "limits")),
    "speed below limits": (_set("uav", 2, "speed_mps", 10.0), ("uav[2].speed_mps", "limits")),
    "uav inside a no-fly zone": (_zone_on_uav1, ("uav[0].position_m", "no_fly_zone[0]")),
    "malformed trigger rule": (_triggered("E2 | | E7"), ("trigger.rule", "column")),
    "unknown trigger condition": (_triggered("E2 | E9"), ("trigger.rule", "E9")),
    "unbalanced trigger rule": (_triggered("(E2 | E7"), ("trigger.rule", "unclosed")),
    "empty trigger rule": (_triggered(""), ("trigger.rule",)),
}


@pytest.mark.parametrize("case", list(INPUT_ERRORS), ids=list(INPUT_ERRORS))
def test_invalid_scenario_exits_2_with_a_short_message(
    case: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    mutate, fragments = INPUT_ERRORS[case]
    out = tmp_path / "out"
    code, stdout, err = cli(capsys, "-q", "run", scenario_file(tmp_path, mutate), "--out", out,
                            "--no-figures")  # fmt: skip
    assert code == 2
    assert_short_error(err, *fragments)
    assert not out.exists()
    assert stdout == ""


@pytest.mark.parametrize(
    ("content", "fragment"),
    [
        (b"this is not TOML\n[[[\n", "valid TOML"),
        (b"name = 'x'\nname = 'y'\n", "valid TOML"),
        (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR\xff\xfe", "UTF-8"),
        (b"", "simulation"),
    ],
    ids=["garbage", "duplicate key", "binary", "empty"],
)
def test_a_file_that_is_not_a_scenario_exits_2(
    content: bytes, fragment: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "bad.toml"
    path.write_bytes(content)
    code, _, err = cli(capsys, "validate", path)
    assert code == 2
    assert_short_error(err, fragment)


def test_a_missing_file_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = cli(capsys, "run", tmp_path / "nope.toml", "--out", tmp_path / "out")
    assert code == 2
    assert_short_error(err, "nope.toml", "no such file")


def test_a_folder_given_as_scenario_exits_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, _, err = cli(capsys, "validate", tmp_path)
    assert code == 2
    assert_short_error(err)


@pytest.mark.parametrize(
    "argv",
    [
        [],
        ["fly"],
        ["run"],
        ["run", SEED_NAME],
        ["run", SEED_NAME, "--out", "x", "--frobnicate"],
        ["validate", SEED_NAME, "--set", "no-equals-sign"],
        ["validate", SEED_NAME, "--set", "uav.uav9.speed_mps=130"],
        ["validate", SEED_NAME, "--set", "simulation.steps.deeper=3"],
        ["run", SEED_NAME, "--out", "x", "--threads", "0"],
        ["run", SEED_NAME, "--out", "x", "--threads", "two"],
        ["reproduce", "--out", "x", "--jobs", "-1"],
        ["reproduce", "--out", "x", "--threads", "0"],
    ],
    ids=["nothing", "unknown command", "no scenario", "no out", "unknown option", "set no =",
         "set unknown uav", "set inside a value", "threads 0", "threads not a number",
         "jobs negative", "reproduce threads 0"],
)  # fmt: skip
def test_bad_arguments_exit_2(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = cli(capsys, *argv)
    assert code == 2
    assert_short_error(err)
    if "--threads" in argv or "--jobs" in argv:
        assert "expected an integer >= 1" in err


def test_existing_output_folder_is_kept_without_force(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "precious.txt").write_text("keep me")
    code, _, err = cli(capsys, "-q", "run", SEED_NAME, "--out", out, "--set",
                       "simulation.steps=3", "--no-figures")  # fmt: skip
    assert code == 2
    assert_short_error(err, "exists", "--force")
    assert [p.name for p in out.iterdir()] == ["precious.txt"]
    assert (out / "precious.txt").read_text() == "keep me"


def test_force_replaces_an_existing_output_folder(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "old.txt").write_text("old")
    write_marker(out, "run")  # --force replaces only a folder swarmpc wrote (issue 16)
    code, _, _ = cli(capsys, "-q", "run", SEED_NAME, "--out", out, "--set", "simulation.steps=3",
                     "--no-figures", "--force")  # fmt: skip
    assert code == 0
    assert not (out / "old.txt").exists()
    assert all((out / name).is_file() for name in RUN_FILES)
    assert [p.name for p in tmp_path.iterdir()] == ["out"]  # no temporary or old folder left


def test_threads_option_reaches_the_kernel_and_the_summary(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from swarmpc.cost.kernel import kernel_threads, set_kernel_threads

    before = kernel_threads()
    try:
        out = tmp_path / "run"
        code, _, err = cli(capsys, "-q", "run", SEED_NAME, "--out", out, "--threads", "1",
                           "--set", "simulation.steps=3", "--no-figures")  # fmt: skip
        assert code == 0, err
        assert kernel_threads() == 1
    finally:
        set_kernel_threads(before)
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert summary["kernel_threads"] == 1


def test_short_run_writes_the_spec_files(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    code, stdout, err = cli(capsys, "-q", "run", SEED_NAME, "--out", out,
                            "--set", "simulation.steps=5", "--no-figures")  # fmt: skip
    assert code == 0, err
    assert str(out) in stdout
    for name in RUN_FILES:
        assert (out / name).is_file(), name
    assert not (out / "figures").exists()
    with (out / "trajectory.csv").open(newline="") as handle:
        rows = list(csv.reader(handle))
    assert rows[0] == list(TRAJECTORY_COLUMNS)
    assert len(rows) == 1 + (5 + 1) * 3  # steps 0..4 and the final state (step 5)
    assert all(row[0] == "5" and row[7:] == [""] * 8 for row in rows[-3:])
    assert {row[2] for row in rows[1:]} == {"uav1", "uav2", "uav3"}
    with (out / "reference.csv").open(newline="") as handle:
        reference = list(csv.reader(handle))
    assert reference[0] == list(REFERENCE_COLUMNS)
    assert len(reference) == 1 + 5
    resolved = tomllib.loads((out / "scenario.toml").read_text(encoding="utf-8"))
    assert resolved["simulation"] == {"dt_s": 0.5, "steps": 5, "seed": 0}
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert summary["version"] == swarmpc.__version__
    assert summary["seed"] == 0
    # The output folder gets ordinary permissions (not the 0700 of a private temp folder).
    probe = tmp_path / "probe"
    probe.mkdir()
    assert (out.stat().st_mode & 0o777) == (probe.stat().st_mode & 0o777)


def test_set_overrides_reach_the_resolved_scenario_and_summary(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    code, _, err = cli(capsys, "-q", "run", SEED_NAME, "--out", out, "--no-figures",
                       "--set", "simulation.steps=3", "--set", "simulation.seed=3",
                       "--set", "solver.algorithm=pso",
                       "--set", "uav.uav2.speed_mps=150")  # fmt: skip
    assert code == 0, err
    resolved = tomllib.loads((out / "scenario.toml").read_text(encoding="utf-8"))
    assert resolved["simulation"]["seed"] == 3
    assert resolved["simulation"]["steps"] == 3
    assert resolved["solver"]["algorithm"] == "pso"
    assert resolved["uav"][1]["speed_mps"] == 150.0
    summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert summary["seed"] == 3
    assert summary["algorithm"] == "pso"


def test_validate_prints_the_resolved_scenario(capsys: pytest.CaptureFixture[str]) -> None:
    code, stdout, _ = cli(capsys, "validate", SEED_NAME, "--set", "simulation.seed=9")
    assert code == 0
    assert tomllib.loads(stdout)["simulation"]["seed"] == 9


def test_help_and_version_exit_0(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli(capsys, "--help")[0] == 0
    code, stdout, _ = cli(capsys, "--version")
    assert code == 0
    assert swarmpc.__version__ in stdout


def _boom(*args: object, **kwargs: object) -> None:
    raise RuntimeError("boom")


def test_internal_error_exits_1_with_one_line_and_no_traceback(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(sim, "simulate", _boom)
    out = tmp_path / "out"
    code, _, err = cli(capsys, "-q", "run", SEED_NAME, "--out", out, "--no-figures")
    assert code == 1
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "internal error: RuntimeError: boom" in lines[0]
    assert "--debug" in lines[0]
    assert "Traceback" not in err
    assert not out.exists()


@pytest.mark.parametrize("where", ["before", "after"])
def test_debug_shows_the_traceback(
    where: str, tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(sim, "simulate", _boom)
    argv = ["-q", "run", SEED_NAME, "--out", tmp_path / "out", "--no-figures"]
    argv = ["--debug", *argv] if where == "before" else [*argv, "--debug"]
    code, _, err = cli(capsys, *argv)
    assert code == 1
    assert "Traceback (most recent call last)" in err
    assert "RuntimeError: boom" in err


def test_out_of_memory_is_an_input_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    def oom(*args: object, **kwargs: object) -> None:
        raise MemoryError("Unable to allocate 7.28 TiB")

    monkeypatch.setattr(sim, "simulate", oom)
    code, _, err = cli(capsys, "-q", "run", SEED_NAME, "--out", tmp_path / "out")
    assert code == 2
    assert_short_error(err, "out of memory", "mpc.horizon")


def test_a_message_is_cut_to_three_short_lines(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    from swarmpc.config import catalog as catalog
    from swarmpc.errors import SwarmpcError

    def flood(text: str) -> Path:
        raise SwarmpcError("\n".join(["x" * 5000] * 50))

    monkeypatch.setattr(catalog, "resolve_scenario_path", flood)
    code, _, err = cli(capsys, "validate", SEED_NAME)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 3
    assert max(map(len, lines)) <= 305


# --- hostile values that the loader accepts today (regression tests of fixed bugs) ------


def test_absurd_step_count_is_an_input_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, _, _ = cli(capsys, "-q", "run", SEED_NAME, "--out", tmp_path / "o", "--no-figures",
                     "--set", f"simulation.steps={10**23}")  # fmt: skip
    assert code == 2


@pytest.mark.parametrize(
    "override",
    [
        "simulation.dt_s=1e300",
        "uav.uav1.position_m=[1e300, 0]",
        "limits.accel_mps2=[-1e308, 1e308]",
    ],
    ids=["dt", "position", "accel box"],
)
def test_astronomical_magnitudes_are_input_errors(
    override: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, _, _ = cli(capsys, "-q", "run", SEED_NAME, "--out", tmp_path / "o", "--no-figures",
                     "--set", "simulation.steps=3", "--set", override)  # fmt: skip
    assert code == 2


def test_deeply_nested_toml_is_an_input_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "deep.toml"
    path.write_text("name = " + "[" * 5000 + "]" * 5000 + "\n", encoding="utf-8")
    code, _, err = cli(capsys, "validate", path)
    assert code == 2
    assert_short_error(err)


def test_huge_integer_from_set_is_an_input_error(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = cli(capsys, "validate", SEED_NAME, "--set", f"uav.uav1.heading_deg={10**400}")
    assert code == 2
    assert_short_error(err, "uav[0].heading_deg")


# --- every output folder describes itself ---------------------------------------------------


def _without_timing(path: Path) -> list[list[str]]:
    with path.open(newline="") as handle:
        rows = list(csv.reader(handle))
    drop = rows[0].index("solve_time_s")
    return [row[:drop] + row[drop + 1 :] for row in rows]


def test_a_run_folder_is_self_describing_and_replots_from_itself_alone(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    first = tmp_path / "first"
    argv = ["-q", "run", SEED_NAME, "--out", first, "--no-figures", "--set", "simulation.steps=4",
            "--set", "simulation.seed=11", "--set", "solver.population=8"]  # fmt: skip
    assert cli(capsys, *argv)[0] == 0
    summary = json.loads((first / "summary.json").read_text(encoding="utf-8"))
    assert summary["seed"] == 11
    assert summary["version"] == swarmpc.__version__
    resolved = tomllib.loads((first / "scenario.toml").read_text(encoding="utf-8"))
    assert resolved["simulation"]["seed"] == 11
    assert resolved["solver"]["population"] == 8

    # Moved away from everything else, the folder alone re-runs to the same trajectory ...
    moved = tmp_path / "elsewhere" / "run"
    moved.parent.mkdir()
    first.rename(moved)
    monkeypatch.chdir(moved.parent)
    again = tmp_path / "again"
    code, _, err = cli(capsys, "-q", "run", moved / "scenario.toml", "--out", again,
                       "--no-figures")  # fmt: skip
    assert code == 0, err
    assert _without_timing(again / "trajectory.csv") == _without_timing(moved / "trajectory.csv")

    # ... and `swarmpc plot` draws its figures from it.
    code, stdout, err = cli(capsys, "plot", moved)
    assert code == 0, err
    figures = sorted(p.name for p in (moved / "figures").glob("*.png"))
    assert figures, stdout
    assert all((moved / "figures" / name).stat().st_size > 1000 for name in figures)


def test_reproduce_keeps_an_existing_report_folder_without_force(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "report"
    out.mkdir()
    (out / "precious.txt").write_text("keep me")
    code, _, err = cli(capsys, "-q", "reproduce", "--out", out, "--only", "example1-cgwo")
    assert code == 2
    assert_short_error(err, "exists", "--force")
    assert [p.name for p in out.iterdir()] == ["precious.txt"]


def test_an_output_folder_that_cannot_be_created_is_an_input_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    code, _, err = cli(capsys, "-q", "run", SEED_NAME, "--out", blocker / "run", "--no-figures",
                       "--set", "simulation.steps=2")  # fmt: skip
    assert code == 2
    assert_short_error(err, "cannot create output folder")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a-file"]


def test_the_console_entry_point_leaves_its_objects_out_of_the_last_collections() -> None:
    # At exit the interpreter's last garbage collections would walk numba's 100 000 objects
    # (0.2-0.3 s after every run); the entry point freezes them once the command is done, and
    # exit handlers still run.
    code = (
        "import atexit, gc, sys\n"
        "atexit.register(lambda: print('frozen', gc.get_freeze_count() > 0))\n"
        "sys.argv = ['swarmpc', '--version']\n"
        "from swarmpc.cli import entry_point\n"
        "entry_point()\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.split()[-2:] == ["frozen", "True"]
