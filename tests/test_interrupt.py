"""Interrupted runs: Ctrl-C or SIGTERM leaves the output folder complete or absent (issue 6).

``swarmpc run`` assembles its folder as ``.<name>.tmp-<random>`` beside the target and renames
it into place at the end (:func:`swarmpc.io.write.atomic_folder`); during ``run`` the CLI's
handlers only record SIGINT and SIGTERM, which are acted on at safe points
(:mod:`swarmpc.interrupts`), exiting 130 and 143. An existing folder is only replaced with
``--force`` (and only if swarmpc wrote it), and then the old one stays in place until the new
one is complete.

The subprocess tests send real signals to ``python -m swarmpc run`` while it simulates (after
its progress bar has started) and while it writes its folder (once the temporary folder is
seen), with bounded waits.
"""

from __future__ import annotations

import json
import os
import select
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from signals import default_sigint, python_sigint
from swarmpc.cli import main
from swarmpc.io import write as results
from swarmpc.io.write import atomic_folder, write_marker
from swarmpc.sim import loop as sim
from swarmpc.viz import figures as plots

SEED_NAME = "example1-circle-cgwo-v1"
RUN_FILES = ("scenario.toml", "trajectory.csv", "reference.csv", "summary.json")
WAIT_S = 30.0


def leftovers(parent: Path, name: str) -> list[str]:
    """Temporary or old folders of ``name`` left in ``parent``."""
    return sorted(p.name for p in parent.iterdir() if p.name.startswith(f".{name}."))


def assert_complete(folder: Path) -> None:
    for file in RUN_FILES:
        assert (folder / file).is_file(), file
    json.loads((folder / "summary.json").read_text(encoding="utf-8"))


# --- in-process ------------------------------------------------------------------------------


def _interrupt(*args: object, **kwargs: object) -> None:
    raise KeyboardInterrupt


