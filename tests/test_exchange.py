"""Information exchange: multi-hop relay, relay delay and estimates (SPEC section 3)."""

import numpy as np
import pytest

from swarmpc.control.agent import Agent, AgentSpec
from swarmpc.control.messages import PlanMessage, RelayBuffer, pad_controls
from swarmpc.control.triggers import TriggerPolicy, TriggerThresholds
from swarmpc.core.model import UAVModel
from swarmpc.core.reference import LineReference
from swarmpc.core.topology import Topology
from swarmpc.cost.terms import CostFunction, NoFlyZones, TrackingTerm
from swarmpc.sim.loop import exchange

MODEL = UAVModel(0.5, 80.0, 200.0)
H = 5


def _agents(names, links, delay):
    topo = Topology.from_links(names, links)
    policy = TriggerPolicy.build(False, "", TriggerThresholds(max_interval_steps=H))
    agents = []
    for k, n in enumerate(names):
        nbs = topo.neighbours(n)
        spec = AgentSpec(
            name=n,
            n_uavs=len(names),
            neighbours=nbs,
            desired_distance=np.full(len(nbs), 100.0),
            desired_bearing=np.zeros(len(nbs)),
            model=MODEL,
            reference=LineReference((0.0, 0.0), 0.0, 100.0),
            cost=CostFunction((TrackingTerm(100.0),), {"tracking": 1.0}),
            zones=NoFlyZones.empty(),
            horizon=H,
            policy=policy,
            relay_delay_steps=delay,
        )
        agents.append(Agent(spec, np.array([100.0 * k, 0.0, 0.0, 100.0 + k])))
    return agents, {n: topo.neighbours(n) for n in names}


def _run_exchange(agents, nbs, steps):
    for t in range(steps):
        for a in agents:
            a.state = a.state + 0.0  # the plant is not needed: states stay, plans are zero
            a.measure(a.state)
        exchange(agents, nbs, t)


def test_pad_controls_holds_last_element():
    c = np.array([[1.0, 0.1], [2.0, 0.2]])
    out = pad_controls(c, 4)
    np.testing.assert_array_equal(out, [[1, 0.1], [2, 0.2], [2, 0.2], [2, 0.2]])
    np.testing.assert_array_equal(pad_controls(c, 1), [[1, 0.1]])


def test_chain_without_delay_everyone_hears_everyone_in_the_same_step():
    names = ["u1", "u2", "u3", "u4"]
    agents, nbs = _agents(names, [("u1", "u2"), ("u2", "u3"), ("u3", "u4")], 0)
    _run_exchange(agents, nbs, 1)
    for a in agents:
        held = a.buffer.newest
        assert set(held) == set(names) - {a.name}
        assert all(m.step == 0 for m in held.values())


def test_chain_with_delay_ages_by_hops():
    names = ["u1", "u2", "u3", "u4"]
    d = 2
    agents, nbs = _agents(names, [("u1", "u2"), ("u2", "u3"), ("u3", "u4")], d)
    _run_exchange(agents, nbs, 1)
    first = agents[0].buffer.newest
    assert set(first) == {"u2"}  # only the direct neighbour at step 0
    _run_exchange_from(agents, nbs, 1, 8)
    t = 7
    held = agents[0].buffer.newest
    # u2 is one hop (age 0), u3 two hops (age d), u4 three hops (age 2d).
    assert t - held["u2"].step == 0
    assert t - held["u3"].step == d
    assert t - held["u4"].step == 2 * d


def _run_exchange_from(agents, nbs, start, stop):
    for t in range(start, stop):
        for a in agents:
            a.measure(a.state)
        exchange(agents, nbs, t)


def test_aged_message_is_rolled_forward_by_its_age():
    controls = np.tile([1.0, 0.01], (H, 1))
    msg = PlanMessage("k", 3, np.array([0.0, 0.0, 0.0, 100.0]), controls)
    est = msg.estimate(MODEL, 5, H)  # two steps old
    full = MODEL.rollout(msg.state, pad_controls(controls, 2 + H))
    np.testing.assert_allclose(est, full[2:])
    assert est.shape == (H + 1, 4)
    with pytest.raises(ValueError):
        msg.estimate(MODEL, 2, H)


