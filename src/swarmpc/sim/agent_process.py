"""One UAV's agent as its own process over Zenoh (``swarmpc agent``).

The agent runs the same :class:`~swarmpc.control.agent.Agent` code as the in-process simulator. Per
step ``t`` it waits for its measured state (``state/<uav>``), publishes its plan message
(``plan/<uav>``), forwards what it receives from its neighbours as soon as it arrives,
and once it holds the step-t message of every other running UAV (or half the deadline has
passed) it decides, solves with its own optimizer and random stream, and publishes its control
with the rest of its plan (``control/<uav>``). The seeded message loss, delay and jitter of
``[network]`` are applied here, to the plan messages it receives.

Every payload is signed with the run key and checked on arrival (:mod:`swarmpc.sim.auth`): a
forged, replayed, malformed, oversized or foreign one is dropped and counted by reason; the
agent never crashes on one. States from the world are checked against the position, heading and
speed limits. A ``hello`` that asks for an answer is answered at most
:data:`HELLO_ANSWERS_PER_S` times per second per peer. The agent exits on the world's (signed)
``stop``, when its parent process is gone, or after ``idle_s`` without a state message.
"""

from __future__ import annotations

import logging
import os
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from swarmpc.config.load import Scenario
from swarmpc.control.agent import Agent
from swarmpc.control.messages import MessageCounts, PlanMessage
from swarmpc.cost.kernel import kernel_threads, set_kernel_threads
from swarmpc.errors import SwarmpcError
from swarmpc.sim.auth import Opened, RateLimit, Signer, Verifier
from swarmpc.sim.build import Setup, build_setup
from swarmpc.sim.faults import FaultModel
from swarmpc.sim.payload import WORLD, DropCounter, PayloadError, plan_body, wire_context
from swarmpc.sim.transport import bits_of_labels, solve_batch
from swarmpc.sim.zenoh_transport import Bus, key

__all__ = ["AgentNode", "run_agent"]

log = logging.getLogger(__name__)

# Share of the deadline an agent waits for plan messages before it decides without the rest.
EXCHANGE_SHARE = 0.5
HELLO_PERIOD_S = 0.1
HELLO_ANSWERS_PER_S = 20  # replies to asking hellos, per peer (a peer asks 5-10 times a second)


