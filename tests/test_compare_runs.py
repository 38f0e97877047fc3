"""``swarmpc compare``, ``swarmpc export --parquet`` and ``swarmpc.load_run`` on run folders."""

from __future__ import annotations

import builtins
import contextlib
import csv
import io

import numpy as np
import pytest

import swarmpc
from fake_runs import make_fake_run
from swarmpc.cli import main
from swarmpc.io.read import RunData
from swarmpc.viz.run_comparison import COMPARISON_FIGURES, run_series


def _quiet(argv: list[str]) -> int:
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        return main(argv)


@pytest.mark.slow  # six figures drawn: about 5 s on an idle core
def test_compare_writes_every_figure_and_a_row_per_run(tmp_path):
    a = make_fake_run(tmp_path, algorithm="cgwo", folder_name="cgwo")
    b = make_fake_run(tmp_path, algorithm="pso", folder_name="pso", seed=1)
    out = tmp_path / "cmp"
    out.mkdir()
    (out / "mine.txt").write_text("keep")
    # Into a folder that is not empty only with --force, which writes only its own files.
    assert _quiet(["compare", str(a), str(b), "--out", str(out)]) == 2
    assert _quiet(["compare", str(a), str(b), "--out", str(out), "--force"]) == 0
    assert (out / "mine.txt").read_text() == "keep"
    for stem in COMPARISON_FIGURES:
        assert (out / f"{stem}.png").stat().st_size > 1000
    rows = list(csv.DictReader((out / "metrics.csv").open()))
    assert [r["run"] for r in rows] == ["cgwo", "pso"]
    assert [r["algorithm"] for r in rows] == ["cgwo", "pso"]
    # (These synthetic folders' summaries have no separation: it comes from the positions.)
    assert float(rows[0]["min_separation_m"]) == run_series(RunData.load(a)).closest_m.min()
    assert "| cgwo | cgwo |" in (out / "metrics.md").read_text()


def test_runs_of_different_swarms_are_refused_naming_the_difference(tmp_path, capsys):
    a = make_fake_run(tmp_path, uavs=3, folder_name="three")
    b = make_fake_run(tmp_path, uavs=4, folder_name="four")
    assert main(["compare", str(a), str(b), "--out", str(tmp_path / "cmp")]) == 2
    err = capsys.readouterr().err
    assert "different swarms" in err and "four has uav4 that three lacks" in err
    assert not (tmp_path / "cmp").exists()
    assert main(["compare", str(a), "--out", str(tmp_path / "cmp")]) == 2


def test_run_series_are_what_the_folder_says(tmp_path):
    run = RunData.load(make_fake_run(tmp_path, uavs=3))
    s = run_series(run)
    i, j = 0, 1
    pair = np.hypot(*(run.positions[:, i] - run.positions[:, j]).T)
    assert np.all(s.closest_m <= pair + 1e-9)
    assert np.array_equal(s.solves, run.solved.sum(axis=1))
    assert np.all(np.isfinite(s.slot_error_m)) and np.all(s.slot_error_m >= 0)


def test_load_run_gives_frames_and_export_writes_parquet(tmp_path):
    pd = pytest.importorskip("pandas")
    pytest.importorskip("pyarrow")
    folder = make_fake_run(tmp_path, steps=20, uavs=3)
    frames = swarmpc.load_run(folder)
    run = RunData.load(folder)
    assert len(frames.trajectory) == 21 * 3  # steps 0..T, with the final state's rows
    first = frames.trajectory[frames.trajectory["step"] == 0].set_index("uav")
    assert first.loc[run.uavs[0], "x_m"] == run.positions[0, 0, 0]
    assert list(frames.links["link"].unique()) == list(run.links)
    assert frames.trajectory["yaw_rate_radps"].dtype.kind == "f"  # NaN in the final rows
    last = frames.trajectory[frames.trajectory["step"] == 20]
    assert last["accel_mps2"].isna().all() and (last["uav"] == list(run.uavs)).all()
    assert frames.summary == run.summary
    assert _quiet(["export", str(folder), "--parquet"]) == 0
    back = pd.read_parquet(folder / "parquet" / "trajectory.parquet")
    pd.testing.assert_frame_equal(back, frames.trajectory)


def test_missing_extras_give_exit_2_and_say_what_to_install(tmp_path, monkeypatch, capsys):
    folder = make_fake_run(tmp_path, steps=10)
    real_import = builtins.__import__

    def no_pyarrow(name, *args, **kwargs):
        if name.split(".")[0] == "pyarrow":
            raise ImportError(name)
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_pyarrow)
    monkeypatch.delitem(__import__("sys").modules, "pyarrow", raising=False)
    assert main(["export", str(folder), "--parquet"]) == 2
    assert "pip install 'swarmpc[parquet]'" in capsys.readouterr().err
    assert not (folder / "parquet").exists()
    assert main(["export", str(folder)]) == 2
