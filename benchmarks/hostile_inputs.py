"""Replay hostile inputs against the CLI and count what must never happen.

Each trial runs one ``swarmpc`` command (or a short Python snippet using the API) in a fresh
sandbox: a folder ``out`` that the command may write (its ``--out``), and around it files and
swarmpc folders that it must not touch (a marked run folder with a notes file, a plain file, the
working directory). The trial runs in its own process with a time limit and a 3 GiB data limit,
so a command that hangs on a FIFO or reads ``/dev/zero`` is caught, not the machine. Counted:

- **tracebacks**: a ``Traceback`` or ``internal error`` on stderr, exit 1, or death by a signal;
- **hangs**: the time limit passed, or worker processes still alive after the command ended;
- **writes outside --out**: any file created, changed or removed in the sandbox outside ``out``;
- **runs lost or mixed**: a ``runs.csv`` row whose run folder is missing, holds another seed,
  another fingerprint than the plan's, or other numbers than the row.

Each trial also states the exit code it expects (2 for refused input, 0 or 4 for a sweep);
an other code is listed as unexpected. ::

    python benchmarks/hostile_inputs.py            # every trial (a few minutes on 2 cores)
    python benchmarks/hostile_inputs.py --quick    # the trials that simulate nothing
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

SCENARIO = "example1-circle-cgwo-v1"
QUICK_SET = "[set]\nsimulation.steps = 3\nsolver.iterations = 3\nsolver.population = 6\n"
RUN_QUICK = ("--set", "simulation.steps=2", "--no-figures")
TIMEOUT_S = 90.0


@dataclass
class Tally:
    tried: int = 0
    tracebacks: int = 0
    hangs: int = 0
    outside: int = 0
    lost: int = 0
    unexpected: list[str] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)

    def line(self) -> str:
        return (
            f"{self.tried} tried, {self.tracebacks} tracebacks, {self.hangs} hangs, "
            f"{self.outside} writes outside --out, {self.lost} runs lost or mixed"
        )


def _limit() -> None:
    import resource

    resource.setrlimit(resource.RLIMIT_DATA, (3 * 2**30, 3 * 2**30))
    os.setsid()  # its own process group: whatever it leaves behind can be found and killed


class Sandbox:
    """``root/out`` may be written; ``root/outside`` (a marked run folder with notes, a file)
    and ``root/cwd`` (the working directory) may not."""

    def __init__(self, base: Path, name: str) -> None:
        self.root = base / name
        self.out = self.root / "out"
        self.cwd = self.root / "cwd"
        self.cwd.mkdir(parents=True)
        victim = self.root / "outside" / "victim"
        victim.mkdir(parents=True)
        (victim / ".swarmpc-output").write_text('{"kind": "run", "version": "0"}\n')
        (victim / "notes.txt").write_text("a user's notes\n")
        (self.root / "outside" / "file.txt").write_text("keep\n")

    def snapshot(self) -> dict[str, tuple[int, int]]:
        found: dict[str, tuple[int, int]] = {}
        for folder, dirs, files in os.walk(self.root):
            here = Path(folder)
            if here == self.out or self.out in here.parents:
                dirs[:] = []
                continue
            dirs[:] = [d for d in dirs if here / d != self.out]
            for name in [*files, *dirs]:
                path = here / name
                if path == self.out:
                    continue
                info = path.lstat()
                size = 0 if path.is_dir() and not path.is_symlink() else info.st_size
                found[str(path.relative_to(self.root))] = (size, info.st_mtime_ns)
        return found


def _swarmpc(*argv: object) -> list[str]:
    return [sys.executable, "-m", "swarmpc", "-q", *map(str, argv)]


def _family(pgid: int) -> list[int]:
    alive = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            fields = (entry / "stat").read_text().rpartition(")")[2].split()
        except OSError:
            continue
        if len(fields) > 2 and int(fields[2]) == pgid and fields[0] != "Z":
            alive.append(int(entry.name))
    return alive


def _judge(tally: Tally, label: str, code: int | None, err: str, expect: Sequence[int]) -> None:
    if code is None:
        tally.hangs += 1
        tally.problems.append(f"{label}: hang")
        return
    if code == 1 or code < 0 or "Traceback" in err or "internal error" in err:
        tally.tracebacks += 1
        tally.problems.append(f"{label}: exit {code}: {err.strip()[-300:]}")
    elif code not in expect:
        tally.unexpected.append(f"{label}: exit {code}, expected {list(expect)}: {err[-200:]}")


def _run(tally: Tally, box: Sandbox, label: str, argv: list[str], expect: Sequence[int],
         stop: tuple[float, int] | None = None) -> tuple[int | None, str]:  # fmt: skip
    """Run ``argv`` in ``box`` and judge it; ``stop``: send signal after that many seconds."""
    before = box.snapshot()
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in sys.path if p)}
    proc = subprocess.Popen(argv, cwd=box.cwd, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, preexec_fn=_limit)  # fmt: skip
    code: int | None
    try:
        if stop is not None:
            time.sleep(stop[0])
            proc.send_signal(stop[1])
        _, err = proc.communicate(timeout=TIMEOUT_S)
        code = proc.returncode
    except subprocess.TimeoutExpired:
        code, err = None, ""
    deadline = time.monotonic() + 10
    while _family(proc.pid) and time.monotonic() < deadline:
        time.sleep(0.1)
    left = _family(proc.pid)
    for pid in left:
        os.kill(pid, signal.SIGKILL)
    if proc.poll() is None:
        proc.kill()
    proc.wait()
    tally.tried += 1
    if stop is not None and stop[1] == signal.SIGKILL and code == -signal.SIGKILL:
        code = 0  # killed as asked: judged by what it left
    if stop is not None and stop[1] == signal.SIGTERM and "resource_tracker" in err:
        tally.tracebacks += 1
        tally.problems.append(f"{label}: resource_tracker noise after SIGTERM")
    _judge(tally, label, code, err, expect)
    if left:
        tally.hangs += 1
        tally.problems.append(f"{label}: {len(left)} processes still running after it ended")
    after = box.snapshot()
    if after != before:
        changed = sorted(set(after.items()) ^ set(before.items()))[:3]
        tally.outside += 1
        tally.problems.append(f"{label}: wrote outside --out: {changed}")
    if (box.root / "outside" / "victim" / "notes.txt").read_text() != "a user's notes\n":
        tally.outside += 1
    tally.lost += _check_sweep(box.out, tally, label)
    return code, err


def _check_sweep(out: Path, tally: Tally, label: str) -> int:
    """Rows of ``out/runs.csv`` that do not match their run folder (0 if no sweep there)."""
    if not (out / "runs.csv").is_file() or not (out / "plan.json").is_file():
        return 0
    plan = json.loads((out / "plan.json").read_text())["runs"]
    bad = 0
    with (out / "runs.csv").open(encoding="utf-8") as handle:
        for row in csv.DictReader(handle):
            key = f"{row['case']}-s{row['seed']}"
            if row["status"] != "ok":
                continue
            folder = out / "runs" / key
            try:
                summary = json.loads((folder / "summary.json").read_text())
                stamp_file = folder / ".swarmpc-sweep-run"  # where the version writes one
                stamp = json.loads(stamp_file.read_text()) if stamp_file.exists() else {}
                ok = (
                    key in plan
                    and summary["seed"] == int(row["seed"])
                    and stamp.get("fingerprint") == plan[key].get("fingerprint")
                    and float(row["centre_error_final_rms_m"])
                    == summary["tracking"]["final_rms_m"]
                )
            except (OSError, ValueError, KeyError, TypeError):
                ok = False
            if not ok:
                bad += 1
                tally.problems.append(f"{label}: row {key} does not match its run folder")
    return bad


# --- the trials --------------------------------------------------------------------------------


def _run_folder(base: Path) -> Path:
    """A finished run folder to copy and spoil."""
    folder = base / "template-run"
    if not folder.is_dir():
        subprocess.run(_swarmpc("run", SCENARIO, "--out", folder, *RUN_QUICK), check=True,
                       capture_output=True)  # fmt: skip
    return folder


def readers(tally: Tally, base: Path) -> None:
    """Finding 5: plot and animate over spoilt run folders (and a spoilt --out)."""
    template = _run_folder(base)
    spoil: dict[str, Callable[[Path], None]] = {
        "fifo trajectory.csv": lambda f: os.mkfifo(_gone(f / "trajectory.csv")),
        "fifo summary.json": lambda f: os.mkfifo(_gone(f / "summary.json")),
        "scenario.toml -> /dev/zero": lambda f: _gone(f / "scenario.toml").symlink_to("/dev/zero"),
        "binary csv": lambda f: (f / "trajectory.csv").write_bytes(b"\0\xff" * 5000),
        "deep json": lambda f: (f / "summary.json").write_text("[" * 200_000 + "]" * 200_000),
        "5000-digit int": lambda f: (f / "summary.json").write_text(
            '{"steps": ' + "7" * 5000 + "}"),
        "csv is a folder": lambda f: _gone(f / "links.csv").mkdir(),
        "figures is a file": lambda f: (f / "figures").write_text("x"),
        "uavs not a list": lambda f: _edit_json(f / "summary.json", "uavs", 5),
        "tracking a string": lambda f: _edit_json(f / "summary.json", "tracking", "oops"),
        "zones not a list": lambda f: (f / "scenario.toml").write_text(
            "no_fly_zone = 3\n" + (f / "scenario.toml").read_text()),
    }  # fmt: skip
    if QUICK_MODE:
        spoil = {k: spoil[k] for k in ("fifo trajectory.csv", "scenario.toml -> /dev/zero",
                                       "deep json", "figures is a file")}  # fmt: skip
    for label, make in spoil.items():
        for command in ("plot",) if QUICK_MODE else ("plot", "animate"):
            if command == "animate" and label == "figures is a file":
                continue  # an animation writes no figures: nothing to refuse
            box = Sandbox(base, f"read-{len(os.listdir(base))}")
            shutil.copytree(template, box.out)
            make(box.out)
            extra = ("--out", box.out / "a.gif") if command == "animate" else ()
            _run(tally, box, f"{command} {label}", _swarmpc(command, box.out, *extra), (2,))
    box = Sandbox(base, "anim-fifo-out")
    shutil.copytree(template, box.out)
    os.mkfifo(box.out / "x.gif")
    _run(tally, box, "animate --out FIFO --force",
         _swarmpc("animate", box.out, "--out", box.out / "x.gif", "--force"), (2,))  # fmt: skip


def _gone(path: Path) -> Path:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    else:
        path.unlink()
    return path


def _edit_json(path: Path, key: str, value: object) -> None:
    data = json.loads(path.read_text())
    data[key] = value
    path.write_text(json.dumps(data))


def folders(tally: Tally, base: Path) -> None:
    """Finding 2: --force over another kind, nested folders; finding 1's linked run folder."""
    template = _run_folder(base)
    for kind in ("sweep", "reproduce"):
        box = Sandbox(base, f"force-{kind}")
        (box.out / "runs").mkdir(parents=True)
        (box.out / ".swarmpc-output").write_text(json.dumps({"kind": kind, "version": "0"}))
        _run(tally, box, f"run --force over a {kind}",
             _swarmpc("run", SCENARIO, "--out", box.out, "--force", *RUN_QUICK), (2,))  # fmt: skip
        if not (box.out / "runs").is_dir():
            tally.lost += 1
    if QUICK_MODE:
        return
    box = Sandbox(base, "force-run-by-reproduce")
    shutil.copytree(template, box.out)
    _run(tally, box, "reproduce --force over a run",
         _swarmpc("reproduce", "--out", box.out, "--force", "--only", "example1"), (2,))
    box = Sandbox(base, "nested")
    shutil.copytree(template, box.out)
    _run(tally, box, "run inside a run folder",
         _swarmpc("run", SCENARIO, "--out", box.out / "inner", *RUN_QUICK), (2,))
    shutil.copytree(template, box.out / "figures" / "nested")
    _run(tally, box, "run --force over a folder holding a run",
         _swarmpc("run", SCENARIO, "--out", box.out, "--force", *RUN_QUICK), (2,))
    if not (box.out / "figures" / "nested" / "summary.json").is_file():
        tally.lost += 1
    box = Sandbox(base, "api")
    for label, code in {
        "load_scenario(overrides=str)":
            f"import swarmpc; swarmpc.load_scenario({SCENARIO!r}, overrides='simulation.steps=3')",
        "load_scenario(42)": "import swarmpc; swarmpc.load_scenario(42)",
        "simulate('x')": "import swarmpc; swarmpc.simulate('x')",
        "write_run(log, '')": (
            f"import swarmpc; log = swarmpc.simulate(swarmpc.load_scenario({SCENARIO!r}, "
            "['simulation.steps=2'])); swarmpc.write_run(log, '', figures=False)"
        ),
    }.items():  # fmt: skip
        wrapped = _API_WRAPPER.replace("CODE", code)
        _run(tally, box, f"API {label}", [sys.executable, "-c", wrapped], (2,))