class AgentNode:
    """The networked agent of UAV ``uav``; :meth:`run` serves until the run stops."""

    def __init__(
        self,
        scenario: Scenario,
        uav: str,
        run: str,
        bus: Bus,
        secret: bytes,
        *,
        ready_timeout_s: float = 300.0,
        idle_s: float | None = None,
        setup: Setup | None = None,
    ) -> None:
        if uav not in scenario.uav_names:
            raise SwarmpcError(f"--uav {uav!r}: expected one of {', '.join(scenario.uav_names)}")
        set_kernel_threads(1)  # one kernel thread per agent: N agents share the machine
        self.scenario, self.uav, self.run_id, self.bus = scenario, uav, run, bus
        self.setup: Setup = build_setup(scenario) if setup is None else setup
        self.spec = self.setup.specs[uav]
        k = self.setup.names.index(uav)
        self.agent = Agent(self.spec, self.setup.initial_states[k])
        self.neighbours = set(self.spec.neighbours)
        self.expected = set(self.neighbours)  # neighbours to hear before saying ready
        self.faults = FaultModel(scenario)
        self.deadline_s = scenario.network.deadline_ms / 1000.0
        self.ctx = wire_context(run, self.setup.names, self.setup.horizon, scenario)
        self.signer = Signer(secret, run, uav)
        self.verifier = Verifier(secret, self.ctx)
        self.answers = RateLimit(HELLO_ANSWERS_PER_S)
        self.counters = MessageCounts()
        self.dropped = DropCounter()
        self.ready_timeout_s = ready_timeout_s
        self.idle_s = idle_s if idle_s is not None else max(30.0, 20 * self.deadline_s)
        self.parent = os.getppid()
        self.future: dict[int, list[tuple[dict[str, Any], int]]] = defaultdict(list)
        self.seq: dict[tuple[str, int], int] = defaultdict(int)
        self.delay_seq: dict[tuple[str, int], int] = defaultdict(int)
        self.got_from: set[str] = set()
        self.stopped = False
        self.state_msg: dict[str, Any] | None = None
        self.heard: set[str] = set()
        self.first_step = 0  # states of earlier steps come from before this agent started
        # The hand-shake needs the hellos of the world and of the neighbours only: hearing
        # every agent's would cost each of N agents the checks of N hellos ten times a second.
        for part in ("state/" + uav, f"hello/{WORLD}", "stop"):
            bus.subscribe(key(run, *part.split("/")))
        for other in self.spec.neighbours:
            bus.subscribe(key(run, "hello", other))
        # Plans of the neighbours (the relay), and of every other UAV when UAVs within the sense
        # range hear each other directly (their own messages only, see _receive).
        safety = self.setup.safety
        self.sense_range = safety.sense_range_m if safety is not None else 0.0
        heard = self.setup.names if self.sense_range > 0.0 else self.spec.neighbours
        for other in heard:
            if other != uav:
                bus.subscribe(key(run, "plan", other))

    # -- wire helpers ---------------------------------------------------------------------
    def _put(self, kind: str, body: dict[str, Any], *parts: str) -> None:
        self.bus.put(key(self.run_id, kind, *parts), self.signer.seal(kind, body))

    def _reject(self, error: PayloadError) -> None:
        self.dropped.add(error)
        self.counters.dropped += 1

    def _screen(self, k: str, data: bytes) -> tuple[tuple[Opened, int], float] | None:
        """Check a payload as it arrives: None when refused (counted), else ``((payload,
        bytes), delay)`` with the seeded delay of a plan payload (0 for everything else)."""
        try:
            opened = self.verifier.open(k, data)
        except PayloadError as error:
            self._reject(error)
            return None
        if opened.kind != "plan" or not (self.faults.delay_s or self.faults.jitter_s):
            return (opened, len(data)), 0.0
        obj = opened.body
        seq_key = (obj["from"], obj["step"])
        seq = self.delay_seq[seq_key]
        self.delay_seq[seq_key] += 1
        return (opened, len(data)), self.faults.delay(self.uav, obj["from"], obj["step"], seq)

    def _handle(self, k: str, data: bytes, step: int) -> None:
        """Check and act on one payload at once while at ``step`` (-1 before the first state)."""
        screened = self._screen(k, data)
        if screened is not None:
            self._act(*screened[0], step)

    def _act(self, opened: Opened, size: int, step: int) -> None:
        """Act on a checked payload of ``size`` bytes while at ``step``."""
        kind, obj = opened.kind, opened.body
        if kind == "hello":
            self.heard.add(obj["uav"])
            alive = obj.get("alive")
            if obj["uav"] == WORLD and isinstance(alive, list):
                # Wait in the hand-shake only for the neighbours whose agents are running.
                self.expected = self.neighbours & {n for n in alive if isinstance(n, str)}
            first = obj.get("step")
            if obj["uav"] == WORLD and isinstance(first, int) and not isinstance(first, bool):
                self.first_step = max(self.first_step, first)  # the step the world is at
            if obj.get("ask") is True and obj["uav"] != self.uav and self._is_ready():
                if self.answers.allow(obj["uav"]):
                    self._say_hello(ask=False)
                else:
                    self._reject(PayloadError("rate", f"hello of {obj['uav']} not answered"))
        elif kind == "stop":
            self.stopped = True
        elif kind == "state":
            if obj["step"] < self.first_step:  # from before this agent was started: replayed
                self._reject(PayloadError("replay", f"state of step {obj['step']}"))
            elif self.state_msg is None or obj["step"] > self.state_msg["step"]:
                self.state_msg = obj
        elif kind == "plan":
            seq_key = (obj["from"], obj["step"])
            seq = self.seq[seq_key]
            self.seq[seq_key] += 1
            if self.faults.lost(self.uav, obj["from"], obj["step"], seq):
                self.counters.lost += 1
                return
            self.counters.received += 1
            self.counters.received_bytes += size
            if obj["step"] > step:
                self.future[obj["step"]].append((obj, size))
            elif step >= 0:
                self._receive(obj, step)

    def _receive(self, obj: dict[str, Any], step: int) -> None:
        msgs: list[PlanMessage] = [m for m in obj["messages"] if m.step <= step]
        if obj["from"] not in self.neighbours:
            # Not linked: only the sender's own message of this step, heard when the sender is
            # within the sense range (as the in-process exchange delivers it).
            here = self.agent.state[:2]
            msgs = [m for m in msgs if m.sender == obj["from"] and m.step == step
                    and float(np.hypot(*(m.state[:2] - here))) <= self.sense_range]  # fmt: skip
            if not msgs:
                return
        if self.agent.receive(msgs, step):
            forward = self.agent.buffer.to_forward(step)
            if forward:
                self._send(forward, step)
        self.got_from.add(obj["from"])

    def _send(self, msgs: list[PlanMessage], step: int) -> None:
        data = self.signer.seal("plan", plan_body(self.uav, step, msgs))
        self.bus.put(key(self.run_id, "plan", self.uav), data)
        self.counters.sent += 1
        self.counters.sent_bytes += len(data)

    def _pump(self, timeout: float, step: int) -> bool:
        """Handle at most one payload, waiting up to ``timeout``; False when none came."""
        item = self.bus.get(timeout, self._screen)
        if item is None:
            return False
        opened, size = item[1]
        self._act(opened, size, step)
        return True

    # -- start-up handshake ---------------------------------------------------------------
    def _is_ready(self) -> bool:
        return self.expected <= self.heard

    def _say_hello(self, ask: bool) -> None:
        self._put("hello", {"uav": self.uav, "ask": ask}, self.uav)

    def handshake(self) -> None:
        """Announce this agent until the world and every neighbour were heard, then ``ready``."""
        end = time.monotonic() + self.ready_timeout_s
        next_hello = 0.0
        while not (WORLD in self.heard and self._is_ready()):
            now = time.monotonic()
            if now >= end:
                missing = sorted((self.expected | {WORLD}) - self.heard)
                raise SwarmpcError(f"agent {self.uav}: did not hear {', '.join(missing)}")
            if now >= next_hello:
                self._say_hello(ask=True)
                next_hello = now + HELLO_PERIOD_S
            self._pump(min(HELLO_PERIOD_S, end - now), -1)
            self._check_alive()
        self._put("ready", {"uav": self.uav, "threads": kernel_threads()}, self.uav)

    def warm_up(self) -> None:
        """Solve once on a throw-away agent so the compiled kernel is built before step 0."""
        warm_up(self.setup, self.uav)

    def _check_alive(self) -> None:
        if os.getppid() != self.parent:
            raise SwarmpcError(f"agent {self.uav}: its parent process is gone")

    # -- steps ----------------------------------------------------------------------------
    def _complete(self, step: int, alive: set[str]) -> bool:
        if self.spec.relay_delay_steps == 0:
            held = self.agent.buffer.newest
            return all(n in held and held[n].step == step for n in alive if n != self.uav)
        return (self.neighbours & alive) <= self.got_from

    def serve_step(self, state: dict[str, Any]) -> None:
        """Measure, exchange, decide, solve and publish the control of one step."""
        t = int(state["step"])
        t_start = time.monotonic()
        agent = self.agent
        agent.measure(state["state"])
        agent.previous_control = np.asarray(state["applied"], dtype=float).copy()
        if agent.plan.solved_step == t - 1:
            self.counters.new_plans += 1
        self.got_from = set()
        self._send(agent.outbox(t, True), t)
        for obj, _ in self.future.pop(t, []):
            self._receive(obj, t)
        for old in [s for s in self.future if s < t]:
            for obj, _ in self.future.pop(old):
                self._receive(obj, t)
        alive = set(state["alive"])
        end = t_start + EXCHANGE_SHARE * self.deadline_s
        while not self._complete(t, alive) and not self.stopped:
            remaining = end - time.monotonic()
            if remaining <= 0:
                break
            self._pump(remaining, t)
        decision = agent.decide(t)
        body: dict[str, Any] = {"uav": self.uav, "step": t, "solved": False, "bits": 0}
        body.update(cost=None, solve_time_s=0.0, evaluations=0, trace=None)
        if decision.solve:
            # CPU time of the solve (one kernel thread, this one): agents that share the cores
            # wait for one, and the wall time would count the other agents' solves.
            result, seconds = solve_batch(self.setup, [agent], t, time.thread_time)[self.uav]
            agent.adopt(t, result)
            cost = float(result.cost)
            body.update(solved=True, bits=bits_of_labels(decision.fired), solve_time_s=seconds)
            body.update(
                cost=cost if np.isfinite(cost) else None, evaluations=int(result.evaluations)
            )
            if t == 0:
                body["trace"] = np.asarray(result.trace, dtype=float).tolist()
        control = agent.next_control(t)
        rest = agent.plan.remaining(t)
        body["control"] = control.tolist()
        body["plan"] = (rest if rest.shape[0] else control[None]).tolist()
        sent = agent.broadcast_plan()
        body["broadcast"] = None if sent is None else sent[1].tolist()
        body["counters"] = self.counters.as_dict()
        body["rejected"] = dict(self.dropped.reasons)
        try:
            data = self.signer.seal("control", body)
        except PayloadError:  # a huge trace: the control matters, the trace does not
            data = self.signer.seal("control", {**body, "trace": None})
        self.bus.put(key(self.run_id, "control", self.uav), data)

    def run(self) -> int:
        """Serve steps until ``stop``; returns the number of steps served."""
        served = 0
        last_state = time.monotonic()
        while not self.stopped:
            if self.state_msg is not None:
                state, self.state_msg = self.state_msg, None
                self.serve_step(state)
                served += 1
                last_state = time.monotonic()
                continue
            if not self._pump(0.2, -1):  # between steps: plan messages wait for their step
                self._check_alive()
                if time.monotonic() - last_state > self.idle_s:
                    raise SwarmpcError(f"agent {self.uav}: no state for {self.idle_s:g} s")
        return served


