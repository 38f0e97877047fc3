"""The side rule: converging pairs apart from the rest keep their present sides."""

from __future__ import annotations

import numpy as np
import pytest

from swarmpc import simulate
from swarmpc.config.load import parse_scenario
from swarmpc.control.safety import RIGHT_HAND_BIAS, separating_planes
from swarmpc.control.sides import conflict_counts, keep_sides, side_rule


def _converging_abreast() -> tuple[np.ndarray, np.ndarray]:
    # i above m, both flying about +x and closing across at 50 m/s.
    k = np.arange(1, 21)[:, None].astype(float)
    return np.hstack((125.0 * k, 100.0 - 25.0 * k)), np.hstack((130.0 * k, -100.0 + 25.0 * k))


def test_a_pair_converging_abreast_apart_from_the_rest_keeps_its_sides():
    # The miss vector would part them along track (speed changes: slow); the side rule keeps
    # the gap now as the normal (turning away), and the two rows still add up to d.
    pi, pm = _converging_abreast()
    d = 125.0
    args_i = (pi, pm[None], np.array([d]), np.array([0.5]), np.array([[0.0, -200.0]]))
    args_m = (pm, pi[None], np.array([d]), np.array([0.5]), np.array([[0.0, 200.0]]))
    ri = separating_planes(*args_i, RIGHT_HAND_BIAS)
    rm = separating_planes(*args_m, RIGHT_HAND_BIAS)
    conflict = np.hypot(*(pm - pi).T) < d
    assert conflict.sum() >= 4
    assert np.abs(ri[0, conflict, 0]).max() > 0.5  # the miss vector: mostly along track
    si = keep_sides(ri, *args_i, np.array([True]))[0]
    sm = keep_sides(rm, *args_m, np.array([True]))[0]
    np.testing.assert_allclose(si[conflict, :2], [[0.0, -1.0]] * int(conflict.sum()), atol=0)
    np.testing.assert_allclose(sm[conflict, :2], [[0.0, 1.0]] * int(conflict.sum()), atol=0)
    np.testing.assert_allclose(si[conflict, 2] + sm[conflict, 2], -d, rtol=1e-12)
    assert np.array_equal(si[~conflict], ri[0, ~conflict])  # apart: the plain rows stay
    # Not apart from the rest (a crowd): the miss vector stays.
    assert np.array_equal(keep_sides(ri, *args_i, np.array([False])), ri)


def test_the_side_rule_leaves_head_on_pairs_to_the_miss_vector():
    # Head-on the gap now is along both headings: keeping the sides would mean stopping.
    k = np.arange(1, 21)[:, None].astype(float)
    pi = np.hstack((50.0 * k, np.zeros_like(k)))
    pm = np.hstack((1000.0 - 50.0 * k, 10.0 + np.zeros_like(k)))
    args = (pi, pm[None], np.array([125.0]), np.array([0.5]), pm[:1] - pi[0] + [[50.0, 0.0]])
    rows = separating_planes(*args, RIGHT_HAND_BIAS)
    assert np.array_equal(keep_sides(rows, *args, np.array([True])), rows)


def test_conflict_counts_count_the_others_each_row_comes_too_close_to():
    k = np.arange(1, 6)[:, None].astype(float)
    line = np.hstack((100.0 * k, np.zeros_like(k)))
    table = np.stack([line + np.array([0.0, y]) for y in (0.0, 100.0, 400.0, 500.0, 2000.0)])
    assert conflict_counts(table, np.array([0, 1, 2, 3, 4]), 125.0).tolist() == [1, 1, 1, 1, 0]
    assert conflict_counts(table, np.array([2]), 501.0).tolist() == [3]  # 400, 300, 100 m
    assert conflict_counts(table, np.zeros(0, dtype=int), 125.0).shape == (0,)


