"""The in-process exchange of a step without faults, as array operations.

:func:`swarmpc.sim.transport.exchange` delivers every round's outbox to each receiver in Python:
with N UAVs that all hear of each other that is N² deliveries a step, most of them messages
the receiver already holds. Without faults and without relay delay, its outcome is fixed by the
graph alone: round 0 brings each UAV's own message to its hearers (its neighbours and the UAVs
within the sense range), and in round r ≥ 1 every UAV forwards to its neighbours the messages
that first reached it in round r − 1. :class:`Flood` runs those rounds on boolean matrices
(``known[v, s]``: v holds s's message of the step), counts the messages and bytes exactly as
``exchange`` counts them, and hands each agent what it holds at the end; when an agent holds
the step's message of every other UAV, it gets them as one shared table
(:class:`~swarmpc.control.held.SharedHeld`). ``tests/sim/test_flood.py`` checks it against
``exchange``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from swarmpc.control.agent import Agent
from swarmpc.control.held import SharedHeld
from swarmpc.control.messages import MessageCounts
from swarmpc.sim.payload import message_size, plan_payload_size

__all__ = ["Flood", "close_pairs"]


def close_pairs(xy: np.ndarray, sense_range: float) -> np.ndarray:
    """``(N, N)`` bool: the UAVs at ``xy (N, 2)`` m within ``sense_range`` m of each other
    (the diagonal False), by the test of :func:`~swarmpc.sim.transport.exchange`. One array
    pass; N = 1000 takes a few milliseconds."""
    gap = xy[:, None, :] - xy[None, :, :]
    out = np.hypot(gap[..., 0], gap[..., 1]) <= sense_range
    np.fill_diagonal(out, False)
    return out


class Flood:
    """The fault-free exchange of a fixed set of UAVs (``names`` sorted) and links."""

    def __init__(self, names: Sequence[str], neighbours: dict[str, tuple[str, ...]]) -> None:
        self.names = tuple(names)
        col = {n: k for k, n in enumerate(self.names)}
        n = len(self.names)
        # linked[v, u]: v is a neighbour of u (receives u's outbox after round 0).
        self.linked = np.zeros((n, n), dtype=bool)
        for u, name in enumerate(self.names):
            for nb in neighbours[name]:
                self.linked[col[nb], u] = True
        self.weights = self.linked.astype(np.int64)
        # Who v receives from, padded with n (a row of zeros).
        degree = int(self.linked.sum(axis=1).max()) if n else 0
        self.inbound = np.full((n, max(degree, 1)), n, dtype=np.int64)
        for v in range(n):
            row = np.flatnonzero(self.linked[v])
            self.inbound[v, : row.shape[0]] = row

    def applies(self, agents: Sequence[Agent]) -> bool:
        """Whether ``agents`` are these UAVs, in order, with no relay delay and nothing
        waiting to be forwarded."""
        return tuple(a.name for a in agents) == self.names and all(
            a.buffer.relay_delay_steps == 0 and a.buffer.idle for a in agents
        )

    def run(
        self,
        agents: Sequence[Agent],
        step: int,
        counters: dict[str, MessageCounts],
        sizes: dict[tuple[str, int], int],
        sense_range: float,
        run_name: str,
    ) -> None:
        """The exchange of ``step`` (as :func:`~swarmpc.sim.transport.exchange` without
        faults): every agent's outbox, the counters, and what each agent holds."""
        n = len(agents)
        own = []
        for a in agents:
            out = a.outbox(step, True)
            if len(out) != 1:  # pragma: no cover - applies() holds: nothing to forward
                raise RuntimeError(f"{a.name}: relayed messages outside the flood")
            own.append(out[0])
        if n == 0:
            return
        size = np.zeros(n, dtype=np.int64)
        for k, m in enumerate(own):
            key = (m.sender, m.step)
            if key not in sizes:
                sizes[key] = message_size(m)
            size[k] = sizes[key]
        head = np.array([plan_payload_size(run_name, s, step, []) for s in self.names])
        heard = self.linked.copy()  # heard[v, s]: v receives s's own message in round 0
        if sense_range > 0.0:
            heard |= close_pairs(np.array([a.state[:2] for a in agents]), sense_range)
        np.fill_diagonal(heard, False)
        # Round 0: every UAV sends its own message to its hearers.
        sent = np.ones(n, dtype=np.int64)
        sent_bytes = head + size
        received = heard.sum(axis=1)
        received_bytes = heard.astype(np.int64) @ sent_bytes
        known = heard.copy()
        new = heard
        padded = np.zeros((n + 1, n), dtype=bool)
        for _ in range(n):  # round r: each UAV forwards what first reached it in round r - 1
            count = new.sum(axis=1)
            active = count > 0
            if not active.any():
                break
            payload = np.where(active, head + new.astype(np.int64) @ size + count - 1, 0)
            sent += active
            sent_bytes += payload
            received += self.weights @ active
            received_bytes += self.weights @ payload
            padded[:n] = new
            new = padded[self.inbound].any(axis=1) & ~known
            np.fill_diagonal(new, False)
            known |= new
        for k, name in enumerate(self.names):
            c = counters[name]
            c.sent += int(sent[k])
            c.sent_bytes += int(sent_bytes[k])
            c.received += int(received[k])
            c.received_bytes += int(received_bytes[k])
        table = SharedHeld(own)
        everyone = known.sum(axis=1) == n - 1
        for k, a in enumerate(agents):
            if everyone[k]:
                a.hold(table.by_sender, table)
            else:
                a.hold({self.names[s]: own[s] for s in np.flatnonzero(known[k])})
