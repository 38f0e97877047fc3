"""The agent process's logic, driven through a fake bus (no network, no processes)."""

import numpy as np
import pytest

from swarmpc.config.catalog import resolve_scenario_path
from swarmpc.config.load import load_scenario
from swarmpc.control.messages import PlanMessage
from swarmpc.sim.agent_process import HELLO_ANSWERS_PER_S, AgentNode
from swarmpc.sim.auth import Signer, Verifier, new_key
from swarmpc.sim.loop import simulate
from swarmpc.sim.payload import WireContext, body_bytes, plan_body
from test_payload import HOSTILE

KEY = bytes(range(32))


class FakeBus:
    """Records what is published; hands out queued payloads through the screen."""

    def __init__(self):
        self.published = []
        self.inbox = []

    def subscribe(self, key_expr):
        pass

    def put(self, key_expr, data):
        self.published.append((key_expr, data))

    def get(self, timeout, screen=None):
        while self.inbox:
            k, data = self.inbox.pop(0)
            if screen is None:
                return k, data
            screened = screen(k, data)
            if screened is not None:
                return k, screened[0]
        return None


@pytest.fixture(scope="module")
def scenario():
    path = resolve_scenario_path("example1-circle-cgwo-v1")
    return load_scenario(path, ["simulation.steps=3", "network.deadline_ms=40"])


WORLD = Signer(KEY, "r1", "world")


def _state(node, step, state, applied=(0.0, 0.0)):
    body = {
        "uav": node.uav,
        "step": step,
        "state": list(state),
        "applied": list(applied),
        "alive": list(node.setup.names),
    }
    data = WORLD.seal("state", body)
    return Verifier(KEY, node.ctx).open(f"swarmpc/r1/state/{node.uav}", data).body


def _frame(signer, kind, body):
    """A payload signed by ``signer`` whose body bytes are ``body`` (possibly malformed)."""
    good = signer.seal(kind, {})
    head = good[: good.index(b"\n") + 1]
    import hashlib
    import hmac

    data = head + body
    return data + hmac.new(signer.key, data, hashlib.sha256).digest()


def test_hostile_payloads_are_dropped_and_counted(scenario):
    node = AgentNode(scenario, "uav2", "r1", FakeBus(), KEY)
    uav1 = Signer(KEY, "r1", "uav1")
    for k, data in enumerate(HOSTILE.values()):
        node._handle("swarmpc/r1/plan/uav1", _frame(uav1, "plan", data), 0)
        assert node.counters.dropped == k + 1
    node._handle("swarmpc/r1/state/uav2", b"{}", 0)
    node._handle("swarmpc/r1/elsewhere", b"{}", 0)
    assert node.counters.dropped == len(HOSTILE) + 2
    assert node.counters.received == 0 and node.agent.buffer.newest == {}
    assert node.dropped.reasons["frame"] == 1 and node.dropped.reasons["kind"] == 1


def test_forged_and_replayed_payloads_are_refused_by_reason(scenario):
    node = AgentNode(scenario, "uav2", "r1", FakeBus(), KEY)
    msg = PlanMessage("uav1", 0, node.setup.initial_states[0], np.zeros((10, 2)))
    signed = Signer(KEY, "r1", "uav1").seal("plan", plan_body("uav1", 0, [msg]))
    forged = Signer(new_key(), "r1", "uav1").seal("plan", plan_body("uav1", 0, [msg]))
    other_run = Signer(KEY, "r2", "uav1").seal("plan", plan_body("uav1", 0, [msg]))
    node._handle("swarmpc/r1/plan/uav1", signed, 0)
    node._handle("swarmpc/r1/plan/uav1", signed, 0)  # a replay
    node._handle("swarmpc/r1/plan/uav1", forged, 0)
    node._handle("swarmpc/r1/plan/uav1", other_run, 0)
    unkeyed = Signer(new_key(), "r1", "world").seal("stop", {"uav": "world"})
    node._handle("swarmpc/r1/stop", unkeyed, 0)
    node._handle("swarmpc/r1/stop", Signer(KEY, "r1", "uav1").seal("stop", {"uav": "uav1"}), 0)
    assert not node.stopped and node.counters.received == 1
    assert dict(node.dropped.reasons) == {"replay": 1, "mac": 2, "run": 1, "sender": 1}
    node._handle("swarmpc/r1/stop", WORLD.seal("stop", {"uav": "world"}), 0)
    assert node.stopped


def test_asking_hellos_are_answered_at_most_so_often_per_peer(scenario):
    node = AgentNode(scenario, "uav2", "r1", FakeBus(), KEY)
    node.heard |= {"world", "uav1", "uav3"}  # ready: it answers
    uav1 = Signer(KEY, "r1", "uav1")
    for _ in range(3 * HELLO_ANSWERS_PER_S):
        node._handle("swarmpc/r1/hello/uav1", uav1.seal("hello", {"uav": "uav1", "ask": True}), 0)
    answers = [k for k, _ in node.bus.published if k == "swarmpc/r1/hello/uav2"]
    assert len(answers) == HELLO_ANSWERS_PER_S
    assert node.dropped.reasons["rate"] == 2 * HELLO_ANSWERS_PER_S