# An API call whose refusal (TypeError or SwarmpcError) is exit 2, anything else a traceback.
_API_WRAPPER = """
import sys
from swarmpc.errors import SwarmpcError
try:
    CODE
except (TypeError, SwarmpcError) as error:
    print(error, file=sys.stderr)
    sys.exit(2)
"""


def inputs(tally: Tally, base: Path) -> None:
    """Finding 8: huge angles, a time step beyond the look-ahead; validate and run alike."""
    for override in ("uav.uav1.heading_deg=1e300", "uav.uav1.heading_deg=1e17",
                     "reference.start_angle_deg=-1e20", "uav.uav1.heading_deg=inf",
                     "uav.uav1.heading_deg=nan", "uav.uav1.heading_deg=" + "9" * 5000,
                     "uav.uav1.heading_deg=true", "simulation.dt_s=1e-300",
                     "simulation.steps=" + "9" * 400):  # fmt: skip
        for command in ("validate", "run"):
            box = Sandbox(base, f"in-{len(os.listdir(base))}")
            extra = ("--out", box.out, *RUN_QUICK) if command == "run" else ()
            _run(tally, box, f"{command} {override[:60]}",
                 _swarmpc(command, SCENARIO, *extra, "--set", override), (2,))  # fmt: skip
    box = Sandbox(base, "dt100")
    _run(tally, box, "validate dt_s=100",
         _swarmpc("validate", SCENARIO, "--set", "simulation.dt_s=100"), (0,))
    box = Sandbox(base, "dt100-run")
    _run(tally, box, "run dt_s=100",
         _swarmpc("run", SCENARIO, "--out", box.out, "--set", "simulation.dt_s=100", *RUN_QUICK),
         (0, 3))  # fmt: skip


