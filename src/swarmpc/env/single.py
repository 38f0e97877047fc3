"""A Gymnasium single-agent view of the formation: one UAV learns, the others fly swarmpc's
controller (:class:`~swarmpc.env.parallel.DMPCPolicy`).

Action, observation, reward and termination are those of the chosen UAV in
:class:`~swarmpc.env.parallel.SwarmParallelEnv`.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np

from swarmpc.config.load import Scenario
from swarmpc.env.parallel import DMPCPolicy, SwarmParallelEnv

__all__ = ["SingleUAVEnv"]


class SingleUAVEnv(gymnasium.Env):
    """One UAV of the formation as a Gymnasium environment.

    Parameters
    ----------
    scenario, overrides
        As for :class:`~swarmpc.env.parallel.SwarmParallelEnv`.
    uav
        The UAV the learner flies (default: the first).
    """

    metadata: dict[str, Any] = {"render_modes": []}  # noqa: RUF012 - gymnasium's own type

    def __init__(
        self, scenario: Scenario | str, overrides: tuple[str, ...] = (), uav: str | None = None
    ) -> None:
        self.swarm = SwarmParallelEnv(scenario, overrides)
        self.uav = uav or self.swarm.possible_agents[0]
        if self.uav not in self.swarm.possible_agents:
            from swarmpc.errors import SwarmpcError

            raise SwarmpcError(f"uav {self.uav!r}: not a UAV of the scenario")
        self.action_space = self.swarm.action_space(self.uav)
        self.observation_space = self.swarm.observation_space(self.uav)
        self.others = DMPCPolicy(self.swarm)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        observations, infos = self.swarm.reset(seed=seed, options=options)
        return observations[self.uav], infos[self.uav]

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        actions = self.others({})
        actions[self.uav] = np.asarray(action, dtype=np.float64)
        obs, rewards, terminations, truncations, infos = self.swarm.step(actions)
        return (obs[self.uav], float(rewards[self.uav]), bool(terminations[self.uav]),
                bool(truncations[self.uav]), infos[self.uav])  # fmt: skip

    def close(self) -> None:
        self.swarm.close()
