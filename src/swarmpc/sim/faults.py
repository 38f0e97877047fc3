"""Seeded network faults (docs/networking.md): message loss, delay with jitter, agent crashes.

Every draw comes from its own generator keyed by ``[seed, purpose, receiver, step, sender,
seq]`` (names through :func:`~swarmpc.control.agent.agent_key`), so whether a message is lost or how
long it is delayed depends only on what the message is, never on the order in which messages
happen to be handled: a faulty run is reproducible.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from swarmpc.config.load import Scenario
from swarmpc.control.agent import agent_key

__all__ = ["FaultModel", "Outage"]

# Purpose keys of the fault streams (distinct from anything else keyed by the seed).
_LOSS, _DELAY = 0x4C4F5353, 0x44454C59


@dataclass(frozen=True)
class Outage:
    """UAV ``uav``'s agent is down from step ``down`` until step ``up`` (None: to the end)."""

    uav: str
    down: int
    up: int | None

    def covers(self, step: int) -> bool:
        return self.down <= step and (self.up is None or step < self.up)


class FaultModel:
    """The ``[network]`` faults of one scenario.

    Parameters
    ----------
    scenario
        A validated scenario; its ``network`` table and master seed are used.
    """

    def __init__(self, scenario: Scenario) -> None:
        net = scenario.network
        dt = scenario.simulation.dt_s
        self.seed = scenario.simulation.seed
        self.loss = net.loss
        self.delay_s = net.delay_ms / 1000.0
        self.jitter_s = net.jitter_ms / 1000.0
        # A crash at at_s takes effect at the first step that starts at or after it.
        self.outages = tuple(
            Outage(
                c.uav,
                math.ceil(c.at_s / dt - 1e-9),
                None if c.restart_s is None else math.ceil(c.restart_s / dt - 1e-9),
            )
            for c in net.crash
        )

    def _rng(
        self, purpose: int, receiver: str, step: int, sender: str, seq: int
    ) -> np.random.Generator:
        key = [self.seed, purpose, agent_key(receiver), step, agent_key(sender), seq]
        return np.random.default_rng(key)

    def lost(self, receiver: str, sender: str, step: int, seq: int) -> bool:
        """Whether message number ``seq`` of ``sender`` to ``receiver`` at ``step`` is lost."""
        if self.loss <= 0.0:
            return False
        return bool(self._rng(_LOSS, receiver, step, sender, seq).random() < self.loss)

    def delay(self, receiver: str, sender: str, step: int, seq: int) -> float:
        """Delay (s) of that message: ``delay + U(-jitter, jitter)``, at least 0."""
        if self.delay_s <= 0.0 and self.jitter_s <= 0.0:
            return 0.0
        jitter = self._rng(_DELAY, receiver, step, sender, seq).uniform(-1.0, 1.0) * self.jitter_s
        return max(0.0, self.delay_s + jitter)

    def down(self, uav: str, step: int) -> bool:
        """Whether ``uav``'s agent is crashed at ``step``."""
        return any(o.uav == uav and o.covers(step) for o in self.outages)

    def crashes_at(self, step: int) -> list[str]:
        """UAVs whose agent crashes at ``step``."""
        return [o.uav for o in self.outages if o.down == step]

    def restarts_at(self, step: int) -> list[str]:
        """UAVs whose agent restarts at ``step``."""
        return [o.uav for o in self.outages if o.up == step]