def test_ctrl_c_during_the_simulation_prints_one_line_and_exits_130(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(sim, "simulate", _interrupt)
    code = main(["-q", "run", SEED_NAME, "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 130
    assert len(err.strip().splitlines()) == 1, err
    assert err.startswith("interrupted")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("existing", [False, True], ids=["new folder", "with --force"])
def test_ctrl_c_while_writing_the_folder_leaves_no_partial_folder(
    existing: bool, tmp_path: Path, capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:  # fmt: skip
    out = tmp_path / "out"
    if existing:
        out.mkdir()
        (out / "old.txt").write_text("old run")
        write_marker(out, "run")

    def half_the_figures(data: object, folder: Path) -> None:
        (folder / "figures").mkdir()
        (folder / "figures" / "ground_tracks.png").write_bytes(b"half a PNG")
        raise KeyboardInterrupt

    monkeypatch.setattr(plots, "save_run_figures", half_the_figures)
    argv = ["-q", "run", SEED_NAME, "--out", str(out), "--set", "simulation.steps=2"]
    code = main([*argv, "--force"] if existing else argv)
    assert code == 130
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
    assert leftovers(tmp_path, "out") == []
    if existing:
        assert sorted(p.name for p in out.iterdir()) == [".swarmpc-output", "old.txt"]
    else:
        assert not out.exists()


def test_interrupt_between_the_renames_of_a_replacement_keeps_the_old_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    target = tmp_path / "out"
    target.mkdir()
    (target / "old.txt").write_text("old run")
    write_marker(target, "run")

    def rename(src: str | Path, dst: str | Path) -> None:
        # The old folder was moved aside; the new one is about to take its place.
        raise KeyboardInterrupt

    monkeypatch.setattr(results, "rename_noreplace", rename)
    with pytest.raises(KeyboardInterrupt), atomic_folder(target, force=True) as tmp:
        (tmp / "new.txt").write_text("new run")
    assert sorted(p.name for p in target.iterdir()) == [".swarmpc-output", "old.txt"]
    assert leftovers(tmp_path, "out") == []


def test_a_signal_during_the_commit_is_deferred_until_the_folder_is_complete(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    target = tmp_path / "out"
    target.mkdir()
    (target / "old.txt").write_text("old run")
    write_marker(target, "run")
    real_commit = results._commit

    def commit_with_ctrl_c(tmp: Path, dst: Path, force: bool) -> None:
        signal.raise_signal(signal.SIGINT)  # the user presses Ctrl-C in the middle
        real_commit(tmp, dst, force)

    monkeypatch.setattr(results, "_commit", commit_with_ctrl_c)
    with python_sigint():
        with pytest.raises(KeyboardInterrupt) as info, atomic_folder(target, force=True) as tmp:
            (tmp / "new.txt").write_text("new run")
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # restored
    assert [p.name for p in target.iterdir()] == ["new.txt"]
    assert info.value.swarmpc_kept == target  # type: ignore[attr-defined]
    assert leftovers(tmp_path, "out") == []


# --- real signals to a real process ------------------------------------------------------------


def start(tmp_path: Path, *args: str) -> subprocess.Popen[bytes]:
    return subprocess.Popen(
        [sys.executable, "-m", "swarmpc", *args],
        cwd=tmp_path,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        preexec_fn=default_sigint,
    )


def read_until(process: subprocess.Popen[bytes], needle: bytes, timeout: float) -> bytes:
    """Read stderr until ``needle`` appears (or the time or the stream runs out)."""
    assert process.stderr is not None
    fd = process.stderr.fileno()
    os.set_blocking(fd, False)
    seen = b""
    deadline = time.monotonic() + timeout
    while needle not in seen and time.monotonic() < deadline:
        ready, _, _ = select.select([fd], [], [], 0.1)
        if ready:
            chunk = os.read(fd, 65536)
            if not chunk:
                break
            seen += chunk
    return seen


def finish(process: subprocess.Popen[bytes], seen: bytes) -> tuple[int, str]:
    """Wait (bounded) for the process; its exit code and whole stderr."""
    assert process.stderr is not None
    os.set_blocking(process.stderr.fileno(), True)
    try:
        rest = process.communicate(timeout=WAIT_S)[1]
    except subprocess.TimeoutExpired:
        process.kill()
        process.communicate()
        pytest.fail("the run did not stop within 30 s of the signal")
    return process.returncode, (seen + rest).decode("utf-8", "replace")


def last_line(stderr: str) -> str:
    """The last line of stderr, after the progress bar's carriage-return updates."""
    return stderr.replace("\r", "\n").strip().splitlines()[-1].strip()


@pytest.mark.parametrize(
    ("sig", "word", "exit_code"),
    [(signal.SIGINT, "interrupted", 130), (signal.SIGTERM, "terminated", 143)],
    ids=["SIGINT", "SIGTERM"],
)  # fmt: skip
def test_a_signal_during_the_simulation_leaves_no_folder(
    sig: signal.Signals, word: str, exit_code: int, tmp_path: Path
) -> None:
    process = start(tmp_path, "run", SEED_NAME, "--out", "out")
    # Progress has started: without a terminal the CLI writes a plain line at each quarter.
    seen = read_until(process, b"/400 steps", timeout=WAIT_S)
    assert b"/400 steps" in seen, seen
    assert process.poll() is None, seen
    time.sleep(0.3)
    process.send_signal(sig)
    code, stderr = finish(process, seen)
    assert code == exit_code, stderr
    assert "Traceback" not in stderr
    assert last_line(stderr) == f"{word}; no partial results were kept"
    assert sorted(p.name for p in tmp_path.iterdir()) == []


def test_quiet_ctrl_c_prints_exactly_one_line(tmp_path: Path) -> None:
    process = start(tmp_path, "-q", "run", SEED_NAME, "--out", "out")
    time.sleep(1.5)
    assert process.poll() is None
    process.send_signal(signal.SIGINT)
    code, stderr = finish(process, b"")
    assert code == 130
    assert stderr.splitlines() == ["interrupted; no partial results were kept"]


def _wait_for_temp_folder(process: subprocess.Popen[bytes], parent: Path) -> bool:
    deadline = time.monotonic() + WAIT_S
    while time.monotonic() < deadline and process.poll() is None:
        if any(p.name.startswith(".out.tmp-") for p in parent.iterdir()):
            return True
        time.sleep(0.002)
    return False


@pytest.mark.parametrize("existing", [False, True], ids=["new folder", "with --force"])
def test_sigterm_while_writing_leaves_a_complete_folder_or_none(
    existing: bool, tmp_path: Path
) -> None:
    out = tmp_path / "out"
    args = ["-q", "run", SEED_NAME, "--out", "out", "--set", "simulation.steps=8"]
    if existing:
        out.mkdir()
        (out / "old.txt").write_text("old run")
        write_marker(out, "run")
        args.append("--force")
    process = start(tmp_path, *args)
    caught = _wait_for_temp_folder(process, tmp_path)  # figures take a second or more
    process.send_signal(signal.SIGTERM)
    code, stderr = finish(process, b"")
    assert "Traceback" not in stderr
    assert leftovers(tmp_path, "out") == []
    if out.exists() and (out / "old.txt").exists():
        assert existing and sorted(p.name for p in out.iterdir()) == [".swarmpc-output", "old.txt"]
        assert stderr.splitlines() == ["terminated; no partial results were kept"]
    elif out.exists():
        assert_complete(out)  # finished, or the signal came during the (deferred) commit
        assert "no partial results" not in stderr  # it says what is there (issue 16)
    else:
        assert not existing, "the old folder was lost"
        assert stderr.splitlines() == ["terminated; no partial results were kept"]
    if caught:
        assert code == 143, stderr


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_during_reproduce_leaves_a_complete_report_or_none(
    sig: signal.Signals, tmp_path: Path
) -> None:
    process = start(tmp_path, "reproduce", "--out", "out", "--only", "example1",
                    "--set", "simulation.steps=60", "--jobs", "1")  # fmt: skip
    seen = read_until(process, b"paper examples", timeout=WAIT_S)
    time.sleep(1.0)
    process.send_signal(sig)
    code, stderr = finish(process, seen)
    assert "Traceback" not in stderr
    assert leftovers(tmp_path, "out") == []
    assert code in (0, 130 if sig == signal.SIGINT else 143), stderr
    if code != 0:
        assert not (tmp_path / "out").exists()
    else:
        assert (tmp_path / "out" / "report.md").is_file()


def test_sigterm_stops_a_parallel_reproduce_promptly(tmp_path: Path) -> None:
    process = subprocess.Popen(
        [sys.executable, "-m", "swarmpc", "-q", "reproduce", "--out", "out", "--only",
         "example1", "--set", "simulation.steps=400", "--jobs", "2"],
        cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
        preexec_fn=default_sigint, start_new_session=True,
    )  # fmt: skip
    time.sleep(3.0)  # both workers are simulating
    process.send_signal(signal.SIGTERM)
    try:
        process.communicate(timeout=5.0)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)  # the workers too
        process.communicate()
        pytest.fail("reproduce did not stop within 5 s of SIGTERM")
    assert process.returncode == 143
    assert not (tmp_path / "out").exists()
    assert leftovers(tmp_path, "out") == []