def test_conflict_counts_with_bounding_boxes_are_the_same_counts():
    # The boxes only skip UAVs that cannot come within the keep-out: on random crowds, paths
    # that touch at a box's edge, and boxes over more steps than the table's (or taken from the
    # table), the counts equal every pair compared at every step.
    from swarmpc.control.held import box_gaps

    rng = np.random.default_rng(11)
    conflicts = skipped = 0
    for trial in range(40):
        n, steps = int(rng.integers(2, 60)), int(rng.integers(1, 12))
        start = rng.uniform(-3000.0, 3000.0, (n, 1, 2))
        velocity = rng.uniform(-150.0, 150.0, (n, 1, 2))
        longer = start + velocity * np.arange(1, steps + 4)[None, :, None]  # (n, steps+3, 2)
        table = longer[:, :steps]
        if trial % 4 == 0:  # two paths exactly the keep-out apart along x
            table[1] = table[0] + np.array([125.0, 0.0])
        xy = longer if trial % 2 else table
        boxes = np.stack((xy[..., 0].min(1), xy[..., 0].max(1), xy[..., 1].min(1),
                          xy[..., 1].max(1)), axis=1)  # fmt: skip
        rows = rng.choice(n, size=min(n, 4), replace=False)
        gap = table[None] - table[rows][:, None]  # every pair, every step: the reference
        near = (np.hypot(gap[..., 0], gap[..., 1]) < 125.0).any(axis=-1)
        near[np.arange(rows.shape[0]), rows] = False
        plain = near.sum(axis=1)
        assert np.array_equal(conflict_counts(table, rows, 125.0, boxes), plain)
        assert np.array_equal(conflict_counts(table, rows, 125.0), plain)
        conflicts += int(plain.sum())
        skipped += int(sum((box_gaps(boxes[r], boxes) > 125.0).sum() for r in rows))
    assert conflicts > 20 and skipped > 1000  # both kinds of UAV were met


@pytest.mark.parametrize(
    "headings, speeds", [((-20.0, 15.0), (125.0, 135.0)), ((-15.0, 20.0), (135.0, 125.0))]
)
def test_a_pair_converging_from_close_starts_turns_away_in_closed_loop(headings, speeds):
    # 220 m apart and closing at about 80 m/s: turning away at the limits keeps 105 m (the
    # best constant inputs from the start); parted along track by the miss vector, 81 m.
    data = {
        "name": "pair-converging-v1", "simulation": {"steps": 24, "seed": 0},
        "uav": [{"name": "a", "position_m": [0.0, 110.0], "heading_deg": headings[0],
                 "speed_mps": speeds[0]},
                {"name": "b", "position_m": [0.0, -110.0], "heading_deg": headings[1],
                 "speed_mps": speeds[1]}],
        "communication": {"topology": "complete"},
        "reference": {"kind": "line", "start_m": [0.0, 0.0], "heading_deg": 0.0,
                      "speed_mps": 135.0},
        "formation": {"shape": "line", "spacing_m": 300.0},
    }  # fmt: skip
    log = simulate(parse_scenario(data))
    p = log.states[:, :, :2]
    assert np.hypot(*(p[:, 0] - p[:, 1]).T).min() >= 100.0
    assert log.controls[0, 0, 1] > 0.0 > log.controls[0, 1, 1]  # a turns left, b right: apart


def test_side_rule_keeps_sides_only_for_current_pairs_apart_from_the_rest():
    pi, pm = _converging_abreast()
    d = 125.0
    args = (pi, pm[None], np.array([d]), np.array([0.5]), np.array([[0.0, -200.0]]))
    rows = separating_planes(*args, RIGHT_HAND_BIAS)
    look = 20
    alone = np.stack([pi, pm])[:, :look]
    kept = side_rule(rows, *args, np.array([0]), alone, 0, np.array([1]), d)
    assert np.array_equal(kept, keep_sides(rows, *args, np.array([True])))
    assert not np.array_equal(kept, rows)
    # A stale estimate of the other: no side rule.
    assert np.array_equal(side_rule(rows, *args, np.array([2]), alone, 0, np.array([1]), d), rows)
    # A third UAV in conflict with the other (on its path, 50 m off): no side rule.
    crowd = np.concatenate((alone, (pm + np.array([0.0, -50.0]))[None, :look]))
    assert np.array_equal(side_rule(rows, *args, np.array([0]), crowd, 0, np.array([1]), d), rows)
