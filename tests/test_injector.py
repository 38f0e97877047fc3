"""An attacker on the same machine cannot steer, stop or flood a networked run, nor learn its key.

One networked Example 1 run (``swarmpc run --transport zenoh`` in its own process group, with a
key file so the test knows the key) is attacked by ``tests/injector.py`` in its own process: it
joins the run's endpoint and publishes forged stops, controls, plans and states (1e308
numbers, the old unsigned format), a hello flood, replays of recorded payloads, oversized
payloads, and the payloads of a second run with its own key. The trajectory must be
bit-identical to the clean (in-process) run, every forgery counted under its reason, the exit
code 0 with one WARNING naming the refusals, and no agent stopped. While the run goes on, the
test reads every process's command line and environment and the agents' logs for the key.
Everything is loopback, bounded in count and time, and killed in the teardown.
"""

import csv
import io
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from signals import kill_groups

pytest.importorskip("zenoh", reason="the networked transport needs eclipse-zenoh")

from swarmpc.config.catalog import resolve_scenario_path
from swarmpc.config.load import load_scenario
from swarmpc.io.write import run_files
from swarmpc.sim.auth import new_key
from swarmpc.sim.loop import simulate
from swarmpc.sim.world import free_port

HERE = Path(__file__).resolve().parent
SRC = str(HERE.parent / "src")
SCENARIO = "example1-circle-cgwo-v1"
STEPS = 1500  # some seconds: the injector must connect and replay while the run lasts
# Which processes of the run receive a payload on each key expression (Example 1: a chain).
NEIGHBOURS = {"uav1": 1, "uav2": 2, "uav3": 1}


def _receivers(key_expr):
    parts = key_expr.split("/")
    if parts[1] != "t1":
        return 0
    kind = parts[2]
    if kind == "stop" or (kind == "hello" and parts[3] == "world"):
        return 3  # every agent
    if kind == "hello":
        return NEIGHBOURS[parts[3]]  # an agent hears the hellos of its neighbours
    if kind == "plan":
        return NEIGHBOURS[parts[3]]
    return 1  # state/<uav>: that agent; control/<uav>: the world


def _children(pid):
    try:
        return [int(p) for p in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]
    except OSError:
        return []


def _descendants(pid):
    out = []
    for child in _children(pid):
        out += [child, *_descendants(child)]
    return out


def _read(path):
    try:
        return Path(path).read_bytes()
    except OSError:
        return b""


def _leaks(blob, key):
    return [form for form in (key, key.hex().encode(), key.hex().upper().encode()) if form in blob]


def _rows(text):
    rows = list(csv.DictReader(io.StringIO(text)))
    for r in rows:
        r.pop("solve_time_s")
    return rows