def test_agent_node_serves_a_step_like_the_in_process_agent(scenario):
    log = simulate(scenario)
    node = AgentNode(scenario, "uav2", "r1", FakeBus(), KEY)
    # Feed uav2 exactly the step-0 messages its neighbours send in-process.
    others = {}
    for k, name in enumerate(node.setup.names):
        others[name] = log.states[0, k]
    node.bus.inbox.append(("swarmpc/r1/plan/uav1", b"forged"))
    for name in ("uav1", "uav3"):
        msg = {"sender": name, "step": 0, "state": others[name].tolist(), "controls": [[0, 0]] * 10}
        body = {"from": name, "step": 0, "messages": [msg]}
        node.bus.inbox.append(
            ("swarmpc/r1/plan/" + name, Signer(KEY, "r1", name).seal("plan", body))
        )
    node.serve_step(_state(node, 0, others["uav2"]))
    controls = [d for k, d in node.bus.published if k == "swarmpc/r1/control/uav2"]
    assert len(controls) == 1
    ctx = WireContext("r1", node.setup.names, 10, 3)
    obj = Verifier(KEY, ctx).open("swarmpc/r1/control/uav2", controls[0]).body
    assert obj["solved"] and obj["control"].tolist() == log.controls[0, 1].tolist()
    assert obj["rejected"] == {"frame": 1} and obj["counters"]["dropped"] == 1
    # It published its own message and forwarded the two it received (one hop further).
    reader = Verifier(KEY, ctx)
    plans = [reader.open(k, d).body for k, d in node.bus.published if "/plan/" in k]
    senders = [[m.sender for m in p["messages"]] for p in plans]
    assert senders[0] == ["uav2"] and sorted(s for group in senders[1:] for s in group) == [
        "uav1",
        "uav3",
    ]


def test_agent_decides_alone_when_messages_do_not_come(scenario):
    node = AgentNode(scenario, "uav1", "r1", FakeBus(), KEY)
    node.serve_step(_state(node, 0, node.setup.initial_states[0]))
    ctx = WireContext("r1", node.setup.names, 10, 3)
    obj = Verifier(KEY, ctx).open(*node.bus.published[-1]).body
    assert obj["step"] == 0 and np.all(np.isfinite(obj["control"]))


def test_unknown_uav_is_an_input_error(scenario):
    from swarmpc.errors import SwarmpcError

    with pytest.raises(SwarmpcError, match="--uav"):
        AgentNode(scenario, "uav9", "r1", FakeBus(), KEY)


def test_plan_payload_from_a_neighbour_is_relayed_once(scenario):
    node = AgentNode(scenario, "uav2", "r1", FakeBus(), KEY)
    node.agent.measure(node.setup.initial_states[1])
    uav1 = Signer(KEY, "r1", "uav1")
    msg = PlanMessage("uav1", 0, node.setup.initial_states[0], np.zeros((10, 2)))
    node._handle("swarmpc/r1/plan/uav1", uav1.seal("plan", plan_body("uav1", 0, [msg])), 0)
    # The same message again, in a new payload: not forwarded again.
    node._handle("swarmpc/r1/plan/uav1", uav1.seal("plan", plan_body("uav1", 0, [msg])), 0)
    assert node.counters.received == 2 and node.counters.sent == 1


def test_state_far_out_of_range_is_refused(scenario):
    node = AgentNode(scenario, "uav2", "r1", FakeBus(), KEY)
    body = {"uav": "uav2", "step": 2, "state": [0.0, 1e300, 0.0, 130.0], "applied": [0, 0]}
    body["alive"] = ["uav2"]
    node._handle("swarmpc/r1/state/uav2", WORLD.seal("state", body), 0)
    assert node.state_msg is None and node.dropped.reasons["number"] == 1
    assert body_bytes(body)  # the body itself is well-formed JSON


def test_a_restarted_agent_takes_no_state_from_before_the_step_the_world_is_at(scenario):
    node = AgentNode(scenario, "uav3", "r1", FakeBus(), KEY)
    hello = {"uav": "world", "ask": True, "alive": ["uav1", "uav2", "uav3"], "step": 2}
    node._handle("swarmpc/r1/hello/world", WORLD.seal("hello", hello), -1)
    old = {"uav": "uav3", "step": 1, "state": [0.0, 0.0, 0.0, 130.0], "applied": [0, 0]}
    old["alive"] = ["uav3"]
    node._handle("swarmpc/r1/state/uav3", WORLD.seal("state", old), -1)  # recorded earlier
    assert node.state_msg is None and node.dropped.reasons["replay"] == 1
    node._handle("swarmpc/r1/state/uav3", WORLD.seal("state", {**old, "step": 2}), -1)
    assert node.state_msg["step"] == 2
