"""The centre-tracking pull on one UAV does not depend on the formation's size (N/3 scaling).

With the factor N/3 the gradient of the tracking term with respect to one UAV's own position is
2 (N/3)(p̂_c − r)/(N s_p²) = 2 E/(3 s_p²) at every N: the paper's pull at N = 3. A factor that
grows faster (the former (N/3)²) makes every UAV answer the same centre error harder as N
grows, and the formation overshoots (docs/method.md).
"""

from __future__ import annotations

import numpy as np
import pytest

from swarmpc.cost.base import Candidates, LocalData
from swarmpc.cost.tracking import TerminalTerm, TrackingTerm

H = 5
ERROR_M = np.array([40.0, -25.0])  # the estimated centre's error to the reference


def _data(n_uavs: int, own: np.ndarray) -> LocalData:
    # The others sit where the centre is ERROR_M off the reference (at the origin).
    others = np.tile(n_uavs * ERROR_M - own, (H, 1))
    return LocalData(
        neighbour_positions=np.zeros((0, H, 2)),
        neighbour_mask=np.zeros(0),
        desired_distance=np.zeros(0),
        desired_bearing=np.zeros(0),
        others_position_sum=others,
        n_uavs=n_uavs,
        reference_position=np.zeros((H, 2)),
        reference_heading=np.zeros(H),
        previous_control=np.zeros(2),
        slot_offset=np.zeros(2),
        others_positions=np.zeros((0, H, 2)),
        others_mask=np.zeros(0),
    )


def _pull(term, n_uavs: int) -> np.ndarray:
    """Central-difference gradient of the term with respect to the UAV's x and y, ``(2,)``."""
    own = np.array([300.0, 100.0])
    data = _data(n_uavs, own)
    step = 1e-3
    shifts = np.array([[step, 0.0], [-step, 0.0], [0.0, step], [0.0, -step]])
    positions = np.broadcast_to(own + shifts[:, None, :], (4, H, 2)).copy()
    cand = Candidates(positions, np.zeros((4, H)), np.zeros((4, H, 2)))
    cost = term(cand, data)
    return np.array([cost[0] - cost[1], cost[2] - cost[3]]) / (2 * step)


@pytest.mark.parametrize("term", [TrackingTerm(100.0), TerminalTerm(100.0)])
def test_the_pull_on_one_uav_is_the_same_at_every_formation_size(term):
    steps = H if isinstance(term, TrackingTerm) else 1
    expected = 2.0 * ERROR_M / 3.0 / 100.0**2 * steps  # the paper's, at N = 3
    for n in (3, 4, 10, 30, 100):
        np.testing.assert_allclose(_pull(term, n), expected, rtol=1e-6)
