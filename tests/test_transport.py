"""In-process transport: message accounting, seeded loss, crashes, and [network] validation."""

import copy

import numpy as np
import pytest

from swarmpc.cli import main
from swarmpc.config.load import parse_scenario
from swarmpc.errors import ScenarioError
from swarmpc.sim.build import build_setup
from swarmpc.sim.loop import simulate
from swarmpc.sim.transport import InProcessTransport
from test_sim import _base, _trajectory_without_timing

LINKS3 = [["u0", "u1"], ["u1", "u2"]]


def _data(steps=16, **network):
    data = _base(3, LINKS3, steps=steps)
    if network:
        data["network"] = network
    return data


def test_counts_are_consistent_without_faults():
    # A sense range shorter than any distance: messages travel on the links alone.
    data = _data()
    data["safety"] = {"min_separation_m": 100.0, "sense_range_m": 1.0}
    log = simulate(parse_scenario(data))
    net = log.network
    neighbours = {"u0": 1, "u1": 2, "u2": 1}
    per = net["per_uav"]
    # Every published plan payload reaches each neighbour once.
    assert sum(per[n]["sent"] * neighbours[n] for n in per) == net["total"]["received"]
    assert net["total"]["lost"] == 0 and net["total"]["late_controls"] == 0
    for k, name in enumerate(log.names):
        # The first message and the one after every solve (but the last step's) carry a new plan.
        assert per[name]["new_plans"] == 1 + int(log.solved[:-1, k].sum())
        assert per[name]["sent_bytes"] > 100 * per[name]["sent"]


def test_uavs_within_the_sense_range_hear_each_other_directly():
    # u0 and u2 are not linked (chain u0-u1-u2): with a relay delay, a relayed message is a step
    # old, a heard one is current. Within the sense range u0 holds u2's message of this step.
    data = _data(steps=3)
    data["communication"]["relay_delay_steps"] = 1
    data["safety"] = {"min_separation_m": 100.0}  # (no separation: no sense-range broadcast)
    setup = build_setup(parse_scenario(data))
    transport = InProcessTransport(setup, parse_scenario(data))
    transport.step(0, setup.initial_states)
    assert transport.agents["u0"].buffer.newest["u2"].step == 0
    data["safety"] = {"min_separation_m": 100.0, "sense_range_m": 1.0}
    far = InProcessTransport(build_setup(parse_scenario(data)), parse_scenario(data))
    far.step(0, setup.initial_states)
    assert "u2" not in far.agents["u0"].buffer.newest  # still on its way through u1
    # Every UAV hears the others' own messages in the first round: more receptions than links.
    data = _data()
    data["safety"] = {"min_separation_m": 100.0}
    log = simulate(parse_scenario(data))
    per = log.network["per_uav"]
    links = {"u0": 1, "u1": 2, "u2": 1}
    assert log.network["total"]["received"] > sum(per[n]["sent"] * links[n] for n in per)


def test_triggering_saves_new_plan_messages():
    data = _data(steps=40)
    data["trigger"] = {"enabled": True, "rule": "E1 | E2 | E7", "tracking_m": 50.0}
    log = simulate(parse_scenario(data))
    per = log.network["per_uav"]
    assert sum(p["new_plans"] for p in per.values()) < 40 * 3
    assert sum(p["new_plans"] for p in per.values()) == 3 + int(log.solved[:-1].sum())


def test_seeded_loss_is_reproducible_and_changes_the_run():
    clean = _trajectory_without_timing(simulate(parse_scenario(_data())))
    a = simulate(parse_scenario(_data(loss=0.5)))
    b = simulate(parse_scenario(_data(loss=0.5)))
    assert _trajectory_without_timing(a) == _trajectory_without_timing(b)
    assert _trajectory_without_timing(a) != clean
    total = a.network["total"]
    assert 0.3 < total["lost"] / (total["lost"] + total["received"]) < 0.7
    assert np.all(np.isfinite(a.states))


