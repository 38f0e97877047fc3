"""Which UAVs enter the separation term (cost/separation.py: SeparationReach): the departure
bound holds for every plan in the input box, the test keeps far UAVs out and converging ones in,
and two columns on the wrong sides still swap without closing below the minimum."""

from __future__ import annotations

import numpy as np
import pytest

from swarmpc.config.load import parse_scenario
from swarmpc.core.model import UAVModel
from swarmpc.cost.separation import (
    SeparationReach,
    avoid_steps,
    departure_bound,
    separation_lookahead,
)
from swarmpc.sim.loop import simulate

ACCEL, YAW, SPEED, DT, H = (-5.0, 5.0), (-0.1, 0.1), (80.0, 200.0), 0.5, 40


def _plans(rng: np.random.Generator, count: int) -> np.ndarray:
    """Plans ``(count, H, 2)`` inside the box: uniform, bang-bang and turn-then-reverse ones."""
    lo, hi = np.array([ACCEL[0], YAW[0]]), np.array([ACCEL[1], YAW[1]])
    plans = rng.uniform(lo, hi, (count, H, 2))
    plans[::3] = np.where(rng.random((len(plans[::3]), H, 2)) < 0.5, lo, hi)
    plans[1::3, : H // 2, 1], plans[1::3, H // 2 :, 1] = YAW[1], YAW[0]
    return plans


@pytest.mark.parametrize("integrator", ["euler", "rk4"])
def test_no_plan_in_the_box_departs_further_than_the_bound(integrator):
    model = UAVModel(DT, *SPEED, integrator)
    rng = np.random.default_rng(11)
    worst = 0.0
    for trial in range(40):
        z0 = np.array([0.0, 0.0, rng.uniform(-3.0, 3.0), rng.uniform(*SPEED)])
        own = _plans(rng, 1)[0] if trial % 2 else np.zeros((H, 2))
        bound = departure_bound(own, ACCEL, YAW, SPEED, DT, rk4=integrator == "rk4")
        assert bound.shape == (H,) and np.all(np.diff(bound) >= 0.0)
        others = _plans(rng, 30)
        gap = model.rollout(z0, others)[:, 1:, :2] - model.rollout(z0, own)[1:, :2]
        dist = np.hypot(gap[..., 0], gap[..., 1])
        assert np.all(dist <= bound + 1e-9)
        worst = max(worst, float(np.max(dist[:, 1:] / bound[1:])))
    assert worst > 0.5  # and not a vacuous bound: some plan gets more than half way


def test_first_euler_position_is_fixed_and_the_bound_grows_with_the_input_gap():
    straight = departure_bound(np.zeros((H, 2)), ACCEL, YAW, SPEED, DT)
    hard_left = departure_bound(np.tile([0.0, YAW[1]], (H, 1)), ACCEL, YAW, SPEED, DT)
    assert straight[0] == 0.0  # step 1 of forward Euler moves with the current state only
    assert np.all(hard_left[1:] > straight[1:])  # a plan at its limit can be departed from more
    assert straight[-1] < 2.0 * SPEED[1] * H * DT  # tighter than both flying at top speed


def test_the_look_ahead_is_long_enough_to_move_aside():
    steps = avoid_steps(100.0, SPEED[0], YAW[1], DT)
    assert steps == 13  # the defaults: 5.05 s of a hard turn at 80 m/s, plus two steps
    # Turning as hard as possible at the slowest speed, the UAV is min_separation aside of its
    # straight path by step L − 1 (the last step is the one the new plan needs to be sent).
    track = UAVModel(DT, *SPEED).rollout(np.array([0.0, 0.0, 0.0, SPEED[0]]),
                                         np.tile([0.0, YAW[1]], (steps, 1)))  # fmt: skip
    assert track[steps - 1, 1] >= 100.0 > track[steps - 3, 1]
    assert avoid_steps(0.0, SPEED[0], YAW[1], DT) == 0
    with pytest.raises(ValueError, match="yaw_rate_max"):
        avoid_steps(100.0, SPEED[0], 0.0, DT)


def test_the_constraint_looks_three_sidesteps_ahead_within_the_horizon():
    one = avoid_steps(125.0, SPEED[0], YAW[1], DT)
    assert one == 14  # the default keep-out, 125 m
    assert separation_lookahead(125.0, SPEED[0], YAW[1], DT, 80) == 3 * one
    assert separation_lookahead(125.0, SPEED[0], YAW[1], DT, 40) == 40  # the whole horizon
    assert separation_lookahead(125.0, SPEED[0], YAW[1], DT, 10) == 10


def _straight(start, heading, speed=135.0):
    k = np.arange(1, H + 1)[:, None]
    return np.asarray(start) + speed * DT * k * np.array([np.cos(heading), np.sin(heading)])


def test_far_uavs_stay_out_and_converging_ones_come_in():
    reach = SeparationReach.from_limits(100.0, ACCEL, YAW, SPEED, DT, H)
    assert reach.lookahead == 13
    own = _straight([0.0, 0.0], 0.0)
    others = np.stack([
        _straight([0.0, 2000.0], 0.0),  # 2 km abreast on a parallel track: out
        _straight([0.0, 600.0], 0.0),  # 600 m abreast: out (100 m + R(13) = 587.5 m)
        _straight([0.0, 500.0], 0.0),  # 500 m abreast: a candidate can get there, in
        _straight([4000.0, 0.0], np.pi),  # 4 km ahead, head on: the paths meet at step 30, in
        _straight([2700.0, -2700.0], np.pi / 2),  # crosses our track at step 40, in
        _straight([-8000.0, 0.0], np.pi),  # 8 km behind, flying away: out
    ])  # fmt: skip
    near = reach.near(own, others, np.zeros((H, 2)))
    assert near.tolist() == [False, False, True, True, True, False]
    # Within the look-ahead the test is exact: no candidate comes within 100 m of a UAV left out.
    model = UAVModel(DT, *SPEED)
    candidates = _plans(np.random.default_rng(3), 200)
    paths = model.rollout(np.array([0.0, 0.0, 0.0, 135.0]), candidates)[:, 1 : 1 + 13, :2]
    for m in np.flatnonzero(~near):
        gap = paths - others[m, :13]
        assert np.hypot(gap[..., 0], gap[..., 1]).min() >= 100.0


def _columns_on_the_wrong_sides(steps: int) -> dict:
    # One column of UAVs per side, each UAV starting on the other side's slot: they must cross.
    uavs, offsets = [], {}
    for side, left in (("left", 300.0), ("right", -300.0)):
        name = f"{side}1"
        offsets[name] = [0.0, left]
        uavs.append({"name": name, "position_m": [0.0, -left], "heading_deg": 0.0,
                     "speed_mps": 135.0})  # fmt: skip
    return {
        "name": "swap",
        "simulation": {"dt_s": DT, "steps": steps, "seed": 0},
        "uav": uavs,
        "communication": {"topology": "ring"},
        "reference": {"kind": "line", "start_m": [0.0, 0.0], "heading_deg": 0.0,
                      "speed_mps": 135.0},
        "formation": {"offsets_m": offsets},
        # A cheaper solver than the default keeps the test to seconds; the separation weight is
        # the default (1e5; with the former default 1000 the pair closed to ~25 m here).
        "solver": {"population": 12, "iterations": 10},
    }  # fmt: skip


@pytest.mark.parametrize("seed", [0, 1])
def test_two_columns_on_the_wrong_sides_swap_without_closing_below_the_minimum(seed):
    # Without safety.margin_m (the default, 25 m here) the pair closed to 92-99 m (6 seeds).
    # Side by side at the same speed the two must first break the tie (one ahead, one behind);
    # that took up to 41 s (seed 1), so the run is 75 s.
    data = _columns_on_the_wrong_sides(150)
    data["simulation"]["seed"] = seed
    log = simulate(parse_scenario(data))
    xy = log.states[:, :, :2]
    gap = np.hypot(*(xy[:, 0] - xy[:, 1]).T)
    assert gap.min() >= 100.0
    # Started 600 m apart at the same x, parallel: at step 0 neither is in the other's term.
    # They end on their own sides, within 20 m of their slots' lateral offsets.
    left = {n: k for k, n in enumerate(log.names)}
    assert abs(xy[-1, left["left1"], 1] - 300.0) < 20.0
    assert abs(xy[-1, left["right1"], 1] + 300.0) < 20.0
