"""Move blocking (mpc.block_steps) through decode/encode/bounds, and the separation term's
pruning to the UAVs within reach."""

from __future__ import annotations

import numpy as np
import pytest

from snapshots import first_problems_of
from swarmpc.config.load import parse_scenario
from swarmpc.control.mpc import candidates_from, control_bounds, decode, encode
from swarmpc.core.model import UAVModel
from swarmpc.cost.separation import reach_m


@pytest.mark.parametrize(("horizon", "block"), [(10, 1), (10, 3), (40, 4), (7, 7)])
def test_decode_holds_each_decision_and_encode_inverts_it(horizon, block):
    rng = np.random.default_rng(horizon * block)
    n = -(-horizon // block)
    bounds = control_bounds((-5.0, 5.0), (-0.1, 0.1), horizon, block)
    assert bounds.lower.shape == (2 * n,)
    x = bounds.from_unit(rng.random((4, 2 * n)))
    controls = decode(x, horizon, block)
    assert controls.shape == (4, horizon, 2)
    for k in range(horizon):
        np.testing.assert_array_equal(controls[:, k, 0], x[:, k // block])
        np.testing.assert_array_equal(controls[:, k, 1], x[:, n + k // block])
    np.testing.assert_array_equal(encode(controls, block), x)


def test_shifted_blocked_plan_encodes_to_the_blocks_ahead():
    # A plan shifted by one step (the warm start) keeps each block's value: encode picks the
    # first step of each new block, which lies inside the old block of the same index.
    x = np.array([1.0, 2.0, 3.0, -1.0, -2.0, -3.0])
    plan = decode(x, 12, 4)
    shifted = np.concatenate((plan[1:], plan[-1:]))
    np.testing.assert_array_equal(encode(shifted, 4), x)


def test_blocked_rollout_equals_the_expanded_one():
    model = UAVModel(0.5, 80.0, 200.0)
    rng = np.random.default_rng(1)
    state = np.array([0.0, 0.0, 0.3, 130.0])
    x = control_bounds((-5.0, 5.0), (-0.1, 0.1), 10, 3).from_unit(rng.random((5, 8)))
    blocked = candidates_from(model, state, x, 10, 3)
    expanded = candidates_from(model, state, decode(x, 10, 3).transpose(0, 2, 1).reshape(5, 20),
                               10)  # fmt: skip
    np.testing.assert_array_equal(blocked.x, expanded.x)
    np.testing.assert_array_equal(blocked.accel, expanded.accel)


def _three_in_a_row(far_m, min_sep=100.0):
    uavs = [
        {"name": n, "position_m": [0.0, y], "heading_deg": 0.0, "speed_mps": 130.0}
        for n, y in (("a", 0.0), ("b", 300.0), ("c", 300.0 + far_m))
    ]
    return parse_scenario({
        "name": "reach",
        "simulation": {"dt_s": 0.5, "steps": 5, "seed": 0},
        "uav": uavs,
        "communication": {"links": [["a", "b"], ["b", "c"]]},
        "reference": {"kind": "line", "start_m": [0.0, 0.0], "heading_deg": 0.0,
                      "speed_mps": 130.0},
        "formation": {"offsets_m": {"a": [0.0, -300.0], "b": [0.0, 0.0], "c": [0.0, 300.0]}},
        "safety": {"min_separation_m": min_sep},
        "trigger": {},
    })  # fmt: skip


def test_only_uavs_within_reach_enter_the_separation_term():
    scenario = _three_in_a_row(far_m=1.0e5)
    reach = reach_m(100.0, scenario.limits.speed_mps[1], scenario.mpc.horizon, 0.5)
    assert 300.0 < reach < 1.0e5
    _, problems = first_problems_of(scenario)
    others = {p.name: p.data.others()[0].shape[0] for p in problems}
    assert others == {"a": 1, "b": 1, "c": 0}  # c is far from both; a and b see each other
    near = first_problems_of(_three_in_a_row(far_m=300.0))[1]
    assert {p.name: p.data.others()[0].shape[0] for p in near} == {"a": 2, "b": 2, "c": 2}


def test_min_separation_zero_turns_the_term_off():
    setup, problems = first_problems_of(_three_in_a_row(300.0, min_sep=0.0))
    assert setup.cost.weights["separation"] == 0.0
    assert all(p.data.others()[0].shape[0] == 0 for p in problems)
