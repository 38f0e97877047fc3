"""Reliability II (issue 16): checks before simulating, no lost runs, no swallowed signals,
bounded scenario reads, hand-edited run folders, names that cannot collide or inject.

Each test failed on the code before issue 16 (see docs/RELIABILITY.md for the record).
"""

from __future__ import annotations

import copy
import csv
import ctypes
import errno
import json
import os
import random
import resource
import select
import signal
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import tomli_w

from fake_runs import make_fake_run
from signals import default_sigint, python_sigint
from swarmpc.cli import main
from swarmpc.config.catalog import shipped_scenarios
from swarmpc.config.load import parse_scenario
from swarmpc.config.schema import MAX_WEIGHT, MIN_SCALE_M, MIN_SCALE_RAD
from swarmpc.control.agent import Agent
from swarmpc.io import write as results
from swarmpc.io.read import RunData
from swarmpc.sim import loop as sim
from swarmpc.sim.build import build_setup
from swarmpc.sim.loop import exchange
from swarmpc.viz import figures as plots

SEED_NAME = "example1-circle-cgwo-v1"
SEED_PATH = shipped_scenarios()[SEED_NAME]
SEED = tomllib.loads(SEED_PATH.read_text(encoding="utf-8"))
QUICK = ("--set", "simulation.steps=2", "--no-figures")
SRC = str(Path(sim.__file__).parents[2])


def run_cli(capsys: pytest.CaptureFixture[str], *argv: object) -> tuple[int, str]:
    code = main([str(a) for a in argv])
    return code, capsys.readouterr().err


def no_simulation(*args: object, **kwargs: object) -> None:
    raise AssertionError("the run simulated although its input was refused")


def one_line_error(err: str, *fragments: str) -> None:
    lines = err.strip().splitlines()
    assert 1 <= len(lines) <= 3 and lines[0].startswith("error: "), err
    assert "Traceback" not in err
    for fragment in fragments:
        assert fragment in err, (fragment, err)


# --- everything that can be checked is checked before simulating ----------------------------


