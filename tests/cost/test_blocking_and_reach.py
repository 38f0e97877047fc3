"""Move blocking (mpc.block_steps) through decode/encode/bounds, and the separation term's
pruning to the UAVs within reach."""

from __future__ import annotations

import numpy as np
import pytest

from first_problems import first_problems_of
from swarmpc.config.load import parse_scenario
from swarmpc.control.mpc import candidates_from, control_bounds, decode, encode
from swarmpc.core.model import UAVModel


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


def _three_in_a_row(far_m, min_sep=100.0, c_ahead_m=0.0, c_heading_deg=0.0, margin=0.0):
    uavs = [
        {"name": n, "position_m": [x, y], "heading_deg": h, "speed_mps": 130.0}
        for n, x, y, h in (("a", 0.0, 0.0, 0.0), ("b", 0.0, 300.0, 0.0),
                           ("c", c_ahead_m, 300.0 + far_m, c_heading_deg))
    ]  # fmt: skip
    return parse_scenario({
        "name": "reach",
        "simulation": {"dt_s": 0.5, "steps": 5, "seed": 0},
        "uav": uavs,
        "communication": {"links": [["a", "b"], ["b", "c"]]},
        "reference": {"kind": "line", "start_m": [0.0, 0.0], "heading_deg": 0.0,
                      "speed_mps": 130.0},
        "formation": {"offsets_m": {"a": [0.0, -300.0], "b": [0.0, 0.0], "c": [0.0, 300.0]}},
        # margin 0: the reach geometry below is worked out for the term acting at min_sep.
        "safety": {"min_separation_m": min_sep} | ({} if margin is None else {"margin_m": margin}),
        "trigger": {},
    })  # fmt: skip


def others_in_terms(scenario):
    return {p.name: p.data.others()[0].shape[0] for p in first_problems_of(scenario)[1]}


def test_only_uavs_within_reach_enter_the_separation_term():
    # At step 0 every plan holds speed and heading: three parallel tracks.
    setup, _ = first_problems_of(_three_in_a_row(far_m=1.0e5))
    assert setup.specs["a"].separation.lookahead == 13  # the defaults (H = 40)
    # With the default margin (25 m with the default limits) the term and its reach act
    # within 125 m, and the look-ahead grows to the steps needed to move 125 m aside.
    with_margin, _ = first_problems_of(_three_in_a_row(far_m=1.0e5, margin=None))
    assert with_margin.specs["a"].separation.min_distance == 125.0
    assert with_margin.specs["a"].separation.lookahead == 14
    assert others_in_terms(_three_in_a_row(far_m=1.0e5)) == {"a": 1, "b": 1, "c": 0}
    # 2 km abreast, on a parallel track: out (the old test, 8.1 km of reach, took it in).
    assert others_in_terms(_three_in_a_row(far_m=2000.0)) == {"a": 1, "b": 1, "c": 0}
    # A candidate gets at most R(13) = 487.5 m from its estimate within the 13 steps; its
    # half-plane lets it move half the slack towards the other (the default share), so an
    # other UAV is in reach within 100 + 2 x 487.5 m. 300 m: in every term, and c, 600 m
    # from a, too; 900 m: c in b's term, 1200 m from a: out.
    assert others_in_terms(_three_in_a_row(far_m=300.0)) == {"a": 2, "b": 2, "c": 2}
    assert others_in_terms(_three_in_a_row(far_m=900.0)) == {"a": 1, "b": 2, "c": 1}
    # 3 km ahead of b and head on: the estimated paths meet within the horizon, so c is in
    # b's term (and b in c's) though it is far now; a's path passes 300 m aside of c's: in.
    head_on = _three_in_a_row(far_m=0.0, c_ahead_m=3000.0, c_heading_deg=180.0)
    assert others_in_terms(head_on) == {"a": 2, "b": 2, "c": 2}


def test_min_separation_zero_turns_the_term_off():
    setup, problems = first_problems_of(_three_in_a_row(300.0, min_sep=0.0))
    assert setup.cost.weights["separation"] == 0.0
    assert all(p.data.others()[0].shape[0] == 0 for p in problems)
