"""The Zenoh transport: the world side of the networked step protocol.

Sessions run in peer mode with explicit endpoints and no multicast scouting: the world listens
on one endpoint, every agent connects to it and listens on its own (loopback by default); the
gossip protocol (over those connections, never multicast) tells peers each other's endpoints, so
agents exchange plan messages directly and no router is needed. A Zenoh configuration file
(``--zenoh-config``) may add what swarmpc does not set, e.g. TLS or mutual TLS for the links.

Key expressions, all under ``swarmpc/<run>/``: ``state/<uav>`` (world → agent), ``plan/<uav>``
(agent → its neighbours), ``control/<uav>`` (agent → world), ``hello/<uav|world>`` and
``ready/<uav>`` (start-up handshake), ``stop`` (end of the run). Payloads are signed with the
run key (:mod:`swarmpc.sim.auth`, :mod:`swarmpc.sim.payload`); the world refuses what does not
check and clamps every control to the input box before the plant sees it.
"""

from __future__ import annotations

import heapq
import json
import logging
import queue
import time
from collections import Counter
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from swarmpc.config.load import Scenario
from swarmpc.control.messages import MessageCounts
from swarmpc.cost.constraints import INFEASIBLE
from swarmpc.errors import SwarmpcError
from swarmpc.sim.auth import Signer, Verifier
from swarmpc.sim.build import Setup
from swarmpc.sim.names import DOWN, LATE, ZENOH
from swarmpc.sim.payload import WORLD, DropCounter, PayloadError, wire_context
from swarmpc.sim.transport import StepResult, Transport, network_summary

__all__ = ["Bus", "ZenohTransport", "key", "zenoh_config"]

log = logging.getLogger(__name__)



def key(run: str, *parts: str) -> str:
    """Key expression ``swarmpc/<run>/<parts...>``."""
    return "/".join(("swarmpc", run, *parts))


def zenoh_config(
    listen: Iterable[str] = (), connect: Iterable[str] = (), base: Path | None = None
) -> Any:
    """A peer-mode :class:`zenoh.Config` with explicit endpoints and no multicast scouting.

    ``base`` is a Zenoh configuration file (JSON5) to start from: swarmpc sets ``mode``,
    ``scouting/multicast/enabled`` and the endpoints; everything else (``transport/link/tls``,
    ...) is taken from the file as it is.
    """
    import zenoh

    if base is None:
        config = zenoh.Config()
    else:
        try:
            config = zenoh.Config.from_file(str(base))
        except Exception as exc:  # zenoh raises its own ZError for a missing or bad file
            raise SwarmpcError(f"--zenoh-config {base}: {exc}") from None
    config.insert_json5("mode", json.dumps("peer"))
    config.insert_json5("scouting/multicast/enabled", "false")
    config.insert_json5("listen/endpoints", json.dumps(list(listen)))
    config.insert_json5("connect/endpoints", json.dumps(list(connect)))
    return config


@dataclass(order=True)
class _Item:
    ready: float
    seq: int
    key: str = field(compare=False)
    data: Any = field(compare=False)


class Bus:
    """A Zenoh session whose subscriptions feed one queue, read by one thread.

    Callbacks run on Zenoh's threads and only enqueue ``(key, bytes, arrival time)``; all
    decoding and state changes happen in the reading thread. ``screen(key, data)`` (optional)
    is called once per payload as it is taken from the queue, in arrival order: it returns None
    to drop the payload, or ``(item, delay)``: ``item`` is handed out (instead of the bytes)
    after ``delay`` more seconds (fault injection; 0 for at once).
    """

    def __init__(
        self, listen: Iterable[str] = (), connect: Iterable[str] = (), config: Path | None = None
    ) -> None:
        import zenoh

        cfg = zenoh_config(listen, connect, config)
        try:
            self.session = zenoh.open(cfg)
        except Exception as exc:  # zenoh raises its own ZError for a bad or busy endpoint
            raise SwarmpcError(f"cannot open a Zenoh session ({exc})") from None
        self._queue: queue.SimpleQueue[tuple[str, bytes, float]] = queue.SimpleQueue()
        self._held: list[_Item] = []
        self._seq = 0
        self._subs: list[Any] = []
        self._pubs: dict[str, Any] = {}

    def subscribe(self, key_expr: str) -> None:
        def on_sample(sample: Any) -> None:
            self._queue.put(
                (str(sample.key_expr), bytes(sample.payload.to_bytes()), time.monotonic())
            )

        self._subs.append(self.session.declare_subscriber(key_expr, on_sample))

    def put(self, key_expr: str, data: bytes) -> None:
        pub = self._pubs.get(key_expr)
        if pub is None:
            pub = self._pubs[key_expr] = self.session.declare_publisher(key_expr)
        pub.put(data)

    def get(
        self, timeout: float, screen: Callable[[str, bytes], tuple[Any, float] | None] | None = None
    ) -> tuple[str, Any] | None:
        """The next ``(key, bytes or screened item)`` due, waiting at most ``timeout`` s; None
        when none came."""
        end = time.monotonic() + max(0.0, timeout)
        while True:
            now = time.monotonic()
            if self._held and self._held[0].ready <= now:
                item = heapq.heappop(self._held)
                return item.key, item.data
            try:
                if now >= end:
                    k, data, arrived = self._queue.get_nowait()
                else:
                    wait = end - now
                    if self._held:
                        wait = min(wait, self._held[0].ready - now)
                    k, data, arrived = self._queue.get(timeout=max(wait, 0.0))
            except queue.Empty:
                if now >= end:
                    return None
                continue
            if screen is None:
                return k, data
            screened = screen(k, data)
            if screened is None:
                continue
            item, extra = screened
            if extra <= 0.0:
                return k, item
            self._seq += 1
            heapq.heappush(self._held, _Item(arrived + extra, self._seq, k, item))

    def close(self) -> None:
        for sub in self._subs:
            sub.undeclare()
        for pub in self._pubs.values():
            pub.undeclare()
        self.session.close()