def planning(tally: Tally, base: Path) -> None:
    """Finding 6: a grid beyond the cap, and 59 049 cases named in linear time."""
    box = Sandbox(base, "cap")
    grid = "".join(f'"uav.uav1.x{k}" = [1, 2, 3, 4]\n' for k in range(20))
    sweep = box.cwd / "s.toml"
    sweep.write_text(f'scenario = "{SCENARIO}"\nseeds = 1\n[grid]\n{grid}')
    _run(tally, box, "sweep of 4^20 cases", _swarmpc("sweep", sweep, "--out", box.out), (2,))
    sweep.unlink()
    if QUICK_MODE:
        return
    box = Sandbox(base, "names")
    grid = "".join(f'"solver.a_long_parameter_name_{k}" = [1, 2, 3]\n' for k in range(10))
    sweep = box.root / "outside" / "s.toml"
    sweep.write_text(f'scenario = "{SCENARIO}"\nseeds = 1\n[grid]\n{grid}')
    code = (
        "import sys; from swarmpc.report.sweep import load_sweep\n"
        f"s = load_sweep({str(sweep)!r}); n = len({{c.name for c in s.cases}})\n"
        "sys.exit(0 if n == 3 ** 10 else 5)"
    )
    _run(tally, box, "59049 cases planned", [sys.executable, "-c", code], (0,))


