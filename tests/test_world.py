"""Networked runs over Zenoh on loopback: equivalence, faults, and the process life cycle.

Every process a test starts runs in its own session (process group) and is killed in the
teardown; every wait is bounded.
"""

import csv
import io
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from signals import kill_groups

zenoh = pytest.importorskip("zenoh", reason="the networked transport needs eclipse-zenoh")

from swarmpc.config.catalog import resolve_scenario_path  # noqa: E402
from swarmpc.config.load import load_scenario  # noqa: E402
from swarmpc.io.write import run_files  # noqa: E402
from swarmpc.sim.loop import simulate  # noqa: E402
from swarmpc.sim.world import free_port, run_networked  # noqa: E402
from swarmpc.sim.zenoh_transport import zenoh_config  # noqa: E402

SRC = str(Path(__file__).resolve().parents[1] / "src")


def _rows(log):
    rows = list(csv.DictReader(io.StringIO(run_files(log)["trajectory.csv"])))
    for r in rows:
        r.pop("solve_time_s")
    return rows


@pytest.mark.parametrize(
    ("name", "steps"), [("example1-circle-cgwo-v1", 20), ("example2-circle-case-a-v1", 30)]
)
def test_zenoh_run_is_identical_to_the_in_process_run(name, steps):
    scenario = load_scenario(resolve_scenario_path(name), [f"simulation.steps={steps}"])
    local = simulate(scenario)
    networked = run_networked(scenario)
    assert _rows(networked) == _rows(local)
    assert networked.kernel_threads == 1  # each agent solves on one kernel thread
    net = networked.network
    assert net["transport"] == "zenoh" and net["total"]["late_controls"] == 0
    assert net["world"]["control_received"] == steps * 3 and net["world"]["dropped"] == 0
    for k, per in enumerate(net["per_uav"].values()):
        assert per["sent"] >= steps and per["received"] >= steps and per["dropped"] == 0
        assert per["new_plans"] == 1 + int(local.solved[:-1, k].sum())


# --- processes started through the CLI -------------------------------------------------------


def _children(pid):
    try:
        text = Path(f"/proc/{pid}/task/{pid}/children").read_text()
    except OSError:
        return []
    return [int(p) for p in text.split()]


def _descendants(pid):
    out = []
    for child in _children(pid):
        out += [child, *_descendants(child)]
    return out


def _agents(pid):
    """The agent processes below ``pid`` by UAV: each writes its stderr to ``<uav>.log``."""
    out = {}
    for p in _descendants(pid):
        try:
            target = os.readlink(f"/proc/{p}/fd/2")
        except OSError:
            continue
        if target.endswith(".log") and not target.endswith("launcher.log"):
            out[Path(target).stem] = p
    return out


def _alive(pid):
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


class Watcher:
    """A test-side Zenoh peer that counts the control messages of a run."""

    def __init__(self, endpoint, run):
        self.steps = {}
        self.session = zenoh.open(zenoh_config(["tcp/127.0.0.1:0"], [endpoint]))
        self.sub = self.session.declare_subscriber(f"swarmpc/{run}/control/*", self._on)
        self.lock = threading.Lock()

    def _on(self, sample):
        data = bytes(sample.payload.to_bytes())  # header \n body MAC: read the body
        obj = json.loads(data[data.index(b"\n") + 1 : -32])
        with self.lock:
            self.steps[obj["uav"]] = max(self.steps.get(obj["uav"], -1), obj["step"])

    def wait_step(self, step, timeout):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            with self.lock:
                if self.steps and min(self.steps.values()) >= step:
                    return True
            time.sleep(0.05)
        return False

    def close(self):
        self.sub.undeclare()
        self.session.close()


