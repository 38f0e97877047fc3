"""The fault-free exchange as array operations (sim/flood.py) against the round-by-round one."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from benchmark_modules import benchmark_module
from swarmpc.config.load import parse_scenario
from swarmpc.control.agent import Agent, AgentSpec
from swarmpc.control.messages import MessageCounts
from swarmpc.control.triggers import TriggerPolicy, TriggerThresholds
from swarmpc.core.model import UAVModel
from swarmpc.core.reference import LineReference
from swarmpc.cost.terms import CostFunction, NoFlyZones, TrackingTerm
from swarmpc.sim import flood as flood_module
from swarmpc.sim.flood import Flood, close_pairs
from swarmpc.sim.loop import simulate
from swarmpc.sim.transport import LOCAL_RUN, exchange

MODEL = UAVModel(0.5, 80.0, 200.0)
H = 5


def _agents(names: list[str], links: list[tuple[str, str]], xs: list[float]):
    # Not through Topology, which refuses a graph in two parts (a swarm split by faults).
    adjacency: dict[str, set[str]] = {n: set() for n in names}
    for a, b in links:
        adjacency[a].add(b)
        adjacency[b].add(a)
    policy = TriggerPolicy.build(False, "", TriggerThresholds(max_interval_steps=H))
    agents = []
    for n, x in zip(names, xs, strict=True):
        nbs = tuple(sorted(adjacency[n]))
        spec = AgentSpec(
            name=n, n_uavs=len(names), neighbours=nbs,
            desired_distance=np.full(len(nbs), 100.0), desired_bearing=np.zeros(len(nbs)),
            model=MODEL, reference=LineReference((0.0, 0.0), 0.0, 100.0),
            cost=CostFunction((TrackingTerm(100.0),), {"tracking": 1.0}),
            zones=NoFlyZones.empty(), horizon=H, policy=policy,
        )  # fmt: skip
        agents.append(Agent(spec, np.array([x, 0.3 * x, 0.0, 100.0])))
    return agents, {n: tuple(sorted(adjacency[n])) for n in names}


CASES = {
    "chain": ([("u1", "u2"), ("u2", "u3"), ("u3", "u4"), ("u4", "u5")], 0.0),
    "chain, sense range": ([("u1", "u2"), ("u2", "u3"), ("u3", "u4"), ("u4", "u5")], 250.0),
    "star": ([("u3", "u1"), ("u3", "u2"), ("u3", "u4"), ("u3", "u5")], 0.0),
    "two parts, sense range": ([("u1", "u2"), ("u4", "u5")], 120.0),
    "two parts": ([("u1", "u2"), ("u3", "u4"), ("u4", "u5")], 0.0),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_flood_counts_and_holds_what_the_rounds_do(case):
    links, sense = CASES[case]
    names = ["u1", "u2", "u3", "u4", "u5"]
    slow, nbs = _agents(names, links, [0.0, 100.0, 200.0, 310.0, 620.0])
    fast = copy.deepcopy(slow)
    counts_slow = {n: MessageCounts() for n in names}
    counts_fast = {n: MessageCounts() for n in names}
    sizes_slow: dict = {}
    sizes_fast: dict = {}
    flood = Flood(names, nbs)
    for t in range(4):
        for a, b in zip(slow, fast, strict=True):
            a.measure(a.state + np.array([10.0 * t, 0, 0, 0]))
            b.measure(b.state + np.array([10.0 * t, 0, 0, 0]))
        exchange(slow, nbs, t, counts_slow, None, sizes_slow, sense)
        assert flood.applies(fast)
        flood.run(fast, t, counts_fast, sizes_fast, sense, LOCAL_RUN)
        for a, b in zip(slow, fast, strict=True):
            held_a = {s: (m.step, m.state.tolist()) for s, m in a.buffer.newest.items()}
            held_b = {s: (m.step, m.state.tolist()) for s, m in b.buffer.newest.items()}
            assert held_a == held_b
            assert b.buffer.idle
            everyone = len(held_b) == len(names) - 1 and all(m[0] == t for m in held_b.values())
            assert (b.buffer.shared is not None) == everyone
        assert {n: c.as_dict() for n, c in counts_slow.items()} == {
            n: c.as_dict() for n, c in counts_fast.items()
        }
    assert counts_fast["u1"].received > 0


def test_close_pairs_is_the_distance_test():
    rng = np.random.default_rng(3)
    xy = rng.uniform(0.0, 1000.0, size=(40, 2))
    got = close_pairs(xy, 300.0)
    d = np.hypot(*(xy[:, None] - xy[None]).transpose(2, 0, 1))
    want = (d <= 300.0) & ~np.eye(40, dtype=bool)
    np.testing.assert_array_equal(got, want)


def _grid(n: int, steps: int):
    with benchmark_module("bench_generality", "generality_results") as module:
        case = module.Case(n=n, shape="grid", topology="grid", reference="line", seed=0)
        data = module.case_data(case, steps)
    data["trigger"] = {"enabled": False}
    return parse_scenario(data)


def test_a_grid_run_equals_the_round_by_round_exchange(monkeypatch):
    """The same bits: states, controls, costs, and the messages and bytes counted (the shared
    table's sums add the others' positions in the order each agent adds them)."""
    scenario = _grid(9, 6)
    fast = simulate(scenario)
    monkeypatch.setattr(flood_module.Flood, "applies", lambda self, agents: False)
    slow = simulate(scenario)
    assert fast.network == slow.network
    np.testing.assert_array_equal(fast.states, slow.states)
    np.testing.assert_array_equal(fast.controls, slow.controls)
    np.testing.assert_array_equal(fast.cost, slow.cost)
