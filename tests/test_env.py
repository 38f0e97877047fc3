"""The learning environments: PettingZoo's parallel API and seed tests, Gymnasium's checker,
DMPCPolicy flying the CLI's trajectory bit for bit, outside actions held as plans, and the
termination on collision."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pettingzoo")

from gymnasium.utils.env_checker import check_env
from pettingzoo.test import parallel_api_test, parallel_seed_test

from swarmpc.config.load import load_scenario
from swarmpc.env import DMPCPolicy, SingleUAVEnv, SwarmParallelEnv
from swarmpc.sim.loop import simulate

QUICK = ("simulation.steps=16", "solver.population=8", "solver.iterations=4")


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("example1-circle-cgwo-v1", QUICK)


def test_parallel_api(scenario) -> None:
    parallel_api_test(SwarmParallelEnv(scenario), num_cycles=8)


def test_parallel_seed_determinism(scenario) -> None:
    parallel_seed_test(lambda: SwarmParallelEnv(scenario), num_cycles=4)


def test_single_agent_wrapper_passes_gymnasium_checks(scenario) -> None:
    env = SingleUAVEnv(scenario, uav="uav2")
    check_env(env, skip_render_check=True)
    obs, _ = env.reset(seed=3)
    assert env.observation_space.contains(obs)


def test_dmpc_policy_flies_the_cli_trajectory_bit_for_bit(scenario) -> None:
    env = SwarmParallelEnv(scenario)
    policy = DMPCPolicy(env)
    obs, _ = env.reset()
    total = 0.0
    while env.agents:
        obs, rewards, terminations, truncations, _ = env.step(policy(obs))
        total += sum(rewards.values())
    assert all(truncations.values()) and not any(terminations.values())
    log_, cli = env.log(), simulate(scenario)
    assert np.array_equal(log_.states, cli.states)
    assert np.array_equal(log_.controls, cli.controls)
    assert np.isfinite(total) and total < 0.0


def test_outside_actions_are_flown_and_observed(scenario) -> None:
    env = SwarmParallelEnv(scenario)
    obs, _ = env.reset(seed=1)
    assert obs["uav2"][7] == 1.0  # uav2 holds uav1's message: its state is in the observation
    assert np.allclose(obs["uav2"][8:12], obs["uav1"][:4])
    turn = {a: np.array([0.0, 0.1]) for a in env.agents}
    for _ in range(4):
        obs, rewards, *_ = env.step(turn)
    heading = env.log().states[:, 0, 2]
    assert np.allclose(np.diff(heading), 0.1 * 0.5)  # the prediction plant flies the action
    assert all(np.isfinite(r) for r in rewards.values())


def test_collision_terminates_every_agent(scenario) -> None:
    env = SwarmParallelEnv(scenario, collision_m=5000.0)  # the starts are 1300 m apart
    obs, _ = env.reset()
    _, _, terminations, truncations, _ = env.step(DMPCPolicy(env)(obs))
    assert all(terminations.values()) and not any(truncations.values())
    assert env.agents == []


def test_entering_a_moving_polygon_terminates_every_agent() -> None:
    # A triangle drifting west at 150 m/s from 2 km east of uav1 (at [0, 150], flying east at
    # 135 m/s): it reaches uav1 within 8 s while uav1 holds its course (zero actions).
    from swarmpc.config.dump import scenario_to_dict

    data = scenario_to_dict(load_scenario("example1-circle-cgwo-v1", QUICK))
    x, y = data["uav"][0]["position_m"]
    triangle = [[x + 2000, y - 300], [x + 2600, y], [x + 2000, y + 300]]

    def steps_to_end(zones: list) -> int:
        env = SwarmParallelEnv(load_scenario({**data, "no_fly_zone": zones}))
        env.reset()
        for step in range(16):
            _, _, terminations, _, _ = env.step({a: np.zeros(2) for a in env.agents})
            if any(terminations.values()):
                assert all(terminations.values()) and env.agents == []
                return step
        return 16

    moving = {"polygon_m": triangle, "velocity_mps": [-150.0, 0.0]}
    assert steps_to_end([moving]) < 16
    assert steps_to_end([{"polygon_m": triangle}]) == 16  # static, it is never reached
