"""How the agents of one step are reached: the transport interface and the in-process transport.

The simulator loop (:func:`swarmpc.sim.loop.simulate`) owns the plant, the clock and the log. Per
step it hands the measured states to a :class:`Transport` and gets back what every UAV applies and
the solve records (:class:`StepResult`). Phases 1-5 of the step contract (measure, exchange,
trigger, solve, apply) happen behind the transport:

* :class:`InProcessTransport` (the default) keeps every :class:`~swarmpc.control.agent.Agent` in
  this process, exchanges messages synchronously and solves the solving agents in one batched
  optimizer run. It counts the messages (and their encoded bytes) that the networked transport
  would send, and applies the seeded message loss and agent crashes of ``[network]``.
* :class:`~swarmpc.sim.zenoh_transport.ZenohTransport` talks to one agent process per UAV.

Both run the same agent code; only the transport differs.
"""

from __future__ import annotations

import abc
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from swarmpc.config.load import Scenario
from swarmpc.control.agent import Agent
from swarmpc.control.descent import descend_violation
from swarmpc.control.messages import MessageCounts, PlanMessage
from swarmpc.control.rules import bits_of_labels
from swarmpc.control.safety import repair_solves, screen_warm_starts
from swarmpc.cost.constraints import INFEASIBLE
from swarmpc.cost.problem import LocalProblem
from swarmpc.errors import ScenarioError
from swarmpc.optimizers.base import OptimizeResult
from swarmpc.sim.build import Setup
from swarmpc.sim.faults import FaultModel
from swarmpc.sim.flood import Flood
from swarmpc.sim.names import DOWN, INPROCESS
from swarmpc.sim.payload import message_size, plan_payload_size

__all__ = [
    "InProcessTransport",
    "StepResult",
    "Transport",
    "bits_of_labels",
    "down_control",
    "exchange",
    "solve_batch",
]

LOCAL_RUN = "local"


@dataclass
class StepResult:
    """What the UAVs do in one step, agent axis in scenario-file order (A agents).

    ``controls (A, 2)`` applied inputs; ``solved (A,)`` bool; ``late (A,)`` a code of
    :mod:`swarmpc.sim.names`: ``ON_TIME``, ``LATE`` (the control missed the deadline) or
    ``DOWN`` (the agent is not running), in both latter cases the UAV flew the next element of
    its last plan; ``trigger_bits (A,)``; ``cost``,
    ``solve_time_s (A,)``; ``evaluations (A,)``; ``fallback (A,)`` 1 where the UAV flies a
    plan that breaks a constraint because no feasible one was found (0 otherwise);
    ``traces`` name → best cost per iteration (step 0 only).
    """

    controls: np.ndarray
    solved: np.ndarray
    trigger_bits: np.ndarray
    cost: np.ndarray
    solve_time_s: np.ndarray
    evaluations: np.ndarray
    late: np.ndarray
    fallback: np.ndarray | None = None
    traces: dict[str, np.ndarray] = field(default_factory=dict)

    @classmethod
    def empty(cls, count: int) -> StepResult:
        return cls(
            controls=np.zeros((count, 2)),
            solved=np.zeros(count, dtype=bool),
            trigger_bits=np.zeros(count, dtype=np.uint8),
            cost=np.full(count, np.nan),
            solve_time_s=np.zeros(count),
            evaluations=np.zeros(count, dtype=np.int64),
            late=np.zeros(count, dtype=np.uint8),
            fallback=np.zeros(count, dtype=np.uint8),
        )


class Transport(abc.ABC):
    """Carries one step of the agents; see the module docstring."""

    name = "abstract"

    @abc.abstractmethod
    def step(self, t: int, states: np.ndarray) -> StepResult:
        """Run phases 1-5 of step ``t`` from the measured ``states (A, 4)``."""

    @abc.abstractmethod
    def accounting(self) -> dict[str, Any]:
        """The ``network`` section of ``summary.json``."""

    def close(self) -> None:  # noqa: B027 - optional hook
        """Release processes and sockets (nothing for the in-process transport)."""