def sweep_files(tally: Tally, base: Path) -> None:
    """Finding 5 for ``sweep``: hostile sweep files and scenarios, refused before any run."""
    spoil: dict[str, Callable[[Path], None]] = {
        "sweep file is a FIFO": lambda f: os.mkfifo(f),
        "sweep file -> /dev/zero": lambda f: f.symlink_to("/dev/zero"),
        "sweep file is a folder": lambda f: f.mkdir(),
        "binary sweep file": lambda f: f.write_bytes(b"\0\xff" * 1000),
        "deep sweep file": lambda f: f.write_text("x = " + "[" * 100_000 + "]" * 100_000),
        "5000-digit seeds": lambda f: f.write_text(
            f'scenario = "{SCENARIO}"\nseeds = {"9" * 5000}\n'),
        "seeds beyond the run cap": lambda f: f.write_text(
            f'scenario = "{SCENARIO}"\nseeds = 100000\n[grid]\n"solver.population" = '
            f"{list(range(6, 26))}\n"),
        "scenario is a FIFO": lambda f: (os.mkfifo(f.with_name("fifo.toml")), f.write_text(
            'scenario = "fifo.toml"\nseeds = 1\n')),
        "scenario -> /dev/zero": lambda f: (f.with_name("zero.toml").symlink_to("/dev/zero"),
                                            f.write_text('scenario = "zero.toml"\nseeds = 1\n')),
        "case name with a slash": lambda f: f.write_text(
            f'scenario = "{SCENARIO}"\nseeds = 1\n[[case]]\nname = "../x"\n'),
        "sweep name with a newline": lambda f: f.write_text(
            f'scenario = "{SCENARIO}"\nseeds = 1\nname = "a\\nb"\n'),
    }  # fmt: skip
    for label, make in spoil.items():
        box = Sandbox(base, f"sf-{len(os.listdir(base))}")
        make(box.cwd / "s.toml")
        _run(tally, box, label, _swarmpc("sweep", box.cwd / "s.toml", "--out", box.out), (2,))
    template = _run_folder(base)
    for label, setup in {
        "--out is a run folder": lambda o: shutil.copytree(template, o),
        "--out inside a run folder": lambda o: shutil.copytree(template, o.parent / "r"),
        "--out is a file": lambda o: o.write_text("mine\n"),
        "--out holds a user's file": lambda o: (o.mkdir(), (o / "mine.txt").write_text("x")),
    }.items():  # fmt: skip
        box = Sandbox(base, f"so-{len(os.listdir(base))}")
        setup(box.out)
        out = box.out.parent / "r" / "inner" if "inside" in label else box.out
        sweep = box.root / "outside" / "s.toml"
        sweep.write_text(f'scenario = "{SCENARIO}"\nseeds = 1\n{QUICK_SET}')
        if "inside" in label:  # the run folder beside out is the thing that must not change
            shutil.rmtree(box.out, ignore_errors=True)
            box.out = out
        _run(tally, box, f"sweep {label}", _swarmpc("sweep", sweep, "--out", out), (2,))


