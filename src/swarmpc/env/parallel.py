"""A PettingZoo ``ParallelEnv`` on the closed loop, and swarmpc's controller as its policy.

One agent per UAV (the scenario's names). **Action**: ``[acceleration m/s², yaw rate rad/s]``
inside ``[limits]``. **Observation** (float64): the UAV's measured state ``[x, y, heading,
speed]`` (:data:`swarmpc.core.schema.STATE_NAMES`), the reference ``[x, y, heading]`` now, and
for each of its formation neighbours (in the order of ``AgentSpec.neighbours``, padded to the
largest neighbourhood) ``[held, x, y, heading, speed]``: 1 and the neighbour's state estimated
from the newest message the UAV holds, or zeros when it holds none. **Reward**: minus the UAV's
local cost J_i (the controller's own cost, with everything it knows) of holding its action over
the horizon, divided by the horizon: the stage cost of that action. **Termination**: every agent
terminates when some pair of UAVs comes closer than ``collision_m`` (default 30 m) or some UAV
is inside a no-fly zone; every agent is truncated at the scenario's last step.

:class:`DMPCPolicy` returns what swarmpc's controllers would apply (each UAV's own solve from
its own messages): driving the environment with it flies the same trajectory as ``swarmpc run``
for the same scenario and seed, bit for bit.
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from swarmpc.config.load import Scenario, load_scenario
from swarmpc.env.transport import EnvTransport
from swarmpc.sim.build import Setup
from swarmpc.sim.loop import SimulationLog, log_of
from swarmpc.sim.stepper import Stepper

__all__ = ["COLLISION_M", "DMPCPolicy", "SwarmParallelEnv"]

COLLISION_M = 30.0


class SwarmParallelEnv(ParallelEnv):
    """The formation as a PettingZoo parallel environment; see the module docstring.

    Parameters
    ----------
    scenario
        A :class:`~swarmpc.config.load.Scenario`, or a path or shipped name for
        :func:`~swarmpc.config.load.load_scenario` (with ``overrides``).
    overrides
        ``KEY=VALUE`` overrides when ``scenario`` is a path or name.
    collision_m
        Distance (m) below which two UAVs count as collided.
    """

    metadata: ClassVar[dict[str, Any]] = {"name": "swarmpc_formation_v0", "render_modes": []}

    def __init__(
        self,
        scenario: Scenario | str,
        overrides: tuple[str, ...] = (),
        collision_m: float = COLLISION_M,
    ) -> None:
        self.scenario = (
            scenario if isinstance(scenario, Scenario) else load_scenario(scenario, overrides)
        )
        self.collision_m = collision_m
        self.possible_agents = list(self.scenario.uav_names)
        self.agents: list[str] = []
        self.render_mode = None
        lim = self.scenario.limits
        low = np.array([lim.accel_mps2[0], lim.yaw_rate_radps[0]])
        high = np.array([lim.accel_mps2[1], lim.yaw_rate_radps[1]])
        self._action = spaces.Box(low, high, dtype=np.float64)
        links = self.scenario.communication.links
        degree = {n: 0 for n in self.possible_agents}
        for a, b in links:
            degree[a] += 1
            degree[b] += 1
        self.max_neighbours = max(degree.values())
        size = 7 + 5 * self.max_neighbours
        self._observation = spaces.Box(-np.inf, np.inf, (size,), dtype=np.float64)
        self.stepper: Stepper | None = None
        self.carrier: EnvTransport | None = None

    # --- spaces ----------------------------------------------------------------------------

    def observation_space(self, agent: str) -> spaces.Box:
        return self._observation

    def action_space(self, agent: str) -> spaces.Box:
        return self._action

    # --- life cycle ------------------------------------------------------------------------

    def _transport(self, setup: Setup, scenario: Scenario) -> EnvTransport:
        self.carrier = EnvTransport(setup, scenario)
        return self.carrier

    def reset(
        self, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, dict[str, Any]]]:
        """Start over (with master seed ``seed`` if given); observations and infos of step 0."""
        self.close()
        self.stepper = Stepper(self.scenario, self._transport)
        self.stepper.reset(seed)
        self.agents = list(self.possible_agents)
        return self._observe(), {a: {"step": 0} for a in self.agents}

    def close(self) -> None:
        if self.stepper is not None:
            self.stepper.close()

    def _observe(self) -> dict[str, np.ndarray]:
        assert self.stepper is not None and self.carrier is not None
        t = self.stepper.t
        states = self.stepper.measured
        live = {a.name: a for a in self.carrier.observe(t, states)}
        ref = self.stepper.setup.reference
        time_s = np.array([t * self.scenario.simulation.dt_s])
        reference = [*ref.position(time_s)[0], float(ref.heading(time_s)[0])]
        out = {}
        for k, name in enumerate(self.possible_agents):
            obs = np.zeros(self._observation.shape)
            obs[:4] = states[k]
            obs[4:7] = reference
            agent = live.get(name)
            if agent is not None:
                held = agent.neighbour_estimates(t)
                for j, nb in enumerate(agent.spec.neighbours):
                    if nb in held:
                        obs[7 + 5 * j] = 1.0
                        obs[8 + 5 * j : 12 + 5 * j] = held[nb][0]
            out[name] = obs
        return out

    def step(
        self, actions: dict[str, np.ndarray]
    ) -> tuple[dict[str, np.ndarray], dict[str, float], dict[str, bool], dict[str, bool],
               dict[str, dict[str, Any]]]:  # fmt: skip
        """Apply ``actions`` (agent → ``(2,)``) for one step."""
        assert self.stepper is not None and self.carrier is not None
        stepper, carrier = self.stepper, self.carrier
        t = stepper.t
        chosen = carrier.chosen
        given = np.array([np.asarray(actions[a], dtype=float) for a in self.possible_agents])
        lim = self.scenario.limits
        given[:, 0] = np.clip(given[:, 0], *lim.accel_mps2)
        given[:, 1] = np.clip(given[:, 1], *lim.yaw_rate_radps)
        if chosen is None or not np.array_equal(given, chosen.controls):
            carrier.actions = given
        rewards = self._rewards(t, given)
        stepper.step()
        done_all = stepper.done
        terminated = self._ended()
        observations = self._observe() if not done_all else self._final_observation()
        infos = {a: {"step": stepper.t} for a in self.agents}
        terminations = dict.fromkeys(self.agents, terminated)
        truncations = dict.fromkeys(self.agents, done_all and not terminated)
        if terminated or done_all:
            self.agents = []
        return observations, rewards, terminations, truncations, infos

    def _final_observation(self) -> dict[str, np.ndarray]:
        assert self.stepper is not None
        states = self.stepper.measured
        obs = {}
        for k, name in enumerate(self.possible_agents):
            o = np.zeros(self._observation.shape)
            o[:4] = states[k]
            obs[name] = o
        return obs

    def _rewards(self, t: int, actions: np.ndarray) -> dict[str, float]:
        assert self.carrier is not None
        h = self.scenario.mpc.horizon
        live = {a.name: a for a in self.carrier.live or []}
        out = {}
        for k, name in enumerate(self.possible_agents):
            agent = live.get(name)
            if agent is None:
                out[name] = 0.0
                continue
            x = np.concatenate((np.full(h, actions[k, 0]), np.full(h, actions[k, 1])))
            cost = float(agent.evaluate(t, x))
            out[name] = -cost / h if math.isfinite(cost) else -1e12
        return out

    def _ended(self) -> bool:
        assert self.stepper is not None
        p = self.stepper.states[self.stepper.t, :, :2]
        gap = np.linalg.norm(p[:, None] - p[None], axis=-1)
        np.fill_diagonal(gap, np.inf)
        if gap.min() < self.collision_m:
            return True
        now = self.stepper.t * self.scenario.simulation.dt_s  # where moving zones are
        for zone in self.scenario.no_fly_zones:
            if np.any(zone.signed_distance_m(p, now) > 0.0):  # inside a circle or a polygon
                return True
        return False

    def log(self) -> SimulationLog:
        """The :class:`~swarmpc.sim.loop.SimulationLog` of the steps run (to write as a run)."""
        assert self.stepper is not None
        return log_of(self.stepper)


class DMPCPolicy:
    """swarmpc's distributed MPC as a policy of :class:`SwarmParallelEnv`.

    ``policy(observations)`` returns, for every agent, the input its controller applies now:
    each UAV's controller triggers and solves its own local problem from its own messages (the
    knowledge the observation summarises), exactly as in ``swarmpc run``.
    """

    def __init__(self, env: SwarmParallelEnv) -> None:
        self.env = env

    def __call__(self, observations: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
        env = self.env
        assert env.stepper is not None and env.carrier is not None
        result = env.carrier.dmpc(env.stepper.t)
        return {a: result.controls[k].copy() for k, a in enumerate(env.possible_agents)}
