"""The agent process's logic, driven through a fake bus (no network, no processes)."""

import json

import numpy as np
import pytest

from swarmpc.config.catalog import resolve_scenario_path
from swarmpc.config.load import load_scenario
from swarmpc.sim.agent_process import AgentNode
from swarmpc.sim.loop import simulate
from swarmpc.sim.payload import WireContext, decode, encode, plan_payload
from test_payload import HOSTILE


class FakeBus:
    """Records what is published; hands out queued payloads."""

    def __init__(self):
        self.published = []
        self.inbox = []

    def subscribe(self, key_expr):
        pass

    def put(self, key_expr, data):
        self.published.append((key_expr, data))

    def get(self, timeout, delay=None):
        return self.inbox.pop(0) if self.inbox else None


@pytest.fixture(scope="module")
def scenario():
    path = resolve_scenario_path("example1-circle-cgwo-v1")
    return load_scenario(path, ["simulation.steps=3", "network.deadline_ms=40"])


def _state(node, step, state, applied=(0.0, 0.0)):
    body = {
        "uav": node.uav,
        "step": step,
        "state": list(state),
        "applied": list(applied),
        "alive": list(node.setup.names),
    }
    return decode(encode("state", "r1", body), "state", node.ctx)


def test_hostile_payloads_are_dropped_and_counted(scenario):
    node = AgentNode(scenario, "uav2", "r1", FakeBus())
    for k, data in enumerate(HOSTILE.values()):
        node._handle("swarmpc/r1/plan/uav1", data, 0)
        assert node.counters.dropped == k + 1
    node._handle("swarmpc/r1/state/uav2", b"{}", 0)
    node._handle("swarmpc/r1/elsewhere", b"{}", 0)
    assert node.counters.dropped == len(HOSTILE) + 2
    assert node.counters.received == 0 and node.agent.buffer.newest == {}


def test_agent_node_serves_a_step_like_the_in_process_agent(scenario):
    log = simulate(scenario)
    node = AgentNode(scenario, "uav2", "r1", FakeBus())
    # Feed uav2 exactly the step-0 messages its neighbours send in-process.
    others = {}
    for k, name in enumerate(node.setup.names):
        others[name] = log.states[0, k]
    for name in ("uav1", "uav3"):
        msg = {"sender": name, "step": 0, "state": others[name].tolist(), "controls": [[0, 0]] * 10}
        node.bus.inbox.append(
            (
                "swarmpc/r1/plan/" + name,
                json.dumps(
                    {
                        "version": 1,
                        "run": "r1",
                        "kind": "plan",
                        "from": name,
                        "step": 0,
                        "messages": [msg],
                    }
                ).encode(),
            )
        )
    node.serve_step(_state(node, 0, others["uav2"]))
    controls = [d for k, d in node.bus.published if k == "swarmpc/r1/control/uav2"]
    assert len(controls) == 1
    ctx = WireContext("r1", node.setup.names, 10, 3)
    obj = decode(controls[0], "control", ctx)
    assert obj["solved"] and obj["control"].tolist() == log.controls[0, 1].tolist()
    # It published its own message and forwarded the two it received (one hop further).
    plans = [decode(d, "plan", ctx) for k, d in node.bus.published if "/plan/" in k]
    senders = [[m.sender for m in p["messages"]] for p in plans]
    assert senders[0] == ["uav2"] and sorted(s for group in senders[1:] for s in group) == [
        "uav1",
        "uav3",
    ]


def test_agent_decides_alone_when_messages_do_not_come(scenario):
    node = AgentNode(scenario, "uav1", "r1", FakeBus())
    node.serve_step(_state(node, 0, node.setup.initial_states[0]))
    ctx = WireContext("r1", node.setup.names, 10, 3)
    obj = decode(node.bus.published[-1][1], "control", ctx)
    assert obj["step"] == 0 and np.all(np.isfinite(obj["control"]))


def test_unknown_uav_is_an_input_error(scenario):
    from swarmpc.errors import SwarmpcError

    with pytest.raises(SwarmpcError, match="--uav"):
        AgentNode(scenario, "uav9", "r1", FakeBus())


def test_plan_payload_from_a_neighbour_is_relayed_once(scenario):
    node = AgentNode(scenario, "uav2", "r1", FakeBus())
    node.agent.measure(node.setup.initial_states[1])
    from swarmpc.control.messages import PlanMessage

    msg = PlanMessage("uav1", 0, node.setup.initial_states[0], np.zeros((10, 2)))
    data = plan_payload("r1", "uav1", 0, [msg])
    node._handle("swarmpc/r1/plan/uav1", data, 0)
    node._handle("swarmpc/r1/plan/uav1", data, 0)  # a duplicate is not forwarded again
    assert node.counters.received == 2 and node.counters.sent == 1
