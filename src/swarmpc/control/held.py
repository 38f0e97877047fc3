"""Every UAV's message of one step, held once for the in-process agents that hold them all.

After the exchange of a step without faults, every agent of a connected swarm holds the same
messages: the step's message of every other UAV. :class:`SharedHeld` keeps them once, sorted by
sender, with what every agent would otherwise compute from them for itself: their estimates
stacked ``(N, H+1, 4)``, the running sums of the estimated positions and each estimated path's
bounding box. An agent's view is the table without its own row (:meth:`Agent._know
<swarmpc.control.agent.Agent>`), so building its local problem costs O(N) array work instead of
O(N) Python calls on N messages. The values are computed from the messages alone, as each
agent would compute them (:meth:`PlanMessage.estimate`, which caches per message), so sharing
them reads no agent's memory.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from swarmpc.control.messages import PlanMessage, estimate_many
from swarmpc.core.model import UAVModel

__all__ = ["SharedHeld", "box_gaps"]


class SharedHeld:
    """The messages of one step from N UAVs, sorted by sender.

    Parameters
    ----------
    messages
        One message per UAV, all of the same step, sorted by sender.
    """

    def __init__(self, messages: Sequence[PlanMessage]) -> None:
        self.messages = tuple(messages)
        self.senders = tuple(m.sender for m in self.messages)
        self.index = {s: k for k, s in enumerate(self.senders)}
        self.step = self.messages[0].step if self.messages else -1
        self.by_sender = dict(zip(self.senders, self.messages, strict=True))
        self._estimates: dict[tuple[int, int], np.ndarray] = {}
        self._sums: dict[tuple[int, int], np.ndarray] = {}
        self._boxes: dict[tuple[int, int], np.ndarray] = {}

    def estimates(self, model: UAVModel, horizon: int) -> np.ndarray:
        """Every sender's estimate at steps ``step .. step+H``, ``(N, H+1, 4)`` (read-only)."""
        key = (id(model), horizon)
        hit = self._estimates.get(key)
        if hit is None:
            hit = estimate_many(self.messages, model, self.step, horizon)
            hit.setflags(write=False)
            self._estimates[key] = hit
        return hit

    def others_sum(self, row: int, model: UAVModel, horizon: int) -> np.ndarray:
        """Σ over the senders but ``row`` of the estimated positions at steps 1..H, ``(H, 2)``
        m, added in sender order one after the other: the same bits as the sum an agent
        forms from its own messages (numpy adds along the first axis row after row), from the
        running sums up to ``row`` and the rows after it."""
        key = (id(model), horizon)
        hit = self._sums.get(key)
        if hit is None:
            xy = np.ascontiguousarray(self.estimates(model, horizon)[:, 1:, :2])
            hit = self._sums[key] = np.stack((xy, np.cumsum(xy, axis=0)))
        xy, running = hit
        if row == 0:
            return xy[1:].sum(axis=0) if xy.shape[0] > 1 else np.zeros(xy.shape[1:])
        if row == xy.shape[0] - 1:
            return running[row - 1].copy()
        return np.concatenate((running[row - 1 : row], xy[row + 1 :])).sum(axis=0)

    def boxes(self, model: UAVModel, horizon: int) -> np.ndarray:
        """Each estimated path's bounding box over steps 1..H, ``(N, 4)``: min x, max x,
        min y, max y (m)."""
        key = (id(model), horizon)
        hit = self._boxes.get(key)
        if hit is None:
            xy = self.estimates(model, horizon)[:, 1:, :2]
            hit = np.stack(
                (xy[..., 0].min(axis=1), xy[..., 0].max(axis=1),
                 xy[..., 1].min(axis=1), xy[..., 1].max(axis=1)), axis=1
            )  # fmt: skip
            self._boxes[key] = hit
        return hit

    def within(
        self, row: int, own: np.ndarray, reach: float, model: UAVModel, horizon: int
    ) -> np.ndarray:
        """The rows other than ``row`` whose estimated paths may come within ``reach`` m of
        ``own (H, 2)`` at some step (their bounding boxes do): the others do not, exactly."""
        box = np.array([own[:, 0].min(), own[:, 0].max(), own[:, 1].min(), own[:, 1].max()])
        close = box_gaps(box, self.boxes(model, horizon)) <= reach * (1.0 + 1e-9) + 1e-6
        close[row] = False
        return np.flatnonzero(close)


def box_gaps(box: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """Distance ``(M,)`` m from the box ``(4,)`` to each of ``boxes (M, 4)`` (0 where they
    meet): no point of one is closer than that to a point of the other."""
    gx = np.maximum(np.maximum(boxes[:, 0] - box[1], box[0] - boxes[:, 1]), 0.0)
    gy = np.maximum(np.maximum(boxes[:, 2] - box[3], box[2] - boxes[:, 3]), 0.0)
    return np.hypot(gx, gy)