def test_relay_buffer_keeps_newest_and_forwards_once():
    buf = RelayBuffer("me", 0)
    m0 = PlanMessage("a", 0, np.zeros(4), np.zeros((H, 2)))
    m1 = PlanMessage("a", 1, np.ones(4), np.zeros((H, 2)))
    assert buf.receive([m1], 1) == 1
    assert buf.receive([m0], 1) == 0  # older: ignored
    assert buf.to_forward(1) == [m1]
    assert buf.to_forward(1) == []
    assert buf.receive([PlanMessage("me", 1, np.zeros(4), np.zeros((H, 2)))], 1) == 0


def test_estimates_come_only_from_messages():
    names = ["u1", "u2", "u3", "u4"]
    agents, nbs = _agents(names, [("u1", "u2"), ("u2", "u3"), ("u3", "u4")], 0)
    _run_exchange(agents, nbs, 1)
    a1 = agents[0]
    # Change u4's internal state after the exchange: u1's estimate must not see it.
    agents[3].state = np.array([9e5, 9e5, 0.0, 100.0])
    data = a1.problem(0).data
    expected = sum(
        MODEL.rollout(np.array([100.0 * k, 0.0, 0.0, 100.0 + k]), np.zeros((H, 2)))[1:, :2]
        for k in (1, 2, 3)
    )
    np.testing.assert_allclose(data.others_position_sum, expected)
    assert data.neighbour_positions.shape == (1, H, 2)


def test_own_prediction_reuses_the_sent_message_only_while_state_and_plan_are_the_same():
    from swarmpc.control.mpc import Plan

    agents, nbs = _agents(["u1", "u2"], [("u1", "u2")], 0)
    _run_exchange(agents, nbs, 1)
    a = agents[0]
    controls = a.assumed_controls(0)
    sent = a._sent[1]
    own = a._own_states(0, controls)
    # The message's estimate (computed once, shared with the receivers) is the plain rollout.
    assert own is sent.estimate(MODEL, 0, H)
    np.testing.assert_array_equal(own, MODEL.rollout(a.state, controls))
    # A new plan (adopted after the message went out) or a new state: rolled out afresh.
    a.plan = Plan(np.full((H, 2), [1.0, 0.05]), 0, 0.0, {})
    moved = a._own_states(0, a.assumed_controls(0))
    assert moved is not own
    np.testing.assert_array_equal(moved, MODEL.rollout(a.state, a.assumed_controls(0)))
    a.plan = sent_plan = a._sent[0]
    a.state = a.state + np.array([1.0, 0.0, 0.0, 0.0])
    assert a.plan is sent_plan
    np.testing.assert_array_equal(
        a._own_states(0, controls), MODEL.rollout(a.state, controls)
    )


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_estimates_rolled_together_equal_one_at_a_time(integrator):
    # The batched rollout of many messages (the in-process table's) gives each message's own
    # estimate to the bit, for messages of several ages, short and long plans and clipped
    # speeds; and each message keeps its row (a second estimate is the cached one).
    from swarmpc.control.messages import estimate_many

    model = UAVModel(0.5, 80.0, 200.0, integrator)
    rng = np.random.default_rng(7)
    for _ in range(30):
        n, h = int(rng.integers(1, 40)), int(rng.integers(2, 30))
        made = []
        for k in range(n):
            length = int(rng.integers(0, h + 4))
            controls = np.column_stack(
                (rng.uniform(-30.0, 30.0, length), rng.uniform(-0.4, 0.4, length))
            )
            state = np.array([*rng.uniform(-1e4, 1e4, 2), rng.uniform(-9.0, 9.0),
                              rng.uniform(60.0, 220.0)])  # fmt: skip
            made.append((f"u{k}", int(rng.integers(0, 4)), state, controls))
        one = np.stack([PlanMessage(*m).estimate(model, 5, h) for m in made])
        many_msgs = [PlanMessage(*m) for m in made]
        many = estimate_many(many_msgs, model, 5, h)
        assert many.shape == (n, h + 1, 4)
        assert np.array_equal(one, many)
        assert all(m.estimate(model, 5, h) is m._cache[(5 - m.step, h)] for m in many_msgs)
    with pytest.raises(ValueError, match="used at step"):
        estimate_many([PlanMessage("u", 6, np.zeros(4), np.zeros((0, 2)))], model, 5, 3)
    assert estimate_many([], model, 5, 3).shape == (0, 4, 4)
