"""``--force`` and existing outputs (issue 16): nothing swarmpc did not write is ever replaced.

Every run and reproduce folder carries the marker ``.swarmpc-output``; ``--force`` replaces
only such a folder, and the commit itself never replaces a folder that appeared while the run
was being written (two runs into one ``--out`` at once: one lands, the other exits 2).
Refusals happen before simulating, so most of these tests take milliseconds.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest

from fake_runs import make_fake_run
from swarmpc.cli import main
from swarmpc.errors import SwarmpcError
from swarmpc.io.read import RunData
from swarmpc.io.write import (
    MARKER,
    atomic_folder,
    check_target,
    is_swarmpc_output,
    write_marker,
)
from swarmpc.sim import loop as sim

SEED_NAME = "example1-circle-cgwo-v1"
QUICK = ("--set", "simulation.steps=2", "--no-figures")


def run_cli(capsys: pytest.CaptureFixture[str], *argv: object) -> tuple[int, str]:
    code = main([str(a) for a in argv])
    return code, capsys.readouterr().err


def no_simulation(*args: object, **kwargs: object) -> None:
    raise AssertionError("the run simulated although its output was refused")


def snapshot(path: Path) -> dict[str, bytes]:
    """Every file under ``path`` (or the file itself) with its bytes; links as their target."""
    if path.is_symlink():
        return {".": os.readlink(path).encode()}
    if path.is_file():
        return {".": path.read_bytes()}
    return {
        str(p.relative_to(path)): (os.readlink(p).encode() if p.is_symlink() else p.read_bytes())
        for p in sorted(path.rglob("*"))
        if p.is_file() or p.is_symlink()
    }


# --- the marker ------------------------------------------------------------------------------


def test_marker_round_trip_and_what_is_not_a_marker(tmp_path: Path) -> None:
    folder = tmp_path / "f"
    folder.mkdir()
    assert not is_swarmpc_output(folder)
    marker = write_marker(folder, "sweep")
    assert json.loads(marker.read_text()) == {"kind": "sweep", "version": sys.modules[
        "swarmpc"].__version__}  # fmt: skip
    assert is_swarmpc_output(folder)
    for bad in ("not json", "[]", '{"kind": "mine"}', '{"version": "1"}'):
        marker.write_text(bad)
        assert not is_swarmpc_output(folder), bad
    marker.unlink()
    elsewhere = tmp_path / "elsewhere"
    elsewhere.write_text('{"kind": "run"}')
    marker.symlink_to(elsewhere)  # a link is not a marker swarmpc wrote
    assert not is_swarmpc_output(folder)
    link = tmp_path / "link"
    link.symlink_to(folder)
    assert not is_swarmpc_output(link)
    assert not is_swarmpc_output(tmp_path / "missing")
    with pytest.raises(ValueError, match="kind"):
        write_marker(folder, "other")


def test_every_run_folder_is_marked(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, err = run_cli(capsys, "-q", "run", SEED_NAME, "--out", tmp_path / "out", *QUICK)
    assert code == 0, err
    assert json.loads((tmp_path / "out" / MARKER).read_text())["kind"] == "run"
    assert is_swarmpc_output(tmp_path / "out")


# --- what --force refuses ---------------------------------------------------------------------


def _unmarked_folder(tmp_path: Path) -> Path:
    path = tmp_path / "work"
    (path / "inner").mkdir(parents=True)
    (path / "inner" / "mywork.txt").write_text("data")
    return path


def _regular_file(tmp_path: Path) -> Path:
    path = tmp_path / "notes.txt"
    path.write_text("my notes")
    return path


def _dangling_link(tmp_path: Path) -> Path:
    path = tmp_path / "dangling"
    path.symlink_to(tmp_path / "nowhere")
    return path


def _link_to_a_run(tmp_path: Path) -> Path:
    run = tmp_path / "real-run"
    run.mkdir()
    write_marker(run, "run")
    path = tmp_path / "link"
    path.symlink_to(run)
    return path


@pytest.mark.parametrize(
    "make",
    [_unmarked_folder, _regular_file, _dangling_link, _link_to_a_run],
    ids=["unmarked folder", "regular file", "dangling symlink", "symlink to a run"],
)
@pytest.mark.parametrize("force", [False, True], ids=["no force", "--force"])
def test_an_existing_path_that_swarmpc_did_not_write_is_refused_and_untouched(
    make: object, force: bool, tmp_path: Path, capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:  # fmt: skip
    monkeypatch.setattr(sim, "simulate", no_simulation)
    target = make(tmp_path)  # type: ignore[operator]
    before = snapshot(target)
    code, err = run_cli(capsys, "-q", "run", SEED_NAME, "--out", target, *QUICK,
                        *(["--force"] if force else []))  # fmt: skip
    assert code == 2, err
    assert str(target) in err
    assert len(err.strip().splitlines()) == 1, err
    assert os.path.lexists(target) and snapshot(target) == before
    assert not [p for p in tmp_path.iterdir() if ".tmp-" in p.name or ".old-" in p.name]


@pytest.mark.parametrize("out", ["/", ".", "..", "../..", "sub/.."])
def test_root_dot_and_dotdot_are_refused_with_force(
    out: str, tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(sim, "simulate", no_simulation)
    cwd = tmp_path / "a" / "b"
    (cwd / "sub").mkdir(parents=True)
    (cwd / "keep.txt").write_text("keep")
    monkeypatch.chdir(cwd)
    code, err = run_cli(capsys, "-q", "run", SEED_NAME, "--out", out, *QUICK, "--force")
    assert code == 2, err
    assert (cwd / "keep.txt").read_text() == "keep"


def test_an_ancestor_of_the_working_directory_is_refused_even_if_marked(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(sim, "simulate", no_simulation)
    old_run = tmp_path / "dd"
    (old_run / "inner").mkdir(parents=True)
    write_marker(old_run, "run")  # even a folder swarmpc wrote: the user is working inside it
    (old_run / "inner" / "mywork.txt").write_text("data")
    monkeypatch.chdir(old_run / "inner")
    for out in ("../../dd", str(old_run)):
        code, err = run_cli(capsys, "-q", "run", SEED_NAME, "--out", out, *QUICK, "--force")
        assert code == 2, err
        assert "working directory" in err
    assert (old_run / "inner" / "mywork.txt").read_text() == "data"


def test_force_replaces_a_marked_folder(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    out.mkdir()
    write_marker(out, "run")
    (out / "old.txt").write_text("old run")
    code, err = run_cli(capsys, "-q", "run", SEED_NAME, "--out", out, *QUICK, "--force")
    assert code == 0, err
    assert not (out / "old.txt").exists() and is_swarmpc_output(out)
    assert [p.name for p in tmp_path.iterdir()] == ["out"]


# --- the commit never replaces what appeared meanwhile ---------------------------------------


@pytest.mark.parametrize("force", [False, True], ids=["no force", "--force"])
def test_the_commit_refuses_a_folder_that_appeared_while_writing(
    force: bool, tmp_path: Path
) -> None:
    target = tmp_path / "out"
    # Without --force: "created by another process"; with it the re-check finds no marker.
    with pytest.raises(SwarmpcError, match=r"another process|not written by swarmpc") as info:
        with atomic_folder(target, force=force, kind="run") as tmp:
            (tmp / "mine.txt").write_text("mine")
            target.mkdir()  # another run lands first (unmarked: it is not ours to replace)
            (target / "theirs.txt").write_text("theirs")
    assert "out" in str(info.value)
    assert [p.name for p in target.iterdir()] == ["theirs.txt"]
    assert [p.name for p in tmp_path.iterdir()] == ["out"]


def test_a_run_whose_folder_appeared_meanwhile_exits_2_and_keeps_its_results_aside(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "out"
    real_simulate = sim.simulate

    def simulate_while_another_run_lands(*args: object, **kwargs: object) -> object:
        log = real_simulate(*args, **kwargs)  # type: ignore[arg-type]
        out.mkdir()
        write_marker(out, "run")
        (out / "theirs.txt").write_text("the other run")
        return log

    monkeypatch.setattr(sim, "simulate", simulate_while_another_run_lands)
    code, err = run_cli(capsys, "-q", "run", SEED_NAME, "--out", out, *QUICK)
    assert code == 2, err
    assert str(out) in err
    assert (out / "theirs.txt").read_text() == "the other run"
    rescued = [p for p in tmp_path.iterdir() if p.name.startswith("out.rescued-")]
    assert len(rescued) == 1 and str(rescued[0]) in err
    assert RunData.load(rescued[0]).steps == 2  # a readable run folder


# Each process waits at its commit until both have reached theirs (bounded), so the two
# commits really race; everything else is the real CLI in two real processes.
_RACE = """
import os, pathlib, sys, time
from swarmpc.io import write as results
from swarmpc.cli import main
real_commit = results._commit
def commit(*args):
    pathlib.Path(f"ready-{os.getpid()}").touch()
    deadline = time.monotonic() + 60
    while len(list(pathlib.Path().glob("ready-*"))) < 2 and time.monotonic() < deadline:
        time.sleep(0.005)
    return real_commit(*args)