@dataclass
class _Last:
    """The newest plan the world received from a UAV: its rest from ``start`` on ``(K, 2)``."""

    start: int = 0
    rest: np.ndarray = field(default_factory=lambda: np.zeros((1, 2)))

    def control(self, step: int) -> np.ndarray:
        """Next element of the plan at ``step``, holding the last one when it runs out."""
        k = min(max(step - self.start, 0), self.rest.shape[0] - 1)
        return self.rest[k].copy()


class ZenohTransport(Transport):
    """World side: publish the measured states, collect controls until the deadline.

    ``agents`` is the process manager of :mod:`swarmpc.sim.world` (it starts, kills and watches the
    agent processes; see :class:`swarmpc.sim.world.AgentProcesses`); ``secret`` the run key every
    payload is signed and checked with. A control is refused when a number in it is not finite
    and clamped to the input box otherwise (``world.clamped`` counts the controls that were).
    """

    name = ZENOH

    def __init__(
        self, setup: Setup, scenario: Scenario, bus: Bus, run: str, agents: Any, secret: bytes
    ) -> None:
        from swarmpc.sim.faults import FaultModel

        self.bus, self.run, self.agents = bus, run, agents
        self.names = setup.names
        self.col = {n: k for k, n in enumerate(self.names)}
        self.deadline_s = scenario.network.deadline_ms / 1000.0
        self.faults = FaultModel(scenario)
        self.ctx = wire_context(run, self.names, setup.horizon, scenario)
        lim = scenario.limits
        self.low = np.array([lim.accel_mps2[0], lim.yaw_rate_radps[0]], dtype=float)
        self.high = np.array([lim.accel_mps2[1], lim.yaw_rate_radps[1]], dtype=float)
        self.signer = Signer(secret, run, WORLD)
        self.verifier = Verifier(secret, self.ctx)
        self.last = {n: _Last() for n in self.names}
        self.applied = {n: np.zeros(2) for n in self.names}
        self.live = set(self.names)
        self.late_count = dict.fromkeys(self.names, 0)
        self.sent: dict[str, _Last] = {}  # the plan each UAV last broadcast (flown when down)
        self.dropped = DropCounter()
        self.world = {
            "state_sent": 0, "state_bytes": 0, "control_received": 0, "control_bytes": 0,
            "clamped": 0,
        }  # fmt: skip
        self.agent_counters: dict[tuple[str, int], dict[str, int]] = {}
        self.agent_rejected: dict[tuple[str, int], dict[str, int]] = {}
        self.incarnation = dict.fromkeys(self.names, 0)
        self.events: list[str] = []
        self.deferred_deaths: list[tuple[str, int]] = []  # seen while waiting for a restart
        self.now = 0  # the step being run (a restarted agent takes no state before it)
        bus.subscribe(key(run, "control", "*"))

    # -- life cycle of agents -------------------------------------------------------------
    def _watch(self, t: int) -> None:
        self.now = t
        for name in self.faults.crashes_at(t):
            if name in self.live:
                self.agents.kill(name)
                self.live.discard(name)
                self.events.append(f"step {t}: {name}'s agent crashed (scheduled)")
        for name in self.faults.restarts_at(t):
            self.incarnation[name] += 1
            if self.agents.restart(name):
                self.live.add(name)
                self.events.append(f"step {t}: {name}'s agent restarted")
        deaths, self.deferred_deaths = [*self.deferred_deaths, *self.agents.died()], []
        for name, code in deaths:
            if name in self.live:
                self.live.discard(name)
                message = (
                    f"agent {name} exited unexpectedly (code {code}) at step {t}; "
                    "its UAV flies its last plan"
                )
                log.warning(message)
                self.events.append(f"step {t}: {message}")

    # -- one step -------------------------------------------------------------------------
    def step(self, t: int, states: np.ndarray) -> StepResult:
        self._watch(t)
        out = StepResult.empty(len(self.names))
        alive = sorted(self.live)
        for name in alive:
            body = {
                "uav": name,
                "step": t,
                "state": states[self.col[name]].tolist(),
                "applied": self.applied[name].tolist(),
                "alive": alive,
            }
            data = self.signer.seal("state", body)
            self.bus.put(key(self.run, "state", name), data)
            self.world["state_sent"] += 1
            self.world["state_bytes"] += len(data)
        end = time.monotonic() + self.deadline_s
        got: dict[str, dict[str, Any]] = {}
        while len(got) < len(alive):
            item = self.bus.get(end - time.monotonic())
            if item is None:
                break
            self._take(item[0], item[1], t, got)
        for name in self.names:
            k = self.col[name]
            msg = got.get(name)
            if msg is None:
                out.late[k] = LATE if name in self.live else DOWN
                if name in self.live:
                    self.late_count[name] += 1
                # Late: the next element of its newest plan (its agent broadcast it at this
                # step); down: of the plan it last broadcast (what the others hold of it).
                sent = self.sent.get(name) if name not in self.live else None
                flown = sent if sent is not None else self.last[name]
                out.controls[k] = flown.control(t)
            else:
                out.controls[k] = msg["control"]
                out.solved[k] = msg["solved"]
                out.trigger_bits[k] = msg["bits"]
                rank = np.nan if msg["cost"] is None else float(msg["cost"])
                out.fallback[k] = rank > INFEASIBLE  # type: ignore[index]  # no feasible plan
                out.cost[k] = rank if rank <= INFEASIBLE else np.nan
                out.solve_time_s[k] = msg["solve_time_s"]
                out.evaluations[k] = msg["evaluations"]
                if msg["trace"] is not None:
                    out.traces[name] = msg["trace"]
            self.applied[name] = out.controls[k].copy()
        return out

    def _take(self, k: str, data: bytes, t: int, got: dict[str, dict[str, Any]]) -> None:
        try:
            opened = self.verifier.open(k, data)
        except PayloadError as error:
            self.dropped.add(error)
            return
        if opened.kind != "control":  # an authentic late ``ready``: nothing to do
            return
        msg = opened.body
        name, step = msg["uav"], msg["step"]
        self.world["control_received"] += 1
        self.world["control_bytes"] += len(data)
        self.agent_counters[(name, self.incarnation[name])] = msg["counters"]
        self.agent_rejected[(name, self.incarnation[name])] = msg["rejected"]
        control = np.clip(msg["control"], self.low, self.high)
        plan = np.clip(msg["plan"], self.low, self.high)
        if not (np.array_equal(control, msg["control"]) and np.array_equal(plan, msg["plan"])):
            self.world["clamped"] += 1
            msg["control"], msg["plan"] = control, plan
        if step >= self.last[name].start:
            self.last[name] = _Last(step, msg["plan"] if len(msg["plan"]) else msg["control"][None])
            if msg["broadcast"] is not None and len(msg["broadcast"]):
                self.sent[name] = _Last(step, np.clip(msg["broadcast"], self.low, self.high))
        if step == t:
            got[name] = msg

    def accounting(self) -> dict[str, Any]:
        counters = {n: MessageCounts() for n in self.names}
        for (name, _), values in self.agent_counters.items():
            c = counters[name]
            for field_name in vars(c):
                setattr(c, field_name, getattr(c, field_name) + int(values.get(field_name, 0)))
        world = {**self.world, "dropped": self.dropped.total}
        rejected = Counter(self.dropped.reasons)
        for reasons in self.agent_rejected.values():
            rejected.update(reasons)
        extra = {
            "world": world,
            "dropped_by_reason": dict(self.dropped.reasons),
            "rejected_by_reason": {r: rejected[r] for r in sorted(rejected) if rejected[r]},
            "events": list(self.events),
        }
        return network_summary(self.name, counters, self.late_count, extra)

    def close(self) -> None:
        try:
            self.bus.put(key(self.run, "stop"), self.signer.seal("stop", {"uav": WORLD}))
        except Exception:  # closing must not fail; the agents also stop on their own
            log.debug("could not publish stop", exc_info=True)