def test_crashed_agent_flies_its_last_plan_then_rejoins():
    data = _data(steps=40, crash=[{"uav": "u1", "at_s": 5.0, "restart_s": 12.0}])
    log = simulate(parse_scenario(data))
    k = log.names.index("u1")
    down = np.flatnonzero(log.late[:, k] == 2)
    assert down.tolist() == list(range(10, 24))
    assert not log.solved[10:24, k].any()
    # The plan of the last solve (step 9, H = 10) runs out at step 19: then the input is held.
    assert np.all(log.controls[19:24, k] == log.controls[18, k])
    assert log.solved[24, k]  # the new agent has no plan: it solves at once
    assert np.all(np.isfinite(log.states))


@pytest.mark.parametrize(
    ("network", "field"),
    [
        ({"loss": 1.5}, "network.loss"),
        ({"deadline_ms": 0}, "network.deadline_ms"),
        ({"stale_steps": -1}, "network.stale_steps"),
        ({"crash": [{"uav": "nobody", "at_s": 1.0}]}, "network.crash[0].uav"),
        ({"crash": [{"uav": "u0", "at_s": 4.0, "restart_s": 2.0}]}, "network.crash[0].restart_s"),
        ({"crash": [{"uav": "u0", "at_s": 99.0}]}, "network.crash[0].at_s"),
        ({"crash": [{"uav": "u0", "at": 1.0}]}, "network.crash[0].at"),
        ({"los": 0.1}, "network.los"),
    ],
)
def test_bad_network_tables_name_the_field(network, field):
    with pytest.raises(ScenarioError) as info:
        parse_scenario(_data(**network))
    assert info.value.field == field


def test_cli_rejects_faults_it_cannot_model_in_process(tmp_path, capsys):
    import tomli_w

    path = tmp_path / "s.toml"
    path.write_text(tomli_w.dumps(_data(delay_ms=50.0)))
    assert main(["run", str(path), "--out", str(tmp_path / "o"), "--no-figures", "-q"]) == 2
    err = capsys.readouterr().err
    assert "network.delay_ms" in err and "zenoh" in err and "Traceback" not in err
    assert not (tmp_path / "o").exists()
    bad = copy.deepcopy(_data(loss=2))
    path.write_text(tomli_w.dumps(bad))
    assert main(["validate", str(path)]) == 2
    assert "network.loss" in capsys.readouterr().err


def test_network_table_round_trips_and_is_omitted_when_default():
    import tomllib

    from swarmpc.config.load import dump_scenario

    plain = parse_scenario(_data())
    assert "[network]" not in dump_scenario(plain)
    crash = [{"uav": "u1", "at_s": 2.0}, {"uav": "u0", "at_s": 4.0, "restart_s": 6.0}]
    faulty = parse_scenario(_data(loss=0.25, stale_steps=3, crash=crash))
    text = dump_scenario(faulty)
    assert parse_scenario(tomllib.loads(text)) == faulty
    assert faulty.network.crash[0].restart_s is None and faulty.network.stale_steps == 3


def test_a_uav_cannot_crash_again_before_it_restarted():
    crash = [{"uav": "u1", "at_s": 2.0, "restart_s": 5.0}, {"uav": "u1", "at_s": 4.0}]
    with pytest.raises(ScenarioError, match="previous crash ends"):
        parse_scenario(_data(crash=crash))


@pytest.mark.parametrize(
    ("flags", "named"),
    [
        (["--listen", "tcp/127.0.0.1:7447"], "--listen"),
        (["--external", "u0"], "--external"),
        (["--transport", "zenoh", "--threads", "2"], "--threads"),
    ],
)
def test_cli_rejects_flags_that_do_not_apply(tmp_path, capsys, flags, named):
    args = ["run", "example1-circle-cgwo-v1", "--out", str(tmp_path / "o"), "-q", *flags]
    assert main(args) == 2
    assert named in capsys.readouterr().err and not (tmp_path / "o").exists()
