"""Messages between UAVs and the estimates built from them (docs/method.md).

A UAV broadcasts its measured state and its *assumed* future controls (the unused rest of its
plan, padded to H by holding the last element). Messages from non-neighbours arrive through
relays; a message that is ``age`` steps old is rolled forward by its age before use.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from swarmpc.core.model import UAVModel

__all__ = ["MessageCounts", "PlanMessage", "RelayBuffer", "estimate_many", "pad_controls"]


def pad_controls(controls: np.ndarray, length: int) -> np.ndarray:
    """Pad or cut a control sequence ``(K, 2)`` to ``(length, 2)`` by holding the last element."""
    controls = np.asarray(controls, dtype=float)
    if controls.shape[0] >= length:
        return controls[:length]
    if controls.shape[0] == 0:
        return np.zeros((length, 2))
    tail = np.repeat(controls[-1:], length - controls.shape[0], axis=0)
    return np.concatenate((controls, tail), axis=0)


@dataclass(frozen=True, eq=False)
class PlanMessage:
    """What a UAV tells the others at one step.

    Attributes
    ----------
    sender
        Name of the UAV the message is about.
    step
        Step at which ``state`` was measured.
    state
        Measured state ``[x, y, θ, v]``, shape ``(4,)``.
    controls
        Assumed controls from ``step`` on, shape ``(H, 2)``.
    """

    sender: str
    step: int
    state: np.ndarray
    controls: np.ndarray
    _cache: dict[tuple[int, int], np.ndarray] = field(default_factory=dict, repr=False)

    def estimate(self, model: UAVModel, now: int, horizon: int) -> np.ndarray:
        """Estimated states of the sender at steps ``now .. now+horizon``, shape ``(H+1, 4)``.

        The message is rolled forward by its age ``now − step`` first. Results are cached per
        message (every receiver in one process shares the computation; it depends only on the
        message content, so it is the same wherever it is computed).
        """
        age = now - self.step
        if age < 0:
            raise ValueError(f"message from {self.sender} at step {self.step} used at step {now}")
        key = (age, horizon)
        hit = self._cache.get(key)
        if hit is None:
            controls = pad_controls(self.controls, age + horizon)
            hit = model.rollout(self.state, controls)[age:]
            hit.setflags(write=False)
            self._cache[key] = hit
        return hit


def estimate_many(
    messages: Sequence[PlanMessage], model: UAVModel, now: int, horizon: int
) -> np.ndarray:
    """Every message's :meth:`PlanMessage.estimate` at ``now``, stacked ``(N, H+1, 4)``.

    The messages not yet estimated are rolled forward together, one batched rollout per age
    (the same operations on each row as one message's rollout, so the same values), and each
    message caches its row."""
    missing: dict[int, list[PlanMessage]] = {}
    for m in messages:
        age = now - m.step
        if age < 0:
            raise ValueError(f"message from {m.sender} at step {m.step} used at step {now}")
        if (age, horizon) not in m._cache:
            missing.setdefault(age, []).append(m)
    for age, group in missing.items():
        key = (age, horizon)
        states = np.stack([np.asarray(m.state, dtype=float) for m in group])
        controls = np.stack([pad_controls(m.controls, age + horizon) for m in group])
        rolled = model.rollout(states, controls)[:, age:]
        rolled.setflags(write=False)
        for m, row in zip(group, rolled, strict=True):
            m._cache[key] = row
    if not messages:
        return np.zeros((0, horizon + 1, 4))
    return np.stack([m._cache[(now - m.step, horizon)] for m in messages])


@dataclass
class MessageCounts:
    """Plan messages of one UAV (or all of them): sent and received, with their bytes.

    ``new_plans`` counts the broadcasts that carried a new plan (1 + solves); ``lost`` the
    messages the fault model dropped; ``dropped`` the malformed, oversized or foreign payloads
    refused; ``late_controls`` the steps whose control missed the deadline. The transports
    count into it during a run; ``summary.json`` (``network``) holds it per UAV and in total.
    """

    sent: int = 0
    sent_bytes: int = 0
    received: int = 0
    received_bytes: int = 0
    new_plans: int = 0
    lost: int = 0
    dropped: int = 0
    late_controls: int = 0

    def as_dict(self) -> dict[str, int]:
        return dict(vars(self))


@dataclass
class RelayBuffer:
    """The newest message a UAV holds from every other UAV, and what it still has to forward.

    Parameters
    ----------
    owner
        Name of the UAV that holds the buffer.
    relay_delay_steps
        Steps a received message waits before it is forwarded (0: forwarded in the same step).
    """

    owner: str
    relay_delay_steps: int = 0
    newest: dict[str, PlanMessage] = field(default_factory=dict)
    _pending: list[tuple[int, PlanMessage]] = field(default_factory=list)
    # The table of the step's messages, when ``newest`` holds exactly its messages but the
    # owner's (set by :meth:`hold`, cleared by :meth:`receive`; see swarmpc.control.held).
    shared: Any = None

    @property
    def idle(self) -> bool:
        """Whether nothing waits to be forwarded."""
        return not self._pending

    def hold(self, messages: dict[str, PlanMessage], shared: Any = None) -> None:
        """Hold ``messages`` (sender → message, each newer than what is held, none of them
        to be forwarded: the relay is done), and the ``shared`` table when they are all its
        messages but the owner's."""
        newest = self.newest
        newest.update(messages)
        newest.pop(self.owner, None)
        self.shared = shared

    def receive(self, messages: list[PlanMessage], step: int) -> int:
        """Keep each message that is newer than what is held; return how many were new."""
        self.shared = None
        fresh = 0
        for msg in messages:
            if msg.sender == self.owner:
                continue
            held = self.newest.get(msg.sender)
            if held is not None and held.step >= msg.step:
                continue
            self.newest[msg.sender] = msg
            self._pending.append((step + self.relay_delay_steps, msg))
            fresh += 1
        return fresh

    def to_forward(self, step: int) -> list[PlanMessage]:
        """Messages due for forwarding at ``step``, sorted by sender.

        Each message waits ``relay_delay_steps`` after its arrival; of several due messages from
        one sender only the newest is forwarded, and each is forwarded once.
        """
        newest_due: dict[str, PlanMessage] = {}
        waiting: list[tuple[int, PlanMessage]] = []
        for ready, msg in self._pending:
            if ready > step:
                waiting.append((ready, msg))
                continue
            held = newest_due.get(msg.sender)
            if held is None or msg.step > held.step:
                newest_due[msg.sender] = msg
        self._pending = waiting
        return [newest_due[s] for s in sorted(newest_due)]
