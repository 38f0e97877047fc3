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
