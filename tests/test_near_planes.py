"""The compiled reach test and half-planes (control/near_planes.py) give the same bits as the
array form they replace: SeparationReach.near followed by safety.separating_planes."""

from __future__ import annotations

import numpy as np
import pytest

from swarmpc.control.near_planes import near_planes, near_planes_numpy
from swarmpc.control.safety import separating_planes
from swarmpc.core.jit import numba_available
from swarmpc.cost.separation import SeparationReach

H = 40


def _case(rng: np.random.Generator, m: int) -> tuple[np.ndarray, ...]:
    own = np.cumsum(rng.normal(60.0, 20.0, (H, 2)), axis=0)
    tracks = own[None] + rng.normal(0.0, 5000.0, (m, 1, 2)) + rng.normal(0.0, 30.0, (m, H, 2))
    if m > 2:
        tracks[1, 5] = own[5]  # estimates that coincide: the normal comes from now_gap
        tracks[2, :3] = own[:3]
    now_gap = rng.normal(0.0, 300.0, (m, 2))
    if m > 2:
        now_gap[2] = 0.0  # and coincide now too: the x axis
    keep = rng.choice([0.0, 125.0, 160.0], m)
    share = rng.choice([0.5, 1.0], m)
    return own, tracks, now_gap, keep, share


@pytest.mark.parametrize("turn", [0.0, 0.25])
@pytest.mark.parametrize("m", [0, 1, 3, 12, 60])
def test_same_bits_as_the_reach_test_and_separating_planes(m, turn):
    rng = np.random.default_rng(m)
    reach = SeparationReach.from_limits(125.0, (-5.0, 5.0), (-0.1, 0.1), (80.0, 200.0), 0.5, H)
    plan = rng.uniform([-5.0, -0.1], [5.0, 0.1], (H, 2))
    for _ in range(5):
        own, tracks, now_gap, keep, share = _case(rng, m)
        extra = np.maximum(keep - reach.min_distance, 0.0)
        want_chosen = reach.near(own, tracks, plan, extra, share)
        want = separating_planes(own, np.ascontiguousarray(tracks[want_chosen]),
                                 keep[want_chosen], share[want_chosen],
                                 now_gap[want_chosen], turn)  # fmt: skip
        limit = reach.min_distance + reach.margins(plan)[None] / share[:, None] + extra[:, None]
        forms = [False, True] if numba_available() else [False]
        for compiled in forms:
            chosen, planes = near_planes(own, tracks, now_gap, limit, keep, share, compiled,
                                         turn)  # fmt: skip
            assert np.array_equal(chosen, want_chosen)
            assert planes.shape == want.shape == (int(want_chosen.sum()), H, 3)
            assert np.array_equal(planes, want)  # bit for bit (0.0 == -0.0 aside)
        assert np.array_equal(near_planes_numpy(own, tracks, now_gap, limit, keep, share,
                                                turn)[1], want)  # fmt: skip
    if m >= 12:
        assert 0 < want_chosen.sum() < m  # the cases test both outcomes


def test_planes_keep_signed_zero_and_tie_rows_as_the_reference():
    own = np.zeros((H, 2))
    tracks = np.zeros((2, H, 2))  # coincide at every step
    now_gap = np.array([[0.0, 0.0], [0.0, -3.0]])
    limit = np.full((2, H), 10.0)
    keep, share = np.array([100.0, 100.0]), np.array([0.5, 0.5])
    want = separating_planes(own, tracks, keep, share, now_gap)
    for compiled in [False, True] if numba_available() else [False]:
        _, planes = near_planes(own, tracks, now_gap, limit, keep, share, compiled)
        assert np.array_equal(planes, want)
        assert np.array_equal(np.signbit(planes), np.signbit(want))
        assert np.array_equal(planes[1, :, :2], np.tile([0.0, -1.0], (H, 1)))


def test_same_bits_in_conflicts_where_the_side_rule_and_the_miss_vector_both_pick():
    # Others converging on this UAV's path from both sides and head-on, closer than the
    # keep-out at some steps: some pairs keep their sides, others take the miss vector.
    rng = np.random.default_rng(7)
    k = np.arange(1, H + 1)[:, None].astype(float)
    own = np.hstack((130.0 * 0.5 * k, np.zeros_like(k)))
    tracks, now_gap = [], []
    for _ in range(16):
        start = rng.uniform([-200.0, -300.0], [400.0, 300.0])
        heading = rng.uniform(-0.5, 0.5) + (np.pi if rng.random() < 0.3 else 0.0)
        if start[1] > 0 and heading < np.pi / 2:
            heading = -abs(heading)  # from above: towards the path
        v = rng.uniform(110.0, 150.0) * 0.5 * np.array([np.cos(heading), np.sin(heading)])
        if heading > np.pi / 2:
            start[0] += 2000.0  # head-on: from ahead
        tracks.append(start + v * k)
        now_gap.append(start)
    tracks, now_gap = np.array(tracks), np.array(now_gap)
    keep = np.full(16, 125.0)
    share = rng.choice([0.5, 1.0], 16)
    limit = np.full((16, H), 1e9)
    want = near_planes_numpy(own, tracks, now_gap, limit, keep, share, 0.25)[1]
    if numba_available():
        assert np.array_equal(near_planes(own, tracks, now_gap, limit, keep, share, True,
                                          0.25)[1], want)  # fmt: skip
    gap = tracks - own
    conflict = np.hypot(gap[..., 0], gap[..., 1]) < 125.0
    tie = now_gap / np.hypot(now_gap[:, 0], now_gap[:, 1])[:, None]
    side = [bool(np.all(want[m, conflict[m], :2] == tie[m]))
            for m in range(16) if conflict[m].any()]  # fmt: skip
    assert any(side) and not all(side)
