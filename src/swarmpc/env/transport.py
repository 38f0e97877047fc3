"""The transport of the environments: the in-process agents, with the inputs chosen outside.

Per step the environment has the agents measure and exchange their messages
(:meth:`EnvTransport.observe`), builds the observations from what they hold, and then either
lets them solve as usual (:meth:`EnvTransport.dmpc`, what :class:`~swarmpc.env.parallel.DMPCPolicy`
returns) or hands them the actions of an outside policy: each agent then holds its action as
its plan over the horizon (so its next messages tell the others so); an agent whose action is
its controller's own input keeps its solved plan. The stepper's
``carrier.step`` applies whichever was chosen.
"""

from __future__ import annotations

import numpy as np

from swarmpc.control.agent import Agent
from swarmpc.control.mpc import encode
from swarmpc.optimizers.base import OptimizeResult
from swarmpc.sim.transport import InProcessTransport, StepResult

__all__ = ["EnvTransport"]


class EnvTransport(InProcessTransport):
    """:class:`~swarmpc.sim.transport.InProcessTransport` split at the policy's decision."""

    name = "env"

    live: list[Agent] | None = None
    observed_step = -1
    chosen: StepResult | None = None
    actions: np.ndarray | None = None

    def observe(self, t: int, states: np.ndarray) -> list[Agent]:
        """Phases 1-2 of step ``t`` (once): measure and exchange."""
        if self.observed_step != t:
            self.live = self.prepare(t, states)
            self.observed_step, self.chosen, self.actions = t, None, None
        assert self.live is not None
        return self.live

    def dmpc(self, t: int) -> StepResult:
        """Phases 3-5 as the controllers do them (once per step): their solve and inputs."""
        if self.chosen is None:
            assert self.live is not None and self.observed_step == t
            self.chosen = self.finish(t, self.live)
        return self.chosen

    def held(self, t: int, actions: np.ndarray) -> StepResult:
        """Step ``t`` with the outside ``actions (A, 2)``: every agent holds its action."""
        out = StepResult.empty(len(self.names))
        assert self.live is not None and self.observed_step == t
        h, block = self.setup.horizon, self.setup.specs[self.names[0]].block_steps
        chosen = self.chosen
        for agent in self.live:
            k = self.col[agent.name]
            if chosen is not None and np.array_equal(actions[k], chosen.controls[k]):
                # Its controller's own input: it keeps its solved plan and its solve records.
                for name in ("solved", "cost", "solve_time_s", "evaluations", "trigger_bits"):
                    getattr(out, name)[k] = getattr(chosen, name)[k]
                continue
            x = encode(np.tile(actions[k], (h, 1)), block)
            agent.adopt(t, OptimizeResult(x=x, cost=np.nan, evaluations=0,
                                          trace=np.array([np.nan]), iterations=0,
                                          stop_reason="outside policy"))  # fmt: skip
        for name in sorted(self.names):
            out.controls[self.col[name]] = self.agents[name].next_control(t)
        return out

    def step(self, t: int, states: np.ndarray) -> StepResult:
        self.observe(t, states)
        if self.actions is not None:
            return self.held(t, self.actions)
        return self.dmpc(t)