@pytest.mark.parametrize(
    ("override", "field"),
    [
        ("cost.distance=1e308", "cost.distance"),
        ("cost.terminal=1e7", "cost.terminal"),
        ("cost.tracking_scale_m=1e-170", "cost.tracking_scale_m"),
        ("cost.distance_scale_m=1e-170", "cost.distance_scale_m"),
        ("cost.angle_scale_rad=1e-300", "cost.angle_scale_rad"),
        ("phase=[{name='late', start_s=1e308}]", "phase[0].start_s"),
        ("solver.iterations=1000000000000", "solver.iterations"),
        ("solver.population=10000000000000000000000000000", "solver.population"),
        ("mpc.horizon=10000000000000000000000000000", "mpc.horizon"),
        ("solver.cgwo.chaotic_search_steps=100000", "solver.cgwo.chaotic_search_steps"),
        ("simulation.steps=100000000", "simulation.steps"),
        ("simulation.dt_s=1e-300", "simulation.dt_s"),
    ],
)
def test_magnitudes_that_overflow_or_never_end_are_refused_by_validate_and_run(
    override: str, field: str, tmp_path: Path, capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:  # fmt: skip
    monkeypatch.setattr(sim, "simulate", no_simulation)
    code, err = run_cli(capsys, "validate", SEED_NAME, "--set", override)
    assert code == 2, err
    one_line_error(err, field)
    code, run_err = run_cli(capsys, "-q", "run", SEED_NAME, "--out", tmp_path / "o",
                            "--set", override)  # fmt: skip
    assert (code, run_err) == (2, err)
    assert not (tmp_path / "o").exists()


def test_costs_stay_finite_at_the_extreme_weights_and_scales() -> None:
    # The bounds promise that no solved cost is inf: every weight at its maximum, every scale
    # at its minimum, UAVs 1e8 m from the reference, inputs at the box corners.
    data = copy.deepcopy(SEED)
    data["cost"] = {
        **dict.fromkeys(
            ("distance", "angle", "tracking", "no_fly", "effort", "rate", "terminal"), MAX_WEIGHT
        ),
        "distance_scale_m": MIN_SCALE_M,
        "tracking_scale_m": MIN_SCALE_M,
        "angle_scale_rad": MIN_SCALE_RAD,
    }
    data["uav"][0]["position_m"] = [1e8, -1e8]
    data["no_fly_zone"] = [{"center_m": [1e8, -1e8 + 5e3], "radius_m": 1e3}]
    data["mpc"]["kernel"] = "numpy"  # the same cost to 1e-12 (test_kernels), without compiling
    scenario = parse_scenario(data)
    setup = build_setup(scenario)  # the first solve, built as sim.simulate builds it
    agents = [Agent(setup.specs[n], setup.initial_states[k]) for k, n in enumerate(setup.names)]
    for agent, state in zip(agents, setup.initial_states, strict=True):
        agent.measure(state)
    exchange(agents, {n: setup.specs[n].neighbours for n in setup.names}, 0)
    problems = [agent.problem(0) for agent in agents]
    corners = np.array([[setup.bounds.lower, setup.bounds.upper, setup.bounds.lower * 0.0]])
    costs = np.asarray(setup.objective(problems)(np.repeat(corners, len(problems), axis=0)))
    assert np.isfinite(costs).all(), costs


def test_a_single_uav_gets_the_same_input_error_from_validate_and_run(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(sim, "simulate", no_simulation)
    data = copy.deepcopy(SEED)
    data["uav"] = data["uav"][:1]
    data["communication"]["links"] = []
    data["formation"]["offsets_m"] = {"uav1": [0.0, 0.0]}
    path = tmp_path / "one.toml"
    path.write_text(tomli_w.dumps(data))
    code, err = run_cli(capsys, "validate", path)
    assert code == 2
    one_line_error(err, "at least two [[uav]]")
    code, run_err = run_cli(capsys, "-q", "run", path, "--out", tmp_path / "o")
    assert (code, run_err) == (2, err)


@pytest.mark.parametrize("make", ["file parent", "file grandparent"])
def test_an_output_whose_parent_is_a_file_is_refused_before_simulating(
    make: str, tmp_path: Path, capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:  # fmt: skip
    monkeypatch.setattr(sim, "simulate", no_simulation)
    (tmp_path / "file").write_text("x")
    out = tmp_path / "file" / "out" if make == "file parent" else tmp_path / "file" / "a" / "b"
    code, err = run_cli(capsys, "-q", "run", SEED_NAME, "--out", out, *QUICK)
    assert code == 2
    one_line_error(err, str(out), "not a folder")
    code, err = run_cli(capsys, "validate", SEED_NAME, "--out", out)
    assert code == 2
    one_line_error(err, "not a folder")
    assert (tmp_path / "file").read_text() == "x"


@pytest.mark.skipif(os.geteuid() == 0, reason="root can write into a read-only folder")
def test_an_unwritable_parent_is_refused_before_simulating(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(sim, "simulate", no_simulation)
    locked = tmp_path / "locked"
    locked.mkdir(mode=0o500)
    try:
        code, err = run_cli(capsys, "-q", "run", SEED_NAME, "--out", locked / "out", *QUICK)
        assert code == 2
        one_line_error(err, "not writable")
    finally:
        locked.chmod(0o700)


# --- a failure while writing never loses the finished simulation -----------------------------


def _figures_fail_with(error: BaseException) -> Any:
    def draw(data: object, folder: Path) -> None:
        raise error

    return draw


@pytest.mark.parametrize(
    ("error", "exit_code"),
    [(OSError(errno.ENOSPC, "No space left on device"), 2), (RuntimeError("a bug"), 1)],
    ids=["disk full", "a bug in the figure code"],
)
def test_a_failure_while_writing_saves_the_run_and_says_where(
    error: BaseException, exit_code: int, tmp_path: Path, capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:  # fmt: skip
    monkeypatch.setattr(plots, "save_run_figures", _figures_fail_with(error))
    out = tmp_path / "out"
    code, err = run_cli(capsys, "-q", "run", SEED_NAME, "--out", out,
                        "--set", "simulation.steps=2")  # fmt: skip
    assert code == exit_code, err
    assert not out.exists()
    rescued = [p for p in tmp_path.iterdir() if p.name.startswith("out.rescued-")]
    assert len(rescued) == 1, list(tmp_path.iterdir())
    assert f"saved to {rescued[0]}" in err
    assert RunData.load(rescued[0]).steps == 2  # `swarmpc plot` can draw it
    assert not [p for p in tmp_path.iterdir() if ".tmp-" in p.name]


def test_when_nothing_can_be_written_beside_the_target_the_run_goes_to_the_temp_folder(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    parent = tmp_path / "parent"
    temp = tmp_path / "system-temp"
    temp.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(temp))

    def parent_replaced_by_a_file(data: object, folder: Path) -> None:
        import shutil

        shutil.rmtree(parent)  # the parent folder is removed while the run is written ...
        parent.write_text("now a file")  # ... and a file takes its name
        raise OSError(errno.ENOENT, "No such file or directory")

    monkeypatch.setattr(plots, "save_run_figures", parent_replaced_by_a_file)
    code, err = run_cli(capsys, "-q", "run", SEED_NAME, "--out", parent / "out",
                        "--set", "simulation.steps=2")  # fmt: skip
    assert code == 2, err
    rescued = list(temp.iterdir())
    assert len(rescued) == 1 and str(rescued[0]) in err
    assert RunData.load(rescued[0]).steps == 2


# --- signals ----------------------------------------------------------------------------------


def _signal_inside_a_c_callback(signum: int) -> None:
    """Deliver ``signum`` while Python runs inside a ctypes callback (as numba's compiler and
    matplotlib's renderer do): an exception raised there is printed and lost."""
    callback = ctypes.CFUNCTYPE(None)(lambda: signal.raise_signal(signum))
    callback()


@pytest.mark.parametrize(
    ("sig", "exit_code", "word"),
    [(signal.SIGINT, 130, "interrupted"), (signal.SIGTERM, 143, "terminated")],
    ids=["SIGINT", "SIGTERM"],
)
def test_a_signal_inside_a_c_callback_is_not_swallowed(
    sig: int, exit_code: int, word: str, tmp_path: Path, capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:  # fmt: skip
    real_simulate = sim.simulate

    def simulate(*args: Any, **kwargs: Any) -> Any:
        _signal_inside_a_c_callback(sig)  # e.g. during the first numba compilation
        return real_simulate(*args, **kwargs)

    monkeypatch.setattr(sim, "simulate", simulate)
    code, err = run_cli(capsys, "-q", "run", SEED_NAME, "--out", tmp_path / "out", *QUICK)
    assert code == exit_code, err
    assert "Exception ignored" not in err
    assert err.strip().splitlines() == [f"{word}; no partial results were kept"]
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    ("sig", "exit_code", "word"),
    [(signal.SIGINT, 130, "interrupted"), (signal.SIGTERM, 143, "terminated")],
    ids=["SIGINT", "SIGTERM"],
)
def test_a_signal_inside_a_c_callback_during_reproduce_is_not_swallowed(
    sig: int, exit_code: int, word: str, tmp_path: Path, capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:  # fmt: skip
    # `reproduce --jobs 1` simulates in this process, where numba compiles on a cold cache.
    real_simulate = sim.simulate

    def simulate(*args: Any, **kwargs: Any) -> Any:
        _signal_inside_a_c_callback(sig)
        return real_simulate(*args, **kwargs)

    monkeypatch.setattr(sim, "simulate", simulate)
    with python_sigint():
        code, err = run_cli(capsys, "-q", "reproduce", "--out", tmp_path / "out", "--only",
                            "example1", "--jobs", "1", "--set", "simulation.steps=2")  # fmt: skip
    assert code == exit_code, err
    assert "Exception ignored" not in err
    assert err.strip().splitlines()[-1] == f"{word}; no partial results were kept"
    assert list(tmp_path.iterdir()) == []


def test_a_signal_just_after_the_commit_says_the_folder_is_complete(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    real_commit = results._commit

    def commit_then_sigterm(tmp: Path, target: Path, force: bool = False) -> None:
        real_commit(tmp, target, force)
        signal.raise_signal(signal.SIGTERM)

    monkeypatch.setattr(results, "_commit", commit_then_sigterm)
    out = tmp_path / "out"
    code, err = run_cli(capsys, "-q", "run", SEED_NAME, "--out", out, *QUICK)
    assert code == 143, err
    assert "no partial results" not in err
    assert err.strip().splitlines() == [
        f"terminated; the results folder {out} is complete (the signal came after it was written)"
    ]
    assert RunData.load(out).steps == 2


def _read_available(fd: int, seen: bytes, until: float, needle: bytes | None = None) -> bytes:
    while time.monotonic() < until and (needle is None or needle not in seen):
        ready, _, _ = select.select([fd], [], [], 0.05)
        if not ready:
            if needle is None:
                break
            continue
        chunk = os.read(fd, 65536)
        if not chunk:
            break
        seen += chunk
    return seen


def test_real_signals_at_random_moments_give_130_or_143_and_a_complete_folder_or_none(
    tmp_path: Path,
) -> None:
    seed = int.from_bytes(os.urandom(4), "little")
    rng = random.Random(seed)
    env = {**os.environ, "PYTHONPATH": SRC, "PYTHONUNBUFFERED": "1"}
    for trial, sig in enumerate([signal.SIGINT, signal.SIGTERM, signal.SIGINT, signal.SIGTERM]):
        delay = rng.uniform(0.0, 3.0)
        folder = tmp_path / f"t{trial}"
        folder.mkdir()
        process = subprocess.Popen(
            [sys.executable, "-m", "swarmpc", "run", SEED_NAME, "--out", "out",
             "--set", "simulation.steps=3"],
            cwd=folder, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
            preexec_fn=default_sigint,
        )  # fmt: skip
        assert process.stdout is not None and process.stderr is not None
        err_fd, out_fd = process.stderr.fileno(), process.stdout.fileno()
        os.set_blocking(err_fd, False)
        os.set_blocking(out_fd, False)
        err = _read_available(err_fd, b"", time.monotonic() + 60, needle=b"/3 [")
        time.sleep(delay)  # somewhere in compiling, simulating, drawing, committing, printing
        out = _read_available(out_fd, b"", time.monotonic())
        finished_work = b"results:" in out  # everything was done before the signal
        sent = process.poll() is None
        if sent:
            process.send_signal(sig)
        os.set_blocking(err_fd, True)
        os.set_blocking(out_fd, True)
        try:
            rest_out, rest_err = process.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            process.kill()
            process.communicate()
            pytest.fail(f"trial {trial} (seed {seed}): no exit within 60 s of the signal")
        stderr = (err + rest_err).decode("utf-8", "replace")
        context = f"trial {trial}, seed {seed}, delay {delay:.2f} s, {sig!r}: {stderr[-400:]}"
        assert "Traceback" not in stderr and "Exception ignored" not in stderr, context
        expected = 130 if sig == signal.SIGINT else 143
        if not sent:  # the run had ended before the signal could be sent
            assert process.returncode == 0, context
            continue
        assert process.returncode in ((0, expected) if finished_work else (expected,)), context
        leftovers = [p.name for p in folder.iterdir() if p.name != "out"]
        assert leftovers == [], context
        if (folder / "out").exists():
            RunData.load(folder / "out")  # complete
            assert "no partial results" not in stderr, context
        else:
            assert stderr.strip().endswith("no partial results were kept"), context
        del rest_out


# --- scenario files that are not files --------------------------------------------------------


def _validate_in_a_child(path: str, tmp_path: Path) -> subprocess.CompletedProcess[bytes]:
    def limit_memory() -> None:  # a reader that does not bound its read fails here, not the host
        resource.setrlimit(resource.RLIMIT_AS, (2 << 30, 2 << 30))

    return subprocess.run(
        [sys.executable, "-m", "swarmpc", "validate", path], cwd=tmp_path,
        env={**os.environ, "PYTHONPATH": SRC}, capture_output=True, timeout=30,
        preexec_fn=limit_memory,
    )  # fmt: skip


def test_a_fifo_and_dev_zero_are_refused_without_reading(tmp_path: Path) -> None:
    fifo = tmp_path / "scenario.toml"
    os.mkfifo(fifo)
    for path in (str(fifo), "/dev/zero"):
        done = _validate_in_a_child(path, tmp_path)
        err = done.stderr.decode()
        assert done.returncode == 2, err
        one_line_error(err, "a readable file (it is not a regular file)")


def test_a_scenario_over_a_megabyte_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "big.toml"
    path.write_text(SEED_PATH.read_text() + ("# padding\n" * 110_000))
    code, err = run_cli(capsys, "validate", path)
    assert code == 2
    one_line_error(err, "at most 1,000,000 bytes")


# --- names: links cannot collide, cells cannot be formulas ------------------------------------


@pytest.mark.parametrize("name", ["a-b", "uav-1", "=HYPERLINK(\"x\")", "+1", "@SUM(A1)", "-2"])
def test_uav_names_that_collide_in_links_or_inject_formulas_are_refused(
    name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    data = copy.deepcopy(SEED)
    data["uav"][0]["name"] = name
    data["communication"]["links"][0][0] = name
    offsets = data["formation"]["offsets_m"]
    offsets[name] = offsets.pop("uav1")
    path = tmp_path / "names.toml"
    path.write_text(tomli_w.dumps(data))
    code, err = run_cli(capsys, "validate", path)
    assert code == 2
    one_line_error(err, "uav[0].name")


def test_an_old_folder_with_colliding_link_names_is_read_by_pair(tmp_path: Path) -> None:
    folder = make_fake_run(tmp_path, steps=5, uavs=3, zones=False)
    path = folder / "links.csv"
    with path.open(newline="") as handle:
        rows = list(csv.reader(handle))
    for row in rows[1:]:
        row[2] = "a-b-c"  # as "a-b"+"c" and "a"+"b-c" were both written
    with path.open("w", newline="") as handle:
        csv.writer(handle, lineterminator="\n").writerows(rows)
    run = RunData.load(folder)
    assert run.link_pairs == (("uav1", "uav2"), ("uav2", "uav3"))
    assert run.distance.shape == (5, 2)


# --- hand-edited run folders: exit 2 naming the file, line and column -------------------------


def _edit_csv(path: Path, line: int, column: str, value: str) -> None:
    with path.open(newline="") as handle:
        rows = list(csv.reader(handle))
    rows[line - 1][rows[0].index(column)] = value
    with path.open("w", newline="") as handle:
        csv.writer(handle, lineterminator="\n").writerows(rows)


def _nan_position(folder: Path) -> None:
    _edit_csv(folder / "trajectory.csv", 5, "x_m", "nan")


def _constant_time(folder: Path) -> None:
    for line in (5, 6, 7):  # step 1 of the three UAVs gets step 0's time
        _edit_csv(folder / "trajectory.csv", line, "time_s", "0.0")


def _reversed_time(folder: Path) -> None:
    path = folder / "trajectory.csv"
    with path.open(newline="") as handle:
        rows = list(csv.reader(handle))
    column = rows[0].index("time_s")
    for row in rows[1:]:
        row[column] = repr(-float(row[column]))
    with path.open("w", newline="") as handle:
        csv.writer(handle, lineterminator="\n").writerows(rows)


def _string_in_summary(folder: Path) -> None:
    path = folder / "summary.json"
    summary = json.loads(path.read_text())
    summary["tracking"]["threshold_m"] = "six"
    path.write_text(json.dumps(summary, indent=2))


def _bad_phase_in_summary(folder: Path) -> None:
    path = folder / "summary.json"
    summary = json.loads(path.read_text())
    summary["phases"][1]["start_s"] = "later"
    path.write_text(json.dumps(summary, indent=2))


def _bad_phase_in_scenario(folder: Path) -> None:
    path = folder / "scenario.toml"
    scenario = tomllib.loads(path.read_text())
    scenario["phase"][1]["start_s"] = "later"
    path.write_text(tomli_w.dumps(scenario))
    summary = json.loads((folder / "summary.json").read_text())
    del summary["phases"]  # the readers fall back to the scenario's start times
    (folder / "summary.json").write_text(json.dumps(summary, indent=2))


def _scenario_of_another_run(folder: Path) -> None:
    other = make_fake_run(folder.parent, steps=12, uavs=3, zones=True, folder_name="other")
    (folder / "scenario.toml").write_bytes((other / "scenario.toml").read_bytes())


def _other_links(folder: Path) -> None:
    path = folder / "scenario.toml"
    scenario = tomllib.loads(path.read_text())
    scenario["communication"]["links"] = [["uav1", "uav3"], ["uav2", "uav3"]]
    path.write_text(tomli_w.dumps(scenario))


EDITS = {
    "NaN position": (_nan_position, ["trajectory.csv", "line 5", "x_m"]),
    "constant time_s": (_constant_time, ["trajectory.csv", "line 5", "time_s"]),
    "reversed time_s": (_reversed_time, ["trajectory.csv", "line ", "time_s"]),
    "string in summary.json": (_string_in_summary, ["summary.json", "tracking.threshold_m",
                                                   "line ", "column "]),
    "bad phase in summary.json": (_bad_phase_in_summary, ["summary.json", "phases[1].start_s",
                                                         "line ", "column "]),
    "bad phase in scenario.toml": (_bad_phase_in_scenario, ["scenario.toml", "phase[1].start_s",
                                                           "line ", "column "]),
    "scenario.toml of another run": (_scenario_of_another_run, ["scenario.toml", "line ",
                                                               "another run"]),
    "links of another scenario": (_other_links, ["scenario.toml", "communication.links",
                                                 "line "]),
}  # fmt: skip


@pytest.mark.parametrize("edit", list(EDITS), ids=list(EDITS))
@pytest.mark.parametrize("command", ["plot", "animate"])
def test_a_hand_edited_folder_exits_2_naming_file_line_and_column(
    edit: str, command: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = make_fake_run(tmp_path, steps=8, uavs=3, zones=True, folder_name="run")
    change, fragments = EDITS[edit]
    change(folder)
    before = sorted(p.name for p in (folder / "figures").iterdir())
    code, err = run_cli(capsys, "-q", command, folder)
    assert code == 2, err
    one_line_error(err, *fragments)
    assert sorted(p.name for p in (folder / "figures").iterdir()) == before
    assert not (folder / "formation.gif").exists()