def exchange(
    agents: Sequence[Agent],
    neighbours: dict[str, tuple[str, ...]],
    step: int,
    counters: dict[str, MessageCounts] | None = None,
    faults: FaultModel | None = None,
    sizes: dict[tuple[str, int], int] | None = None,
    sense_range: float = 0.0,
) -> None:
    """Synchronous message exchange of one step (multi-hop relay, see docs/method.md).

    Every round's outbox of a sender goes to its communication neighbours (the relay) and, with
    ``sense_range`` > 0 (m), the sender's own message of the step also to every other UAV whose
    measured position is within that range of the sender's (a broadcast every UAV within reach
    hears, so each holds a direct estimate of every UAV it may meet). With ``counters`` every
    round's non-empty outbox counts as one message published by its sender (one plan payload)
    and one received by each UAV that gets it; with ``faults`` a delivery may be lost (seeded
    per receiver, sender, step and round).
    """
    by_name = {a.name: a for a in agents}
    hearers = _hearers(agents, neighbours, sense_range)
    links = {name: set(nbs) for name, nbs in neighbours.items()}
    first = True
    for rnd in range(len(agents) + 1):
        outboxes = {a.name: a.outbox(step, first) for a in agents}
        own_round = first
        first = False
        if not any(outboxes.values()):
            return
        for sender in sorted(outboxes):
            msgs = outboxes[sender]
            if not msgs:
                continue
            size = 0
            if counters is not None:
                size = _payload_size(sender, step, msgs, {} if sizes is None else sizes)
                counters[sender].sent += 1
                counters[sender].sent_bytes += size
            for nb in hearers[sender] if own_round else neighbours[sender]:
                if nb not in by_name:  # crashed: nobody receives
                    continue
                if faults is not None and faults.lost(nb, sender, step, rnd):
                    if counters is not None:
                        counters[nb].lost += 1
                    continue
                if counters is not None:
                    counters[nb].received += 1
                    counters[nb].received_bytes += size
                # A UAV in range but not linked hears the sender's own message only.
                by_name[nb].receive(msgs if nb in links[sender] else msgs[:1], step)


def _hearers(
    agents: Sequence[Agent], neighbours: dict[str, tuple[str, ...]], sense_range: float
) -> dict[str, tuple[str, ...]]:
    """Who hears each sender: its neighbours, then the others within ``sense_range`` (sorted)."""
    if sense_range <= 0.0 or len(agents) < 2:
        return {a.name: neighbours[a.name] for a in agents}
    names = [a.name for a in agents]
    xy = np.array([a.state[:2] for a in agents])
    gap = xy[:, None, :] - xy[None, :, :]
    close = np.hypot(gap[..., 0], gap[..., 1]) <= sense_range
    out = {}
    for k, name in enumerate(names):
        links = neighbours[name]
        extra = sorted(n for n, c in zip(names, close[k], strict=True)
                       if c and n != name and n not in links)  # fmt: skip
        out[name] = (*links, *extra)
    return out


def _payload_size(
    sender: str, step: int, msgs: list[PlanMessage], sizes: dict[tuple[str, int], int]
) -> int:
    """Encoded size of a plan payload; each message is encoded once (``sizes`` caches it)."""
    parts = []
    for m in msgs:
        k = (m.sender, m.step)
        if k not in sizes:
            sizes[k] = message_size(m)
        parts.append(sizes[k])
    return plan_payload_size(LOCAL_RUN, sender, step, parts)


def solve_batch(
    setup: Setup, solving: list[Agent], step: int, clock: Callable[[], float] = time.perf_counter
) -> dict[str, tuple[Any, float]]:
    """Solve the problems of ``solving`` at ``step`` in one batched run; name → (result, s),
    s the run's time on ``clock`` (wall time by default) shared among them."""
    problems = [a.problem(step) for a in solving]
    if setup.safety is not None:
        problems = screen_warm_starts(problems, setup.objective, setup.safety.backups)
    rngs = [a.rng(setup.seed, step) for a in solving]
    t0 = clock()
    solver = setup.solver
    results = solver.solve(problems, rngs)
    if setup.safety is not None and setup.safety.repairs:
        results = repair_solves(problems, results, solver.solve,
                                lambda k, r: solving[k].rng(setup.seed, step, r),
                                setup.safety.repairs)  # fmt: skip
    if setup.safety is not None and setup.safety.descent:
        results = _descend(setup, [a.name for a in solving], problems, results)
    per_agent = (clock() - t0) / len(solving)
    return {a.name: (r, per_agent) for a, r in zip(solving, results, strict=True)}


def _descend(
    setup: Setup, names: list[str], problems: list[LocalProblem], results: list[OptimizeResult]
) -> list[OptimizeResult]:
    """:func:`~swarmpc.control.descent.descend_violation` of the batch, each UAV on its own
    objective and input box (a mixed fleet's groups apart)."""
    assert setup.safety is not None
    iterations = setup.safety.descent
    if setup.fleet is None:
        return descend_violation(problems, results, setup.objective, setup.bounds, iterations)
    out = list(results)
    for k, group in enumerate(setup.fleet.groups):
        rows = [i for i, n in enumerate(names) if setup.fleet.group_of[n] == k]
        if not rows:
            continue
        done = descend_violation([problems[i] for i in rows], [out[i] for i in rows],
                                 group.objective(setup.horizon, setup.constraints),
                                 group.bounds, iterations)  # fmt: skip
        for i, r in zip(rows, done, strict=True):
            out[i] = r
    return out