@pytest.fixture
def world(tmp_path):
    """Start ``swarmpc run --transport zenoh`` in its own process group; kill it afterwards."""
    started = []

    def start(*extra, steps=400):
        port = free_port()
        endpoint = f"tcp/127.0.0.1:{port}"
        out = tmp_path / "out"
        command = [sys.executable, "-m", "swarmpc", "-q", "run", "example1-circle-cgwo-v1"]
        command += ["--out", str(out), "--no-figures", "--transport", "zenoh"]
        command += ["--listen", endpoint, "--run", "t1", "--set", f"simulation.steps={steps}"]
        env = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
        proc = subprocess.Popen(
            [*command, *extra],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            start_new_session=True,
            env=env,
        )
        started.append(proc)
        # Open the watcher once the world listens: a Zenoh session that connects too early
        # retries with a back-off, and a whole run now takes only seconds.
        end = time.monotonic() + 60
        while time.monotonic() < end and proc.poll() is None:
            try:
                socket.create_connection(("127.0.0.1", port), timeout=1).close()
                break
            except OSError:
                time.sleep(0.05)
        return proc, out, Watcher(endpoint, "t1")

    yield start
    kill_groups(started)


def test_sigint_stops_the_world_and_every_agent(world):
    proc, out, watcher = world()
    try:
        assert watcher.wait_step(3, timeout=90), "the run did not reach step 3"
        assert sorted(_agents(proc.pid)) == ["uav1", "uav2", "uav3"]
        agents = _descendants(proc.pid)  # the agents and the launcher they were forked from
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=20)
    finally:
        watcher.close()
    assert proc.returncode == 130
    assert b"Traceback" not in err and b"interrupted" in err
    end = time.monotonic() + 5
    while any(_alive(p) for p in agents) and time.monotonic() < end:
        time.sleep(0.05)
    assert not any(_alive(p) for p in agents)
    assert not out.exists() and list(out.parent.iterdir()) == []


def test_a_world_killed_outright_leaves_no_launcher_or_agent_behind(world):
    proc, _out, watcher = world()
    try:
        assert watcher.wait_step(2, timeout=90), "the run did not reach step 2"
        assert sorted(_agents(proc.pid)) == ["uav1", "uav2", "uav3"]
        below = _descendants(proc.pid)  # the launcher and its agents
        os.kill(proc.pid, signal.SIGKILL)  # no clean-up code of the world runs
        proc.wait(timeout=10)
    finally:
        watcher.close()
    end = time.monotonic() + 10  # the launcher sees end of file; the agents their parent go
    while any(_alive(p) for p in below) and time.monotonic() < end:
        time.sleep(0.05)
    assert not any(_alive(p) for p in below)


def test_an_agent_killed_mid_run_is_reported_and_the_run_completes(world):
    # 400 steps (some seconds now that agents fork from a warmed launcher): a shorter run can
    # end before the watcher's session has connected
    proc, out, watcher = world(steps=400)
    try:
        assert watcher.wait_step(5, timeout=90), "the run did not reach step 5"
        victim = _agents(proc.pid)["uav3"]
        os.kill(victim, signal.SIGKILL)
        _, err = proc.communicate(timeout=120)
    finally:
        watcher.close()
    assert proc.returncode == 0, err.decode()
    assert b"WARNING: " in err and b"agent uav3 exited unexpectedly" in err
    rows = list(csv.DictReader((out / "trajectory.csv").open()))
    down = [int(r["step"]) for r in rows if r["uav"] == "uav3" and r["triggers"] == "down"]
    assert down and down[-1] == 399
    assert all(r["solved"] == "0" for r in rows if r["triggers"] == "down")
    summary = json.loads((out / "summary.json").read_text())
    assert any("uav3" in e for e in summary["network"]["events"])


def test_faulty_networked_run_with_a_crash_and_restart_completes(tmp_path):
    overrides = [
        "simulation.steps=30",
        "network.loss=0.3",
        "network.delay_ms=20",
        "network.jitter_ms=10",
        "network.deadline_ms=600",
    ]
    scenario = load_scenario(resolve_scenario_path("example1-circle-cgwo-v1"), overrides)
    import dataclasses

    from swarmpc.config.schema import CrashConfig

    crash = CrashConfig(uav="uav3", at_s=4.0, restart_s=8.0)
    scenario = dataclasses.replace(
        scenario, network=dataclasses.replace(scenario.network, crash=(crash,))
    )
    log = run_networked(scenario)
    k = log.names.index("uav3")
    assert np.flatnonzero(log.late[:, k] == 2).tolist() == list(range(8, 16))
    assert log.solved[16:, k].any()  # the restarted agent rejoins
    assert np.all(np.isfinite(log.states))
    total = log.network["total"]
    assert total["lost"] > 0 and total["received"] > 0
    assert any("restarted" in e for e in log.network["events"])