results._commit = commit
sys.exit(main(sys.argv[1:]))
"""


def test_two_concurrent_runs_into_one_folder_one_lands_the_other_exits_2(tmp_path: Path) -> None:
    args = [sys.executable, "-c", _RACE, "-q", "run", SEED_NAME, "--out", "out", *QUICK]
    env = {**os.environ, "PYTHONPATH": str(Path(sim.__file__).parents[2])}
    processes = [
        subprocess.Popen(
            args, cwd=tmp_path, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE
        )
        for _ in range(2)
    ]
    results = []
    for process in processes:
        try:
            _, err = process.communicate(timeout=120)
        except subprocess.TimeoutExpired:
            for p in processes:
                p.kill()
                p.communicate()
            pytest.fail("a run did not finish within 120 s")
        results.append((process.returncode, err.decode()))
    assert len(list(tmp_path.glob("ready-*"))) == 2, results  # both reached the commit
    codes = sorted(code for code, _ in results)
    assert codes == [0, 2], results
    loser = next(err for code, err in results if code == 2)
    assert "output folder out was created by another process" in loser, loser
    assert "saved to out.rescued-" in loser and "Traceback" not in loser
    assert is_swarmpc_output(tmp_path / "out")
    assert RunData.load(tmp_path / "out").steps == 2
    assert not [p for p in tmp_path.iterdir() if ".tmp-" in p.name or ".old-" in p.name]


def test_check_target_names_a_parent_that_is_a_file(tmp_path: Path) -> None:
    (tmp_path / "file").write_text("x")
    with pytest.raises(SwarmpcError, match="not a folder"):
        check_target(tmp_path / "file" / "sub" / "out")


# --- animate: no silent overwrite -------------------------------------------------------------


@pytest.fixture(scope="module")
def small_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return make_fake_run(tmp_path_factory.mktemp("runs"), steps=6, uavs=3, zones=False)


def test_animate_does_not_overwrite_an_existing_file(
    small_run: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    text = tmp_path / "existing.txt"
    text.write_text("precious")
    for force in ([], ["--force"]):
        code, err = run_cli(capsys, "-q", "animate", small_run, "--out", text, *force)
        assert code == 2, err
        assert str(text) in err
        assert text.read_text() == "precious"


def test_animate_replaces_a_gif_only_with_force(
    small_run: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    gif = tmp_path / "anim.gif"
    code, err = run_cli(capsys, "-q", "animate", small_run, "--out", gif, "--fps", "5")
    assert code == 0, err
    first = gif.read_bytes()
    assert first[:4] == b"GIF8"
    code, err = run_cli(capsys, "-q", "animate", small_run, "--out", gif)
    assert code == 2 and "--force" in err
    assert gif.read_bytes() == first
    code, err = run_cli(capsys, "-q", "animate", small_run, "--out", gif, "--fps", "10", "--force")
    assert code == 0, err
    assert gif.read_bytes()[:4] == b"GIF8"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["anim.gif"]


# --- reproduce folders are marked too -----------------------------------------------------------


def test_reproduce_marks_its_folder_and_force_replaces_only_a_marked_one(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    reproduce = pytest.importorskip("swarmpc.report.reproduce")

    def no_run(
        spec: Any, runs_dir: Path, overrides: object, seed: object = None, progress: object = None
    ) -> tuple[str, float]:
        return spec.label, 0.0

    def report(folder: Path, *args: object, **kwargs: object) -> tuple[Path, Path]:
        md, html = folder / "report.md", folder / "report.html"
        md.write_text("# report")
        html.write_text("<p>report</p>")
        return md, html

    # Only the folder handling is under test: no simulation, no figures.
    monkeypatch.setattr(reproduce, "_run_one", no_run)
    monkeypatch.setattr("swarmpc.report.sections.build_sections", lambda *args: ([], "table"))
    monkeypatch.setattr(reproduce, "write_report", report)
    out = tmp_path / "results"
    reproduce.reproduce(out, only=["example1"], jobs=1)
    assert json.loads((out / MARKER).read_text())["kind"] == "reproduce"
    reproduce.reproduce(out, force=True, only=["example1"], jobs=1)  # marked: replaced
    assert is_swarmpc_output(out)
    (out / MARKER).unlink()
    with pytest.raises(SwarmpcError, match="not written by swarmpc"):
        reproduce.reproduce(out, force=True, only=["example1"], jobs=1)
    assert (out / "report.md").read_text() == "# report"