def warm_up(setup: Setup, uav: str) -> None:
    """Solve once for ``uav`` on a throw-away agent (at its initial state, every other UAV
    announced at its own) so that every compiled kernel its solves call is loaded."""
    k = setup.names.index(uav)
    scratch = Agent(setup.specs[uav], setup.initial_states[k])
    scratch.measure(setup.initial_states[k])
    h = setup.horizon
    others = [
        PlanMessage(n, 0, setup.initial_states[j], np.zeros((h, 2)))
        for j, n in enumerate(setup.names)
        if n != uav
    ]
    scratch.receive(others, 0)
    solve_batch(setup, [scratch], 0)


def run_agent(
    scenario: Scenario,
    uav: str,
    connect: list[str],
    run: str,
    listen: list[str],
    key: bytes,
    ready_timeout_s: float = 300.0,
    zenoh_config: Path | None = None,
    setup: Setup | None = None,
    close_session: bool = True,
) -> int:
    """Start the agent of ``uav`` with the run ``key``, serve the run, return the steps served.

    ``zenoh_config`` is a Zenoh configuration file to start from (e.g. TLS), or None; ``setup``
    the set-up of ``scenario`` built (and warmed up, :func:`warm_up`) by a parent this process
    was forked from (None: built here). ``close_session=False`` leaves the Zenoh
    session open for a caller that ends the process at once (its sockets close with it): the
    polite close of a session linked to 30 peers takes 1-2 s.
    """
    bus = Bus(listen=listen, connect=connect, config=zenoh_config)
    try:
        node = AgentNode(scenario, uav, run, bus, key, ready_timeout_s=ready_timeout_s, setup=setup)
        # Also when forked from a warmed parent: the first solve of a fork writes to pages it
        # shares with the parent (copied then), which would slow its solve of step 0.
        node.warm_up()
        node.handshake()
        return node.run()
    finally:
        if close_session:
            bus.close()