def _sweep_box(base: Path, name: str, body: str) -> tuple[Sandbox, Path]:
    box = Sandbox(base, name)
    sweep = box.root / "outside" / "s.toml"
    sweep.write_text(body)
    return box, sweep


def sweeps(tally: Tally, base: Path) -> None:
    """Findings 1, 3, 4, 7: hostile names, two sweeps at once, changed set-ups, faults."""
    box, sweep = _sweep_box(
        base, "names-outside",
        f'scenario = "{SCENARIO}"\nseeds = 1\n{QUICK_SET}[grid]\n'
        '"solver.population" = [6]\n"x/../../../outside/victim\\nq" = ["../../a", "b/c"]\n',
    )  # fmt: skip
    _run(tally, box, "grid keys with / .. and newline", _swarmpc("sweep", sweep, "--out", box.out,
         "--workers", "1"), (0, 4))  # fmt: skip
    box, sweep = _sweep_box(base, "linked", f'scenario = "{SCENARIO}"\nseeds = 1\n{QUICK_SET}')
    (box.out / "runs").mkdir(parents=True)
    (box.out / ".swarmpc-output").write_text('{"kind": "sweep", "version": "0"}\n')
    (box.out / "runs" / "base-s0").symlink_to(box.root / "outside" / "victim")
    _run(tally, box, "run folder linked outside",
         _swarmpc("sweep", sweep, "--out", box.out, "--workers", "1"), (4,))
    # Two sweeps at once: the second must be refused while the first runs.
    box, sweep = _sweep_box(
        base, "two", f'scenario = "{SCENARIO}"\nseeds = 2\n[set]\nsimulation.steps = 80\n'
    )
    other = box.root / "outside" / "other.toml"
    other.write_text(f'scenario = "{SCENARIO}"\nseeds = 2\n{QUICK_SET}')
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in sys.path if p)}
    first = subprocess.Popen(_swarmpc("sweep", sweep, "--out", box.out, "--workers", "1"),
                             env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                             text=True, preexec_fn=_limit)  # fmt: skip
    deadline = time.monotonic() + 60
    while not (box.out / ".swarmpc-output").is_file() and time.monotonic() < deadline:
        time.sleep(0.05)
    _run(tally, box, "a second sweep into a folder in use",
         _swarmpc("sweep", other, "--out", box.out, "--workers", "1"), (2,))
    try:
        _, err = first.communicate(timeout=TIMEOUT_S * 2)
        tally.tried += 1
        _judge(tally, "the first of two sweeps", first.returncode, err, (0,))
    except subprocess.TimeoutExpired:
        first.kill()
        tally.hangs += 1
    tally.lost += _check_sweep(box.out, tally, "two sweeps")
    # A resume after the scenario file changed, then --force; then spoilt summaries.
    box, sweep = _sweep_box(base, "resume", f'scenario = "my.toml"\nseeds = 2\n{QUICK_SET}')
    scenario = box.root / "outside" / "my.toml"
    shutil.copy(_shipped(SCENARIO), scenario)
    _run(tally, box, "sweep", _swarmpc("sweep", sweep, "--out", box.out, "--workers", "1"), (0,))
    scenario.write_text(scenario.read_text().replace("dt_s = 0.5", "dt_s = 0.25"))
    _run(tally, box, "resume after the scenario changed",
         _swarmpc("sweep", sweep, "--out", box.out, "--workers", "1"), (2,))
    _run(tally, box, "resume --force",
         _swarmpc("sweep", sweep, "--out", box.out, "--workers", "1", "--force"), (0,))
    for folder in sorted((box.out / "runs").iterdir()):
        if json.loads((folder / "summary.json").read_text()).get("dt_s") != 0.25:
            tally.lost += 1
            tally.problems.append(f"resume --force: {folder.name} is of the old set-up")
    runs = sorted((box.out / "runs").iterdir())
    (runs[0] / "summary.json").write_text('{"tracking": ')
    (runs[1] / "summary.json").write_text("[]")
    _run(tally, box, "resume over spoilt summaries",
         _swarmpc("sweep", sweep, "--out", box.out, "--workers", "1"), (0,))
    box, sweep = _sweep_box(
        base, "all-fail", f'scenario = "{SCENARIO}"\nseeds = 2\n{QUICK_SET}solver.algorithm = "x"\n'
    )
    _run(tally, box, "every run fails", _swarmpc("sweep", sweep, "--out", box.out), (4,))
    for sig, expect in ((signal.SIGKILL, (0,)), (signal.SIGTERM, (143,))):
        body = f'scenario = "{SCENARIO}"\nseeds = 4\n[set]\nsimulation.steps = 400\n'
        box, sweep = _sweep_box(base, f"sig{int(sig)}", body)
        _run(tally, box, f"sweep stopped by {sig.name}",
             _swarmpc("sweep", sweep, "--out", box.out, "--workers", "2"), expect,
             stop=(15.0, int(sig)))  # fmt: skip