@pytest.fixture(scope="module")
def attacked(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("attacked")
    key = new_key()
    key_file = tmp / "run.key"
    key_file.write_text(key.hex() + "\n")
    key_file.chmod(0o600)
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    out = tmp / "out"
    env = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
    world_cmd = [sys.executable, "-m", "swarmpc", "-q", "run", SCENARIO, "--out", str(out)]
    world_cmd += ["--no-figures", "--transport", "zenoh", "--listen", endpoint, "--run", "t1"]
    world_cmd += ["--key-file", str(key_file), "--set", f"simulation.steps={STEPS}"]
    world_cmd += ["--set", "network.deadline_ms=20000"]  # a loaded machine must not be late
    report = tmp / "injector.json"
    inject_cmd = [sys.executable, str(HERE / "injector.py"), "--connect", endpoint]
    inject_cmd += ["--run", "t1", "--report", str(report), "--max-seconds", "40"]
    procs = []
    seen = {"argv": b"", "environ": b"", "logs": b"", "pids": set(), "agents": 0}
    try:
        world = subprocess.Popen(
            world_cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env,
            start_new_session=True,
        )  # fmt: skip
        procs.append(world)
        injector = subprocess.Popen(
            inject_cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env,
            start_new_session=True,
        )  # fmt: skip
        procs.append(injector)
        end = time.monotonic() + 120  # about 15 s on an idle machine
        while world.poll() is None and time.monotonic() < end:
            agents = _descendants(world.pid)  # the launcher and the agents forked from it
            seen["agents"] = max(seen["agents"], len(agents) - 1)
            for pid in [world.pid, *agents]:
                seen["pids"].add(pid)
                argv = _read(f"/proc/{pid}/cmdline")
                seen["argv"] += argv
                for arg in argv.split(b"\0"):
                    if arg.endswith(b"scenario.toml"):  # the world's folder of agent files
                        for path in Path(os.fsdecode(arg)).parent.glob("*"):
                            seen["logs"] += _read(path)
                seen["environ"] += _read(f"/proc/{pid}/environ")
                for fd in ("1", "2"):
                    try:
                        target = os.readlink(f"/proc/{pid}/fd/{fd}")
                    except OSError:
                        continue
                    if target.startswith("/") and os.path.isfile(target):
                        seen["logs"] += _read(target)  # the agents' log files ...
                        for path in Path(target).parent.glob("*"):  # ... and their folder's
                            if path.is_file() and str(path) != target:
                                seen["logs"] += _read(path)
            time.sleep(0.25)
        stdout, stderr = world.communicate(timeout=max(1.0, end - time.monotonic()))
        injector.wait(timeout=30)
        inj_err = injector.stderr.read().decode(errors="replace")
    finally:
        kill_groups(procs)
    assert injector.returncode == 0, inj_err
    return {
        "key": key,
        "out": out,
        "code": world.returncode,
        "stdout": stdout,
        "stderr": stderr,
        "report": json.loads(report.read_text()),
        "seen": seen,
    }


def test_the_attacked_run_is_bit_identical_to_the_clean_run(attacked):
    assert attacked["code"] == 0, attacked["stderr"].decode()
    scenario = load_scenario(
        resolve_scenario_path(SCENARIO),
        [f"simulation.steps={STEPS}", "network.deadline_ms=20000"],
    )
    clean = _rows(run_files(simulate(scenario))["trajectory.csv"])
    got = _rows((attacked["out"] / "trajectory.csv").read_text())
    assert got == clean  # every column but solve_time_s, every step, as the same text


def test_every_forgery_is_counted_under_its_reason_and_no_agent_stopped(attacked):
    summary = json.loads((attacked["out"] / "summary.json").read_text())
    net = summary["network"]
    expected: dict[str, int] = {}
    for key_expr, reason, count in attacked["report"]["sent"]:
        if _receivers(key_expr):
            expected[reason] = expected.get(reason, 0) + count * _receivers(key_expr)
    assert attacked["report"]["replays"] > 50
    assert set(expected) == {"mac", "frame", "oversized", "replay", "run"}
    assert net["rejected_by_reason"] == expected
    assert net["events"] == [] and net["total"]["late_controls"] == 0
    assert net["world"]["control_received"] == 3 * STEPS  # every agent served every step
    assert net["world"]["clamped"] == 0
    rows = list(csv.DictReader((attacked["out"] / "trajectory.csv").open()))
    assert not [r for r in rows if r["triggers"] in ("down", "late")]


def test_exit_0_with_one_warning_naming_the_refusals(attacked):
    err = attacked["stderr"].decode()
    lines = [line for line in err.splitlines() if line.startswith("WARNING: network:")]
    assert len(lines) == 1, err
    for reason in ("mac", "frame", "oversized", "replay", "run"):
        assert f" {reason}" in lines[0]
    assert "Traceback" not in err


def test_the_key_is_in_no_file_argv_environment_or_log_of_the_run(attacked):
    key, seen = attacked["key"], attacked["seen"]
    assert seen["agents"] == 3 and len(seen["pids"]) >= 4
    assert b"--control-fd" in seen["argv"]  # the agents got it through a socket pair ...
    assert not _leaks(seen["argv"], key)  # ... not on their command line
    assert not _leaks(seen["environ"], key)
    assert not _leaks(seen["logs"], key)
    assert not _leaks(attacked["stdout"] + attacked["stderr"], key)
    files = [p for p in attacked["out"].rglob("*") if p.is_file()]
    assert files and not any(_leaks(p.read_bytes(), key) for p in files)