class InProcessTransport(Transport):
    """All agents in this process; synchronous exchange; one batched solve per step."""

    name = INPROCESS

    def __init__(self, setup: Setup, scenario: Scenario) -> None:
        net = scenario.network
        if net.delay_ms or net.jitter_ms:
            raise ScenarioError(
                "network.delay_ms",
                net.delay_ms or net.jitter_ms,
                "0 with the in-process transport (message delay needs --transport zenoh)",
            )
        self.setup = setup
        self.names = setup.names
        self.col = {n: k for k, n in enumerate(self.names)}
        self.agents = {
            n: Agent(setup.specs[n], setup.initial_states[k]) for k, n in enumerate(self.names)
        }
        self.neighbours = {n: setup.specs[n].neighbours for n in self.names}
        self.counters = {n: MessageCounts() for n in self.names}
        self.faults = FaultModel(scenario) if net.faulty else None
        self.sizes: dict[tuple[str, int], int] = {}
        self.keep = 16 + 2 * scenario.mpc.horizon * (1 + scenario.communication.relay_delay_steps)
        self.sense_range = setup.safety.sense_range_m if setup.safety is not None else 0.0
        self.flood = Flood(sorted(self.names), self.neighbours)

    def step(self, t: int, states: np.ndarray) -> StepResult:
        return self.finish(t, self.prepare(t, states))

    def prepare(self, t: int, states: np.ndarray) -> list[Agent]:
        """Phases 1-2 of step ``t`` (measure, exchange); returns the live agents."""
        faults = self.faults
        if faults is not None:
            for name in faults.restarts_at(t):  # a new agent: no plan, no messages held
                self.agents[name] = Agent(self.setup.specs[name], states[self.col[name]])
        live = [
            self.agents[n] for n in sorted(self.names) if faults is None or not faults.down(n, t)
        ]
        for a in live:  # 1. measure
            a.measure(states[self.col[a.name]])
            if a.plan.solved_step == t - 1:
                self.counters[a.name].new_plans += 1
        if faults is None and self.flood.applies(live):  # 2. exchange (the same outcome)
            self.flood.run(live, t, self.counters, self.sizes, self.sense_range, LOCAL_RUN)
        else:
            exchange(live, self.neighbours, t, self.counters, faults, self.sizes,
                     self.sense_range)  # fmt: skip
        if t % 16 == 0:  # forget the sizes of messages too old to be forwarded again
            self.sizes = {k: v for k, v in self.sizes.items() if k[1] >= t - self.keep}
        return live

    def finish(self, t: int, live: list[Agent]) -> StepResult:
        """Phases 3-5 of step ``t`` (trigger, solve, apply) for the ``live`` agents."""
        out = StepResult.empty(len(self.names))
        faults = self.faults
        decisions = {a.name: a.decide(t) for a in live}  # 3. trigger
        solving = [a for a in live if decisions[a.name].solve]
        if solving:  # 4. solve
            for name, (result, seconds) in solve_batch(self.setup, solving, t).items():
                self.agents[name].adopt(t, result)
                k = self.col[name]
                out.solved[k] = True
                out.fallback[k] = result.cost > INFEASIBLE  # type: ignore[index]
                out.cost[k] = result.cost if result.cost <= INFEASIBLE else np.nan
                out.solve_time_s[k] = seconds
                out.evaluations[k] = result.evaluations
                out.trigger_bits[k] = bits_of_labels(decisions[name].fired)
                if t == 0:
                    out.traces[name] = np.asarray(result.trace)
        for name in sorted(self.names):  # 5. apply
            agent = self.agents[name]
            if faults is not None and faults.down(name, t):
                # A crashed agent's UAV flies the plan it last broadcast: what the others hold
                # of it (the one it solved after sending was never seen by anyone).
                out.controls[self.col[name]] = down_control(agent.broadcast_plan(), t)
                out.late[self.col[name]] = DOWN
            else:
                out.controls[self.col[name]] = agent.next_control(t)
        return out

    def accounting(self) -> dict[str, Any]:
        return network_summary(self.name, self.counters, late=dict.fromkeys(self.names, 0))


def down_control(sent: tuple[int, np.ndarray] | None, step: int) -> np.ndarray:
    """The control ``(2,)`` at ``step`` of a UAV whose agent is down: the next element of the
    plan it last broadcast (``(sent step, controls (H, 2))``), its last element held when it
    runs out; zero inputs if it never sent one."""
    if sent is None:
        return np.zeros(2)
    start, controls = sent
    k = min(max(step - start, 0), controls.shape[0] - 1)
    return np.array(controls[k], dtype=float)


def network_summary(
    transport: str,
    counters: dict[str, MessageCounts],
    late: dict[str, int],
    extra: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The ``network`` section of ``summary.json`` from per-UAV counters."""
    per_uav = {n: {**c.as_dict(), "late_controls": late.get(n, 0)} for n, c in counters.items()}
    total = {key: sum(v[key] for v in per_uav.values()) for key in next(iter(per_uav.values()))}
    return {"transport": transport, "per_uav": per_uav, "total": total, **(extra or {})}