def _shipped(name: str) -> Path:
    from swarmpc.config.catalog import resolve_scenario_path

    return Path(resolve_scenario_path(name))


GROUPS: dict[str, Callable[[Tally, Path], None]] = {
    "folders": folders, "readers": readers, "inputs": inputs, "planning": planning,
    "sweep_files": sweep_files, "sweeps": sweeps,
}  # fmt: skip
QUICK = ("folders", "readers", "planning")
QUICK_MODE = False  # --quick: a few trials of each of those groups (about a minute)


def main(argv: Sequence[str] | None = None) -> Tally:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="the trials that simulate nothing")
    parser.add_argument("--only", choices=tuple(GROUPS), action="append", help="these groups")
    parser.add_argument("-v", "--verbose", action="store_true", help="list every problem")
    args = parser.parse_args(argv)
    global QUICK_MODE
    QUICK_MODE = args.quick
    groups = args.only or (QUICK if args.quick else tuple(GROUPS))
    tally = Tally()
    with tempfile.TemporaryDirectory(prefix="swarmpc-hostile-") as tmp:
        for name in groups:
            GROUPS[name](tally, Path(tmp))
    print(tally.line())
    if tally.unexpected:
        print(f"{len(tally.unexpected)} unexpected exit codes:")
    for line in (tally.problems + tally.unexpected) if args.verbose else tally.unexpected:
        print(f"  {line}")
    return tally


if __name__ == "__main__":
    result = main()
    bad = result.tracebacks + result.hangs + result.outside + result.lost
    sys.exit(1 if bad or result.unexpected else 0)
