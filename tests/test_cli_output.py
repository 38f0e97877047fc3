"""What a new user sees: help texts, the run summary, progress output, scenarios, animate checks."""

from __future__ import annotations

import csv
import io
import itertools
import shutil
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import pytest
from PIL import Image

from fake_runs import make_fake_run
from swarmpc.cli import main
from swarmpc.config.catalog import shipped_scenarios
from swarmpc.io.progress_text import PlainProgress, SilentProgress, progress_reporter
from swarmpc.io.summary_text import format_summary

SEED_NAME = "example1-circle-cgwo-v1"
FAST = ("--set", "solver.population=6", "--set", "solver.iterations=2")


def cli(capsys: pytest.CaptureFixture[str], *argv: object) -> tuple[int, str, str]:
    code = main([str(a) for a in argv])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


# --- help ------------------------------------------------------------------------------------


def test_top_level_help_has_no_rest_markup(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = cli(capsys, "--help")
    assert code == 0
    assert "``" not in out
    assert "swarmpc run | agent | sweep | reproduce" in out


@pytest.mark.parametrize(
    ("command", "argument"),
    [("validate", "scenario"), ("plot", "folder"), ("animate", "folder"), ("animate", "--fps")],
)
def test_every_argument_has_help(
    capsys: pytest.CaptureFixture[str], command: str, argument: str
) -> None:
    code, out, _ = cli(capsys, command, "--help")
    assert code == 0
    # Past the usage lines, argparse prints "  NAME   help" (or the help on the next line).
    lines = out.split("\n\n", 1)[1].splitlines()
    at = next(k for k, line in enumerate(lines) if line.strip().startswith(argument))
    entry = lines[at].strip()[len(argument) :].strip()
    if argument == "--fps":
        entry = entry.removeprefix("FPS").strip()
    following = lines[at + 1].strip() if at + 1 < len(lines) else ""
    assert len(entry or following) > 10, out


# --- scenarios -------------------------------------------------------------------------------


def test_scenarios_lists_where_the_files_are_and_how_to_copy_one(
    capsys: pytest.CaptureFixture[str],
) -> None:
    code, out, _ = cli(capsys, "scenarios")
    assert code == 0
    folder = next(iter(shipped_scenarios().values())).parent
    assert str(folder) in out
    assert "--show" in out and "> my.toml" in out


def test_scenarios_show_prints_the_file(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = cli(capsys, "scenarios", "--show", SEED_NAME)
    assert code == 0
    assert out == shipped_scenarios()[SEED_NAME].read_text(encoding="utf-8")


def test_scenarios_show_of_an_unknown_name_exits_2(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = cli(capsys, "scenarios", "--show", "example9")
    assert code == 2
    assert err.startswith("error: --show 'example9'") and SEED_NAME in err


# --- run output ------------------------------------------------------------------------------


def test_progress_without_a_terminal_is_a_few_plain_lines(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # capsys's stderr is not a terminal, as in a log file or CI.
    code, out, err = cli(capsys, "run", SEED_NAME, "--out", tmp_path / "run", "--no-figures",
                         "--set", "simulation.steps=400", "--set", "mpc.horizon=2",
                         *FAST)  # fmt: skip
    assert code == 0, err
    assert len(err.encode()) < 2048, err
    assert "\r" not in err
    lines = err.splitlines()
    assert 1 <= len(lines) <= 5 and lines[-1].startswith(f"{SEED_NAME}: 100% (400/400 steps")
    # The summary explains its numbers.
    assert "final RMS" in out and "last quarter" in out
    assert "converged at" in out or "did not converge (centre error above 6 m" in out


def test_plain_progress_writes_one_line_per_quarter() -> None:
    stream = io.StringIO()
    bar = PlainProgress(7, "x", stream)
    for _ in range(7):
        bar.update(1)
    bar.close()
    assert [line.split(" (")[0] for line in stream.getvalue().splitlines()] == [
        "x: 28%", "x: 57%", "x: 85%", "x: 100%"
    ]  # fmt: skip


def test_a_disabled_progress_reporter_writes_nothing(capsys) -> None:
    bar = progress_reporter(False, 7, "x")
    assert isinstance(bar, SilentProgress)
    for _ in range(7):
        bar.update(1)
    bar.set_postfix_str("2 failed")
    bar.close()
    assert bar.n == 7
    assert capsys.readouterr() == ("", "")


def _records(value: Any, keyed: bool = False) -> Any:
    # The parts of a Summary that format_summary reads, as attributes (tables keyed by UAV or
    # link name stay mappings of records).
    if isinstance(value, dict):
        items = {k: _records(v, k in _KEYED) for k, v in value.items()}
        return items if keyed else SimpleNamespace(**items)
    if isinstance(value, list):
        return [_records(v) for v in value]
    return value


_KEYED = {"solves", "last_quarter", "links", "slots"}


def _summary(converged: float | None, zones: int = 1, uavs: int = 3) -> Any:
    names = [f"uav{k}" for k in range(uavs)]
    return _records({
        "name": "s-v1", "seed": 0, "algorithm": "cgwo", "steps": 400, "dt_s": 0.5,
        "uavs": names,
        "tracking": {"threshold_m": 6.0, "convergence_time_s": converged, "final_error_m": 40.0,
                     "final_rms_m": 35.0,
                     "max_after_convergence_m": None if converged is None else 4.0},
        "solves": {n: {"total": 400} for n in names},
        "last_quarter": {n: {"mean_speed_mps": 135.0, "mean_yaw_rate_radps": 0.02}
                         for n in names},
        "links": {f"{a}-{b}": {"mean_distance_last_quarter_m": 1001.0,
                               "desired_distance_m": 1000.0,
                               "mean_abs_angle_error_last_quarter_rad": 0.001}
                  for a, b in itertools.pairwise(names)},
        "no_fly_zones": [{"min_clearance_m": 120.0, "violations": 0}] * zones,
        "timing": {"wall_time_s": 3.0, "uav_solves": 1200, "solve_time_median_s": 0.002},
        "slots": {}, "separation": None, "chatter": None,
    })  # fmt: skip


def test_summary_of_an_unconverged_run_says_so() -> None:
    text = format_summary(_summary(None))
    assert "did not converge (centre error above 6 m at the end" in text
    assert "—" not in text
    assert "root mean square over the last quarter, t >= 150 s" in text
    assert "violations 0 (UAV-steps inside the zone)" in text


def test_summary_of_a_converged_run_names_the_tolerance() -> None:
    text = format_summary(_summary(12.5))
    assert "converged at 12.5 s: within 6 m from then on (largest afterwards 4 m)" in text


def test_summary_of_many_uavs_stays_one_screen() -> None:
    text = format_summary(_summary(12.5, uavs=100))
    assert len(text.splitlines()) < 20
    assert "100 UAVs" in text and "99 links" in text and "worst" in text


# --- animate ---------------------------------------------------------------------------------


@pytest.mark.parametrize("fps", ["0", "-5", "1000", "ten"])
def test_animate_rejects_a_bad_fps_before_rendering(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], fps: str
) -> None:
    folder = make_fake_run(tmp_path, steps=6)
    code, _, err = cli(capsys, "animate", folder, "--fps", fps)
    assert code == 2, err
    assert "--fps" in err and "from 1 to 60" in err and "Traceback" not in err
    assert not (folder / "formation.gif").exists()


def test_animate_rejects_an_unknown_suffix(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = make_fake_run(tmp_path, steps=6)
    code, _, err = cli(capsys, "animate", folder, "--out", tmp_path / "x.avi")
    assert code == 2 and "expected a file ending in .gif or .mp4" in err


def test_animate_mp4_without_ffmpeg_is_refused(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    folder = make_fake_run(tmp_path, steps=6)
    monkeypatch.setenv("PATH", str(tmp_path / "empty-bin"))
    monkeypatch.setitem(__import__("matplotlib").rcParams, "animation.ffmpeg_path", "ffmpeg")
    code, _, err = cli(capsys, "animate", folder, "--out", tmp_path / "x.mp4")
    assert code == 2 and "needs ffmpeg on PATH" in err
    assert not (tmp_path / "x.mp4").exists()


@pytest.mark.skipif(shutil.which("ffmpeg") is None, reason="ffmpeg is not on PATH")
def test_animate_writes_an_mp4_with_ffmpeg(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = make_fake_run(tmp_path, steps=8)
    out = tmp_path / "x.mp4"
    code, _, err = cli(capsys, "animate", folder, "--out", out, "--fps", "5")
    assert code == 0, err
    probe = subprocess.run(["ffmpeg", "-i", str(out)], capture_output=True, text=True,
                           timeout=30, check=False)  # fmt: skip
    assert "h264" in probe.stderr


def test_animate_follow_writes_every_frame_and_the_final_state(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    folder = make_fake_run(tmp_path, steps=9)
    out = tmp_path / "f.gif"
    code, _, err = cli(capsys, "animate", folder, "--out", out, "--follow")
    assert code == 0, err
    with Image.open(out) as image:
        assert image.n_frames == 10  # steps 0..8 and the final state


# --- trajectory.csv --------------------------------------------------------------------------


def test_trajectory_holds_the_final_state_and_reads_back(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from swarmpc import RunData

    out = tmp_path / "run"
    code, _, err = cli(capsys, "-q", "run", SEED_NAME, "--out", out, "--no-figures",
                       "--set", "simulation.steps=4", *FAST)  # fmt: skip
    assert code == 0, err
    with (out / "trajectory.csv").open(newline="") as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == (4 + 1) * 3
    final = [row for row in rows if row["step"] == "4"]
    assert [row["uav"] for row in final] == ["uav1", "uav2", "uav3"]
    assert all(row["accel_mps2"] == row["solved"] == row["cost"] == "" for row in final)
    run = RunData.load(out)
    assert run.steps == 4 and run.track.shape == (5, 3, 2)
    assert run.final_positions[0].tolist() == [float(final[0]["x_m"]), float(final[0]["y_m"])]


def test_cli_module_runs_as_a_program() -> None:
    # The entry point still works in a subprocess without a terminal (no bar, no flood).
    done = subprocess.run([sys.executable, "-m", "swarmpc", "scenarios"], capture_output=True,
                          text=True, timeout=60, check=False)  # fmt: skip
    assert done.returncode == 0 and SEED_NAME in done.stdout
