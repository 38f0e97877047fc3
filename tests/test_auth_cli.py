"""The run key on the command line: key files, their mode, and the options around them."""

import pytest

from signals import kill_groups
from swarmpc.cli import main

KEY_HEX = bytes(range(32)).hex()


@pytest.fixture
def key_file(tmp_path):
    path = tmp_path / "run.key"
    path.write_text(KEY_HEX + "\n")
    path.chmod(0o600)
    return path


def _run(tmp_path, *flags):
    return ["run", "example1-circle-cgwo-v1", "--out", str(tmp_path / "o"), "-q", *flags]


@pytest.mark.parametrize("flag", ["--key-file", "--zenoh-config"])
def test_network_options_need_the_zenoh_transport(tmp_path, capsys, key_file, flag):
    assert main(_run(tmp_path, flag, str(key_file))) == 2
    err = capsys.readouterr().err
    assert f"{flag}: only with --transport zenoh" in err and not (tmp_path / "o").exists()


def test_hand_started_agents_need_a_key_file_and_the_world_says_how_to_make_one(
    tmp_path, capsys
):
    assert main(_run(tmp_path, "--transport", "zenoh", "--external", "uav3")) == 2
    err = capsys.readouterr().err
    assert "--external uav3" in err and "secrets.token_hex(32)" in err and "umask 077" in err
    assert "--key-file" in err and "Traceback" not in err and not (tmp_path / "o").exists()


def test_a_key_file_others_may_read_is_refused_by_the_world_and_the_agent(
    tmp_path, capsys, key_file
):
    key_file.chmod(0o644)
    assert main(_run(tmp_path, "--transport", "zenoh", "--key-file", str(key_file))) == 2
    err = capsys.readouterr().err
    assert "mode 0644, expected 0600" in err and "chmod 600" in err
    agent = ["agent", "example1-circle-cgwo-v1", "--uav", "uav1", "--connect", "tcp/127.0.0.1:9"]
    assert main([*agent, "--key-file", str(key_file)]) == 2
    assert "expected 0600" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_an_agent_needs_exactly_one_key_source(capsys, key_file):
    agent = ["agent", "example1-circle-cgwo-v1", "--uav", "uav1", "--connect", "tcp/127.0.0.1:9"]
    assert main(agent) == 2
    err = capsys.readouterr().err
    assert "--key-file" in err and "secrets.token_hex(32)" in err
    assert main([*agent, "--key-file", str(key_file), "--key-fd", "0"]) == 2
    assert "not both" in capsys.readouterr().err


def test_a_malformed_key_file_is_refused(tmp_path, capsys, key_file):
    key_file.write_text("not a key\n")
    assert main(_run(tmp_path, "--transport", "zenoh", "--key-file", str(key_file))) == 2
    assert "64 hex digits" in capsys.readouterr().err


def test_a_missing_zenoh_config_is_an_input_error(tmp_path, capsys):
    missing = tmp_path / "missing.json5"
    pytest.importorskip("zenoh")
    assert main(_run(tmp_path, "--transport", "zenoh", "--zenoh-config", str(missing))) == 2
    err = capsys.readouterr().err
    assert f"--zenoh-config {missing}" in err and "Traceback" not in err
    assert not (tmp_path / "o").exists()


def test_an_agent_started_by_hand_with_the_key_file_joins_the_run(tmp_path, key_file):
    """The world starts uav1 and uav2 itself; uav3's agent is started by hand (--key-file)."""
    import csv
    import io
    import os
    import subprocess
    import sys
    from pathlib import Path

    pytest.importorskip("zenoh")
    from swarmpc.config.catalog import resolve_scenario_path
    from swarmpc.config.load import load_scenario
    from swarmpc.io.write import run_files
    from swarmpc.sim.loop import simulate
    from swarmpc.sim.world import free_port

    src = str(Path(__file__).resolve().parents[1] / "src")
    env = {**os.environ, "PYTHONPATH": src + os.pathsep + os.environ.get("PYTHONPATH", "")}
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    sets = ["--set", "simulation.steps=10"]
    base = [sys.executable, "-m", "swarmpc", "-q"]
    world_cmd = [*base, "run", "example1-circle-cgwo-v1", "--out", str(tmp_path / "o"), *sets]
    world_cmd += ["--no-figures", "--transport", "zenoh", "--listen", endpoint, "--run", "h1"]
    world_cmd += ["--external", "uav3", "--key-file", str(key_file)]
    agent_cmd = [*base, "agent", "example1-circle-cgwo-v1", "--uav", "uav3", *sets]
    agent_cmd += ["--connect", endpoint, "--run", "h1", "--key-file", str(key_file)]
    procs = []
    try:
        for command in (world_cmd, agent_cmd):
            pipe = subprocess.PIPE
            proc = subprocess.Popen(
                command, stdout=pipe, stderr=pipe, env=env, start_new_session=True
            )
            procs.append(proc)
        _, err = procs[0].communicate(timeout=120)
        procs[1].wait(timeout=30)
    finally:
        kill_groups(procs)
    text = err.decode()
    assert procs[0].returncode == 0, text
    assert procs[1].returncode == 0, procs[1].stderr.read().decode()
    assert "agents started by hand: swarmpc agent SCENARIO --uav NAME" in text
    assert "WARNING: network" not in text and "unexpectedly" not in text
    scenario = load_scenario(resolve_scenario_path("example1-circle-cgwo-v1"), [sets[1]])

    def rows(csv_text):
        out = list(csv.DictReader(io.StringIO(csv_text)))
        for r in out:
            r.pop("solve_time_s")
        return out

    local = rows(run_files(simulate(scenario))["trajectory.csv"])
    assert rows((tmp_path / "o" / "trajectory.csv").read_text()) == local
